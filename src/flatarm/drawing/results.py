"""Figures of one simulation, of a study result and of a measured run; drawn from results only."""

from __future__ import annotations

import numpy as np

from . import plot_contour_map, plot_swept_region, plot_time_series, plot_tip_paths

#: Settle times (s) below which the settle figure's axis is linear (above: logarithmic), so that 0 s is drawn.
SETTLE_LINEAR_S = 0.01


def simulation_figures(evaluation, poses=(), obstacles=()):
    """(name, figure) of an :class:`~flatarm.analysis.evaluate.Evaluation`: joints, torques, paths and, with an area, swept.

    ``poses`` are the start and end link outlines to draw on the swept region (lists of (k, 2) arrays, m).
    """
    r, arm = evaluation.result, evaluation.plan.arm
    yield "joints", plot_time_series([("", r.t, r.q)], ylabels=[f"q{i + 1} (deg)" for i in range(arm.n_links)],
                                     scale=180 / np.pi, title="Joint variables")
    yield "torques", plot_time_series([("", r.t, r.torque)], ylabels=[f"τ{i + 1} (N m)" for i in range(arm.n_motors)],
                                      title="Motor torques")
    yield "paths", plot_tip_paths([("tip", r.tip)], back_ends=[r.back_end], title="Tip (solid) and back-end (dashed)")
    if evaluation.area is not None:
        yield "swept", plot_swept_region(evaluation.area.region.rings, r.tip, r.back_end, poses, obstacles=obstacles,
                                         area=evaluation.area.area, title="Swept region")


def study_figures(ds):
    """(name, figure) for every output of a study Dataset: contour maps over its first two dimensions, or lines.

    Outputs with an extra dimension (per motor or joint) show its first entry;
    dimensions past the second are taken at their first value.
    """
    dims = list(ds["status"].dims)
    names = [v for v in ds.data_vars if v not in ("status", "message") and ds[v].dims[: len(dims)] == tuple(dims)]
    for name in names:
        da = ds[name]
        da = da.isel({d: 0 for d in da.dims if d not in dims[:2]})
        label = f"{name} ({da.attrs.get('units', '')})"
        if len(dims) >= 2:
            a, b = dims[0], dims[1]
            fig = plot_contour_map(ds[b].values, ds[a].values, da.transpose(a, b).values, xlabel=b, ylabel=a,
                                   zlabel=label, title=name)
        else:
            fig = plot_time_series([("", ds[dims[0]].values, da.values[:, None])], ylabels=[name], title=name)
            fig.axes[-1].set_xlabel(dims[0])
        yield name, fig


def comparison_figure(result):
    """Measured against modelled tip and back-end paths of one run (a ``bench.records.Comparison``)."""
    curves = [("model tip", result.model_tip_m), ("measured tip", result.tip_m)]
    return plot_tip_paths(curves, back_ends=[result.model_back_end_m, result.back_end_m],
                          title=f"tf = {result.tf_s} s: tip (solid), back-end (dashed)")


