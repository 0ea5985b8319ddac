"""Animations: the expected frames, the final pose in the last one, clear errors."""

import numpy as np
import pytest
from PIL import Image

from flatarm.cli import main
from flatarm.dynamics import ClosedFormMotion
from flatarm.errors import FlatarmError
from flatarm.plotting.animation import animate


def dark_near(frame: Image.Image, pixel, radius: int = 3) -> bool:
    """Whether a black (link) pixel lies within ``radius`` of a display pixel (origin bottom-left)."""
    rgb = np.asarray(frame.convert("RGB"), dtype=int)
    x, y = int(round(pixel[0])), rgb.shape[0] - int(round(pixel[1]))
    patch = rgb[max(y - radius, 0):y + radius + 1, max(x - radius, 0):x + radius + 1]
    return bool((patch.sum(axis=-1) < 150).any())


def test_gif_has_its_frames_and_ends_on_the_final_pose(paper, tmp_path):
    motion = ClosedFormMotion(paper.plan())
    result = animate(motion, tmp_path / "arm.gif", fps=10, duration=1.2, size=(480, 380))
    gif = Image.open(result.path)
    assert gif.n_frames == len(result.frame_times) == 13
    assert result.frame_times[-1] == pytest.approx(paper.tf)
    gif.seek(gif.n_frames - 1)
    assert dark_near(gif, result.tip_pixels[-1])  # the arm is drawn where its final tip is
    gif.seek(0)
    assert not dark_near(gif, result.tip_pixels[-1])  # and was not there at the start


def test_animate_command_and_its_errors(tmp_path, capsys):
    assert main(["animate", "--preset", "prototype", "--fps", "5", "--out", str(tmp_path / "p.gif"), "--quiet"]) == 0
    assert Image.open(tmp_path / "p.gif").n_frames == 4  # 0.6 s at 5 fps: 3 intervals, 4 frames
    assert main(["animate", "--out", str(tmp_path / "p.avi")]) == 2
    assert "must end in .gif or .mp4" in capsys.readouterr().err
    assert main(["animate", "--fps", "500", "--out", str(tmp_path / "p.gif")]) == 2
    assert "fps = 500.0 must be in (0, 120]" in capsys.readouterr().err
    with pytest.raises(FlatarmError, match="at most 5000 frames"):
        animate(ClosedFormMotion(__import__("flatarm").load_preset("paper").plan()), tmp_path / "x.gif",
                fps=100, duration=100)


def test_side_by_side_plain_and_equivalent_arm_end_on_their_final_poses(paper, tmp_path):
    from flatarm.evaluate import EquivalentArmMotion

    equivalent = EquivalentArmMotion.of(paper.arm, paper.q_start, paper.q_end, paper.tf)
    result = animate([ClosedFormMotion(paper.plan()), equivalent], tmp_path / "two.gif", labels=["flat", "rigid"],
                     fps=10, duration=0.6, size=(400, 340))
    gif = Image.open(result.path)
    assert gif.size == (800, 340) and gif.n_frames == len(result.frame_times) == 7
    assert result.tip_pixels.shape == (7, 2, 2)
    last = result.tip_pixels[-1]
    assert last[0][0] < 400 <= last[1][0]  # each tip in its own panel
    gif.seek(gif.n_frames - 1)
    assert dark_near(gif, last[0]) and dark_near(gif, last[1])
    gif.seek(0)
    assert not dark_near(gif, last[0]) and not dark_near(gif, last[1])
    # both arms reach the same tip at the end: the fused chain is the arm with its passive joint straight
    assert np.allclose(last[1] - last[0], [400, 0], atol=1.5)


def test_animate_compare_option(tmp_path, capsys):
    out = tmp_path / "c.gif"
    assert main(["animate", "--fps", "5", "--compare", "robust1", "--out", str(out), "--quiet"]) == 0
    assert Image.open(out).size == (1440, 560)
    assert main(["animate", "--compare", "nonsense", "--out", str(out)]) == 2
    assert "--compare = 'nonsense' must be equivalent, plain, robust1" in capsys.readouterr().err
    with pytest.raises(FlatarmError, match="1 to 3 motions"):
        animate([], tmp_path / "x.gif")
