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

import math
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from ..errors import FlatarmError
from ..extrema import NOISE_FRACTION, local_extrema
from .swept import SweptRegion, _as_edges, _region, swept_region

#: Default relative tolerance of converged swept areas.
AREA_RTOL = 1e-4
#: First cap on each step's chord height, as the angle (rad) of a rotation of the motion's extent with that height.
INITIAL_ANGLE_STEP = 0.06
#: Hard cap on samples in the refinement (per halving level).
MAX_SAMPLES = 200_000
#: Weight of time against rotation in :meth:`RotationProbe.grid` (drawings of a motion's path).
TIME_BLEND = 0.5
#: Samples of the first level at least (the steps double at every level).
MIN_SAMPLES = 16
#: Probe points of a motion at first; doubled until the probe resolves the links' angles (see :class:`CurvatureProbe`).
PROBE_POINTS = 513
#: Most probe points (a motion this fast needs more samples than :data:`MAX_SAMPLES` anyway).
PROBE_MAX = 65537
#: Largest turn of a link between probe points (rad): the outlines' accelerations are measured on every
#: :data:`CURVATURE_STRIDE`-th point, and a rotation of ``phi`` per step errs by ``phi^2 / 12`` there.
PROBE_TURN = 0.05
#: Largest second difference of a link angle over the probe (rad) for the probe to resolve it (its chord height / 8).
PROBE_ANGLE_SAG = 2e-3
#: Every this many probe points the outlines are evaluated to measure their accelerations.
CURVATURE_STRIDE = 4
#: Sample density floor, relative to the mean density: keeps the placement measure strictly increasing.
DENSITY_FLOOR = 1e-3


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

    def __init__(self, theta: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, *, probe: int = 4001,
                 angles: np.ndarray | None = None):
        self.t = np.linspace(t0, t1, probe)
        angles = np.atleast_2d(theta(self.t) if angles is None else angles).reshape(probe, -1)
        self.turn = np.abs(np.diff(angles, axis=0))  # (P-1, n)
        times, _, _ = local_extrema(lambda tt: np.atleast_2d(theta(tt)).reshape(tt.size, -1), self.t, angles)
        self.turning = np.unique(np.clip(times, t0, t1))

    def rotation(self, links: int | None = None) -> float:
        """Total rotation (rad) of the fastest of links ``1..links`` (all if None), summed step by step."""
        return float(np.max(self.turn[:, :links], axis=1).sum())

    def measure(self, links: int | None = None) -> tuple[np.ndarray, float]:
        """Placement measure of links ``1..links`` (all if None) at the probe times, and its total.

        Returns ``(s, total)``: ``s`` (P,) rises from 0 to 1; samples equally
        spaced in ``s``, ``total / angle_step`` steps of them, turn links
        ``1..links`` about ``angle_step`` per step at most.  The measure is the
        largest link rotation blended with time (weight :data:`TIME_BLEND`): the
        time step then halves with the angle step too, which a rotation cap
        alone misses where the links nearly stop and the motion turns in pose
        space (rotation, then translation).
        """
        ds = np.max(self.turn[:, :links], axis=1)
        rotation = float(ds.sum())
        time = np.linspace(0.0, 1.0, self.t.size)
        if rotation == 0.0:
            return time, 0.0
        s = (np.concatenate([[0.0], np.cumsum(ds)]) / rotation + TIME_BLEND * time) / (1.0 + TIME_BLEND)
        return s, (1.0 + TIME_BLEND) * rotation

    def with_turning(self, times: np.ndarray) -> np.ndarray:
        """``times`` (sorted) with every turning point added (one kept where a turning point is on a sample)."""
        if self.turning.size == 0:
            return times
        merged = np.sort(np.concatenate([times, self.turning]))
        keep = np.empty(merged.size, bool)
        keep[0] = True
        np.greater(merged[1:] - merged[:-1], 1e-12 * (self.t[-1] - self.t[0]), out=keep[1:])  # one of a pair kept
        return merged[keep]

    def grid(self, angle_step: float, links: int | None = None, *, min_samples: int = MIN_SAMPLES) -> np.ndarray:
        """Times such that links ``1..links`` (all if None) turn at most about ``angle_step`` per step.

        Every link's turning points are among the times.
        """
        s, total = self.measure(links)
        n = max(min_samples, int(math.ceil(total / angle_step)) + 1)
        if n > MAX_SAMPLES:
            rotation = self.rotation(links)
            raise SamplingLimitError(f"the links turn {rotation:.3g} rad ({rotation / (2 * math.pi):.3g} turns), "
                                     f"which needs {n} samples per link for an angle step of {angle_step:.3g} rad, "
                                     f"more than {MAX_SAMPLES}")
        return self.with_turning(np.interp(np.linspace(0.0, 1.0, n), s, self.t))


