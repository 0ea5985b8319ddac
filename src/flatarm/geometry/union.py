"""Union of sweep pieces by GEOS (snap rounding) or Clipper2, with a self-check, and ring helpers.

Both engines work on an integer grid (``grid`` units per unit length; the
callers pass coordinates already scaled to the motion's extent).  Every
result can be checked by :func:`check_union`: its area must not exceed the
sum of the pieces' areas and an interior point of every piece must lie
inside it (see :mod:`flatarm.geometry.swept` for why both are needed).
"""

from __future__ import annotations

import numpy as np
import pyclipr
import shapely

from ..base.errors import FlatarmError, GeometryError

#: Integer grid of the unions: 1e9 units across the motion's extent.  Coordinates are taken
#: relative to the motion's bounding box and scaled by its size first, so the result is invariant
#: under translation and scaling; the grid is refined up to :data:`GRID_MAX` when the rounding
#: bound (perimeter times grid step) exceeds :data:`RESOLUTION_RTOL` of the area (tiny motions).
CLIPPER_SCALE = 1e9
#: Pieces are united in chunks of this many consecutive pieces, then the chunk
#: results pairwise (measured: 24 is the fastest for paper motions, ~6x faster
#: than one union of all pieces).
CHUNK_PIECES = 24
#: Ribbon paths (see :func:`flatarm.geometry.pieces.sweep_paths`) are united in chunks of this many (measured:
#: twice as fast as 24 on a map corner whose passive link turns 15 times, the same on the paper's motions).
CHUNK_PATHS = 8


class UnionCheckError(GeometryError):
    """A polygon union failed its self-check (area lost or gained)."""


#: Polygons with at most this many vertices get their shoelace sum term by term (numpy reduces a short last
#: axis slowly: for the 4-vertex sweep pieces this is several times faster).
SHORT_POLYGON = 8


def signed_area(poly: np.ndarray) -> np.ndarray:
    """Signed (shoelace) area of polygons (..., k, 2), counter-clockwise positive."""
    poly = np.asarray(poly)
    x, y = poly[..., 0], poly[..., 1]
    k = poly.shape[-2]
    if k <= SHORT_POLYGON:
        twice = x[..., k - 1] * y[..., 0] - x[..., 0] * y[..., k - 1]
        for i in range(k - 1):
            twice = twice + (x[..., i] * y[..., i + 1] - x[..., i + 1] * y[..., i])
        return 0.5 * twice
    inner = np.sum(x[..., :-1] * y[..., 1:] - x[..., 1:] * y[..., :-1], axis=-1)
    return 0.5 * (inner + x[..., -1] * y[..., 0] - x[..., 0] * y[..., -1])


def ring_perimeter(ring: np.ndarray) -> float:
    """Length of a closed ring (k, 2), its closing edge included (m)."""
    closed = np.vstack([ring, ring[:1]])
    return float(np.hypot(np.diff(closed[:, 0]), np.diff(closed[:, 1])).sum())


def _clipper(paths: list[np.ndarray], grid: float = CLIPPER_SCALE) -> list[np.ndarray]:
    """NonZero union of rings by Clipper2 on the integer grid of ``grid`` units per unit length."""
    clipper = pyclipr.Clipper()
    clipper.scaleFactor = grid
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


UNION_ENGINES = ("auto", "geos", "clipper")


def uncovered_area(rings: list[np.ndarray], paths: list[np.ndarray], grid: float = CLIPPER_SCALE) -> float:
    """Area of the union ``rings`` that no path covers (NonZero), by a Clipper2 difference (unit coordinates).

    A correct union leaves nothing but rounding (of the order of its
    perimeter over the grid); a hole that Clipper2 filled (upstream #1109)
    shows as an uncovered region of its own area.
    """
    if not rings:
        return 0.0
    clipper = pyclipr.Clipper()
    clipper.scaleFactor = grid
    clipper.addPaths(list(rings), pyclipr.Subject)
    clipper.addPaths(list(paths), pyclipr.Clip)
    return rings_area(list(clipper.execute(pyclipr.Difference, pyclipr.FillRule.NonZero)))


