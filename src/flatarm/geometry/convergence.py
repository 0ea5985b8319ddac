"""Swept area of a continuous motion, converged in its sampling, with an honest error estimate.

The chord quadrilateral under-estimates what a moving link sweeps: between
two samples ``h`` apart every point ``p(t)`` of a link strays from its chord
by at most ``max |p''| h^2 / 8`` (the chord height), and so does the swept
boundary.  :func:`converged_swept_area` therefore places samples so that
every step's chord height is about the same (the density of samples goes
as ``sqrt(max |p''|)`` over the link's outline points, measured on the
motion), halves the steps until two estimates agree to the tolerance, and
Richardson-extrapolates (the error is second order in the step).

Three things keep that estimate honest:

* the chord heights are equal across the motion, so the error is a smooth
  function of the step whose two levels see every part of it shrink by 4:
  a cap on the links' rotation alone leaves steps long where the links
  nearly stop while the motion turns in pose space (rotation, then
  translation), an error of first order there that the Richardson estimate
  cannot see, and a kinked density whose error moves with the placement;
* every grid holds every link's turning points (zeros of its angular
  velocity, found on the continuous motion): a link that reverses between
  two samples sweeps beyond both;
* the error reported is at least the union's rounding bound (perimeter
  times grid step), which dominates for tiny motions; and every level has
  twice the steps of the one before, so two levels never coincide and
  report a zero difference.

Each level's grid holds the one before it, so only the new half of its
times is evaluated, all links in one call.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError
from .probes import MAX_SAMPLES as _MAX_SAMPLES
from .probes import MIN_SAMPLES, CurvatureProbe, RotationProbe, SamplingLimitError, per_link
from .swept import SweptRegion, _as_edges, _regions, swept_region  # noqa: F401

#: Default relative tolerance of converged swept areas.
AREA_RTOL = 1e-4
#: First cap on each step's chord height, as the angle (rad) of a rotation of the motion's extent with that height.
INITIAL_ANGLE_STEP = 0.03
#: Hard cap on samples in the refinement (per halving level).
MAX_SAMPLES = _MAX_SAMPLES
#: Loosest relative tolerance of a swept area; :func:`converged_swept_area` refuses a larger one.
MAX_RTOL = 0.1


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
        Chord-height cap of the finest level, as the angle (rad) of a rotation of the motion's extent with
        that chord height (see :meth:`flatarm.geometry.probes.CurvatureProbe.placement`).
    levels : list of (int, float)
        (samples, area) of every level computed.
    """

    area: float
    rel_error: float
    region: SweptRegion
    samples: int
    angle_step: float
    levels: list