class CurvatureProbe(RotationProbe):
    """A motion probed once: link angles and turning points, and the accelerations of every outline point.

    The probe starts at :data:`PROBE_POINTS` points and is refined until the
    second difference of every link angle is at most :data:`PROBE_ANGLE_SAG`
    (the probe then resolves the motion; the turning points are found on
    it as in :class:`RotationProbe`).  Every :data:`CURVATURE_STRIDE`-th probe
    time the outlines are evaluated; the second differences of their points
    give each link's largest acceleration ``a_l(t) = max |p''|`` over its
    outline points, whose square root is the sample density that makes every
    step's chord height ``a_l h^2 / 8`` the same.

    Parameters
    ----------
    theta : callable
        ``theta(t) -> (N, n)`` absolute link angles (rad).
    outlines_at : callable
        ``outlines_at(t)``: per-link outlines (N, k_l, 2) in a list, or
        segments (N, L, 2, 2) (m).
    t0, t1 : float
        Time span (s).

    Attributes
    ----------
    density : ndarray (M - 1, L)
        ``sqrt(a_l)`` on each interval of the coarse probe ``t[::CURVATURE_STRIDE]`` (m^0.5 / s).
    extent : float
        Largest side of the bounding box of all outline points on the coarse probe (m).
    """

    def __init__(self, theta: Callable[[np.ndarray], np.ndarray], outlines_at, t0: float, t1: float):
        points = PROBE_POINTS
        while True:
            t = np.linspace(t0, t1, points)
            angles = np.atleast_2d(theta(t)).reshape(points, -1)
            turn = float(np.max(np.abs(np.diff(angles, axis=0)), initial=0.0))
            sag = float(np.max(np.abs(np.diff(angles, 2, axis=0)), initial=0.0))
            need = max(turn / PROBE_TURN, math.sqrt(sag / PROBE_ANGLE_SAG))  # the sag goes as the step squared
            if not need > 1.0 or points >= PROBE_MAX:  # a NaN stops too: the outlines refuse it
                break
            points = min(PROBE_MAX, (points - 1) * 2 ** math.ceil(math.log2(need)) + 1)
        self.t, self.turn = t, np.abs(np.diff(angles, axis=0))
        self.turning = np.unique(np.clip(_vertex_times(t, angles), t0, t1))
        #: The probe resolves the motion; if not, samples are placed by rotation (:meth:`RotationProbe.measure`).
        self.resolved = not need > 1.0
        self.coarse = t[::CURVATURE_STRIDE]
        links = _per_link(outlines_at(self.coarse))
        accel = np.column_stack([_largest_second_difference(o) for o in links]) / (self.coarse[1] - self.coarse[0]) ** 2
        accel = np.vstack([accel[:1], accel, accel[-1:]])  # (M, L): the ends take their neighbours'
        self.density = np.sqrt(np.maximum(accel[1:], accel[:-1]))  # the larger end of each interval
        flat = np.concatenate([o.reshape(-1) for o in links])
        self.extent = float(max(np.ptp(flat[0::2]), np.ptp(flat[1::2])))

    def placement(self, link: int | None) -> tuple[np.ndarray, np.ndarray, float]:
        """Placement measure of one link's grid (all links' if None), and its total.

        Returns ``(times, s, steps)``: ``s`` rises from 0 to 1 over ``times``;
        ``steps / angle_step`` steps equally spaced in ``s`` give every step about
        the chord height of a rotation of :attr:`extent` by ``angle_step``:
        ``extent angle_step^2 / 8``.  A motion too fast for the probe to
        resolve within :data:`PROBE_MAX` points is placed by rotation instead
        (:meth:`RotationProbe.measure`, links ``1..link``).
        """
        if not self.resolved:
            s, total = self.measure(None if link is None else link + 1)
            return self.t, s, total
        dens = self.density.max(axis=1) if link is None else self.density[:, link]
        dens = dens + DENSITY_FLOOR * float(np.mean(dens)) if dens.size else dens
        ds = dens * np.diff(self.coarse)
        total = float(ds.sum())
        if not (total > 0.0 and self.extent > 0.0):  # nothing accelerates: chords are exact, time steps will do
            return self.coarse, np.linspace(0.0, 1.0, self.coarse.size), 0.0
        return self.coarse, np.concatenate([[0.0], np.cumsum(ds)]) / total, total / math.sqrt(self.extent)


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
        self.links = list(range(probe.density.shape[1])) if chain else [None]
        self.placements = [probe.placement(link) for link in self.links]
        self.cache = [(np.zeros(0), None) for _ in self.links]
        self._times = {}

    def times(self, track: int, level: int) -> np.ndarray:
        """Sample times (sorted) of one track at one level (s); raises :class:`SamplingLimitError`."""
        if (track, level) not in self._times:
            self._times[track, level] = self._place(track, level)
        return self._times[track, level]

    def _place(self, track: int, level: int) -> np.ndarray:
        """The times of :meth:`times`, computed."""
        times, s, total = self.placements[track]
        steps = max(MIN_SAMPLES - 1, int(math.ceil(total / self.angle_step))) * 2 ** level
        if steps + 1 > MAX_SAMPLES:
            link = self.links[track]
            rotation = self.probe.rotation(None if link is None else link + 1)
            raise SamplingLimitError(f"the links turn {rotation:.3g} rad ({rotation / (2 * math.pi):.3g} turns), "
                                     f"which needs {steps + 1} samples per link for an angle step of "
                                     f"{self.angle_step / 2 ** level:.3g} rad, more than {MAX_SAMPLES}")
        return self.probe.with_turning(np.interp(np.arange(steps + 1) / steps, s, times))

    def outlines(self, level: int) -> list[tuple[np.ndarray, list[np.ndarray]]]:
        """(times, per-link outlines) of every track at ``level``; the new times evaluated in one call.

        Level 0 also evaluates level 1's new times (every refinement needs two levels): one call less.
        """
        grids = [self.times(k, level) for k in range(len(self.links))]
        if level == 0:
            try:
                finer = [self.times(k, 1) for k in range(len(self.links))]
            except SamplingLimitError:  # level 0 alone may still fit
                finer = None
            if finer is not None:
                self._evaluate(finer)
                return [(t, self._subset(k, t)) for k, t in enumerate(grids)]
        return self._evaluate(grids)

    def _subset(self, k: int, t: np.ndarray) -> list[np.ndarray]:
        """Cached outlines of track ``k`` at times ``t``, all of which are cached."""
        cached_t, cached = self.cache[k]
        pos = np.searchsorted(cached_t, t)
        return [o[pos] for o in cached]

    def _evaluate(self, grids: list[np.ndarray]) -> list[tuple[np.ndarray, list[np.ndarray]]]:
        """(times, outlines) of every track on ``grids``, evaluating only what is not cached, then caching them."""
        found = []
        for (cached_t, _), t in zip(self.cache, grids):
            pos = np.minimum(np.searchsorted(cached_t, t), max(cached_t.size - 1, 0))
            found.append((cached_t[pos] == t) if cached_t.size else np.zeros(t.size, bool))
        new_t = np.concatenate([t[~f] for t, f in zip(grids, found)])
        new = _per_link(self.outlines_at(new_t)) if new_t.size else []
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
        """Outlines of track ``k`` at times ``t``: the cached ones where ``found``, ``fresh`` elsewhere; cached."""
        cached_t, cached = self.cache[k]
        if cached is None or not found.any():
            merged = fresh
        else:
            pos = np.searchsorted(cached_t, t[found])
            merged = []
            for j, old in enumerate(cached):
                arr = np.empty((t.size,) + old.shape[1:])
                arr[found] = old[pos]
                if fresh is not None:
                    arr[~found] = fresh[j]
                merged.append(arr)
        self.cache[k] = (t, merged)
        return merged

    def region(self, level: int, check: bool, engine: str) -> tuple[SweptRegion, int]:
        """Swept region at ``level`` and its largest grid's sample count."""
        edge_sets, first = [], []
        tracks = self.outlines(level)
        for _, outl in tracks:
            edges, f = _as_edges(outl)
            edge_sets.append(edges)
            first += f
        return _region(edge_sets, first, engine=engine, check=check), max(t.size for t, _ in tracks)


