"""Local extrema of sampled continuous functions, refined on the function itself.

Used wherever a figure must not depend on a sampling: the largest passive
deflection of a motion, and the turning points of every link, where a
swept-area sampling must have a sample (a link reversing between two
samples sweeps beyond both).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Golden-section iterations: a bracket of two probe steps shrinks by 0.618^n.
REFINE_ITERATIONS = 40
#: Sign changes of steps below this fraction of a column's largest step are rounding noise.
NOISE_FRACTION = 1e-13
_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def local_extrema(f: Callable[[np.ndarray], np.ndarray], t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """Interior local extrema of every column of ``y = f(t)``, refined by golden-section search.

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
    sense = np.where(d[idx, cols] > 0, 1.0, -1.0)  # +1: a maximum
    lo, hi = t[idx], t[idx + 2]

    def g(times):
        return sense * f(times)[np.arange(times.size), cols]

    a = hi - _GOLDEN * (hi - lo)
    b = lo + _GOLDEN * (hi - lo)
    ga, gb = g(a), g(b)
    for _ in range(REFINE_ITERATIONS):
        left = ga >= gb  # the maximum of g is in [lo, b]
        hi = np.where(left, b, hi)
        lo = np.where(left, lo, a)
        new = np.where(left, hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo))
        gn = g(new)
        a, b, ga, gb = (np.where(left, new, b), np.where(left, a, new),
                        np.where(left, gn, gb), np.where(left, ga, gn))
    best = np.where(ga >= gb, a, b)
    return best, cols, sense * np.maximum(ga, gb)


def max_abs(f: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, *, probe: int = 2049) -> np.ndarray:
    """Largest ``|f|`` of every column over the continuous interval [t0, t1], shape (k,).

    ``f`` is probed on ``probe`` points, then every interior extremum is
    refined on ``f`` itself, so the result does not depend on a sampling.
    """
    t = np.linspace(t0, t1, probe)
    y = np.atleast_2d(f(t)).reshape(probe, -1)
    peak = np.max(np.abs(y), axis=0)
    times, cols, values = local_extrema(f, t, y)
    if times.size:
        np.maximum.at(peak, cols, np.abs(values))
    return peak


__all__ = ["local_extrema", "max_abs"]
