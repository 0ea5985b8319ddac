"""Area swept by the links: the paper's union of quadrilaterals, made robust and converged.

The paper's algorithm (section 3, Figure 6): for consecutive samples ``i``
and ``i + 1`` every link edge's two positions are joined into a
quadrilateral; all quadrilaterals are united and the overlaps counted once.

Two things make a naive implementation lose area silently:

* a link whose instantaneous centre of rotation lies on it gives a
  self-intersecting "bow-tie" quadrilateral; GEOS' ``make_valid`` and
  ``buffer(0)`` drop parts of it.  Here every bow-tie is split at its
  crossing point into two triangles (vectorised), and every piece is made
  counter-clockwise;
* float-mode unions of many pieces that touch at single points can drop
  pieces (GEOS/JTS robustness bugs).  Two union engines are offered, both on
  a 1 nm grid, and every result is checked (its area must not exceed the sum
  of the pieces' areas and every piece's interior point must lie inside it):

  - ``geos``: shapely ``union_all`` with ``grid_size`` (snap rounding),
    robust; the default of :func:`swept_region` / :func:`swept_area`, i.e.
    of the paper's algorithm on given samples;
  - ``clipper``: Clipper2 (``pyclipr``) with the NonZero fill rule, fed
    runs of pieces as a few long "ribbon" paths (:func:`sweep_paths`) in a
    cascade over chunks: tens of times faster; the default of
    :func:`converged_swept_area`.  Clipper2 (upstream issue #1109, still
    open) can fill a hole that integer rounding pinches off: the union then
    contains a region no piece covers.  On coarse samplings of paper motions
    (20 samples) this added up to 2e-3 of the area; on the fine samplings
    the convergence uses it stays below 1e-6 (checked against ``geos`` in
    the tests; 2e-9 on 40 random points of the Figure 12 map), far inside
    the 1e-4 tolerance.

The chord quadrilateral under-estimates what a rotating link sweeps (by
about ``dtheta^2 / 6`` of the step's area).  :func:`converged_swept_area`
therefore samples the continuous motion with a cap on every link's rotation
per step, halves the cap until two estimates agree to the tolerance, and
Richardson-extrapolates (the error is second order in the step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np
import pyclipr
import shapely

from ..errors import FlatarmError, GeometryError

#: Clipper2 integer grid: 1e9 units per metre (1 nm), far below any link
#: dimension and far above float64 round-off for work cells up to ~1e3 m.
CLIPPER_SCALE = 1e9
#: Pieces are united in chunks of this many consecutive pieces, then the chunk
#: results pairwise (measured: 24 is the fastest for paper motions, ~6x faster
#: than one union of all pieces).
CHUNK_PIECES = 24
#: Default relative tolerance of converged swept areas.
AREA_RTOL = 1e-4
#: First cap on each link's rotation per step (rad) of the refinement.
INITIAL_ANGLE_STEP = 0.06
#: Hard cap on samples in the refinement (per halving level).
MAX_SAMPLES = 200_000


class UnionCheckError(GeometryError):
    """A polygon union failed its self-check (area lost or gained)."""


# ---------------------------------------------------------------------------
# pieces


def _signed_area(poly: np.ndarray) -> np.ndarray:
    """Signed (shoelace) area of polygons (..., k, 2), counter-clockwise positive."""
    x, y = poly[..., 0], poly[..., 1]
    inner = np.sum(x[..., :-1] * y[..., 1:] - x[..., 1:] * y[..., :-1], axis=-1)
    return 0.5 * (inner + x[..., -1] * y[..., 0] - x[..., 0] * y[..., -1])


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


@dataclass(frozen=True)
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
        second = np.where(e, np.stack([X, B, C, C], axis=1), np.stack([Y, C, D, D], axis=1))
        both = np.stack([first, second], axis=1)  # (K, 2, 4, 2)
        out = both[np.stack([np.ones_like(simple), ~simple], axis=1)]
        area = _signed_area(out)
        scale = np.max(np.abs(out)) if out.size else 1.0
        keep = np.abs(area) > (1e-14 * scale * scale)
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


def _runs(keys: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of equal rows of ``keys`` (K, ...)."""
    if keys.shape[0] == 0:
        return []
    change = np.flatnonzero(np.any(keys[1:] != keys[:-1], axis=tuple(range(1, keys.ndim)))) + 1
    bounds = np.r_[0, change, keys.shape[0]]
    return list(zip(bounds[:-1], bounds[1:]))


