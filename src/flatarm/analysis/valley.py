"""The (natural period, motion time) map as a study, and its valley of minimum swept area, refined between points."""

from __future__ import annotations

import numpy as np
from ..planning import plan

#: Most points of a map: 100 x 100 (the paper's is 60 x 60).  At the measured 0.07 s a point (the paper's arm, areas
#: to rtol 1e-4, one core) that is about 12 minutes; a larger grid is a study (``flatarm study run``, resumable, on
#: local processes or a Dask cluster).
MAX_MAP_POINTS = 10_000


def check_map_grid(n_periods: int, n_tfs: int) -> None:
    """Raise :class:`~flatarm.base.errors.FlatarmError` unless a map of ``n_periods`` x ``n_tfs`` points is within
    :data:`MAX_MAP_POINTS`, naming its size, the range and the study that computes a larger one instead."""
    from ..base.errors import FlatarmError

    size = n_periods * n_tfs
    if not 1 <= size <= MAX_MAP_POINTS:
        raise FlatarmError(f"map grid = {n_periods} natural periods x {n_tfs} motion times = {size} points must be "
                           f"1 to {MAX_MAP_POINTS} (about 12 min on one core at 0.07 s a point); for a larger grid "
                           "write a study file ([parameters] natural_period, tf) and run it with flatarm study run "
                           "FILE --out OUT --workers N (or --scheduler for Dask): it is resumable")


def map_study(scenario, natural_periods, tfs, *, rtol: float = 1e-4, chunk_size: int = 8, name: str = "map"):
    """The :class:`~flatarm.analysis.study.Study` of a map over ``natural_periods`` (s) x ``tfs`` (s), at most
    :data:`MAX_MAP_POINTS` points, with :data:`~flatarm.analysis.study.MAP_OUTPUTS`.

    Raises
    ------
    FlatarmError
        For a larger grid, naming its size, the range and the study that computes it instead.
    """
    from .study import MAP_OUTPUTS, Study

    check_map_grid(len(natural_periods), len(tfs))
    return Study(scenario=scenario, parameters={"natural_period": tuple(natural_periods), "tf": tuple(tfs)},
                 outputs=MAP_OUTPUTS, rtol=rtol, chunk_size=chunk_size, name=name)


def valley_of_minima(area, *, along: str, other: str):
    """For every value of ``other``, the ``along`` value minimising ``area`` (parabolic refinement).

    Parameters
    ----------
    area : xarray.DataArray
        2-D, dims (``other``, ``along``) in any order.

    Returns
    -------
    xarray.Dataset
        ``{along}_at_min`` and ``area_min`` over ``other``; NaN where the
        minimum sits on the grid edge (no interior valley there).

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> tf = np.linspace(0.0, 1.0, 11)
    >>> a = xr.DataArray([(tf - 0.43) ** 2 + 1.0], dims=("T", "tf"), coords={"T": [1.0], "tf": tf})
    >>> v = valley_of_minima(a, along="tf", other="T")
    >>> round(float(v.tf_at_min[0]), 12), round(float(v.area_min[0]), 12)
    (0.43, 1.0)
    """
    import xarray as xr

    a = area.transpose(other, along)
    x = a[along].values
    best_x = np.full(a.shape[0], np.nan)
    best_a = np.full(a.shape[0], np.nan)
    for i, row in enumerate(a.values):
        if not np.any(np.isfinite(row)):
            continue
        j = int(np.nanargmin(row))
        if 0 < j < len(row) - 1 and np.all(np.isfinite(row[j - 1:j + 2])):
            y0, y1, y2 = row[j - 1:j + 2]
            denom = y0 - 2 * y1 + y2
            shift = 0.5 * (y0 - y2) / denom if denom > 0 else 0.0
            shift = float(np.clip(shift, -1, 1))
            h = x[j + 1] - x[j] if shift > 0 else x[j] - x[j - 1]
            best_x[i] = x[j] + shift * h
            best_a[i] = y1 - 0.25 * (y0 - y2) * shift
    return xr.Dataset({f"{along}_at_min": ((other,), best_x), "area_min": ((other,), best_a)},
                      coords={other: a[other].values})


def add_valley(ds):
    """Add the valley of minimum swept area to a (``natural_period``, ``tf``) map Dataset.

    Adds ``tf_at_min`` and ``area_min_per_period`` along ``natural_period``,
    ``natural_period_at_min`` and ``area_min_per_tf`` along ``tf``.
    """
    by_period = valley_of_minima(ds["swept_area_m2"], along="tf", other="natural_period")
    by_tf = valley_of_minima(ds["swept_area_m2"], along="natural_period", other="tf")
    return ds.assign(
        tf_at_min=("natural_period", by_period["tf_at_min"].values,
                   {"units": "s", "long_name": "tf minimising the area, per natural period"}),
        area_min_per_period=("natural_period", by_period["area_min"].values, {"units": "m^2"}),
        natural_period_at_min=("tf", by_tf["natural_period_at_min"].values,
                               {"units": "s", "long_name": "natural period minimising the area, per tf"}),
        area_min_per_tf=("tf", by_tf["area_min"].values, {"units": "m^2"}),
    )


def area_over_time_ratio(scenario, ratios, *, rtol: float = 1e-3) -> np.ndarray:
    """Converged swept area (m²) of ``scenario``'s move at each motion time ``tf = r T`` (natural periods).

    With a constant damping ratio, the passive joint's path, and so the swept
    area, depends on ``tf`` and the natural period ``T`` only through
    ``r = tf / T`` (time scales out of the dimensionless equations), so this
    one curve is the whole (tf, T) map: ``area(tf, T) = curve(tf / T)``, and
    its minima are the map's valley ``tf = r* T``.  Via points fix times, not
    ratios, so they are left out.

    Parameters
    ----------
    ratios : array_like (N,)
        Motion times in natural periods.

    Returns
    -------
    ndarray (N,)
        NaN where a motion cannot be planned.

    Examples
    --------
    >>> from flatarm import load_preset
    >>> s = load_preset("paper")
    >>> r0 = s.tf / s.arm.natural_period
    >>> a = area_over_time_ratio(s, [r0])
    >>> bool(abs(a[0] - 0.1533) < 2e-4)
    True
    """
    from dataclasses import replace

    from ..base.errors import FlatarmError
    from .evaluate import motion_swept_area
    from ..dynamics.motions import make_motion

    base = replace(scenario, via=(), linear_range=None)
    period = scenario.arm.natural_period
    out = []
    for r in np.asarray(ratios, dtype=float):
        try:
            s = base.with_changes(tf=float(r) * period)
            out.append(motion_swept_area(s.arm, make_motion(plan(s), "closed-form"), rtol=rtol).area)
        except FlatarmError:
            out.append(np.nan)
    return np.array(out)
