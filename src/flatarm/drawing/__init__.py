"""Figures drawn from result objects; nothing here computes physics.

matplotlib is imported lazily (with the non-interactive Agg backend when no
backend was chosen), and every function returns the figure it drew.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..base.io import atomic_path
from ..geometry.union import signed_area

_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"]


def _plt():
    import matplotlib

    interactive = matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo")
    if interactive and "MPLBACKEND" not in __import__("os").environ:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, *, formats: Sequence[str] = ("png",), dpi: int = 150) -> list[Path]:
    """Save ``fig`` as ``path`` with each suffix in ``formats``, atomically; closes the figure."""

    plt = _plt()
    path = Path(path)
    out = []
    for fmt in formats:
        target = path.with_suffix("." + fmt)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight")
        out.append(target)
    plt.close(fig)
    return out


def plot_tip_paths(curves: Sequence[tuple[str, np.ndarray]], *, title: str = "", back_ends=None, ax=None):
    """Tip paths (Figures 3, 8): ``curves`` of (label, (N, 2) positions in m); drawn in mm."""
    plt = _plt()
    fig, ax = (plt.subplots(figsize=(6, 5)) if ax is None else (ax.figure, ax))
    for i, (label, xy) in enumerate(curves):
        ax.plot(xy[:, 0] * 1e3, xy[:, 1] * 1e3, color=_COLORS[i % len(_COLORS)], label=label, lw=1.4)
        if back_ends is not None:
            be = back_ends[i]
            ax.plot(be[:, 0] * 1e3, be[:, 1] * 1e3, color=_COLORS[i % len(_COLORS)], lw=1.0, ls="--")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    if any(label for label, _ in curves):
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
    if title:
        ax.set_title(title)
    return fig


def plot_time_series(t_curves: Sequence[tuple[str, np.ndarray, np.ndarray]], *, ylabels: Sequence[str],
                     title: str = "", scale: float = 1.0):
    """Stacked panels, one per column: ``t_curves`` of (label, t (N,), values (N, k)) (Figures 4, 5, 9, 10)."""
    plt = _plt()
    k = len(ylabels)
    fig, axes = plt.subplots(k, 1, figsize=(6.5, 2.2 * k + 0.6), sharex=True, squeeze=False)
    for i, (label, t, values) in enumerate(t_curves):
        for j in range(k):
            axes[j, 0].plot(t, values[:, j] * scale, color=_COLORS[i % len(_COLORS)], label=label, lw=1.3)
    for j, yl in enumerate(ylabels):
        axes[j, 0].set_ylabel(yl)
        axes[j, 0].grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    if title:
        axes[0, 0].set_title(title)
    fig.tight_layout()
    if any(label for label, _, _ in t_curves):
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    return fig


def draw_region(ax, rings, *, color="#9ecae1", edge="#3182bd", obstacles=()):
    """Fill a swept region given as rings (m), drawn in mm; obstacles hatched grey."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    verts, codes = [], []
    for r in rings:
        r = np.asarray(r) * 1e3
        verts.extend(r.tolist() + [r[0].tolist()])
        codes.extend([MplPath.MOVETO] + [MplPath.LINETO] * (len(r) - 1) + [MplPath.CLOSEPOLY])
    if verts:
        # no stroke: zero-area slits and pin-holes of the discrete union would show as lines
        ax.add_patch(PathPatch(MplPath(verts, codes), facecolor=color, edgecolor="none"))
        areas = [abs(float(signed_area(np.asarray(r)))) for r in rings]
        for r, a in zip(rings, areas):
            if a > 1e-4 * max(areas):  # outline the region and real holes, not pin-holes of the union
                r = np.asarray(r) * 1e3
                ax.plot(np.r_[r[:, 0], r[0, 0]], np.r_[r[:, 1], r[0, 1]], color=edge, lw=0.5)
    for ob in obstacles:
        p = np.asarray(ob.polygon) * 1e3
        ax.fill(p[:, 0], p[:, 1], facecolor="#bbbbbb", edgecolor="#444444", hatch="//", lw=0.8, alpha=0.6)


def plot_swept_region(rings, tip: np.ndarray, back_end: np.ndarray, poses: Sequence[list[np.ndarray]] = (), *,
                      title: str = "", obstacles=(), ax=None, area: float | None = None):
    """Figure 7 / 11 style: region filled, tip path red, back-end path blue, poses with white dots.

    Parameters
    ----------
    rings : list of ndarray
        Region boundary rings (m).
    tip, back_end : ndarray, shape (N, 2)
        Paths (m).
    poses : sequence of list of ndarray
        Link outlines at the poses to draw (start and end), each a list of
        (k, 2) arrays (m).
    """
    plt = _plt()
    fig, ax = (plt.subplots(figsize=(5.5, 5)) if ax is None else (ax.figure, ax))
    draw_region(ax, rings, obstacles=obstacles)
    ax.plot(tip[:, 0] * 1e3, tip[:, 1] * 1e3, color="red", lw=1.2, label="tip")
    ax.plot(back_end[:, 0] * 1e3, back_end[:, 1] * 1e3, color="blue", lw=1.2, label="back-end")
    for pose in poses:
        for pts in pose:
            p = np.asarray(pts) * 1e3
            closed = np.vstack([p, p[:1]]) if len(p) > 2 else p
            ax.plot(closed[:, 0], closed[:, 1], color="black", lw=2.2, solid_capstyle="round")
        last = np.asarray(pose[-1]) * 1e3
        ends = last[[0, -1]] if len(last) == 2 else last[[np.argmin(last[:, 0]), np.argmax(last[:, 0])]]
        ax.plot(ends[:, 0], ends[:, 1], "o", mfc="white", mec="black", ms=5, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(alpha=0.3)
    ttl = title + (f"\nA = {area:.4f} m²" if area is not None else "")
    if ttl:
        ax.set_title(ttl, fontsize=10)
    ax.autoscale_view()
    return fig


def plot_contour_map(x: np.ndarray, y: np.ndarray, z: np.ndarray, *, xlabel: str, ylabel: str, zlabel: str,
                     title: str = "", valley: Sequence[tuple[np.ndarray, np.ndarray, str]] = (), ax=None,
                     log: bool = False):
    """Contour map (Figure 12): ``z`` of shape (len(y), len(x)); lighter colours are larger values.

    ``valley`` holds (x points, y points, label) to mark, e.g. the minima;
    ``log`` spaces the levels logarithmically (for quantities spanning decades).
    """
    plt = _plt()
    fig, ax = (plt.subplots(figsize=(6, 5)) if ax is None else (ax.figure, ax))
    levels = 20
    if log:
        finite = z[np.isfinite(z) & (z > 0)]
        levels = np.geomspace(finite.min(), finite.max(), 21) if finite.size else 20
    from matplotlib.colors import LogNorm

    norm = LogNorm() if log else None
    cs = ax.contourf(x, y, z, levels=levels, cmap="viridis", norm=norm)
    ax.contour(x, y, z, levels=levels, colors="k", linewidths=0.3, alpha=0.5)
    cbar = fig.colorbar(cs, ax=ax, label=zlabel)
    if log:
        from matplotlib.ticker import LogFormatterSciNotation, LogLocator

        cbar.locator, cbar.formatter = LogLocator(subs=(1.0, 2.0, 5.0)), LogFormatterSciNotation()
        cbar.update_ticks()
    for i, (vx, vy, label) in enumerate(valley):
        style = dict(marker="o", color="red", ms=3.5) if i == 0 else dict(marker="s", mfc="none", mec="orange", ms=5)
        ax.plot(vx, vy, ls="none", label=label, **style)
    if valley:
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    return fig