def union_rings(pieces: np.ndarray, extra: list[np.ndarray] = (), *, engine: str = "geos",
                paths: list[np.ndarray] | None = None, grid: float = CLIPPER_SCALE) -> list[np.ndarray]:
    """Union of counter-clockwise pieces, by GEOS (snap rounding) or Clipper2 (a cascade over chunks).

    Parameters
    ----------
    pieces : ndarray, shape (P, k, 2)
        Counter-clockwise simple polygons, in step order (m).
    extra : list of ndarray
        More counter-clockwise rings to unite (e.g. the first pose of a
        polygon link).
    engine : {'geos', 'clipper'}
        (``auto`` is resolved by the caller, :func:`flatarm.geometry.swept.swept_region`.)
    paths : list of ndarray, optional
        For ``clipper``: paths with the same NonZero union as ``pieces``
        (see :func:`sweep_paths`), united instead of them.
    grid : float
        Snap-rounding grid, units per unit length.

    Returns
    -------
    list of ndarray
        Result rings (m): outer boundaries counter-clockwise, holes clockwise.
    """
    if engine == "geos":
        polys = list(shapely.polygons(pieces)) + [shapely.Polygon(r) for r in extra]
        return geometry_to_rings(shapely.union_all(polys, grid_size=1.0 / grid))
    if engine != "clipper":
        raise FlatarmError(f"engine = {engine!r} must be one of {UNION_ENGINES}")
    todo, chunk = (list(pieces), CHUNK_PIECES) if paths is None else (paths, CHUNK_PATHS)
    level = [_clipper(todo[i:i + chunk], grid) for i in range(0, len(todo), chunk)]
    if len(extra):
        level.append(_clipper(list(extra), grid))
    while len(level) > 1:
        level = [_clipper(level[i] + level[i + 1], grid) if i + 1 < len(level) else level[i]
                 for i in range(0, len(level), 2)]
    return level[0] if level else []


def drop_slits(rings: list[np.ndarray], total_area: float) -> list[np.ndarray]:
    """Remove zero-area rings (slits the integer union leaves where pieces only touch).

    Rings whose area is below 1e-12 of the total are rounding artefacts, not
    regions; real holes, however small, are kept.
    """
    limit = 1e-12 * abs(total_area)
    return [r for r in rings if abs(signed_area(np.asarray(r))) > limit]


def rings_area(rings: list[np.ndarray]) -> float:
    """Area of a union given as rings with holes clockwise (m^2)."""
    return float(sum(signed_area(np.asarray(r)) for r in rings)) if rings else 0.0


def _interior_triangles(pieces: np.ndarray) -> np.ndarray:
    """The larger of the two triangles on an interior diagonal of each simple CCW piece, (P, 3, 2).

    Its centroid lies strictly inside the piece, also for non-convex quads and
    for triangles stored with a repeated vertex.
    """
    v0, v1, v2, v3 = (pieces[:, i] for i in range(4))
    t = [np.stack(x, axis=1) for x in ((v0, v1, v2), (v0, v2, v3), (v1, v2, v3), (v1, v3, v0))]
    area = [signed_area(x) for x in t]
    diag02 = (area[0] >= 0) & (area[1] >= 0)  # diagonal v0-v2 inside the piece
    first = np.where((diag02 & (area[0] >= area[1]))[:, None, None], t[0], t[1])
    second = np.where((area[2] >= area[3])[:, None, None], t[2], t[3])
    return np.where(diag02[:, None, None], first, second)


