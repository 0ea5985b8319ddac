"""The arm moving: links, the swept region growing, tip and back-end paths, time and motor torques, as GIF or MP4.

:func:`animate` draws one frame per time of the motion (any Motion: closed
form, ODE, servo, or the equivalent fully actuated arm) and writes it with
matplotlib's Pillow writer (GIF) or ffmpeg (MP4, when installed).  Several
motions are drawn side by side on the same clock, say a plain and a robust
plan, or the arm and its equivalent fully actuated arm.  The swept region of
each frame is the paper's union over the samples so far.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError

#: Frames per second and size (px) of an animation unless given.
DEFAULT_FPS = 20
DEFAULT_SIZE = (720, 560)
#: Motions one animation draws side by side at most.
MAX_PANELS = 3
#: Highest frame rate (frames per second).
MAX_FPS = 120.0
#: Most frames of one animation.
MAX_FRAMES = 5000
#: Smallest panel (px): the text takes a fixed 176 px of the width (the arm's y ticks and label, the bars' ticks and
#: label) and 92 px of the height (the two-line title, the x ticks and label) at 100 dpi; the 10-point title (about
#: 230 px wide) must fit above the arm's axes, which then take what the bars (12 %) leave of the width.
MIN_SIZE_PX = (480, 240)
#: Largest frame (px, each direction): a GIF stores its size in 16 bits and matplotlib's Agg canvas is below 2^16.
MAX_FRAME_PX = 65535
#: Bytes of frames a writer may hold: a GIF keeps every frame (RGBA, 4 bytes a pixel) until it is written, an MP4
#: one at a time.
MEMORY_BUDGET_BYTES = 1 << 30
#: Slowest GIF frame rate: a GIF frame lasts at most 655.35 s (16 bits of centiseconds).
MIN_GIF_FPS = 100.0 / 65535
#: Settling shown after tf by ``flatarm animate`` unless given: this many natural periods of the passive joint...
SETTLE_PERIODS = 3.0
#: ...but no more than this many motion times (a very soft spring would otherwise make the video mostly stillness).
SETTLE_MAX_TF = 4.0
#: Playback speed of ``flatarm animate`` unless given (s of motion per s of video): a 0.6 s move plays for 1.2 s.
DEFAULT_SPEED = 0.5
#: Panel layout in pixels, so the text never runs into the arm's axes whatever the size: the arm's axes' left
#: margin (its y ticks and label), the room right of the torque bars (their ticks and label, on that side, away from
#: the arm), the gap between the arm and the bars, the bars' width as a fraction of the panel; the margins below the
#: arm's axes (x ticks and label) and above them (a two-line title).
LEFT_PX, BARS_TEXT_PX, GAP_PX, BARS_WIDTH = 84, 76, 16, 0.12
BOTTOM_PX, TOP_PX = 48, 44
#: Largest turn of any link between two samples of the drawn paths and region (rad): smooth to the eye.
PATH_ANGLE_STEP = 0.05
#: Most samples of the drawn paths and region (each frame redraws the region over those up to its time).
MAX_PATH_SAMPLES = 20000


@dataclass(frozen=True, eq=False)
class Animation:
    """What :func:`animate` wrote: the file, the motion time of each frame (s), and per frame the pixel of each
    panel's tip, shape (frames, 2) for one motion, (frames, panels, 2) for several."""

    path: Path
    frame_times: np.ndarray
    tip_pixels: np.ndarray


def default_settle_time(arm, tf: float) -> float:
    """Time shown after tf unless given (s): :data:`SETTLE_PERIODS` natural periods, at most
    :data:`SETTLE_MAX_TF` motion times ``tf`` (s)."""
    return float(min(SETTLE_PERIODS * arm.natural_period, SETTLE_MAX_TF * tf))


def _playback(t_end: float, duration: float | None, speed: float | None) -> float:
    """Seconds of video: ``duration``, or ``t_end / speed``, or real time."""
    if duration is not None and speed is not None:
        raise FlatarmError(f"give duration ({duration!r} s) or speed ({speed!r}), not both")
    if speed is not None:
        if not (np.isfinite(speed) and speed > 0):
            raise FlatarmError(f"speed = {speed!r} must be > 0: seconds of motion per second of video "
                               "(0.25: slow motion, 1: real time)")
        return t_end / speed
    duration = t_end if duration is None else duration
    if not (np.isfinite(duration) and duration > 0):
        raise FlatarmError(f"duration = {duration!r} s must be > 0 (playback length)")
    return float(duration)


