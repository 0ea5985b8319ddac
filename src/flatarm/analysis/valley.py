"""The (natural period, motion time) map as a study, and its valley of minimum swept area, refined between points."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError
from ..dynamics.models import make_motion
from ..planning import plan
from .evaluate import motion_swept_area
from .executors import OutputLock
from .study import MAP_OUTPUTS, Study, load_dataset, write_dataset

#: Most points of a map: 100 x 100 (the paper's is 60 x 60).  At the measured 0.07 s a point (the paper's arm, areas
#: to rtol 1e-4, one core) that is about 12 minutes; a larger grid is a study (``flatarm study run``, resumable, on
#: local processes or a Dask cluster).
MAX_MAP_POINTS = 10_000


def check_map_grid(n_periods: int, n_tfs: int) -> None:
    """Raise :class:`~flatarm.base.errors.FlatarmError` unless a map of ``n_periods`` x ``n_tfs`` points is within
    :data:`MAX_MAP_POINTS`, naming its size, the range and the study that computes a larger one instead."""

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
            vx, vy = _parabola_vertices(x, row, np.array([j]))
            best_x[i], best_a[i] = vx[0], vy[0]
    return xr.Dataset({f"{along}_at_min": ((other,), best_x), "area_min": ((other,), best_a)},
                      coords={other: a[other].values})


def _parabola_vertices(x: np.ndarray, y: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` of the minimum of the parabola through ``y[j - 1], y[j], y[j + 1]``, for grid minima ``j`` (M,).

    The vertex is sought within one grid step of ``x[j]`` (the step on its side); a flat or concave triple
    keeps ``(x[j], y[j])``.
    """
    y0, y1, y2 = y[j - 1], y[j], y[j + 1]
    denom = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(denom > 0, 0.5 * (y0 - y2) / denom, 0.0)
    shift = np.clip(shift, -1, 1)
    h = np.where(shift > 0, x[j + 1] - x[j], x[j] - x[j - 1])
    return x[j] + shift * h, y1 - 0.25 * (y0 - y2) * shift


def local_minima(x, y) -> tuple[np.ndarray, np.ndarray]:
    """The interior local minima of a sampled curve ``y(x)``, each refined by a parabola through its neighbours.

    A minimum is a sample below the one before it and not above the one after (NaN samples are none);
    the refinement is :func:`valley_of_minima`'s, so ``x`` should be (near) evenly spaced.

    Parameters
    ----------
    x, y : array_like (N,)
        The curve's abscissae (ascending) and values.

    Returns
    -------
    x_min, y_min : ndarray (M,)
        The refined minima, in ascending ``x``.

    Examples
    --------
    >>> x = np.linspace(0.0, 4.0, 41)
    >>> xm, ym = local_minima(x, np.cos(np.pi * x))  # minima at x = 1 and 3
    >>> [round(float(v), 6) for v in xm], [round(float(v), 6) for v in ym]
    ([1.0, 3.0], [-1.0, -1.0])
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    inner = np.flatnonzero((y[1:-1] < y[:-2]) & (y[1:-1] <= y[2:])) + 1
    return _parabola_vertices(x, y, inner)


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


def add_valley_to_file(path: str | Path) -> None:
    """Add the valley of minimum swept area (:func:`flatarm.analysis.valley.add_valley`) to a map result file, under
    its lock."""
    with OutputLock(path):
        write_dataset(add_valley(load_dataset(path)), path)
