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

from ..errors import FlatarmError

#: Frames per second and size (px) of an animation unless given.
DEFAULT_FPS = 20
DEFAULT_SIZE = (720, 560)
#: Motions one animation draws side by side at most.
MAX_PANELS = 3


@dataclass(frozen=True, eq=False)
class Animation:
    """What :func:`animate` wrote: the file, the motion time of each frame (s), and per frame the pixel of each
    panel's tip, shape (frames, 2) for one motion, (frames, panels, 2) for several."""

    path: Path
    frame_times: np.ndarray
    tip_pixels: np.ndarray


def _frame_times(t_end: float, fps: float, duration: float | None) -> np.ndarray:
    """Motion times of the frames: ``duration`` seconds of playback (default: real time) at ``fps``."""
    if not (fps > 0 and np.isfinite(fps)) or fps > 120:
        raise FlatarmError(f"fps = {fps!r} must be in (0, 120] frames per second")
    duration = t_end if duration is None else duration
    if not (duration > 0 and np.isfinite(duration)) or duration * fps > 5000:
        raise FlatarmError(f"duration = {duration!r} s must be > 0 and give at most 5000 frames at {fps:g} fps")
    count = max(int(round(duration * fps)) + 1, 2)
    return np.linspace(0.0, t_end, count)


class _Panel:
    """One motion's axes: the region growing, its paths and pose, and (when it has a plan) its torque bars."""

    def __init__(self, fig, box, motion, label: str, obstacles, t_end: float, samples: int, reach_mm: float):
        from ..kinematics import tip_and_back_end

        x0, width = box
        self.motion, self.label, self.obstacles, self.reach = motion, label, obstacles, reach_mm
        self.plan = getattr(motion, "plan", None)
        self.tf = float(getattr(motion, "tf", None) or self.plan.tf)
        self.ax = fig.add_axes([x0 + 0.1 * width, 0.08, 0.62 * width, 0.84])
        self.bars = fig.add_axes([x0 + 0.8 * width, 0.2, 0.16 * width, 0.6]) if self.plan is not None else None
        self.fine = np.linspace(0.0, t_end, samples)
        self.q_fine = motion.q(self.fine)
        self.tips, self.backs = tip_and_back_end(motion.arm, self.q_fine)
        torque = self.plan.torque(self.fine) if self.plan is not None else np.zeros((1, 1))
        self.tmax = max(float(np.abs(torque).max()), 1e-12) * 1.1

    def draw(self, t: float) -> np.ndarray:
        """Draw the panel at motion time ``t``; the tip's position (mm)."""
        from ..geometry.swept import swept_region
        from ..kinematics import link_outlines, tip_and_back_end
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
            bars = self.bars
            bars.clear()
            now = self.plan.torque(np.array([t]))[0] if t <= self.tf else np.zeros(arm.n_motors)
            bars.bar([f"τ{i + 1}" for i in range(arm.n_motors)], now, color="#1f77b4")
            bars.set_ylim(-self.tmax, self.tmax)
            bars.set_ylabel("motor torque (N m)")
            bars.axhline(0, color="black", lw=0.5)
        return tip_and_back_end(arm, q)[0][0] * 1e3


def _checked_motions(motions, labels) -> tuple[list, list[str]]:
    motions = list(motions) if isinstance(motions, (list, tuple)) else [motions]
    if not 1 <= len(motions) <= MAX_PANELS:
        raise FlatarmError(f"animate draws 1 to {MAX_PANELS} motions side by side, not {len(motions)}")
    labels = [""] * len(motions) if labels is None else [str(x) for x in labels]
    if len(labels) != len(motions):
        raise FlatarmError(f"labels = {labels!r} must name each of the {len(motions)} motions")
    return motions, labels


def animate(motions, out: str | Path, *, labels=None, obstacles=(), t_end: float | None = None,
            fps: float = DEFAULT_FPS, duration: float | None = None, size=DEFAULT_SIZE, progress=None) -> Animation:
    """Write an animation of one motion, or of several side by side, to ``out`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    motions : Motion or sequence of Motion
        Motions with ``q(t)``, their ``arm`` and ``tf`` (or ``plan``, whose torques are drawn); up to
        :data:`MAX_PANELS`, drawn side by side on the same clock.
    labels : sequence of str, optional
        A title per motion.
    t_end : float, optional
        Last motion time shown (s); default the longest motion's tf.
    fps : float
        Frames per second of playback.
    duration : float, optional
        Playback length (s); default real time (``t_end``); longer is slowed down.
    size : (int, int)
        Width and height (px) of one panel; several panels make the frame as many times wider.
    progress : callable, optional
        ``progress(n_done, n_total)`` as frames render.

    Returns
    -------
    Animation
    """
    from matplotlib import animation as mpl_animation

    from . import _plt

    out = Path(out)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise FlatarmError(f"--out {out} must end in .gif or .mp4")
    if out.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise FlatarmError("an MP4 needs the program ffmpeg, which is not installed (apt-get install ffmpeg); "
                           "write a .gif instead")
    motions, labels = _checked_motions(motions, labels)
    tfs = [float(getattr(m, "tf", None) or m.plan.tf) for m in motions]
    t_end = max(tfs) if t_end is None else float(t_end)
    times = _frame_times(t_end, fps, duration)
    plt = _plt()
    count = len(motions)
    fig = plt.figure(figsize=(count * size[0] / 100, size[1] / 100), dpi=100)
    reach = max(sum(m.arm.lengths) for m in motions) * 1.15e3
    samples = max(4 * len(times), 200)
    panels = [_Panel(fig, (i / count, 1.0 / count), m, label, obstacles, t_end, samples, reach)
              for i, (m, label) in enumerate(zip(motions, labels))]
    tip_pixels = []
    writer = (mpl_animation.PillowWriter(fps=fps) if out.suffix.lower() == ".gif"
              else mpl_animation.FFMpegWriter(fps=fps))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")  # the writers choose the format by the suffix
    try:
        with writer.saving(fig, str(tmp), dpi=100):
            for t in times:
                tips_mm = [p.draw(float(t)) for p in panels]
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