def _frame_times(t_end: float, fps: float, playback: float, gif: bool) -> np.ndarray:
    """Motion times of the frames: ``playback`` seconds of video at ``fps``, at least 2 frames."""
    slowest = max(1.0 / playback, MIN_GIF_FPS if gif else 0.0)  # one frame interval over the playback
    if not (np.isfinite(fps) and slowest <= fps <= MAX_FPS):
        why = (f"at least 2 frames over the {playback:.3g} s of playback" if slowest == 1.0 / playback else
               "a GIF frame lasts at most 655 s")
        raise FlatarmError(f"fps = {fps!r} must be in [{slowest:.3g}, {MAX_FPS:g}] frames per second ({why})")
    count = int(round(playback * fps)) + 1
    if count > MAX_FRAMES:
        raise FlatarmError(f"{playback:.3g} s of playback at {fps:g} fps is {count} frames, more than {MAX_FRAMES}: "
                           "a shorter time after tf, a faster speed, a shorter duration or a lower fps")
    return np.linspace(0.0, t_end, count)


def _checked_size(size, panels: int, frames: int, gif: bool) -> tuple[int, int]:
    """``(width, height)`` of one panel (px), refused unless the frame can be drawn, stored and held in memory."""
    try:
        width, height = (int(v) for v in size)
        if (width, height) != tuple(size):
            raise ValueError
    except (TypeError, ValueError):
        raise FlatarmError(f"size = {size!r} must be two whole numbers of pixels (width, height)") from None
    most_w, most_h = MAX_FRAME_PX // panels, MAX_FRAME_PX
    held = frames if gif else 1
    per_frame = MEMORY_BUDGET_BYTES // (4 * held)  # pixels of one frame within the budget
    if not (MIN_SIZE_PX[0] <= width <= most_w and MIN_SIZE_PX[1] <= height <= most_h):
        raise FlatarmError(f"size = {width} x {height} px must be a width in [{MIN_SIZE_PX[0]}, {most_w}] and a "
                           f"height in [{MIN_SIZE_PX[1]}, {most_h}] px ({panels} panel(s) side by side)")
    if panels * width * height > per_frame:
        raise FlatarmError(f"{held} frame(s) of {panels * width} x {height} px take "
                           f"{4 * held * panels * width * height / 2 ** 30:.3g} GiB while the "
                           f"{'GIF' if gif else 'MP4'} is written, more than {MEMORY_BUDGET_BYTES / 2 ** 30:g} GiB: "
                           f"at most {per_frame // panels:.0f} px a panel (say {int((per_frame / panels) ** 0.5)} x "
                           f"{int((per_frame / panels) ** 0.5)}), fewer frames" + ("" if not gif else " or an MP4"))
    return width, height


def _motor_torque(motion):
    """``torque(t) -> (N, n_motors)`` the motors apply (N m): the motion's own, else its plan's (zero after tf);
    None for a motion with neither (the equivalent fully actuated arm)."""
    if hasattr(motion, "motor_torque"):
        return motion.motor_torque
    plan = getattr(motion, "plan", None)
    return None if plan is None else plan.torque


