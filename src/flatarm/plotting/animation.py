"""The arm moving: links, the swept region growing, tip and back-end paths, time and motor torques, as GIF or MP4.

:func:`animate` draws one frame per sample of the motion (any Motion: closed
form, ODE, servo) and writes it with matplotlib's Pillow writer (GIF) or
ffmpeg (MP4, when installed).  The swept region of each frame is the
paper's union over the samples so far.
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


@dataclass(frozen=True, eq=False)
class Animation:
    """What :func:`animate` wrote: the file, the motion time of each frame (s), the tip's pixel in each frame."""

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


def animate(motion, out: str | Path, *, obstacles=(), t_end: float | None = None, fps: float = DEFAULT_FPS,
            duration: float | None = None, size=DEFAULT_SIZE, progress=None) -> Animation:
    """Write an animation of ``motion`` to ``out`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    motion : Motion
        Any motion with ``q(t)`` and its ``arm`` (and ``plan`` for the torques).
    t_end : float, optional
        Last motion time shown (s); default the motion's tf.
    fps : float
        Frames per second of playback.
    duration : float, optional
        Playback length (s); default real time (``t_end``); longer is slowed down.
    size : (int, int)
        Width and height (px).
    progress : callable, optional
        ``progress(n_done, n_total)`` as frames render.

    Returns
    -------
    Animation
    """
    from matplotlib import animation as mpl_animation

    from . import _plt, draw_region

    out = Path(out)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise FlatarmError(f"--out {out} must end in .gif or .mp4")
    if out.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise FlatarmError("an MP4 needs the program ffmpeg, which is not installed (apt-get install ffmpeg); "
                           "write a .gif instead")
    arm, plan = motion.arm, getattr(motion, "plan", None)
    tf = float(getattr(motion, "tf", None) or plan.tf)
    t_end = tf if t_end is None else float(t_end)
    times = _frame_times(t_end, fps, duration)
    from ..geometry.swept import swept_region
    from ..kinematics import link_outlines, tip_and_back_end

    fine = np.linspace(0.0, t_end, max(4 * len(times), 200))
    q_fine = motion.q(fine)
    tips, backs = tip_and_back_end(arm, q_fine)
    plt = _plt()
    fig = plt.figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    ax = fig.add_axes([0.08, 0.08, 0.6, 0.84])
    bars = fig.add_axes([0.78, 0.2, 0.18, 0.6])
    reach = sum(arm.lengths) * 1.15e3
    torque = plan.torque(fine) if plan is not None else np.zeros((fine.size, arm.n_motors))
    tmax = max(float(np.abs(torque).max()), 1e-12) * 1.1
    tip_pixels = []

    def draw(k):
        t = times[k]
        upto = max(int(np.searchsorted(fine, t, side="right")), 2)
        ax.clear()
        region = swept_region(links=link_outlines(arm, q_fine[:upto]), check=False)
        draw_region(ax, region.rings, obstacles=obstacles)
        ax.plot(tips[:upto, 0] * 1e3, tips[:upto, 1] * 1e3, color="red", lw=1.0)
        ax.plot(backs[:upto, 0] * 1e3, backs[:upto, 1] * 1e3, color="blue", lw=1.0)
        q = motion.q(np.array([t]))
        for outline in link_outlines(arm, q):
            p = outline[0] * 1e3
            ax.plot(np.r_[p[:, 0], p[:1, 0]] if len(p) > 2 else p[:, 0],
                    np.r_[p[:, 1], p[:1, 1]] if len(p) > 2 else p[:, 1], color="black", lw=2.5)
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach * 0.7, reach)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(f"t = {t:.3f} s, swept area {region.area:.4f} m²", fontsize=10)
        bars.clear()
        now = plan.torque(np.array([min(t, tf)]))[0] if plan is not None and t <= tf else np.zeros(arm.n_motors)
        bars.bar([f"τ{i + 1}" for i in range(arm.n_motors)], now, color="#1f77b4")
        bars.set_ylim(-tmax, tmax)
        bars.set_ylabel("motor torque (N m)")
        bars.axhline(0, color="black", lw=0.5)
        fig.canvas.draw()
        tip = tip_and_back_end(arm, q)[0][0] * 1e3
        tip_pixels.append(ax.transData.transform(tip))
        if progress is not None:
            progress(1, len(times))

    writer = (mpl_animation.PillowWriter(fps=fps) if out.suffix.lower() == ".gif"
              else mpl_animation.FFMpegWriter(fps=fps))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")  # the writers choose the format by the suffix
    try:
        with writer.saving(fig, str(tmp), dpi=100):
            for k in range(len(times)):
                draw(k)
                writer.grab_frame()
        tmp.replace(out)  # atomic: a reader never sees a half-written animation
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)
    return Animation(out, times, np.array(tip_pixels))
