"""Sweep pieces: the quadrilaterals between an edge's consecutive positions, bow-ties split, and their ribbons.

For consecutive samples ``i`` and ``i + 1`` every link edge's two positions
are joined into a quadrilateral (the paper's Figure 6).  A link whose
instantaneous centre of rotation lies on it gives a self-intersecting
"bow-tie" quadrilateral, which is split at its crossing point into two
triangles; every piece is made counter-clockwise.  For the Clipper2 engine
runs of pieces become a few long "ribbon" paths (:func:`sweep_paths`) with
the same NonZero union.  Everything is vectorised over all edges of all
links at once, whatever their sample counts (:func:`sweep_paths` takes a
list of edge sets).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .union import signed_area

#: Pieces whose area is below this (relative to the extent squared) are degenerate, not swept area.
DEGENERATE_AREA = 1e-28


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _crossing(p1, p2, p3, p4) -> tuple[np.ndarray, np.ndarray]:
    """Whether segments p1p2 and p3p4 properly cross, and where; arrays (K,) and (K, 2)."""
    d1, d2 = p2 - p1, p4 - p3
    denom = _cross(d1, d2)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = _cross(p3 - p1, d2) / denom
        u = _cross(p3 - p1, d1) / denom
    hit = (denom != 0) & (s > 0) & (s < 1) & (u > 0) & (u < 1)
    point = p1 + np.where(hit, s, 0.0)[:, None] * d1
    return hit, point


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class _Steps:
    """Quadrilaterals A-B-C-D between an edge's positions at consecutive samples, and their crossings."""

    A: np.ndarray  # (K, 2): edge start at sample i
    B: np.ndarray  # edge end at sample i
    C: np.ndarray  # edge end at sample i + 1
    D: np.ndarray  # edge start at sample i + 1
    pivot: np.ndarray  # (K,) the two edge positions cross (the edge turns about a point X on it)
    X: np.ndarray
    paths_cross: np.ndarray  # (K,) the end points' paths cross, at Y
    Y: np.ndarray

    @classmethod
    def of(cls, a: np.ndarray, b: np.ndarray) -> "_Steps":
        A, B, C, D = a[:, 0], a[:, 1], b[:, 1], b[:, 0]
        pivot, X = _crossing(A, B, D, C)
        paths_cross, Y = _crossing(B, C, A, D)
        return cls(A, B, C, D, pivot, X, paths_cross & ~pivot, Y)

    def pieces(self, sel=slice(None)) -> np.ndarray:
        """Simple counter-clockwise pieces of the selected steps, (P, 4, 2), in step order."""
        A, B, C, D, X, Y = (v[sel] for v in (self.A, self.B, self.C, self.D, self.X, self.Y))
        pivot, paths_cross = self.pivot[sel], self.paths_cross[sel]
        simple = ~(pivot | paths_cross)
        e = pivot[:, None, None]
        first = np.where(simple[:, None, None], np.stack([A, B, C, D], axis=1),
                         np.where(e, np.stack([A, X, D, D], axis=1), np.stack([A, B, Y, Y], axis=1)))
        if np.all(simple):  # the common case: no second triangles to interleave
            out = first
        else:
            second = np.where(e, np.stack([X, B, C, C], axis=1), np.stack([Y, C, D, D], axis=1))
            both = np.stack([first, second], axis=1)  # (K, 2, 4, 2)
            out = both[np.stack([np.ones_like(simple), ~simple], axis=1)]
        area = signed_area(out)
        scale = np.max(np.abs(out)) if out.size else 1.0
        keep = np.abs(area) > (DEGENERATE_AREA * scale * scale)
        out, area = out[keep], area[keep]
        out[area < 0] = out[area < 0, ::-1]
        return out