def _vertex_times(t: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Times (K,) of the interior extrema of every column of ``angles`` (P, n) sampled at ``t``.

    Each sign change of a column's steps is refined to the vertex of the
    parabola through its three probe points, within O(h^3) of the extremum
    (h the probe step) when the probe resolves the motion (see
    :class:`CurvatureProbe`), as :func:`flatarm.extrema.local_extrema` does
    before it checks the vertex on the function: a sample there is what the
    grids need, and any time near the extremum serves.
    """
    d = np.diff(angles, axis=0)
    scale = np.max(np.abs(d), axis=0, initial=0.0)
    d = np.where(np.abs(d) > NOISE_FRACTION * scale, d, 0.0)
    idx, cols = np.nonzero(d[:-1] * d[1:] < 0)
    y0, y1, y2 = angles[idx, cols], angles[idx + 1, cols], angles[idx + 2, cols]
    curvature = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curvature != 0, 0.5 * (y0 - y2) / curvature, 0.0)
    return t[idx + 1] + np.clip(shift, -1.0, 1.0) * (t[idx + 1] - t[idx])


def _largest_second_difference(outline: np.ndarray) -> np.ndarray:
    """Largest length over a link's outline points of their second differences in time, (M - 2,) (m)."""
    d2 = outline[2:] - 2.0 * outline[1:-1] + outline[:-2]  # (M - 2, k, 2)
    size = np.hypot(d2[..., 0], d2[..., 1])
    return np.maximum(size[:, 0], size[:, 1]) if size.shape[1] == 2 else size.max(axis=1)


def _per_link(outlines) -> list[np.ndarray]:
    """Per-link outline arrays (N, k_l, 2) of what ``outlines_at`` returns (a list, or segments (N, L, 2, 2))."""
    if isinstance(outlines, (list, tuple)):
        return [np.asarray(o, dtype=float) for o in outlines]
    seg = np.asarray(outlines, dtype=float)
    return [seg[:, link] for link in range(seg.shape[1])]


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


__all__ = ["AREA_RTOL", "ConvergedArea", "MAX_RTOL", "RotationProbe", "SamplingLimitError", "converged_swept_area",
           "MIN_SAMPLES"]