def design_figure(rings, default_rings, obstacles, tip, segment=None, *, title: str = ""):
    """A design among the obstacles: its swept region, the default motion's outline, the clearance marked (mm)."""
    from . import _plt, draw_region

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    for k, ring in enumerate(default_rings):
        r = np.asarray(ring) * 1e3
        ax.plot(np.r_[r[:, 0], r[0, 0]], np.r_[r[:, 1], r[0, 1]], "--", color="#888888", lw=1.0,
                label="default motion's region" if k == 0 else None)
    draw_region(ax, rings, obstacles=obstacles)
    ax.plot(tip[:, 0] * 1e3, tip[:, 1] * 1e3, color="red", lw=1.2, label="tip of the design")
    if segment is not None:
        s = np.asarray(segment) * 1e3
        ax.plot(s[:, 0], s[:, 1], "-o", color="black", ms=3, lw=1.5,
                label=f"clearance {np.hypot(*(s[1] - s[0])):.1f} mm")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(fontsize=8, loc="lower center")
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def front_figure(front: list[dict], clearance_needed: float, winner_ratio: float):
    """The trade-off over r = tf / T: clearance (mm) and the shortest tf the torque limits allow (s)."""
    from . import _plt

    plt = _plt()
    r = np.array([row["ratio_tf_over_period"] for row in front])
    clearance = np.array([row["min_clearance_m"] for row in front]) * 1e3
    tf = np.array([row["shortest_tf_s"] for row in front])
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(r, clearance, "o-", color="#1f77b4", ms=3, label="clearance (mm)")
    ax.axhline(clearance_needed * 1e3, color="#1f77b4", ls=":", lw=1, label="clearance required")
    ax.axvline(winner_ratio, color="black", lw=0.8, label="design")
    ax.set_xscale("log")
    ax.set_xlabel("r = tf / T")
    ax.set_ylabel("min clearance (mm)")
    ax.grid(alpha=0.3)
    if np.any(np.isfinite(tf)):
        ax2 = ax.twinx()
        ax2.plot(r, tf, "s-", color="#d62728", ms=3, label="shortest tf within the torque limits (s)")
        ax2.set_ylabel("shortest tf (s)", color="#d62728")
        ax2.legend(fontsize=8, loc="upper right")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Trade-off: clearance and motion time against tf / T")
    fig.tight_layout()
    return fig


def sensitivity_figure(errors, curves: dict, tol_pct: float = 5.0, title: str = "Residual vibration against the "
                       "spring's error"):
    """V (%) against the relative stiffness error, one curve per plan or shaped command, the 5 % line marked."""
    from . import _COLORS, _plt

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, (name, v) in enumerate(curves.items()):
        ax.plot(np.asarray(errors) * 100, v, "-o", ms=2.5, color=_COLORS[i % len(_COLORS)], label=name)
    ax.axhline(tol_pct, color="black", ls=":", lw=1, label=f"{tol_pct:g} %")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("stiffness error of the real arm (%)")
    ax.set_ylabel("V: residual / rigid plan's residual (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def settle_figure(comparison, title: str | None = None, goal_s: float | None = None):
    """Settle time after tf (s) against the stiffness error, one curve per method that fits.

    ``comparison`` is a :class:`flatarm.analysis.settle_study.SettleComparison`.  The time axis is logarithmic
    above :data:`SETTLE_LINEAR_S` and linear below (a motion within the tolerance at tf settles in 0 s).  A point
    that did not settle within its span is drawn at the span, hollow; a method that does not fit is named in the
    legend without a curve.  ``goal_s``: a settle time to mark (s), dotted.
    """
    from . import _COLORS, _plt

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 6.0))
    errors = 100 * np.asarray(comparison.stiffness_errors)
    for i, curve in enumerate(comparison.curves):
        color, label = _COLORS[i % len(_COLORS)], curve.method.label
        if not curve.fits:
            ax.plot([], [], " ", label=f"{label}: does not fit in tf")
            continue
        settled = np.isfinite(curve.settle_s)
        shown = np.where(settled, curve.settle_s, curve.span_s)
        ax.plot(errors, shown, "-", color=color, lw=1.2, label=label)
        ax.plot(errors[settled], shown[settled], "o", ms=3.5, color=color)
        ax.plot(errors[~settled], shown[~settled], "o", ms=6, mfc="none", color=color)
    if goal_s is not None:
        ax.axhline(goal_s, color="black", ls=":", lw=1, label=f"goal: {goal_s:g} s")
    ax.set_yscale("symlog", linthresh=SETTLE_LINEAR_S)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("stiffness error of the real arm (%)")
    ax.set_ylabel(f"settle time to {comparison.tolerance_rad * 1e3:g} mrad after tf (s)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    ax.set_title(title or f"Settle time against the spring's error, tf = {comparison.tf:.4g} s "
                          "(hollow: not settled within the span)", fontsize=9)
    fig.tight_layout()
    return fig
