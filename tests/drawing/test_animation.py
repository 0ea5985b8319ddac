"""Animations: the expected frames, the final pose in the last one, clear errors."""

import numpy as np
import pytest
from PIL import Image

import flatarm
from flatarm.analysis.frames import frame_times, motion_frames
from flatarm.base.errors import FlatarmError
from flatarm.cli import main
from flatarm.drawing.animation import animate
from flatarm.dynamics.simulation import ClosedFormMotion


def frames_of(motions, t_end, *, fps, labels=None, **playback):
    """The frames :func:`animate` draws (what ``flatarm animate`` computes first)."""
    return motion_frames(motions, frame_times(t_end, fps=fps, **playback), fps=fps, labels=labels)


def dark_near(frame: Image.Image, pixel, radius: int = 3) -> bool:
    """Whether a black (link) pixel lies within ``radius`` of a display pixel (origin bottom-left)."""
    rgb = np.asarray(frame.convert("RGB"), dtype=int)
    x, y = round(pixel[0]), rgb.shape[0] - round(pixel[1])
    patch = rgb[max(y - radius, 0):y + radius + 1, max(x - radius, 0):x + radius + 1]
    return bool((patch.sum(axis=-1) < 150).any())


def test_gif_has_its_frames_and_ends_on_the_final_pose(paper, tmp_path):
    motion = ClosedFormMotion(flatarm.plan(paper))
    result = animate(frames_of(motion, paper.tf, fps=10, duration=1.2), tmp_path / "arm.gif", size=(480, 380))
    gif = Image.open(result.path)
    assert gif.n_frames == len(result.frame_times) == 13
    assert result.frame_times[-1] == pytest.approx(paper.tf)
    gif.seek(gif.n_frames - 1)
    assert dark_near(gif, result.tip_pixels[-1])  # the arm is drawn where its final tip is
    gif.seek(0)
    assert not dark_near(gif, result.tip_pixels[-1])  # and was not there at the start


def test_animate_command_and_its_errors(tmp_path, capsys):
    assert main(["animate", "--preset", "prototype", "--fps", "5", "--t-after", "0", "--speed", "1",
                 "--out", str(tmp_path / "p.gif"), "--quiet"]) == 0
    assert Image.open(tmp_path / "p.gif").n_frames == 4  # 0.6 s at 5 fps: 3 intervals, 4 frames
    assert main(["animate", "--out", str(tmp_path / "p.avi")]) == 2
    assert "must end in .gif or .mp4" in capsys.readouterr().err
    assert main(["animate", "--fps", "500", "--out", str(tmp_path / "p.gif")]) == 2
    assert "fps = 500.0 must be in [0.184, 120] frames per second" in capsys.readouterr().err  # 5.43 s of playback
    with pytest.raises(FlatarmError, match="is 10001 frames, more than 5000"):
        frame_times(0.6, fps=100, duration=100)
    with pytest.raises(FlatarmError, match="animate draws a Frames record, not ClosedFormMotion: make it with"):
        animate(ClosedFormMotion(flatarm.plan(__import__("flatarm").load_preset("paper"))), tmp_path / "x.gif")


#: Width of each panel side by side (px): the smallest a panel may be.
PANEL = 480


def test_side_by_side_plain_and_equivalent_arm_end_on_their_final_poses(paper, tmp_path):
    from flatarm.dynamics.equivalent import EquivalentArmMotion

    equivalent = EquivalentArmMotion.of(paper.arm, paper.q_start, paper.q_end, paper.tf)
    frames = frames_of([ClosedFormMotion(flatarm.plan(paper)), equivalent], paper.tf, fps=10, duration=0.6,
                       labels=["flat", "rigid"])
    result = animate(frames, tmp_path / "two.gif", size=(PANEL, 340))
    gif = Image.open(result.path)
    assert gif.size == (2 * PANEL, 340) and gif.n_frames == len(result.frame_times) == 7
    assert result.tip_pixels.shape == (7, 2, 2)
    last = result.tip_pixels[-1]
    assert last[0][0] < PANEL <= last[1][0]  # each tip in its own panel
    gif.seek(gif.n_frames - 1)
    assert dark_near(gif, last[0]) and dark_near(gif, last[1])
    gif.seek(0)
    assert not dark_near(gif, last[0]) and not dark_near(gif, last[1])
    # both arms reach the same tip at the end: the fused chain is the arm with its passive joint straight (the
    # equivalent arm has no torques, hence no bars: its arm's axes are wider, its scale larger)
    assert abs(last[1][1] - last[0][1]) < 30


