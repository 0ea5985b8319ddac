"""Where to sample a continuous motion: its links' rotation, turning points and chord heights, probed once.

:class:`RotationProbe` measures the links' cumulative rotation and their
turning points on a probe grid (drawings of a motion's path sample by
rotation); :class:`CurvatureProbe` adds the largest acceleration of every
link's outline points, whose square root is the sample density that gives
every step the same chord height (the converged swept area samples by it,
see :mod:`flatarm.geometry.convergence`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..base.errors import FlatarmError
from ..base.extrema import NOISE_FRACTION, local_extrema

#: Hard cap on samples of a grid (per halving level of a refinement).
MAX_SAMPLES = 200_000
#: Weight of time against rotation in :meth:`RotationProbe.grid` (drawings of a motion's path).
TIME_BLEND = 0.5
#: Samples of a grid at least (of the first level of a refinement; the steps double at every level).
MIN_SAMPLES = 16
#: Probe points of a motion at first; doubled until the probe resolves the links' angles (see :class:`CurvatureProbe`).
PROBE_POINTS = 257
#: Most probe points (a motion this fast needs more samples than :data:`MAX_SAMPLES` anyway).
PROBE_MAX = 65537
#: Largest turn of a link between the points where the outlines' accelerations are measured (rad): their second
#: differences err by ``phi^2 / 12`` for a rotation of ``phi`` per step (1.3 % here, plenty to place samples).
PROBE_TURN = 0.4
#: Largest second difference of a link angle over the probe (rad) for the probe to resolve it (its chord height / 8).
PROBE_ANGLE_SAG = 2e-3
#: The outlines' accelerations are measured on every 1st, 2nd or 4th probe point, as the links' turn allows.
CURVATURE_STRIDE = 4
#: Sample density floor, relative to the mean density: keeps the placement measure strictly increasing.
DENSITY_FLOOR = 1e-3


class SamplingLimitError(FlatarmError):
    """A grid would need more than :data:`MAX_SAMPLES` samples: the links turn too far for the angle step."""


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
        n = max(min_samples, math.ceil(total / angle_step) + 1)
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
    time (or every 2nd or every one, so that no link turns more than
    :data:`PROBE_TURN` in between) the outlines are evaluated; the second differences of their points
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
        ``sqrt(a_l)`` on each interval of the coarse probe :attr:`coarse` (m^0.5 / s).
    coarse : ndarray (M,)
        The probe times where the outlines were evaluated (s).
    extent : float
        Largest side of the bounding box of all outline points on the coarse probe (m).
    """

    def __init__(self, theta: Callable[[np.ndarray], np.ndarray], outlines_at, t0: float, t1: float):
        points = PROBE_POINTS
        while True:
            t = np.linspace(t0, t1, points)
            angles = np.ascontiguousarray(np.atleast_2d(theta(t)).reshape(points, -1).T)  # (n, P): rows are fast
            steps = angles[:, 1:] - angles[:, :-1]
            self.turn = np.abs(steps).T  # (P - 1, n)
            turn = float(self.turn.max(initial=0.0))
            sag = float(np.abs(steps[:, 1:] - steps[:, :-1]).max(initial=0.0))
            need = max(turn / PROBE_TURN, math.sqrt(sag / PROBE_ANGLE_SAG))  # the sag goes as the step squared
            if not need > 1.0 or points >= PROBE_MAX:  # a NaN stops too: the outlines refuse it
                break
            points = min(PROBE_MAX, (points - 1) * 2 ** math.ceil(math.log2(need)) + 1)
        self.t = t
        self.turning = np.unique(np.clip(_vertex_times(t, angles, steps), t0, t1))
        #: The probe resolves the motion; if not, samples are placed by rotation (:meth:`RotationProbe.measure`).
        self.resolved = not need > 1.0
        stride = CURVATURE_STRIDE
        while stride > 1 and not stride * turn <= PROBE_TURN:
            stride //= 2
        self.coarse = t[::stride]
        links = per_link(outlines_at(self.coarse))
        accel = np.column_stack([_largest_second_difference(o) for o in links]) / (self.coarse[1] - self.coarse[0]) ** 2
        accel = np.vstack([accel[:1], accel, accel[-1:]])  # (M, L): the ends take their neighbours'
        self.density = np.sqrt(np.maximum(accel[1:], accel[:-1]))  # the larger end of each interval
        flat = np.concatenate([o.reshape(-1) for o in links])
        self.extent = float(max(np.ptp(flat[0::2]), np.ptp(flat[1::2])))

    def totals(self) -> tuple[float, np.ndarray]:
        """The ``steps`` of :meth:`placement` for all links' grid, and for each link's own (L,), at once."""
        if not self.resolved:
            return self.placement(None)[2], np.array([self.placement(k)[2] for k in range(self.density.shape[1])])
        dens = np.column_stack([self.density.max(axis=1), self.density])  # all links', then each link's
        dens = dens + DENSITY_FLOOR * dens.mean(axis=0)
        totals = np.diff(self.coarse) @ dens / math.sqrt(self.extent) if self.extent > 0 else 0.0 * dens[0]
        return float(totals[0]), totals[1:]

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


def _vertex_times(t: np.ndarray, angles: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Times (K,) of the interior extrema of every row of ``angles`` (n, P) sampled at ``t``.

    ``steps`` (n, P - 1) are the rows' differences.  Each sign change of a
    row's steps is refined to the vertex of the parabola through its three
    probe points, within O(h^3) of the extremum (h the probe step) when the
    probe resolves the motion (see :class:`CurvatureProbe`), as
    :func:`flatarm.base.extrema.local_extrema` does before it checks the vertex on
    the function: a sample there is what the grids need, and any time near
    the extremum serves.
    """
    scale = np.abs(steps).max(axis=1, initial=0.0)[:, None]
    d = np.where(np.abs(steps) > NOISE_FRACTION * scale, steps, 0.0)
    rows, idx = np.nonzero(d[:, :-1] * d[:, 1:] < 0)
    y0, y1, y2 = angles[rows, idx], angles[rows, idx + 1], angles[rows, idx + 2]
    curvature = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curvature != 0, 0.5 * (y0 - y2) / curvature, 0.0)
    return t[idx + 1] + np.clip(shift, -1.0, 1.0) * (t[idx + 1] - t[idx])


def _largest_second_difference(outline: np.ndarray) -> np.ndarray:
    """Largest length over a link's outline points of their second differences in time, (M - 2,) (m)."""
    d2 = outline[2:] - 2.0 * outline[1:-1] + outline[:-2]  # (M - 2, k, 2)
    size = np.hypot(d2[..., 0], d2[..., 1])
    return np.maximum(size[:, 0], size[:, 1]) if size.shape[1] == 2 else size.max(axis=1)


def per_link(outlines) -> list[np.ndarray]:
    """Per-link outline arrays (N, k_l, 2) of what ``outlines_at`` returns (a list, or segments (N, L, 2, 2))."""
    if isinstance(outlines, (list, tuple)):
        return [np.asarray(o, dtype=float) for o in outlines]
    seg = np.asarray(outlines, dtype=float)
    return [seg[:, link] for link in range(seg.shape[1])]


__all__ = ["MAX_SAMPLES", "MIN_SAMPLES", "TIME_BLEND", "CurvatureProbe", "RotationProbe", "SamplingLimitError",
           "per_link"]
