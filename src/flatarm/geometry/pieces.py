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
    def of(cls, a: np.ndarray, b: np.ndarray) -> _Steps:
        A, B, C, D = a[:, 0], a[:, 1], b[:, 1], b[:, 0]
        pivot, X = _crossing(A, B, D, C)
        paths_cross, Y = _crossing(B, C, A, D)
        return cls(A, B, C, D, pivot, X, paths_cross & ~pivot, Y)

    def pieces(self, sel=slice(None)) -> np.ndarray:
        """Simple counter-clockwise pieces of the selected steps, (P, 4, 2), in step order."""
        A, B, C, D, X, Y = (v[sel] for v in (self.A, self.B, self.C, self.D, self.X, self.Y))
        pivot, paths_cross = self.pivot[sel], self.paths_cross[sel]
        simple = ~(pivot | paths_cross)
        if np.all(simple):  # the common case: every step is its quadrilateral
            out = np.stack([A, B, C, D], axis=1)
        else:  # a bow-tie is two triangles (the last vertex repeated), following each other
            e = pivot[:, None]
            first = np.stack([A, np.where(e, X, B), np.where(e, D, Y), np.where(e, D, Y)], axis=1)
            first[simple] = np.stack([A[simple], B[simple], C[simple], D[simple]], axis=1)
            second = np.stack([np.where(e, X, Y), np.where(e, B, C), np.where(e, C, D), np.where(e, C, D)], axis=1)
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
    """Every edge of every edge set as one track of positions, concatenated; the steps are between neighbours.

    Step ``k`` joins positions ``k`` and ``k + 1`` (views, no copies): the step from a track's last position
    to the next track's first is not one (``valid`` is False there).
    """

    A: np.ndarray  # (M, 2): edge start at every position of every track
    B: np.ndarray  # (M, 2): edge end
    valid: np.ndarray  # (M - 1,) step k joins two positions of one track
    track: np.ndarray  # (M - 1,) track of each step (of its first position)
    first: np.ndarray  # (M - 1,) the step is its track's first
    scale: np.ndarray  # (M - 1,) largest coordinate of the step's edge set

    @classmethod
    def of(cls, edge_sets: list[np.ndarray]) -> _Tracks:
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
        begins = np.cumsum(sizes) - sizes
        valid = np.ones(int(sizes.sum()) - 1, bool)
        valid[begins[1:] - 1] = False
        first = np.zeros(valid.size, bool)
        first[begins[sizes > 1]] = True
        track = np.repeat(np.arange(sizes.size), sizes)[:-1]
        return cls(np.concatenate(starts), np.concatenate(ends), valid, track, first, np.asarray(scales)[track])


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
    return grouped_sweep_paths(sets, [0] * len(sets))[0]


def grouped_sweep_paths(edge_sets: list[np.ndarray], groups: list[int]) -> list[tuple[np.ndarray, list[np.ndarray]]]:
    """:func:`sweep_paths` of several groups of edge sets (e.g. the levels of a refinement) in one pass.

    Parameters
    ----------
    edge_sets : list of ndarray (N_i, E_i, 2, 2)
    groups : list of int
        The group (0, 1, ...) of each edge set.

    Returns
    -------
    list of (pieces, paths)
        One per group, as :func:`sweep_paths` returns them for its sets.
    """
    tr = _Tracks.of(edge_sets)
    track_group = np.repeat(np.asarray(groups), [edges.shape[1] for edges in edge_sets])
    A0, B0, A1, B1 = tr.A[:-1], tr.B[:-1], tr.A[1:], tr.B[1:]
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
    key[~tr.valid] = -1  # not a step: a run of its own, skipped
    bounds = np.r_[0, np.flatnonzero(key[1:] != key[:-1]) + 1, key.size] if key.size else np.zeros(1, int)
    steps = _Steps(A0, B0, B1, A1, pivot, X, paths_cross, Y)
    n_groups = max(groups) + 1 if groups else 0
    out = [[] for _ in range(n_groups)]
    starts, stops = bounds[:-1], bounds[1:]
    runs = tr.valid[starts] if key.size else np.zeros(0, bool)
    run_groups = track_group[tr.track[starts[runs]]].tolist()
    for start, stop, group in zip(starts[runs].tolist(), stops[runs].tolist(), run_groups):
        paths = out[group]
        if kind[start] == 0:  # the run's positions are start .. stop, contiguous in its track
            paths.append(_ribbon(tr.A[start:stop + 1], tr.B[start:stop + 1], sign_q[start]))
        elif kind[start] == 1:
            P = np.concatenate([X[start:stop], X[stop - 1:stop]])
            paths.append(_ribbon(P, tr.A[start:stop + 1], sign_a[start]))
            paths.append(_ribbon(P, tr.B[start:stop + 1], sign_b[start]))
        else:  # the end points' paths cross (rare): the two triangles
            paths.extend(steps.pieces(slice(start, stop)))
    if n_groups == 1:
        return [(_check_pieces(steps, quad_area, kind, tr.valid, tr.scale), out[0])]
    step_group = track_group[tr.track]
    return [(_check_pieces(steps, quad_area, kind, tr.valid & (step_group == g), tr.scale), out[g])
            for g in range(n_groups)]


def _check_pieces(steps: _Steps, quad_area: np.ndarray, kind: np.ndarray, sel: np.ndarray,
                  scale: np.ndarray) -> np.ndarray:
    """The pieces of :func:`sweep_pieces` (unordered: they are for the union's self-check), (P, 4, 2).

    Simple steps are their quadrilaterals, bow-ties their two triangles (a repeated last vertex), all
    reoriented counter-clockwise; degenerate ones, below :data:`DEGENERATE_AREA` of their edge set's
    ``scale`` (K,) squared, dropped.  ``sel`` (K,) selects the steps.
    """
    A, B, C, D, X, Y = steps.A, steps.B, steps.C, steps.D, steps.X, steps.Y
    simple = np.flatnonzero((kind == 0) & sel)
    pivot = np.flatnonzero((kind == 1) & sel)
    cross = np.flatnonzero((kind == 2) & sel)
    groups = [((A, B, C, D), simple)]
    if pivot.size:
        groups += [((A, X, D, D), pivot), ((X, B, C, C), pivot)]
    if cross.size:
        groups += [((A, B, Y, Y), cross), ((Y, C, D, D), cross)]
    count = sum(idx.size for _, idx in groups)
    layout = np.empty((4, 2, count))  # vertex-major: what the check reads (see union._interior_points)
    offset = 0
    for corners, idx in groups:
        for j, corner in enumerate(corners):
            for c in range(2):
                layout[j, c, offset:offset + idx.size] = corner[idx, c]
        offset += idx.size
    x, y = layout[:, 0], layout[:, 1]
    area = 0.5 * ((x[0] * y[1] - x[1] * y[0]) + (x[1] * y[2] - x[2] * y[1]) + (x[2] * y[3] - x[3] * y[2])
                  + (x[3] * y[0] - x[0] * y[3]))
    size = np.concatenate([scale[idx] for _, idx in groups]) if count else np.zeros(0)
    keep = np.abs(area) > DEGENERATE_AREA * size * size
    clockwise = area < 0
    if clockwise.any():
        layout[:, :, clockwise] = layout[::-1, :, clockwise]
    return layout.transpose(2, 0, 1)[keep] if not keep.all() else layout.transpose(2, 0, 1)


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


__all__ = ["DEGENERATE_AREA", "grouped_sweep_paths", "quad_pieces", "sweep_paths", "sweep_pieces"]