class _NestedSampling:
    """The grids of every level of a refinement, each link's outlines evaluated once per sample time.

    A grid family ("track": one link's, or all links' when not a chain)
    places ``steps * 2**level`` steps equally spaced in its placement measure
    (:meth:`CurvatureProbe.placement`), plus every turning point: each
    level's grid holds the one before it, so only the new half of the times
    is evaluated (all tracks in one ``outlines_at`` call).  Correctness never
    depends on that: times are matched exactly, anything not cached is
    evaluated.

    Parameters
    ----------
    outlines_at : callable
        As :func:`converged_swept_area`.
    probe : CurvatureProbe
    angle_step : float
        Chord-height cap at level 0, as an angle (rad): see :meth:`CurvatureProbe.placement`.
    chain : bool
        One track per link (its density its own outline's); else one track for all links.
    """

    def __init__(self, outlines_at, probe: CurvatureProbe, angle_step: float, chain: bool):
        self.outlines_at, self.probe, self.angle_step = outlines_at, probe, angle_step
        n_links = probe.density.shape[1]
        self.links = [None]
        if chain and n_links > 1:
            common, own = probe.totals()
            # a sample costs about as much to evaluate (all links) as one link's piece to unite and check
            if 2 * sum(self._steps(total) for total in own) < (1 + n_links) * self._steps(common):
                self.links = list(range(n_links))
        self.placements = [probe.placement(link) for link in self.links]
        self.cache = [(np.zeros(0), None) for _ in self.links]
        self._times, self._regions = {}, {}

    def _steps(self, total: float, level: int = 0) -> int:
        """Steps of a track whose placement total is ``total`` at ``level``."""
        return max(MIN_SAMPLES - 1, math.ceil(total / self.angle_step)) * 2 ** level

    def times(self, track: int, level: int) -> np.ndarray:
        """Sample times (sorted) of one track at one level (s); raises :class:`SamplingLimitError`."""
        if (track, level) not in self._times:
            times, s, total = self.placements[track]
            steps = self._steps(total, level)
            if steps + 1 > MAX_SAMPLES:
                link = self.links[track]
                rotation = self.probe.rotation(None if link is None else link + 1)
                raise SamplingLimitError(f"the links turn {rotation:.3g} rad ({rotation / (2 * math.pi):.3g} "
                                         f"turns), which needs {steps + 1} samples per link for an angle step of "
                                         f"{self.angle_step / 2 ** level:.3g} rad, more than {MAX_SAMPLES}")
            self._times[track, level] = self.probe.with_turning(np.interp(np.arange(steps + 1) / steps, s, times))
        return self._times[track, level]

    def outlines(self, level: int) -> list[tuple[np.ndarray, list[np.ndarray]]]:
        """(times, per-link outlines) of every track at ``level``, evaluating (in one call) only what is not cached."""
        grids = [self.times(k, level) for k in range(len(self.links))]
        found = []
        for (cached_t, _), t in zip(self.cache, grids):
            pos = np.minimum(np.searchsorted(cached_t, t), max(cached_t.size - 1, 0))
            found.append((cached_t[pos] == t) if cached_t.size else np.zeros(t.size, bool))
        new_t = np.concatenate([t[~f] for t, f in zip(grids, found)])
        new = per_link(self.outlines_at(new_t)) if new_t.size else []
        out, offset = [], 0
        for k, (t, f) in enumerate(zip(grids, found)):
            count = t.size - int(f.sum())
            fresh = [o[offset:offset + count] for o in new] if count else None
            offset += count
            if fresh is not None and self.links[k] is not None:
                fresh = [fresh[self.links[k]]]
            out.append((t, self._merge(k, t, f, fresh)))
        return out

    def _merge(self, k: int, t: np.ndarray, found: np.ndarray, fresh) -> list[np.ndarray]:
        """Outlines of track ``k`` at times ``t``: the cached ones where ``found``, ``fresh`` elsewhere.

        The larger of the cached and the new grid stays cached (a finer level holds the coarser).
        """
        cached_t, cached = self.cache[k]
        if cached is None or not found.any():
            merged = fresh
        elif found.all():  # a coarser level: all cached
            pos = np.searchsorted(cached_t, t)
            merged = [old[pos] for old in cached]
        else:
            pos = np.searchsorted(cached_t, t[found])
            merged = []
            for j, old in enumerate(cached):
                arr = np.empty((t.size,) + old.shape[1:])
                arr[found] = old[pos]
                if fresh is not None:
                    arr[~found] = fresh[j]
                merged.append(arr)
        if t.size > cached_t.size:
            self.cache[k] = (t, merged)
        return merged

    def region(self, level: int, check: bool, engine: str) -> tuple[SweptRegion, int]:
        """Swept region at ``level`` and its largest grid's sample count.

        Level 0 is computed with level 1 (every refinement needs both): the finer level's outlines in one
        call, the coarser's taken from them, both sweeps in one vectorised pass.
        """
        if level in self._regions:
            return self._regions.pop(level)
        levels = [level]
        if level == 0:
            with contextlib.suppress(SamplingLimitError):  # level 0 alone may still fit
                for k in range(len(self.links)):
                    self.times(k, 1)
                levels = [1, 0]
        groups, sizes = [], []
        for lv in levels:  # finest first: the coarser level's outlines are then all cached
            tracks = self.outlines(lv)
            edges = [_as_edges(outl) for _, outl in tracks]
            groups.append(([e for e, _ in edges], [r for _, f in edges for r in f]))
            sizes.append(max(t.size for t, _ in tracks))
        for lv, region, size in zip(levels, _regions(groups, engine=engine, check=check), sizes):
            self._regions[lv] = (region, size)
        return self._regions.pop(level)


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

    Each level samples the motion so that every step's chord height (the
    most any outline point strays from its chord, ``max |p''| h^2 / 8``) is
    about that of a rotation of the motion's extent by the level's angle
    step, and at every link's turning point; each link may be sampled on its
    own grid (its own outline's accelerations), or all links on one, which
    ever costs less (``chain=False``: always one).  The step is halved until
    the error estimate (the Richardson estimate, the last two levels'
    difference over 3, the chord error being second order in the step; at
    least the union's rounding bound) is below ``rtol``; the extrapolated
    area is returned.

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
        Chord-height cap of the first level, as an angle (rad, see
        ``ConvergedArea.angle_step``); default :data:`INITIAL_ANGLE_STEP`.
    chain : bool
        Allow a grid per link (False: one grid for all links).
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
    probe = CurvatureProbe(theta, outlines_at, t0, t1)
    levels, prev = [], None
    step = float(INITIAL_ANGLE_STEP if angle_step is None else angle_step)
    sampling = _NestedSampling(outlines_at, probe, step, chain)
    err = math.inf  # the error estimate of the last level; none before two levels
    for level in range(max_levels):
        try:
            region, samples = sampling.region(level, check, engine)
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


__all__ = [
    "AREA_RTOL",
    "MAX_RTOL",
    "MIN_SAMPLES",
    "ConvergedArea",
    "RotationProbe",
    "SamplingLimitError",
    "converged_swept_area",
]