class _Panel:
    """One motion's axes: the region growing, its paths and pose, and (when it has motor torques) the torque bars."""

    def __init__(self, fig, index: int, size: tuple[int, int], motion, label: str, obstacles, times: np.ndarray,
                 reach_mm: float):
        from ..model.kinematics import tip_and_back_end

        self.motion, self.label, self.obstacles, self.reach = motion, label, obstacles, reach_mm
        torque = _motor_torque(motion)
        self.ax, self.bars = _panel_axes(fig, index, size, with_bars=torque is not None)
        self.fine = _path_times(motion, times)
        self.q_fine = motion.q(self.fine)
        self.tips, self.backs = tip_and_back_end(motion.arm, self.q_fine)
        if torque is not None:  # the scale from every sample, the bars at the frames (which are samples)
            on_fine = np.asarray(torque(self.fine), dtype=float)
            self.torque_at = dict(zip(times.tolist(), on_fine[np.searchsorted(self.fine, times)]))
            self.tmax = max(float(np.abs(on_fine).max()), 1e-12) * 1.1

    def draw(self, t: float) -> np.ndarray:
        """Draw the panel at motion time ``t`` (s, one of the frame times); the tip's position (mm)."""
        from ..geometry.swept import swept_region
        from ..model.kinematics import link_outlines, tip_and_back_end
        from . import draw_region

        arm, ax = self.motion.arm, self.ax
        upto = max(int(np.searchsorted(self.fine, t, side="right")), 2)
        ax.clear()
        region = swept_region(links=link_outlines(arm, self.q_fine[:upto]), check=False)
        draw_region(ax, region.rings, obstacles=self.obstacles)
        ax.plot(self.tips[:upto, 0] * 1e3, self.tips[:upto, 1] * 1e3, color="red", lw=1.0)
        ax.plot(self.backs[:upto, 0] * 1e3, self.backs[:upto, 1] * 1e3, color="blue", lw=1.0)
        q = self.motion.q(np.array([t]))
        for outline in link_outlines(arm, q):
            p = outline[0] * 1e3
            closed = len(p) > 2
            ax.plot(np.r_[p[:, 0], p[:1, 0]] if closed else p[:, 0], np.r_[p[:, 1], p[:1, 1]] if closed else p[:, 1],
                    color="black", lw=2.5)
        ax.set_xlim(-self.reach, self.reach)
        ax.set_ylim(-self.reach * 0.7, self.reach)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        title = f"t = {t:.3f} s, swept area {region.area:.4f} m²"
        ax.set_title(f"{self.label}\n{title}" if self.label else title, fontsize=10)
        if self.bars is not None:
            self._draw_bars(self.torque_at[t])
        return tip_and_back_end(arm, q)[0][0] * 1e3

    def _draw_bars(self, now: np.ndarray) -> None:
        bars = self.bars
        bars.clear()
        bars.bar([f"τ{i + 1}" for i in range(now.size)], now, color="#1f77b4")
        bars.set_ylim(-self.tmax, self.tmax)
        bars.yaxis.tick_right()  # ticks and label on the far side: clear of the arm's axes
        bars.yaxis.set_label_position("right")
        bars.set_ylabel("motor torque (N m)")
        bars.axhline(0, color="black", lw=0.5)


def _path_times(motion, times: np.ndarray) -> np.ndarray:
    """Times (s) of the drawn paths and region: every frame's, and enough that no link turns more than
    :data:`PATH_ANGLE_STEP` between two (uniform if that takes over :data:`MAX_PATH_SAMPLES`)."""
    from ..geometry.convergence import RotationProbe, SamplingLimitError

    t_end = float(times[-1])
    try:
        grid = RotationProbe(lambda t: np.cumsum(motion.q(t), axis=1), 0.0, t_end).grid(PATH_ANGLE_STEP)
    except SamplingLimitError:
        grid = np.empty(MAX_PATH_SAMPLES + 1)
    if grid.size > MAX_PATH_SAMPLES:
        grid = np.linspace(0.0, t_end, MAX_PATH_SAMPLES)
    return np.union1d(grid, times)


def _panel_axes(fig, index: int, size: tuple[int, int], *, with_bars: bool):
    """The arm's axes and the torque bars' (or None) of panel ``index``, placed in pixels (see :data:`LEFT_PX`)."""
    width, height = size
    total = fig.get_figwidth() * fig.dpi
    x0 = index * width
    bars_w = BARS_WIDTH * width if with_bars else 0.0
    bars_x = x0 + width - BARS_TEXT_PX - bars_w
    right = bars_x - GAP_PX if with_bars else x0 + width - GAP_PX
    ax = fig.add_axes([(x0 + LEFT_PX) / total, BOTTOM_PX / height, (right - x0 - LEFT_PX) / total,
                       1 - (BOTTOM_PX + TOP_PX) / height])
    bars = fig.add_axes([bars_x / total, 0.2, bars_w / total, 0.6]) if with_bars else None
    return ax, bars


