"""The paper's figures, one function each, drawn from the saved studies (Datasets); nothing computed here.

Each function returns its figure; :func:`flatarm.paper.report.draw_figures`
saves them as ``figureNN.{png,svg}``.
"""

from __future__ import annotations

import numpy as np

from . import _plt, draw_region, plot_contour_map, plot_swept_region, plot_time_series, plot_tip_paths

_LINK_COLORS = ["#1f77b4", "#2ca02c", "#d62728"]


def _curves(ds, dim: str, var: str, label_format: str, with_time: bool):
    out = []
    for v in ds[dim].values:
        row = ds.sel({dim: v})
        out.append((label_format.format(v), row.t.values, row[var].values) if with_time
                   else (label_format.format(v), row[var].values))
    return out


def figure_tip_paths(ds, dim: str, label_format: str, title: str):
    """Figures 3 and 8: the end-effector paths for every value of ``dim`` of a trajectory study."""
    return plot_tip_paths(_curves(ds, dim, "tip", label_format, False), title=title)


def figure_joint_variables(ds, dim: str, label_format: str, title: str):
    """Figures 4 and 9: the joint variables (deg) against time."""
    n = ds.sizes["joint"]
    return plot_time_series(_curves(ds, dim, "q", label_format, True), ylabels=[f"q{i + 1} (deg)" for i in range(n)],
                            scale=180 / np.pi, title=title)


def figure_motor_torques(ds, dim: str, label_format: str, title: str):
    """Figures 5 and 10: the motor torques (N m) against time."""
    n = ds.sizes["motor"]
    return plot_time_series(_curves(ds, dim, "torque", label_format, True),
                            ylabels=[f"τ{i + 1} (N m)" for i in range(n)], title=title)


def figure_sweep_step(outlines, per_link, union, title: str = "Figure 6: area swept between two configurations"):
    """Figure 6: (a) each link's quadrilaterals over one step, (b) their union (see ``paper.studies.figure06_data``)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), sharex=True, sharey=True)
    for i, (pieces, color) in enumerate(zip(per_link, _LINK_COLORS)):
        for j, piece in enumerate(pieces):
            p = np.vstack([piece, piece[:1]]) * 1e3
            axes[0].fill(p[:, 0], p[:, 1], color=color, alpha=0.35, lw=0.8, ec=color,
                         label=f"link {i + 1}" if j == 0 else None)
    axes[0].legend(fontsize=8, loc="lower left")
    draw_region(axes[1], union)
    for ax, panel in zip(axes, ("(a) quadrilaterals of each link (bow-ties split)", "(b) their union")):
        for outline in outlines:
            for k in (0, 1):
                ax.plot(outline[k, :, 0] * 1e3, outline[k, :, 1] * 1e3, "k-", lw=1.5)
        ax.set_aspect("equal")
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel("x (mm)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y (mm)")
    fig.suptitle(title)
    return fig


def figure_swept_regions(panels, title: str):
    """Figures 7 and 11: four swept regions, ``panels`` of (rings, tip, back_end, poses, area, label)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10, 9))
    for ax, (rings, tip, back_end, poses, area, label), letter in zip(axes.ravel(), panels, "abcd"):
        plot_swept_region(rings, tip, back_end, poses, ax=ax, area=area, title=f"({letter}) {label}")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def figure_map(m, title: str = "Figure 12"):
    """Figure 12: (a) torque cost, (b) swept area with its valley of minima, over (tf, natural period)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    x, y = m.tf.values, m.natural_period.values
    plot_contour_map(x, y, m.torque_cost.transpose("natural_period", "tf").values, xlabel="motion time tf (s)",
                     ylabel="natural period T (s)", zlabel="Σ ∫τ² dt (N² m² s), log scale", title="(a) torque cost",
                     ax=axes[0], log=True)
    valley = [(m.tf_at_min.values, y, "min over tf, per T"), (x, m.natural_period_at_min.values, "min over T, per tf")]
    plot_contour_map(x, y, m.swept_area_m2.transpose("natural_period", "tf").values, xlabel="motion time tf (s)",
                     ylabel="natural period T (s)", zlabel="swept area (m²)", title="(b) swept area, valley of minima",
                     valley=valley, ax=axes[1])
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def figure_prototype(rings, tip, back_end, measured: dict | None, title: str):
    """Figures 14-16: the prototype's model region and paths, with the measured paths when given."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 5))
    draw_region(ax, rings, color="#deebf7", edge="#9ecae1")
    paths = [("model", tip, back_end, "#1f77b4")]
    if measured:
        paths.append(("measured", np.asarray(measured["tip_m"]), np.asarray(measured["back_end_m"]), "#ff7f0e"))
    for source, tip_xy, back_xy, color in paths:
        ax.plot(tip_xy[:, 0] * 1e3, tip_xy[:, 1] * 1e3, color=color, label=f"{source} tip")
        ax.plot(back_xy[:, 0] * 1e3, back_xy[:, 1] * 1e3, "--", color=color, label=f"{source} back-end")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(fontsize=8)
    ax.set_title(title + ("" if measured else " (model only: no measured data given)"), fontsize=10)
    return fig