def test_animate_compare_option(tmp_path, capsys):
    out = tmp_path / "c.gif"
    assert main(["animate", "--fps", "5", "--speed", "1", "--t-after", "0", "--compare", "robust1", "--out", str(out),
                 "--quiet"]) == 0
    assert Image.open(out).size == (1440, 560)
    assert main(["animate", "--compare", "nonsense", "--out", str(out)]) == 2
    assert "--compare = 'nonsense' must be equivalent, plain, robust1" in capsys.readouterr().err
    with pytest.raises(FlatarmError, match="1 to 3 motions"):
        motion_frames([], [0.0, 1.0])


# ---------------------------------------------------------------------------
# issue 19: the settling shown, a playback speed, the motors' torques, a layout whose text stays clear, sizes refused

#: The GIF stores frame durations in milliseconds rounded to 10 ms (centiseconds).
GIF_DURATION_TOL_MS = 10


def test_the_command_shows_the_settling_at_half_speed_by_default(paper, tmp_path, capsys):
    """Issue 19: ``flatarm animate`` wrote 13 frames, 0 to tf = 0.6 s; now 0 to tf + 3 natural periods (3 x 0.7045 s)
    at half speed: 5.427 s of video, 12 frames at 2 fps."""
    out = tmp_path / "a.gif"
    assert main(["animate", "--fps", "2", "--width", "480", "--height", "240", "--out", str(out)]) == 0
    t_end = paper.tf + 3 * paper.arm.natural_period
    frames = round(t_end / 0.5 * 2) + 1
    assert t_end == pytest.approx(2.7135, abs=1e-4) and frames == 12
    assert f"({frames} frames, 0 to 2.71 s of motion)" in capsys.readouterr().out
    gif = Image.open(out)
    assert gif.n_frames == frames and abs(gif.info["duration"] - 500) <= GIF_DURATION_TOL_MS


def test_the_settling_is_at_most_four_motion_times(paper):
    from flatarm.analysis.frames import default_settle_time

    soft = paper.with_changes(stiffness=paper.arm.stiffness[0] / 100)  # a natural period 10 x longer: 7 s
    assert default_settle_time(paper.arm, paper.tf) == pytest.approx(3 * 0.704518, rel=1e-5)
    assert default_settle_time(soft.arm, soft.tf) == pytest.approx(4 * paper.tf)


def test_speed_sets_the_motion_each_frame_covers(paper, tmp_path):
    """--speed 0.25: a second of video covers 0.25 s of motion, so frames at 4 fps are 0.0625 s of motion apart."""
    result = animate(frames_of(ClosedFormMotion(flatarm.plan(paper)), 1.0, fps=4, speed=0.25), tmp_path / "slow.gif",
                     size=(480, 240))
    assert np.allclose(np.diff(result.frame_times), 0.25 / 4) and result.frame_times[-1] == 1.0
    assert len(result.frame_times) == 17  # 4 s of video at 4 fps
    assert abs(Image.open(result.path).info["duration"] - 250) <= GIF_DURATION_TOL_MS  # the record's fps, written
    with pytest.raises(FlatarmError, match=r"give duration \(2.0 s\) or speed \(0.5\), not both"):
        frame_times(1.0, speed=0.5, duration=2.0)


def _panel(motion, times, size=(720, 560)):
    from flatarm.drawing import _plt
    from flatarm.drawing.animation import _Panel

    fig = _plt().figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    frames = motion_frames(motion, times, labels=["a label"])
    return fig, _Panel(fig, 0, size, frames.panels[0], (), 400.0)


def test_the_bars_show_the_torques_the_motors_apply(paper):
    """A servo drive on an arm whose spring is 30 % stiff: after tf the motors hold against the passive link's swing
    (inverse dynamics, ``motion.motor_torque``), where the plan's torques are zero."""
    from flatarm.dynamics.servo import ServoMotion

    real = paper.arm.with_spring(paper.arm.stiffness[0] * 1.3)
    motion = ServoMotion(flatarm.plan(paper), arm=real, t_after=1.0)
    times = [0.3, 1.2]
    _fig, panel = _panel(motion, times)
    expected = motion.motor_torque(np.array(times))
    assert np.abs(expected[1]).max() > 1e-3 and np.all(flatarm.plan(paper).torque(np.array([1.2])) == 0)
    for k, (t, want) in enumerate(zip(times, expected)):
        panel.draw(k, t)
        assert [b.get_height() for b in panel.bars.patches] == pytest.approx(want.tolist(), rel=1e-12, abs=1e-15)
    assert panel.tmax >= np.abs(expected).max()