def _checked_motions(motions, labels) -> tuple[list, list[str]]:
    motions = list(motions) if isinstance(motions, (list, tuple)) else [motions]
    if not 1 <= len(motions) <= MAX_PANELS:
        raise FlatarmError(f"animate draws 1 to {MAX_PANELS} motions side by side, not {len(motions)}")
    labels = [""] * len(motions) if labels is None else [str(x) for x in labels]
    if len(labels) != len(motions):
        raise FlatarmError(f"labels = {labels!r} must name each of the {len(motions)} motions")
    return motions, labels


def animate(motions, out: str | Path, *, labels=None, obstacles=(), t_end: float | None = None,
            fps: float = DEFAULT_FPS, duration: float | None = None, speed: float | None = None, size=DEFAULT_SIZE,
            progress=None) -> Animation:
    """Write an animation of one motion, or of several side by side, to ``out`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    motions : Motion or sequence of Motion
        Motions with ``q(t)``, their ``arm`` and ``tf`` (or ``plan``); up to :data:`MAX_PANELS`, drawn side by side
        on the same clock.  The torque bars show ``motion.motor_torque(t)`` (N m) when the motion has it, else its
        plan's torques (zero after tf); none for a motion with neither.
    labels : sequence of str, optional
        A title per motion.
    t_end : float, optional
        Last motion time shown (s); default the longest motion's tf (see :func:`default_settle_time` for the
        settling ``flatarm animate`` adds).
    fps : float
        Frames per second of playback, at least 2 frames over it and at most :data:`MAX_FPS`.
    duration : float, optional
        Playback length (s); default real time (``t_end``).
    speed : float, optional
        Instead of ``duration``: seconds of motion per second of video (0.25: slow motion, four times slower).
    size : (int, int)
        Width and height (px) of one panel, at least :data:`MIN_SIZE_PX`; several panels make the frame as many
        times wider; the frames must fit :data:`MAX_FRAME_PX` and :data:`MEMORY_BUDGET_BYTES`.
    progress : callable, optional
        ``progress(n_done, n_total)`` as frames render.

    Returns
    -------
    Animation
    """
    out = Path(out)
    gif = out.suffix.lower() == ".gif"
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise FlatarmError(f"--out {out} must end in .gif or .mp4")
    if not gif and shutil.which("ffmpeg") is None:
        raise FlatarmError("an MP4 needs the program ffmpeg, which is not installed (apt-get install ffmpeg); "
                           "write a .gif instead")
    motions, labels = _checked_motions(motions, labels)
    tfs = [float(getattr(m, "tf", None) or m.plan.tf) for m in motions]
    t_end = max(tfs) if t_end is None else float(t_end)
    if not (np.isfinite(t_end) and t_end > 0):
        raise FlatarmError(f"t_end = {t_end!r} s must be > 0 (the last motion time shown)")
    times = _frame_times(t_end, fps, _playback(t_end, duration, speed), gif)
    size = _checked_size(size, len(motions), len(times), gif)
    return _write(motions, labels, obstacles, times, fps, size, out, progress)


def _write(motions, labels, obstacles, times, fps, size, out: Path, progress) -> Animation:
    """Render the frames and write them atomically to ``out``."""
    from matplotlib import animation as mpl_animation

    from . import _plt

    plt = _plt()
    count = len(motions)
    fig = plt.figure(figsize=(count * size[0] / 100, size[1] / 100), dpi=100)
    reach = max(sum(m.arm.lengths) for m in motions) * 1.15e3
    panels = [_Panel(fig, i, size, m, label, obstacles, times, reach)
              for i, (m, label) in enumerate(zip(motions, labels))]
    tip_pixels = []
    writer = (mpl_animation.PillowWriter(fps=fps) if out.suffix.lower() == ".gif"
              else mpl_animation.FFMpegWriter(fps=fps))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")  # the writers choose the format by the suffix
    try:
        with writer.saving(fig, str(tmp), dpi=100):
            for t in times.tolist():
                tips_mm = [p.draw(t) for p in panels]
                fig.canvas.draw()  # an equal-aspect axes takes its final place when drawn: transform after
                tips = [p.ax.transData.transform(tip) for p, tip in zip(panels, tips_mm)]
                tip_pixels.append(tips[0] if count == 1 else tips)
                writer.grab_frame()
                if progress is not None:
                    progress(1, len(times))
        tmp.replace(out)  # atomic: a reader never sees a half-written animation
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)
    return Animation(out, times, np.array(tip_pixels))