def quad_pieces(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Valid counter-clockwise pieces of the quadrilaterals joining edge ``a`` to edge ``b``.

    Parameters
    ----------
    a, b : ndarray, shape (K, 2, 2)
        The same K edges at two consecutive samples: edge, end point, x/y (m).

    Returns
    -------
    ndarray, shape (P, 4, 2)
        Simple, counter-clockwise pieces (a triangle repeats its last
        vertex); degenerate pieces are dropped.  A bow-tie (the two edge
        positions cross, or the two end-point paths cross) becomes two
        triangles meeting at the crossing point.
    """
    return _Steps.of(a, b).pieces()


def _orientation(area: np.ndarray, scale: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """Sign of each area, zero-area ones taking the sign before them in their track (they join that run).

    ``scale`` (K,) is the size of each step's track, ``anchor`` (K,) marks each track's first step (which
    keeps its own sign, zero if degenerate).
    """
    sign = np.where(np.abs(area) > DEGENERATE_AREA * scale * scale, np.sign(area), 0.0)
    idx = np.where((sign != 0) | anchor, np.arange(sign.size), 0)
    return sign[np.maximum.accumulate(idx)] if sign.size else sign


def _ribbon(P: np.ndarray, Q: np.ndarray, sign: float) -> np.ndarray:
    """The path ``P_0, Q_0 .. Q_N, P_N .. P_1``: the sum of the quads (P_k, Q_k, Q_k+1, P_k+1)."""
    path = np.concatenate([P[:1], Q, P[:0:-1]])
    return path if sign >= 0 else path[::-1]


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class _Tracks:
    """Every edge of every edge set as one track of positions, concatenated, and the steps between them."""

    A: np.ndarray  # (M, 2): edge start at every position of every track
    B: np.ndarray  # (M, 2): edge end
    start: np.ndarray  # (K,) index into A/B of each step's first position
    track: np.ndarray  # (K,) track of each step
    first: np.ndarray  # (K,) the step is its track's first
    scale: np.ndarray  # (K,) largest coordinate of the step's edge set

    @classmethod
    def of(cls, edge_sets: list[np.ndarray]) -> "_Tracks":
        starts, ends, sizes, scales = [], [], [], []
        for edges in edge_sets:
            n, e = edges.shape[:2]
            tracks = edges.transpose(1, 0, 2, 3)  # edge-major: each edge's positions contiguous
            starts.append(tracks[:, :, 0].reshape(-1, 2))
            ends.append(tracks[:, :, 1].reshape(-1, 2))
            flat = edges.reshape(-1)  # reduced flat: much faster than along small axes
            sizes += [n] * e
            scales += [max(float(flat.max(initial=0.0)), -float(flat.min(initial=0.0)), 1e-300)] * e
        sizes = np.asarray(sizes)
        last = np.zeros(int(sizes.sum()), bool)
        last[np.cumsum(sizes) - 1] = True
        start = np.flatnonzero(~last)
        steps = sizes - 1
        first = np.zeros(start.size, bool)
        first[(np.cumsum(steps) - steps)[steps > 0]] = True
        return cls(np.concatenate(starts), np.concatenate(ends), start, np.repeat(np.arange(sizes.size), steps),
                   first, np.repeat(np.asarray(scales), steps))


def sweep_paths(edge_sets: list[np.ndarray] | np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Closed paths whose NonZero union is the union of the sweep pieces, with far fewer paths.

    Winding numbers add, and edges traversed both ways cancel.  So a run of
    consecutive simple quadrilaterals ``(A_k, B_k, B_k+1, A_k+1)`` of one edge
    with the same orientation is replaced by its "ribbon" ``A_0, B_0 .. B_N,
    A_N .. A_1``, whose winding number at a point is the number of the run's
    pieces covering it: its NonZero fill is exactly their union, even where
    it crosses itself.  A run of bow-tie steps, where the edge turns about a
    point ``X_k`` on itself, is two such ribbons, with the pivots ``X_k`` as
    the inner end: the quad ``(X_k, A_k, A_k+1, X_k+1)`` is the triangle
    ``(X_k, A_k, A_k+1)`` plus a triangle of zero area (``X_k``, ``X_k+1``
    and ``A_k+1`` all lie on the edge's position k+1).  Used by the Clipper
    engine, which unites a few long paths much faster than many pieces.

    Parameters
    ----------
    edge_sets : ndarray (N, E, 2, 2), or list of them
        Edge sets, each sampled on its own times: sample, edge, end point,
        x/y (m).  All are processed in one vectorised pass.

    Returns
    -------
    pieces : ndarray (P, 4, 2)
        The pieces, as :func:`sweep_pieces` (for the union's self-check).
    paths : list of ndarray, each (k, 2)
    """
    sets = [edge_sets] if isinstance(edge_sets, np.ndarray) else list(edge_sets)
    tr = _Tracks.of(sets)
    A0, B0, A1, B1 = tr.A[tr.start], tr.B[tr.start], tr.A[tr.start + 1], tr.B[tr.start + 1]
    pivot, X = _crossing(A0, B0, A1, B1)  # the edge's two positions cross: it turns about X on itself
    paths_cross, Y = _crossing(B0, B1, A0, A1)
    paths_cross &= ~pivot
    kind = np.where(pivot, 1, np.where(paths_cross, 2, 0))
    quad_area = 0.5 * (_cross(A0, B0) + _cross(B0, B1) + _cross(B1, A1) + _cross(A1, A0))
    sign_q = _orientation(quad_area, tr.scale, tr.first)
    # one integer key per step (track, kind, orientations: signs in {-1, 0, 1} take 3 values): runs are equal keys
    key = (tr.track * 3 + kind) * 3 + np.where(kind == 0, sign_q, 0).astype(int) + 1
    if pivot.any():  # the two triangles' orientations split runs of bow-ties
        sign_a = _orientation(0.5 * (_cross(X, A0) + _cross(A0, A1) + _cross(A1, X)), tr.scale, tr.first)
        sign_b = _orientation(0.5 * (_cross(X, B0) + _cross(B0, B1) + _cross(B1, X)), tr.scale, tr.first)
        key = (key * 3 + np.where(pivot, sign_a, 0).astype(int) + 1) * 3 + np.where(pivot, sign_b, 0).astype(int) + 1
    bounds = np.r_[0, np.flatnonzero(key[1:] != key[:-1]) + 1, key.size] if key.size else np.zeros(1, int)
    steps = _Steps(A0, B0, B1, A1, pivot, X, paths_cross, Y)
    out = []
    for start, stop in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
        p0, p1 = tr.start[start], tr.start[stop - 1] + 2  # the run's positions, contiguous in its track
        if kind[start] == 0:
            out.append(_ribbon(tr.A[p0:p1], tr.B[p0:p1], sign_q[start]))
        elif kind[start] == 1:
            P = np.concatenate([X[start:stop], X[stop - 1:stop]])
            out.append(_ribbon(P, tr.A[p0:p1], sign_a[start]))
            out.append(_ribbon(P, tr.B[p0:p1], sign_b[start]))
        else:  # the end points' paths cross (rare): the two triangles
            out.extend(steps.pieces(slice(start, stop)))
    return _check_pieces(steps, quad_area, kind), out


def _check_pieces(steps: _Steps, quad_area: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """The pieces of :func:`sweep_pieces` (unordered: they are for the union's self-check), (P, 4, 2).

    Simple steps are their quadrilaterals, reoriented counter-clockwise; bow-ties their two triangles.
    """
    simple = kind == 0
    quads = np.stack([steps.A, steps.B, steps.C, steps.D], axis=1)[simple]
    area = quad_area[simple]
    scale = np.max(np.abs(quads)) if quads.size else 1.0
    keep = np.abs(area) > DEGENERATE_AREA * scale * scale
    quads, area = quads[keep], area[keep]
    quads[area < 0] = quads[area < 0, ::-1]
    if simple.all():
        return quads
    return np.concatenate([quads, steps.pieces(~simple)])


def sweep_pieces(edges: np.ndarray) -> np.ndarray:
    """Pieces of the sweep of every edge between consecutive samples.

    Parameters
    ----------
    edges : ndarray, shape (N, E, 2, 2)
        Sample, edge, end point, x/y (m).

    Returns
    -------
    ndarray, shape (P, 4, 2)
        Ordered by step, so that consecutive pieces are neighbours.
    """
    a = edges[:-1].reshape(-1, 2, 2)
    b = edges[1:].reshape(-1, 2, 2)
    return quad_pieces(a, b)


__all__ = ["DEGENERATE_AREA", "quad_pieces", "sweep_paths", "sweep_pieces"]
