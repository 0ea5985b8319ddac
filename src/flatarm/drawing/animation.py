"""The arm moving: links, the swept region growing, tip and back-end paths, time and motor torques, as GIF or MP4.

:func:`animate` draws a :class:`~flatarm.analysis.frames.Frames` record
(:func:`flatarm.analysis.frames.motion_frames`: every frame's poses, region
so far, paths and torques, computed there) and writes it with matplotlib's
Pillow writer (GIF) or ffmpeg (MP4, when installed).  Several motions are
drawn side by side on the same clock, say a plain and a robust plan, or the
arm and its equivalent fully actuated arm.  Nothing here computes: a frame
is drawn from the record alone.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# the timeline's constants and default_settle_time are the analysis layer's; named here too, where the CLI reads them
from ..analysis.frames import (  # noqa: F401
    DEFAULT_FPS,
    DEFAULT_SPEED,
    MAX_FPS,
    MAX_MOTIONS,
    SETTLE_MAX_TF,
    SETTLE_PERIODS,
    Frames,
    default_settle_time,
)
from ..base.errors import FlatarmError
from ..base.io import atomic_path
from . import _plt, draw_region

#: Motions one animation draws side by side at most (the frames' limit).
MAX_PANELS = MAX_MOTIONS
#: Size (px) of a panel unless given.
DEFAULT_SIZE = (720, 560)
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
#: Panel layout in pixels, so the text never runs into the arm's axes whatever the size: the arm's axes' left
#: margin (its y ticks and label), the room right of the torque bars (their ticks and label, on that side, away from
#: the arm), the gap between the arm and the bars, the bars' width as a fraction of the panel; the margins below the
#: arm's axes (x ticks and label) and above them (a two-line title).
LEFT_PX, BARS_TEXT_PX, GAP_PX, BARS_WIDTH = 84, 76, 16, 0.12
BOTTOM_PX, TOP_PX = 48, 44
#: Room above the largest torque on the bars' scale (a fraction of it).
TORQUE_HEADROOM = 1.1


@dataclass(frozen=True, eq=False)
class Animation:
    """What :func:`animate` wrote: the file, the motion time of each frame (s), and per frame the pixel of each
    panel's tip, shape (frames, 2) for one motion, (frames, panels, 2) for several."""

    path: Path
    frame_times: np.ndarray
    tip_pixels: np.ndarray


def check_animation(out: str | Path, *, size=DEFAULT_SIZE, panels: int = 1, frames: int = 2,
                    fps: float = DEFAULT_FPS) -> tuple[Path, tuple[int, int]]:
    """Refuse, before anything is computed, an animation :func:`animate` could not write.

    Parameters
    ----------
    out : path
        ``.gif`` or ``.mp4`` (which needs the program ffmpeg).
    size : (int, int)
        Width and height (px) of one panel, at least :data:`MIN_SIZE_PX`; ``panels`` side by side make the frame
        as many times wider; the frames must fit :data:`MAX_FRAME_PX` and :data:`MEMORY_BUDGET_BYTES`.
    panels, frames : int
        Motions side by side, and frames.
    fps : float
        Frames per second of playback (a GIF: at least :data:`MIN_GIF_FPS`).

    Returns
    -------
    out : Path
    size : (int, int)
    """
    out = Path(out)
    gif = out.suffix.lower() == ".gif"
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise FlatarmError(f"--out {out} must end in .gif or .mp4")
    if not gif and shutil.which("ffmpeg") is None:
        raise FlatarmError("an MP4 needs the program ffmpeg, which is not installed (apt-get install ffmpeg); "
                           "write a .gif instead")
    if gif and not fps >= MIN_GIF_FPS:
        raise FlatarmError(f"fps = {fps!r} must be in [{MIN_GIF_FPS:.3g}, {MAX_FPS:g}] frames per second for a GIF "
                           "(a GIF frame lasts at most 655 s); write an MP4 instead")
    return out, _checked_size(size, panels, frames, gif)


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


