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
