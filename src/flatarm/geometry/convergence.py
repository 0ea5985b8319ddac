"""Swept area of a continuous motion, converged in its sampling, with an honest error estimate.

The chord quadrilateral under-estimates what a rotating link sweeps (by
about ``dtheta^2 / 6`` of the step's area).  :func:`converged_swept_area`
therefore samples the motion with a cap on every link's rotation per step,
halves the cap until two estimates agree to the tolerance, and
Richardson-extrapolates (the error is second order in the step).

Two things keep that estimate honest:

* every grid holds every link's turning points (zeros of its angular
  velocity, found on the continuous motion): a link that reverses between
  two samples sweeps beyond both, an error that does not shrink as the
  step halves and that the Richardson estimate cannot see;
* the error reported is at least the union's rounding bound (perimeter
  times grid step), which dominates for tiny motions; and every level has
  at least twice the samples of the one before, so two levels never
  coincide and report a zero difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from ..errors import FlatarmError
from ..extrema import local_extrema
from .swept import SweptRegion, _as_edges, _region, swept_region

#: Default relative tolerance of converged swept areas.
AREA_RTOL = 1e-4
#: First cap on each link's rotation per step (rad) of the refinement.
INITIAL_ANGLE_STEP = 0.06
#: Hard cap on samples in the refinement (per halving level).
MAX_SAMPLES = 200_000
#: Weight of time against rotation in placing samples (see :meth:`RotationProbe.grid`).
TIME_BLEND = 0.5
#: Samples of the first level at least (doubled at every halving of the step).
MIN_SAMPLES = 16


#: Loosest relative tolerance of a swept area; :func:`converged_swept_area` refuses a larger one.
MAX_RTOL = 0.1


class SamplingLimitError(FlatarmError):
    """A grid would need more than :data:`MAX_SAMPLES` samples: the links turn too far for the angle step."""


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class ConvergedArea:
    """A swept area converged in the sampling of a continuous motion.

    Attributes
    ----------
    area : float
        Richardson-extrapolated area (m^2).
    rel_error : float
        Estimated relative error of ``area``: the larger of the last two
        levels' difference over 3 and the union's rounding bound, relative.
    region : SweptRegion
        The region at the finest level.
    samples : int
        Samples at the finest level.
    angle_step : float
        Cap on each link's rotation per step at the finest level (rad).
    levels : list of (int, float)
        (samples, area) of every level computed.
    """

    area: float
    rel_error: float
    region: SweptRegion
    samples: int
    angle_step: float
    levels: list


class RotationProbe:
    """Cumulative link rotation of a continuous motion, measured once on a fine probe grid.

    Placing samples equally spaced in the cumulative rotation keeps every
    link's turn per step near a given cap; :meth:`grid` does that for the
    links a link's pose depends on (links ``1..l`` of a serial chain), and
    adds every link's turning points.

    Parameters
    ----------
    theta : callable
        ``theta(t) -> (N, n)`` absolute link angles (rad).
    t0, t1 : float
        Time span (s).
    probe : int
        Points of the probe grid.

    Attributes
    ----------
    turning : ndarray (K,)
        Times where some link reverses (its angular velocity changes sign) (s).
    """

    def __init__(self, theta: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, *, probe: int = 4001):
        self.t = np.linspace(t0, t1, probe)
        angles = np.atleast_2d(theta(self.t)).reshape(probe, -1)
        self.turn = np.abs(np.diff(angles, axis=0))  # (P-1, n)
        times, _, _ = local_extrema(lambda tt: np.atleast_2d(theta(tt)).reshape(tt.size, -1), self.t, angles)
        self.turning = np.unique(np.clip(times, t0, t1))

    def grid(self, angle_step: float, links: int | None = None, *, min_samples: int = MIN_SAMPLES) -> np.ndarray:
        """Times such that links ``1..links`` (all if None) turn at most about ``angle_step`` per step.

        Every link's turning points are among the times.
        """
        ds = np.max(self.turn[:, :links], axis=1)
        total = float(ds.sum())
        s = np.concatenate([[0.0], np.cumsum(ds)])
        # blend with time: the time step then halves with the angle step too, which a rotation cap alone
        # misses where the links nearly stop and the motion turns in pose space (rotation, then translation)
        s = s / max(s[-1], 1e-300) + TIME_BLEND * np.linspace(0.0, 1.0, s.size)
        n = max(min_samples, int(math.ceil((1 + TIME_BLEND) * total / angle_step)) + 1)
        if n > MAX_SAMPLES:
            raise SamplingLimitError(f"the links turn {total:.3g} rad ({total / (2 * math.pi):.3g} turns), which "
                                     f"needs {n} samples per link for an angle step of {angle_step:.3g} rad, more "
                                     f"than {MAX_SAMPLES}")
        times = np.interp(np.linspace(s[0], s[-1], n), s, self.t)
        if self.turning.size == 0:
            return times
        merged = np.union1d(times, self.turning)
        span = self.t[-1] - self.t[0]
        keep = np.r_[True, np.diff(merged) > 1e-12 * span]  # a turning point on a sample: keep one
        return merged[keep]


def _per_link_region(outlines_at, probe: RotationProbe, step: float, chain: bool, check: bool,
                     engine: str, min_samples: int) -> tuple[SweptRegion, int]:
    """Swept region with each link sampled on its own grid (capped on the links it hangs from)."""
    if not chain:
        grid = probe.grid(step, min_samples=min_samples)
        outl = outlines_at(grid)
        return swept_region(links=outl if isinstance(outl, list) else None,
                            segments=None if isinstance(outl, list) else outl, check=check, engine=engine), grid.size
    n_links = probe.turn.shape[1]
    grids = [probe.grid(step, link + 1, min_samples=min_samples) for link in range(n_links)]
    edge_sets, first = [], []
    for link, t in enumerate(grids):
        outl = outlines_at(t)
        edges, f = _as_edges([outl[link] if isinstance(outl, list) else outl[:, link]])
        edge_sets.append(edges)
        first += f
    return _region(edge_sets, first, engine=engine, check=check), max(g.size for g in grids)


def converged_swept_area(
    outlines_at: Callable[[np.ndarray], object],
    theta: Callable[[np.ndarray], np.ndarray],
    t0: float,
    t1: float,
    *,
    rtol: float = AREA_RTOL,
    angle_step: float | None = None,
    max_levels: int = 8,
    chain: bool = True,
    check: bool = True,
    engine: str = "clipper",
) -> ConvergedArea:
    """Swept area of a continuous motion, refined until it meets ``rtol``.

    Each level samples the motion so that no link turns more than the
    level's angle step between samples, and at every link's turning point;
    for a serial chain (``chain=True``) link ``l`` is sampled on its own
    grid, capped on links ``1..l``, which are all its pose depends on.  The
    step is halved until the error estimate (the Richardson estimate, the
    last two levels' difference over 3, the chord error being second order
    in the step; at least the union's rounding bound) is below ``rtol``; the
    extrapolated area is returned.

    Parameters
    ----------
    outlines_at : callable
        ``outlines_at(t)`` returns the outlines at times ``t``: a list of
        per-link arrays (N, k_l, 2), or segments (N, L, 2, 2); links in chain
        order.
    theta : callable
        ``theta(t) -> (N, n)`` absolute link angles (rad), to place samples.
    t0, t1 : float
        Time span of the motion (s).
    rtol : float
        Relative tolerance on the area (default 1e-4), in [1e-12, 0.1].
    angle_step : float, optional
        Cap on each link's rotation per step at the first level (rad);
        default :data:`INITIAL_ANGLE_STEP`.
    chain : bool
        Link ``l``'s pose depends only on ``theta_1..theta_l``.
    engine : {'clipper', 'geos'}
        Union engine; ``clipper`` (default) for speed, see the module notes.

    Returns
    -------
    ConvergedArea

    Examples
    --------
    A rod of length 1 turning a quarter turn about one end sweeps pi/4:

    >>> import numpy as np
    >>> def rod(t):
    ...     a = np.pi / 2 * t
    ...     return [np.stack([np.zeros((t.size, 2)), np.column_stack([np.cos(a), np.sin(a)])], axis=1)]
    >>> res = converged_swept_area(rod, lambda t: (np.pi / 2 * t)[:, None], 0.0, 1.0, rtol=1e-6)
    >>> abs(res.area / (np.pi / 4) - 1) < 1e-6
    True
    """
    if isinstance(rtol, bool) or not (isinstance(rtol, (int, float)) and 1e-12 <= rtol <= MAX_RTOL):
        raise FlatarmError(f"rtol = {rtol!r} must be a number in [1e-12, {MAX_RTOL:g}] (relative tolerance of the "
                           "swept area)")
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise FlatarmError(f"the time span [{t0!r}, {t1!r}] must be finite with t1 > t0 (s)")
    probe = RotationProbe(theta, t0, t1)
    levels, prev = [], None
    step = float(INITIAL_ANGLE_STEP if angle_step is None else angle_step)
    err = math.inf  # the error estimate of the last level; none before two levels
    for level in range(max_levels):
        try:
            region, samples = _per_link_region(outlines_at, probe, step, chain, check, engine,
                                               MIN_SAMPLES * 2 ** level)
        except SamplingLimitError as exc:
            raise FlatarmError(f"swept area at rtol = {rtol:g}: {exc}; {_advice(err)}") from None
        levels.append((samples, region.area))
        if prev is not None:
            diff = region.area - prev
            extrapolated = region.area + diff / 3.0
            scale = max(abs(extrapolated), 1e-300)
            err = max(abs(diff) / 3.0, region.rounding_error) / scale
            if err <= rtol:
                return ConvergedArea(extrapolated, err, region, samples, step, levels)
            if region.area == 0.0 and prev == 0.0 and region.rounding_error == 0.0:
                return ConvergedArea(0.0, 0.0, region, samples, step, levels)  # nothing moves
        prev = region.area
        step /= 2
    floor = region.rounding_error / max(region.area, 1e-300)
    raise FlatarmError(f"swept area did not converge to rtol = {rtol:g} in {max_levels} levels "
                       f"(last estimates {levels[-2][1]:.8g}, {levels[-1][1]:.8g} m^2; rounding floor {floor:.2g} "
                       f"relative: the links barely move against their size); {_advice(err)}")


def _round_up(x: float) -> float:
    """``x > 0`` rounded up to two significant digits, so that the tolerance printed is never below ``x``."""
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(x * (1 + 1e-9) / unit) * unit


def _advice(err: float) -> str:
    """What to do when the area stops short of its tolerance, having reached the relative error ``err``.

    An rtol of ``err`` (or more) would have stopped at the level that reached it, so that is the advice when it is
    a valid tolerance; when it is not (or no level had an estimate yet) no tolerance helps, and saying "a larger
    rtol" would send the user round in circles.
    """
    if err <= MAX_RTOL:
        return f"an rtol >= {_round_up(err):.2g} (at most {MAX_RTOL:g}) stops at the error reached"
    reached = "no estimate of its error was reached" if math.isinf(err) else f"the error reached is {err:.2g}"
    return (f"{reached} and no rtol in [1e-12, {MAX_RTOL:g}] helps: skip the swept area (--no-area, area=False) or "
            "make the motion move less (a longer tf turns the passive link less)")


__all__ = ["AREA_RTOL", "ConvergedArea", "MAX_RTOL", "RotationProbe", "SamplingLimitError", "converged_swept_area",
           "MIN_SAMPLES"]