def test_a_plan_without_motor_torque_shows_its_own_zero_after_tf(paper):
    class PlanOnly:  # a motion with a plan and no motor_torque: the bars are the plan's torques
        def __init__(self, motion):
            self.plan, self.arm, self.tf, self.q = motion.plan, motion.arm, motion.plan.tf, motion.q

    _fig, panel = _panel(PlanOnly(ClosedFormMotion(flatarm.plan(paper))), [0.3, 1.0])
    panel.draw(0, 0.3)
    assert [b.get_height() for b in panel.bars.patches] == pytest.approx(flatarm.plan(paper).torque([0.3])[0].tolist())
    panel.draw(1, 1.0)
    assert [b.get_height() for b in panel.bars.patches] == [0.0, 0.0]


@pytest.mark.parametrize("size", [(720, 560), (480, 240), (1200, 900)])
def test_the_text_stays_clear_of_the_arm_and_inside_the_frame(paper, size):
    """Issue 19: the torque label ran into the arm's axes; the arm's y label was clipped at the left edge."""
    fig, panel = _panel(ClosedFormMotion(flatarm.plan(paper)), [0.0, 0.3], size)
    panel.draw(1, 0.3)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    arm = panel.ax.get_window_extent(renderer)
    torque_label = panel.bars.yaxis.label.get_window_extent(renderer)
    assert torque_label.x0 > arm.x1  # right of the arm's axes, not over it
    bars_text = panel.bars.get_tightbbox(renderer)
    assert bars_text.x0 > arm.x1 and bars_text.x1 <= size[0]
    arm_text = panel.ax.get_tightbbox(renderer)
    assert arm_text.x0 >= 0 and arm_text.y0 >= 0 and arm_text.y1 <= size[1]
    assert not panel.ax.title.get_window_extent(renderer).overlaps(bars_text)


@pytest.mark.parametrize("argv, message", [
    (["--fps", "0.001"], "fps = 0.001 must be in [0.184, 120] frames per second (at least 2 frames over the 5.43 s"),
    (["--width", "0"], "size = 0 x 560 px must be a width in [480, 65535] and a height in [240, 65535] px"),
    (["--width=-5"], "size = -5 x 560 px must be a width in [480, 65535]"),
    (["--width", "100000"], "size = 100000 x 560 px must be a width in [480, 65535]"),
    (["--width", "800", "--compare", "plain", "--width", "40000"], "width in [480, 32767]"),
    (["--height", "10"], "a height in [240, 65535] px"),
    (["--width", "8000", "--height", "8000"], "110 frame(s) of 8000 x 8000 px take 26.2 GiB while the GIF is "
                                              "written, more than 1 GiB: at most 2440322 px a panel"),
    (["--speed", "0"], "speed = 0.0 must be > 0"),
    (["--speed", "nan"], "speed = nan must be > 0"),
    (["--speed", "1e-9"], "2.71e+09 s of playback at 20 fps is 54271059334 frames, more than 5000"),
    (["--duration", "-1"], "duration = -1.0 s must be > 0"),
    (["--t-after", "-1"], "--t-after = -1.0 s must be >= 0"),
    (["--t-after", "inf"], "--t-after = inf s must be >= 0"),
    (["--speed", "1", "--duration", "2"], "argument --duration: not allowed with argument --speed"),
])
def test_bad_sizes_and_rates_are_one_line_with_the_valid_range(tmp_path, capsys, argv, message):
    out = tmp_path / "x.gif"
    assert main(["animate", "--out", str(out), "--quiet"] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and not out.exists()


def test_an_interrupted_write_leaves_the_previous_animation_and_no_partial_file(paper, tmp_path):
    """The write goes through base.io's atomic helper: a failure mid-way keeps what was there."""
    out = tmp_path / "arm.gif"
    out.write_bytes(b"the previous animation")

    def fail_at_the_third_frame(done, total, seen=[]):  # noqa: B006 - counts the calls of this one write
        seen.append(done)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        animate(frames_of(ClosedFormMotion(flatarm.plan(paper)), paper.tf, fps=5), out, size=(480, 240),
                progress=fail_at_the_third_frame)
    assert out.read_bytes() == b"the previous animation" and list(tmp_path.iterdir()) == [out]