def _orientation(area: np.ndarray, scale: float) -> np.ndarray:
    """Sign of each area, zero-area ones taking the sign before them (they join that run)."""
    sign = np.where(np.abs(area) > 1e-14 * scale * scale, np.sign(area), 0.0)
    idx = np.where(sign != 0, np.arange(sign.size), 0)
    return sign[np.maximum.accumulate(idx)] if sign.size else sign


def _ribbon(P: np.ndarray, Q: np.ndarray, sign: float) -> np.ndarray:
    """The path ``P_0, Q_0 .. Q_N, P_N .. P_1``: the sum of the quads (P_k, Q_k, Q_k+1, P_k+1)."""
    path = np.concatenate([P[:1], Q, P[:0:-1]])
    return path if sign >= 0 else path[::-1]


def sweep_paths(edges: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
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
    edges : ndarray, shape (N, E, 2, 2)

    Returns
    -------
    pieces : ndarray (P, 4, 2)
        The pieces, as :func:`sweep_pieces` (for the union's self-check).
    paths : list of ndarray, each (k, 2)
    """
    out, pieces = [], []
    for e in range(edges.shape[1]):
        pts = edges[:, e]
        A, B = pts[:, 0], pts[:, 1]
        steps = _Steps.of(pts[:-1], pts[1:])
        pieces.append(steps.pieces())
        scale = max(float(np.max(np.abs(pts))), 1e-300)
        X = steps.X
        kind = np.where(steps.pivot, 1, np.where(steps.paths_cross, 2, 0))
        sign_q = _orientation(_signed_area(np.stack([A[:-1], B[:-1], B[1:], A[1:]], axis=1)), scale)
        sign_a = _orientation(_signed_area(np.stack([X, A[:-1], A[1:]], axis=1)), scale)
        sign_b = _orientation(_signed_area(np.stack([X, B[:-1], B[1:]], axis=1)), scale)
        keys = np.stack([kind, np.where(kind == 0, sign_q, 0), np.where(kind == 1, sign_a, 0),
                         np.where(kind == 1, sign_b, 0)], axis=1)
        for start, stop in _runs(keys):
            if kind[start] == 0:
                out.append(_ribbon(A[start:stop + 1], B[start:stop + 1], sign_q[start]))
            elif kind[start] == 1:
                P = np.concatenate([X[start:stop], X[stop - 1:stop]])
                out.append(_ribbon(P, A[start:stop + 1], sign_a[start]))
                out.append(_ribbon(P, B[start:stop + 1], sign_b[start]))
            else:  # the end points' paths cross (rare): the two triangles
                out.extend(steps.pieces(slice(start, stop)))
    return np.concatenate(pieces), out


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
    n, e = edges.shape[:2]
    a = edges[:-1].reshape(-1, 2, 2)
    b = edges[1:].reshape(-1, 2, 2)
    return quad_pieces(a, b)


# ---------------------------------------------------------------------------
# union


def _clipper(paths: list[np.ndarray]) -> list[np.ndarray]:
    """NonZero union of rings by Clipper2 on the integer grid."""
    clipper = pyclipr.Clipper()
    clipper.scaleFactor = CLIPPER_SCALE
    clipper.addPaths(paths, pyclipr.Subject)
    return list(clipper.execute(pyclipr.Union, pyclipr.FillRule.NonZero))


def rings_to_geometry(rings: list[np.ndarray]):
    """Shapely (Multi)Polygon of a union's rings (outers CCW, holes CW, nested even-odd).

    Rings are combined by symmetric difference (even-odd nesting holds for a
    union's rings); rings too small to be valid polygons are skipped.
    """
    polys = [shapely.make_valid(shapely.Polygon(r)) for r in rings if len(r) >= 3]
    polys = [p for p in polys if p.area > 0]
    polys.sort(key=lambda p: -p.area)
    geom = shapely.Polygon()
    for p in polys:
        geom = shapely.symmetric_difference(geom, p)
    return geom


def geometry_to_rings(geom) -> list[np.ndarray]:
    """Rings of a shapely (Multi)Polygon: exteriors counter-clockwise, holes clockwise (m)."""
    out = []
    for poly in shapely.get_parts(shapely.orient_polygons(geom)):
        if poly.geom_type != "Polygon" or poly.is_empty:
            continue
        out.append(np.asarray(poly.exterior.coords)[:-1])
        out.extend(np.asarray(h.coords)[:-1] for h in poly.interiors)
    return out


UNION_ENGINES = ("geos", "clipper")


def union_rings(pieces: np.ndarray, extra: list[np.ndarray] = (), *, engine: str = "geos",
                paths: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """Union of counter-clockwise pieces, by GEOS (snap rounding) or Clipper2 (a cascade over chunks).

    Parameters
    ----------
    pieces : ndarray, shape (P, k, 2)
        Counter-clockwise simple polygons, in step order (m).
    extra : list of ndarray
        More counter-clockwise rings to unite (e.g. the first pose of a
        polygon link).
    engine : {'geos', 'clipper'}
    paths : list of ndarray, optional
        For ``clipper``: paths with the same NonZero union as ``pieces``
        (see :func:`sweep_paths`), united instead of them.

    Returns
    -------
    list of ndarray
        Result rings (m): outer boundaries counter-clockwise, holes clockwise.
    """
    if engine == "geos":
        polys = list(shapely.polygons(pieces)) + [shapely.Polygon(r) for r in extra]
        return geometry_to_rings(shapely.union_all(polys, grid_size=1.0 / CLIPPER_SCALE))
    if engine != "clipper":
        raise FlatarmError(f"engine = {engine!r} must be one of {UNION_ENGINES}")
    todo = list(pieces) if paths is None else paths
    level = [_clipper(todo[i:i + CHUNK_PIECES]) for i in range(0, len(todo), CHUNK_PIECES)]
    if len(extra):
        level.append(_clipper(list(extra)))
    while len(level) > 1:
        level = [_clipper(level[i] + level[i + 1]) if i + 1 < len(level) else level[i]
                 for i in range(0, len(level), 2)]
    return level[0] if level else []


def drop_slits(rings: list[np.ndarray], total_area: float) -> list[np.ndarray]:
    """Remove zero-area rings (slits the integer union leaves where pieces only touch).

    Rings whose area is below 1e-12 of the total are rounding artefacts, not
    regions; real holes, however small, are kept.
    """
    limit = 1e-12 * abs(total_area)
    return [r for r in rings if abs(_signed_area(np.asarray(r))) > limit]


def rings_area(rings: list[np.ndarray]) -> float:
    """Area of a union given as rings with holes clockwise (m^2)."""
    return float(sum(_signed_area(np.asarray(r)) for r in rings)) if rings else 0.0


def _interior_triangles(pieces: np.ndarray) -> np.ndarray:
    """The larger of the two triangles on an interior diagonal of each simple CCW piece, (P, 3, 2).

    Its centroid lies strictly inside the piece, also for non-convex quads and
    for triangles stored with a repeated vertex.
    """
    v0, v1, v2, v3 = (pieces[:, i] for i in range(4))
    t = [np.stack(x, axis=1) for x in ((v0, v1, v2), (v0, v2, v3), (v1, v2, v3), (v1, v3, v0))]
    area = [_signed_area(x) for x in t]
    diag02 = (area[0] >= 0) & (area[1] >= 0)  # diagonal v0-v2 inside the piece
    first = np.where((diag02 & (area[0] >= area[1]))[:, None, None], t[0], t[1])
    second = np.where((area[2] >= area[3])[:, None, None], t[2], t[3])
    return np.where(diag02[:, None, None], first, second)


def check_union(pieces: np.ndarray, rings: list[np.ndarray], area: float) -> None:
    """Raise :class:`UnionCheckError` unless the union is consistent with its pieces.

    Checks that the union's area does not exceed the pieces' total area, and
    that an interior point of every piece lies inside the union (parity of
    the result rings).  Slivers thinner than a few grid units are skipped.
    """
    piece_area = np.abs(_signed_area(pieces))
    total = float(piece_area.sum())
    # rounding to the integer grid moves the boundary by at most one grid unit
    perimeter = sum(float(np.sum(np.linalg.norm(np.diff(np.vstack([r, r[:1]]), axis=0), axis=1))) for r in rings)
    if area > total + 2 * perimeter / CLIPPER_SCALE:
        raise UnionCheckError(f"union area {area:.12g} m^2 exceeds the pieces' total {total:.12g} m^2")
    if not rings or len(pieces) == 0:
        if total > 0:
            raise UnionCheckError("union is empty but the pieces are not")
        return
    tri = _interior_triangles(pieces)
    cx, cy = tri[..., 0].mean(axis=1), tri[..., 1].mean(axis=1)
    tri_area = np.abs(_signed_area(tri))
    perim = np.sum(np.linalg.norm(tri - tri[:, [1, 2, 0]], axis=-1), axis=1)
    thick = 2 * tri_area / np.maximum(perim, 1e-300) > 20 / CLIPPER_SCALE
    cx, cy = cx[thick], cy[thick]
    parity = np.zeros(cx.shape, dtype=int)
    for r in rings:
        parity += shapely.contains_xy(shapely.Polygon(r), cx, cy)
    lost = np.flatnonzero(parity % 2 == 0)
    if lost.size:
        raise UnionCheckError(f"{lost.size} of {cx.size} pieces lie outside the union (first near "
                              f"({cx[lost[0]]:.6g}, {cy[lost[0]]:.6g}) m): area was dropped")


@dataclass(frozen=True)
class SweptRegion:
    """The region swept by a motion.

    Attributes
    ----------
    area : float
        Swept area (m^2).
    rings : list of ndarray
        Boundary rings (outer counter-clockwise, holes clockwise) (m).
    n_pieces : int
        Number of valid pieces united.
    """

    area: float
    rings: list
    n_pieces: int

    @property
    def geometry(self):
        """The region as a shapely (Multi)Polygon."""
        return rings_to_geometry(self.rings)


def _as_edges(outlines: np.ndarray | list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Edges (N, E, 2, 2) of segment and polygon outlines, and the first-pose rings of polygons."""
    if isinstance(outlines, np.ndarray):
        outlines = [outlines[:, i] for i in range(outlines.shape[1])]
    edges, first = [], []
    for pts in outlines:
        pts = np.asarray(pts, dtype=float)
        if pts.ndim != 3 or pts.shape[-1] != 2 or pts.shape[1] < 2:
            raise GeometryError(f"each link outline needs shape (n_samples, k >= 2, 2), got {pts.shape}")
        if pts.shape[1] == 2:
            edges.append(pts[:, None, :, :])
        else:
            nxt = np.roll(pts, -1, axis=1)
            edges.append(np.stack([pts, nxt], axis=2))
            ring = pts[0]
            first.append(ring if _signed_area(ring) > 0 else ring[::-1])
    return np.concatenate(edges, axis=1), first


def swept_region(outlines, *, check: bool = True, engine: str = "geos") -> SweptRegion:
    """Region swept by links sampled at given poses: the paper's algorithm, robustly.

    Parameters
    ----------
    outlines : ndarray, shape (N, L, 2, 2), or list of ndarray (N, k_l, 2)
        Either segments (sample, link, start/end point, x/y), or for each link
        its outline points per sample (two points: a segment; three or more:
        a closed polygon, whose swept set is its first pose united with the
        sweep of its edges) (m).
    check : bool
        Run :func:`check_union` on the result.
    engine : {'geos', 'clipper'}
        Union engine (see the module notes): ``geos`` is robust, ``clipper``
        much faster.

    Returns
    -------
    SweptRegion
    """
    edges, first = _as_edges(outlines)
    if edges.shape[0] < 2:
        raise GeometryError(f"a swept region needs at least 2 samples, got {edges.shape[0]}")
    if not np.all(np.isfinite(edges)):
        raise GeometryError("outline coordinates must be finite")
    return _region([edges], first, engine=engine, check=check)


def _region(edge_sets: list[np.ndarray], first: list[np.ndarray], *, engine: str, check: bool) -> SweptRegion:
    """Unite the sweeps of several edge sets (N_i, E_i, 2, 2), each sampled on its own times, and check."""
    pieces, paths = [], []
    for edges in edge_sets:
        if engine == "clipper":
            set_pieces, set_paths = sweep_paths(edges)
            paths += set_paths
        else:
            set_pieces = sweep_pieces(edges)
        pieces.append(set_pieces)
    pieces = np.concatenate(pieces)
    rings = union_rings(pieces, first, engine=engine, paths=paths if engine == "clipper" else None)
    area = rings_area(rings)
    rings = drop_slits(rings, area)
    if check:
        check_union(pieces if not first else np.concatenate([pieces] + [_tri_fan(r) for r in first]), rings, area)
    return SweptRegion(area=area, rings=rings, n_pieces=len(pieces))


def _tri_fan(ring: np.ndarray) -> np.ndarray:
    """Triangulated (ear-clipped by shapely) pieces of a CCW ring, shape (T, 4, 2), for checks."""
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(shapely.Polygon(ring)))
    out = np.array([np.asarray(t.exterior.coords)[:3] for t in tris])
    out = np.concatenate([out, out[:, 2:3]], axis=1)
    area = _signed_area(out)
    out[area < 0] = out[area < 0, ::-1]
    return out


def swept_area(outlines, *, check: bool = True, engine: str = "geos") -> float:
    """Area swept by links sampled at given poses (m^2); see :func:`swept_region`.

    ``outlines`` of shape (n_samples, n_links, 2, 2) are segments: sample,
    link, start/end point, x/y, in metres.  This is the paper's algorithm on
    exactly these samples; use :func:`converged_swept_area` for the area of
    the continuous motion.
    """
    return swept_region(outlines, check=check, engine=engine).area


# ---------------------------------------------------------------------------
# convergence


@dataclass(frozen=True)
class ConvergedArea:
    """A swept area converged in the sampling of a continuous motion.

    Attributes
    ----------
    area : float
        Richardson-extrapolated area (m^2).
    rel_error : float
        Estimated relative error of ``area`` (the last two levels' difference
        over 3, relative).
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
    links a link's pose depends on (links ``1..l`` of a serial chain).

    Parameters
    ----------
    theta : callable
        ``theta(t) -> (N, n)`` absolute link angles (rad).
    t0, t1 : float
        Time span (s).
    probe : int
        Points of the probe grid.
    """

    def __init__(self, theta: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, *, probe: int = 4001):
        self.t = np.linspace(t0, t1, probe)
        self.turn = np.abs(np.diff(np.atleast_2d(theta(self.t)).reshape(probe, -1), axis=0))  # (P-1, n)

    def grid(self, angle_step: float, links: int | None = None, *, min_samples: int = 16) -> np.ndarray:
        """Times such that links ``1..links`` (all if None) turn at most about ``angle_step`` per step."""
        ds = np.max(self.turn[:, :links], axis=1)
        total = float(ds.sum())
        s = np.concatenate([[0.0], np.cumsum(ds)])
        # blend with time so that still phases keep a few samples
        s = s / max(s[-1], 1e-300) + 1e-3 * np.linspace(0.0, 1.0, s.size)
        n = max(min_samples, int(math.ceil(total / angle_step)) + 1)
        if n > MAX_SAMPLES:
            raise FlatarmError(f"the motion needs {n} samples for angle_step = {angle_step:g} rad, "
                               f"more than {MAX_SAMPLES}")
        return np.interp(np.linspace(s[0], s[-1], n), s, self.t)


def _per_link_region(outlines_at, probe: RotationProbe, step: float, chain: bool, check: bool,
                     engine: str) -> tuple[SweptRegion, int]:
    """Swept region with each link sampled on its own grid (capped on the links it hangs from)."""
    n_links = probe.turn.shape[1]
    grids = [probe.grid(step, (l + 1) if chain else None) for l in range(n_links)] if chain else [probe.grid(step)]
    if not chain:
        return swept_region(outlines_at(grids[0]), check=check, engine=engine), grids[0].size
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
    level's angle step between samples; for a serial chain (``chain=True``)
    link ``l`` is sampled on its own grid, capped on links ``1..l``, which
    are all its pose depends on.  The step is halved until the Richardson
    estimate of the error (the last two levels' difference over 3, the chord
    error being second order in the step) is below ``rtol``; the
    extrapolated area is returned.

    Parameters
    ----------
    outlines_at : callable
        ``outlines_at(t)`` returns the outlines at times ``t`` in a form
        :func:`swept_region` accepts, links in chain order.
    theta : callable
        ``theta(t) -> (N, n)`` absolute link angles (rad), to place samples.
    t0, t1 : float
        Time span of the motion (s).
    rtol : float
        Relative tolerance on the area (default 1e-4).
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
    """
    if not (rtol > 0 and math.isfinite(rtol)):
        raise FlatarmError(f"rtol = {rtol!r} must be > 0")
    probe = RotationProbe(theta, t0, t1)
    levels = []
    prev = None
    step = float(INITIAL_ANGLE_STEP if angle_step is None else angle_step)
    for _ in range(max_levels):
        region, samples = _per_link_region(outlines_at, probe, step, chain, check, engine)
        levels.append((samples, region.area))
        if prev is not None:
            diff = region.area - prev
            extrapolated = region.area + diff / 3.0
            err = abs(diff) / 3.0 / max(abs(extrapolated), 1e-300)
            if err <= rtol:
                return ConvergedArea(extrapolated, err, region, samples, step, levels)
        prev = region.area
        step /= 2
    raise FlatarmError(f"swept area did not converge to rtol = {rtol:g} in {max_levels} levels "
                       f"(last estimates {levels[-2][1]:.8g}, {levels[-1][1]:.8g} m^2)")
