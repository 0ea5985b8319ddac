"""Clearance between moving links and obstacles over the continuous motion, not just at samples.

The distance ``d(t)`` between the links and the obstacles changes no faster
than the fastest point of the links moves.  On a rigid link the velocity
field is affine, so its fastest point is a vertex of its outline: the
largest vertex speed, measured on the samples and padded by
:data:`SPEED_MARGIN`, is a Lipschitz constant ``L`` of ``d``.  On an
interval with end values ``d_a, d_b`` the distance then stays above
``(d_a + d_b - L (b - a)) / 2``.  Intervals whose bound is positive are
clear; the others are bisected, which finds the first contact to
:data:`CONTACT_TIME_TOL` (a time at which the links do touch) and the
minimum clearance to :data:`CLEARANCE_TOL` (a distance the links do reach).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely

#: Time resolution of the first contact (s).
CONTACT_TIME_TOL = 1e-6
#: Resolution of the minimum clearance (m): the reported value is at most this above the true minimum.
CLEARANCE_TOL = 1e-7
#: Factor on the largest sampled vertex speed, for speed peaks between samples.
SPEED_MARGIN = 1.25
#: Most bisection rounds (each halves every open interval).
MAX_ROUNDS = 60


def link_geometries(outlines: list[np.ndarray]) -> np.ndarray:
    """Shapely geometries (N, L) of link outlines (segments or polygons)."""
    cols = []
    for pts in outlines:
        cols.append(shapely.linestrings(pts) if pts.shape[1] == 2 else shapely.polygons(pts))
    return np.stack(cols, axis=1)


def distances(outlines_at: Callable[[np.ndarray], list[np.ndarray]], cell, t: np.ndarray) -> np.ndarray:
    """Distance (N,) between all links and the obstacle set ``cell`` at times ``t`` (m); 0 on contact."""
    if t.size == 0:
        return np.zeros(0)
    return outline_distances(outlines_at(t), cell)


def outline_distances(outlines: list[np.ndarray], cell) -> np.ndarray:
    """Distance (N,) between link outlines sampled N times and ``cell`` (m)."""
    return shapely.distance(link_geometries(outlines), cell).min(axis=1)


def vertex_speed(outlines: list[np.ndarray], t: np.ndarray) -> float:
    """Largest speed of any outline vertex between consecutive samples (m/s), padded by :data:`SPEED_MARGIN`."""
    dt = np.diff(t)
    peak = 0.0
    for pts in outlines:
        step = np.linalg.norm(np.diff(pts, axis=0), axis=-1).max(axis=1)  # (N-1,)
        peak = max(peak, float(np.max(step / np.maximum(dt, 1e-300))))
    return SPEED_MARGIN * peak


def first_contact(outlines_at, cell, t: np.ndarray, d: np.ndarray, speed: float) -> float | None:
    """A time the links touch ``cell``, at most :data:`CONTACT_TIME_TOL` after their first contact (s); or None."""
    if d[0] == 0:
        return float(t[0])
    lo, hi, dlo, dhi = t[:-1], t[1:], d[:-1], d[1:]
    for _ in range(MAX_ROUNDS):
        open_ = (dlo + dhi - speed * (hi - lo)) / 2 <= 0  # contact not excluded
        touch = dhi == 0
        if not np.any(open_):
            return None
        first = int(np.argmax(open_))
        if touch[first] and hi[first] - lo[first] <= CONTACT_TIME_TOL:
            return float(hi[first])
        lo, hi, dlo, dhi = lo[open_], hi[open_], dlo[open_], dhi[open_]
        keep = np.arange(lo.size) <= np.argmax(dhi == 0) if np.any(dhi == 0) else np.ones(lo.size, bool)
        lo, hi, dlo, dhi = lo[keep], hi[keep], dlo[keep], dhi[keep]  # nothing after a known contact matters
        mid = 0.5 * (lo + hi)
        dmid = distances(outlines_at, cell, mid)
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        dlo, dhi = np.concatenate([dlo, dmid]), np.concatenate([dmid, dhi])
        order = np.argsort(lo)
        lo, hi, dlo, dhi = lo[order], hi[order], dlo[order], dhi[order]
    first = int(np.argmax(dhi == 0)) if np.any(dhi == 0) else None
    return None if first is None else float(hi[first])


def minimum_clearance(outlines_at, cell, t: np.ndarray, d: np.ndarray, speed: float) -> tuple[float, float]:
    """Smallest distance over the continuous motion (m, within :data:`CLEARANCE_TOL`) and when (s)."""
    i = int(np.argmin(d))
    best, when = float(d[i]), float(t[i])
    lo, hi, dlo, dhi = t[:-1], t[1:], d[:-1], d[1:]
    for _ in range(MAX_ROUNDS):
        bound = (dlo + dhi - speed * (hi - lo)) / 2
        open_ = bound < best - CLEARANCE_TOL
        if not np.any(open_) or best == 0:
            break
        lo, hi, dlo, dhi = lo[open_], hi[open_], dlo[open_], dhi[open_]
        mid = 0.5 * (lo + hi)
        dmid = distances(outlines_at, cell, mid)
        j = int(np.argmin(dmid))
        if dmid[j] < best:
            best, when = float(dmid[j]), float(mid[j])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        dlo, dhi = np.concatenate([dlo, dmid]), np.concatenate([dmid, dhi])
    return best, when


__all__ = ["distances", "first_contact", "link_geometries", "minimum_clearance", "outline_distances", "vertex_speed"]
