"""Figures of one simulation, of a study result and of a measured run; drawn from results only."""

from __future__ import annotations

import numpy as np

from . import plot_contour_map, plot_swept_region, plot_time_series, plot_tip_paths


def simulation_figures(evaluation, poses=(), obstacles=()):
    """(name, figure) of an :class:`~flatarm.evaluate.Evaluation`: joints, torques, paths and, with an area, swept.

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