class _Panel:
    """One motion's axes, drawn from its :class:`~flatarm.analysis.frames.MotionFrames`: the region so far, the
    paths and the pose, and (when it has motor torques) the torque bars."""

    def __init__(self, fig, index: int, size: tuple[int, int], frames, obstacles, reach_mm: float):
        self.frames, self.obstacles, self.reach = frames, obstacles, reach_mm
        with_bars = frames.motor_torques is not None
        self.ax, self.bars = _panel_axes(fig, index, size, with_bars=with_bars)
        self._drawn = {}  # per axes, the artists the last frame added
        if with_bars:
            self.tmax = max(frames.peak_motor_torque, 1e-12) * TORQUE_HEADROOM

    def _clear(self, ax) -> None:
        """Remove what the last frame drew on ``ax``; what stays is what ``ax.clear()`` would rebuild the same (the
        ticks above all, a third of a frame's time to make again), set again by every frame."""
        for artist in self._drawn.get(ax, ()):
            artist.remove()
        self._drawn[ax] = set(ax.get_children())

    def _added(self, ax) -> None:
        """Note what this frame drew on ``ax`` (after :meth:`_clear`), in the order it was added."""
        before = self._drawn[ax]
        self._drawn[ax] = [a for a in ax.get_children() if a not in before]

    def draw(self, k: int, t: float) -> np.ndarray:
        """Draw frame ``k``, at motion time ``t`` (s); the tip's position (mm)."""
        f, ax = self.frames, self.ax
        upto = f.path_counts[k]
        self._clear(ax)
        draw_region(ax, f.regions[k], obstacles=self.obstacles)
        ax.plot(f.tip_path[:upto, 0] * 1e3, f.tip_path[:upto, 1] * 1e3, color="red", lw=1.0)
        ax.plot(f.back_end_path[:upto, 0] * 1e3, f.back_end_path[:upto, 1] * 1e3, color="blue", lw=1.0)
        for outline in f.poses:
            p = outline[k] * 1e3
            closed = len(p) > 2
            ax.plot(np.r_[p[:, 0], p[:1, 0]] if closed else p[:, 0], np.r_[p[:, 1], p[:1, 1]] if closed else p[:, 1],
                    color="black", lw=2.5)
        ax.set_xlim(-self.reach, self.reach)
        ax.set_ylim(-self.reach * 0.7, self.reach)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        title = f"t = {t:.3f} s, swept area {f.region_areas[k]:.4f} m²"
        ax.set_title(f"{f.label}\n{title}" if f.label else title, fontsize=10)
        self._added(ax)
        if self.bars is not None:
            self._draw_bars(f.motor_torques[k])
        return f.tip[k] * 1e3

    def _draw_bars(self, now: np.ndarray) -> None:
        bars = self.bars
        self._clear(bars)
        bars.bar([f"τ{i + 1}" for i in range(now.size)], now, color="#1f77b4")
        bars.set_ylim(-self.tmax, self.tmax)
        bars.yaxis.tick_right()  # ticks and label on the far side: clear of the arm's axes
        bars.yaxis.set_label_position("right")
        bars.set_ylabel("motor torque (N m)")
        bars.axhline(0, color="black", lw=0.5)
        self._added(bars)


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


def animate(frames: Frames, out: str | Path, *, obstacles=(), size=DEFAULT_SIZE, progress=None) -> Animation:
    """Write the frames of one motion, or of several side by side, to ``out`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    frames : Frames
        What to draw (:func:`flatarm.analysis.frames.motion_frames`); its ``fps`` is the playback rate.  The torque
        bars show each panel's ``motor_torques``; none for a panel without.
    out : path
        ``.gif`` or ``.mp4`` (which needs ffmpeg); written atomically.
    obstacles : sequence of Obstacle
        Drawn in every panel.
    size : (int, int)
        Width and height (px) of one panel (see :func:`check_animation`).
    progress : callable, optional
        ``progress(n_done, n_total)`` as frames render.

    Returns
    -------
    Animation
    """
    if not isinstance(frames, Frames):
        raise FlatarmError(f"animate draws a Frames record, not {type(frames).__name__}: make it with "
                           "flatarm.analysis.frames.motion_frames(motions, frame_times(t_end, fps=...))")
    out, size = check_animation(out, size=size, panels=len(frames.panels), frames=len(frames.times), fps=frames.fps)
    return _write(frames, obstacles, size, out, progress)


def _write(frames: Frames, obstacles, size, out: Path, progress) -> Animation:
    """Render the frames and write them atomically to ``out``."""
    from matplotlib import animation as mpl_animation

    plt = _plt()
    count, times = len(frames.panels), frames.times
    fig = plt.figure(figsize=(count * size[0] / 100, size[1] / 100), dpi=100)
    reach = max(p.reach_m for p in frames.panels) * 1.15e3
    panels = [_Panel(fig, i, size, p, obstacles, reach) for i, p in enumerate(frames.panels)]
    tip_pixels = []
    writer = (mpl_animation.PillowWriter(fps=frames.fps) if out.suffix.lower() == ".gif"
              else mpl_animation.FFMpegWriter(fps=frames.fps))
    try:
        # atomic: a reader never sees a half-written animation; the writers choose the format by the suffix
        with atomic_path(out, keep_suffix=True) as tmp, writer.saving(fig, str(tmp), dpi=100):
            for k, t in enumerate(times.tolist()):
                tips_mm = [p.draw(k, t) for p in panels]
                # the writer draws the frame (once: a canvas.draw() before it drew every frame twice), and an
                # equal-aspect axes takes its final place when drawn: transform after
                writer.grab_frame()
                tips = [p.ax.transData.transform(tip) for p, tip in zip(panels, tips_mm)]
                tip_pixels.append(tips[0] if count == 1 else tips)
                if progress is not None:
                    progress(1, len(times))
    finally:
        plt.close(fig)
    return Animation(out, times, np.array(tip_pixels))
