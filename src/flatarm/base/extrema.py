"""Local extrema and integrals of continuous functions, refined on the function itself.

Used wherever a figure must not depend on a sampling: the largest passive
deflection of a motion, and the turning points of every link, where a
swept-area sampling must have a sample (a link reversing between two
samples sweeps beyond both).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Sign changes of steps below this fraction of a column's largest step are rounding noise.
NOISE_FRACTION = 1e-13


def local_extrema(f: Callable[[np.ndarray], np.ndarray], t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """Interior local extrema of every column of ``y = f(t)``, refined by parabolic interpolation on ``f``.

    Parameters
    ----------
    f : callable
        ``f(times) -> (N, k)``, the continuous function sampled in ``y``.
    t : ndarray, shape (N,)
        Increasing sample times.
    y : ndarray, shape (N, k)
        ``f(t)``.

    Returns
    -------
    times, columns, values : ndarray, each shape (E,)
        Where each extremum is, in which column, and its value.
    """
    y = np.asarray(y, dtype=float).reshape(t.size, -1)
    d = np.diff(y, axis=0)
    scale = np.max(np.abs(d), axis=0, initial=0.0)
    d = np.where(np.abs(d) > NOISE_FRACTION * scale, d, 0.0)
    idx, cols = np.nonzero(d[:-1] * d[1:] < 0)
    if idx.size == 0:
        return np.zeros(0), np.zeros(0, dtype=int), np.zeros(0)
    # the parabola through the three probe points around each sign change: its vertex lies within
    # O(h^3) of the extremum (h the probe step), far below what any use here can see
    y0, y1, y2 = y[idx, cols], y[idx + 1, cols], y[idx + 2, cols]
    h = t[idx + 1] - t[idx]
    curvature = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curvature != 0, 0.5 * (y0 - y2) / curvature, 0.0)
    times = t[idx + 1] + np.clip(shift, -1.0, 1.0) * h
    values = f(times)[np.arange(times.size), cols]
    better = np.where(d[idx, cols] > 0, values >= y1, values <= y1)  # keep the sample if it is further out
    return np.where(better, times, t[idx + 1]), cols, np.where(better, values, y1)


def max_abs(f: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, *, probe: int = 2049) -> np.ndarray:
    """Largest ``|f|`` of every column over the continuous interval [t0, t1], shape (k,).

    ``f`` is probed on ``probe`` points, then every interior extremum is
    refined on ``f`` itself (to O(h^3) in time of the probe step h, O(h^6) in value),
    so the result does not depend on a sampling.
    """
    t = np.linspace(t0, t1, probe)
    y = np.atleast_2d(f(t)).reshape(probe, -1)
    peak = np.max(np.abs(y), axis=0)
    times, cols, values = local_extrema(f, t, y)
    if times.size:
        np.maximum.at(peak, cols, np.abs(values))
    return peak


#: Panels and Gauss-Legendre nodes per panel of :func:`integral` (on a smooth integrand, exact to rounding).
QUADRATURE_PANELS, QUADRATURE_NODES = 64, 12
#: Bisection steps refining a sign change of :func:`integral`'s integrand (to 2^-60 of a probe step).
ROOT_BISECTIONS = 60


def _sign_changes(f: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, probe: int) -> np.ndarray:
    """Times (K,) in (t0, t1) where a column of ``f`` changes sign, refined by vectorised bisection."""
    t = np.linspace(t0, t1, probe)
    y = np.atleast_2d(f(t)).reshape(probe, -1)
    idx, cols = np.nonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    lo, hi, y_lo = t[idx], t[idx + 1], y[idx, cols]
    for _ in range(ROOT_BISECTIONS if idx.size else 0):
        mid = 0.5 * (lo + hi)
        y_mid = np.atleast_2d(f(mid)).reshape(mid.size, -1)[np.arange(mid.size), cols]
        same = np.sign(y_mid) == np.sign(y_lo)
        lo, y_lo, hi = np.where(same, mid, lo), np.where(same, y_mid, y_lo), np.where(same, hi, mid)
    return np.unique(0.5 * (lo + hi))


def integral(f: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, *, absolute: bool = False,
             probe: int = 2049) -> np.ndarray:
    """``int_t0^t1 f dt`` (or ``int |f| dt``) of every column of a continuous ``f(times) -> (N, k)``, shape (k,).

    Composite Gauss-Legendre (:data:`QUADRATURE_PANELS` panels of
    :data:`QUADRATURE_NODES` nodes); for ``absolute``, the panels are also
    split where a column changes sign (found on ``probe`` points and
    bisected), so the kinks of ``|f|`` fall on panel ends and the rule stays
    exact for a smooth ``f``.
    """
    knots = np.linspace(t0, t1, QUADRATURE_PANELS + 1)
    if absolute:
        knots = np.union1d(knots, _sign_changes(f, t0, t1, probe))
    x, w = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
    a, b = knots[:-1, None], knots[1:, None]
    nodes = (0.5 * (a + b) + 0.5 * (b - a) * x).reshape(-1)
    weights = (0.5 * (b - a) * w).reshape(-1)
    y = np.atleast_2d(f(nodes)).reshape(nodes.size, -1)
    return weights @ (np.abs(y) if absolute else y)


__all__ = ["integral", "local_extrema", "max_abs"]