def _interior_points(pieces: np.ndarray, grid: float) -> tuple[np.ndarray, np.ndarray, float]:
    """A point strictly inside each simple CCW piece that is thicker than a few grid units, x and y (Q,), and the
    pieces' total area.

    A convex piece (all its turns left; a triangle stored with a repeated
    vertex is one) has its vertex mean inside, at least a quarter of
    ``2 area / perimeter`` from every edge; the others (rare) use the centroid
    of the larger triangle on an interior diagonal (:func:`_interior_triangles`),
    a third of that triangle's ``2 area / perimeter`` inside.  Pieces where that
    depth is below 5 grid units are skipped: rounding to the grid may move
    their boundary by one.
    """
    v = np.ascontiguousarray(pieces.transpose(1, 2, 0))  # (4, 2, P): vertex coordinates as contiguous rows
    x, y = list(v[:, 0]), list(v[:, 1])
    ex = [x[(i + 1) % 4] - x[i] for i in range(4)]
    ey = [y[(i + 1) % 4] - y[i] for i in range(4)]
    convex = ex[0] * ey[1] - ey[0] * ex[1] >= 0
    for i in range(1, 4):
        convex &= ex[i] * ey[(i + 1) % 4] - ey[i] * ex[(i + 1) % 4] >= 0
    twice_area = ((x[0] * y[1] - x[1] * y[0]) + (x[1] * y[2] - x[2] * y[1]) + (x[2] * y[3] - x[3] * y[2])
                  + (x[3] * y[0] - x[0] * y[3]))
    perimeter = np.hypot(ex[0], ey[0]) + np.hypot(ex[1], ey[1]) + np.hypot(ex[2], ey[2]) + np.hypot(ex[3], ey[3])
    depth = 0.25 * np.abs(twice_area) / np.maximum(perimeter, 1e-300)
    cx, cy = 0.25 * (x[0] + x[1] + x[2] + x[3]), 0.25 * (y[0] + y[1] + y[2] + y[3])
    if not convex.all():
        tri = _interior_triangles(pieces[~convex])
        perim = np.sum(np.linalg.norm(tri - tri[:, [1, 2, 0]], axis=-1), axis=1)
        centre = tri.mean(axis=1)
        cx[~convex], cy[~convex] = centre[:, 0], centre[:, 1]
        depth[~convex] = 2.0 / 3.0 * np.abs(signed_area(tri)) / np.maximum(perim, 1e-300)
    thick = depth > 5.0 / grid
    return cx[thick], cy[thick], 0.5 * float(np.abs(twice_area).sum())


def check_union(pieces: np.ndarray, rings: list[np.ndarray], area: float, grid: float = CLIPPER_SCALE, *,
                perimeter: float | None = None) -> None:
    """Raise :class:`UnionCheckError` unless the union is consistent with its pieces.

    Checks that the union's area does not exceed the pieces' total area, and
    that an interior point of every piece lies inside the union (parity of
    the result rings).  Slivers thinner than a few grid units are skipped.
    ``perimeter``: the rings' length, if known.
    """
    cx, cy, total = _interior_points(np.asarray(pieces, dtype=float).reshape(-1, 4, 2), grid)
    # rounding to the integer grid moves the boundary by at most one grid unit
    perimeter = sum(ring_perimeter(r) for r in rings) if perimeter is None else perimeter
    if area > total + 2 * perimeter / grid:
        raise UnionCheckError(f"union area {area:.12g} m^2 exceeds the pieces' total {total:.12g} m^2")
    if not rings or len(pieces) == 0:
        if total > 0:
            raise UnionCheckError("union is empty but the pieces are not")
        return
    parity = np.zeros(cx.shape, dtype=int)
    for r in rings:
        parity += shapely.contains_xy(shapely.Polygon(r), cx, cy)
    lost = np.flatnonzero(parity % 2 == 0)
    if lost.size:
        raise UnionCheckError(f"{lost.size} of {cx.size} pieces lie outside the union (first near "
                              f"({cx[lost[0]]:.6g}, {cy[lost[0]]:.6g}) m): area was dropped")


__all__ = ["CLIPPER_SCALE", "UNION_ENGINES", "UnionCheckError", "check_union", "drop_slits", "geometry_to_rings",
           "ring_perimeter", "rings_area", "rings_to_geometry", "signed_area", "uncovered_area", "union_rings"]
