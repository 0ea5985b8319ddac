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

Coordinates are taken relative to the motion's bounding box and scaled
by its extent before the union (the area is invariant under translation and
scaling), and the grid is refined for tiny motions until the rounding bound
is negligible; :class:`SweptRegion` reports that bound.  The union engines
live in :mod:`flatarm.geometry.union`; the converged area of a continuous
motion in :mod:`flatarm.geometry.convergence`, where to sample it in
:mod:`flatarm.geometry.probes`; the pieces and ribbons in
:mod:`flatarm.geometry.pieces`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from ..base.errors import FlatarmError, GeometryError
from .pieces import DEGENERATE_AREA, grouped_sweep_paths, quad_pieces, sweep_paths, sweep_pieces  # noqa: F401
from .union import (  # noqa: F401
    CLIPPER_SCALE,
    UNION_ENGINES,
    UnionCheckError,
    check_union,
    drop_slits,
    geometry_to_rings,
    ring_perimeter,
    rings_area,
    rings_to_geometry,
    signed_area,
    uncovered_area,
    union_rings,
)

#: Finest grid per engine (units across the extent): int64 Clipper2 and GEOS' float snap rounding
#: stay exact far inside these.
GRID_MAX = {"clipper": 1e14, "geos": 1e13}
#: Rounding bound, relative to the area, that the grid is refined to meet.
RESOLUTION_RTOL = 1e-7
#: Extents (m) and offsets (extents from the origin) a region may have: beyond, float64 cannot hold it.
EXTENT_RANGE = (1e-100, 1e100)
OFFSET_MAX = 1e9


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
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
    rounding_error : float
        Bound on what snapping to the union's grid can change of ``area``
        (perimeter times grid step) (m^2).
    engine : str
        The union engine that made it (``clipper``, ``geos``, or ``geos
        (fallback)`` when ``auto`` found a region Clipper2 filled).
    """

    area: float
    rings: list
    n_pieces: int
    rounding_error: float = 0.0
    engine: str = ""

    @property
    def geometry(self):
        """The region as a shapely (Multi)Polygon."""
        return rings_to_geometry(self.rings)


def _as_edges(outlines: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Edges (N, E, 2, 2) of per-link outlines (N, k_l, 2), and the first-pose rings of polygons."""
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
            first.append(ring if signed_area(ring) > 0 else ring[::-1])
    if len({e.shape[0] for e in edges}) > 1:
        raise GeometryError(f"every link needs the same number of samples, got {[e.shape[0] for e in edges]}")
    return np.concatenate(edges, axis=1), first


def _segments_as_links(segments) -> list[np.ndarray]:
    """Per-link outlines of segments given as an (N, L, 2, 2) array-like; refuses the ambiguous list of arrays."""
    if isinstance(segments, (list, tuple)) and any(isinstance(x, np.ndarray) for x in segments):
        raise GeometryError("segments given as a list of arrays is ambiguous: pass one (n_samples, n_links, 2, 2) "
                            "array (or nested lists) for segments, or links=[...] for per-link outlines "
                            "(n_samples, k, 2) each")
    try:
        seg = np.asarray(segments, dtype=float)
    except (TypeError, ValueError):
        raise GeometryError("segments must be numbers of shape (n_samples, n_links, 2, 2)") from None
    if seg.ndim != 4 or seg.shape[2:] != (2, 2) or seg.shape[1] < 1:
        raise GeometryError(f"segments need shape (n_samples, n_links, 2, 2) (sample, link, start/end, x/y), "
                            f"got {seg.shape}; per-link outlines go in links=[...]")
    return [seg[:, i] for i in range(seg.shape[1])]


def swept_region(segments=None, *, links=None, check: bool = True, engine: str = "auto") -> SweptRegion:
    """Region swept by links sampled at given poses: the paper's algorithm, robustly.

    Parameters
    ----------
    segments : array_like, shape (N, L, 2, 2), optional
        Segment links: sample, link, start/end point, x/y (m).  Nested lists
        are read the same way.
    links : list of ndarray (N, k_l, 2), optional
        Instead of ``segments``: for each link its outline points per sample
        (two points: a segment; three or more: a closed polygon, whose swept
        set is its first pose united with the sweep of its edges) (m).
    check : bool
        Run :func:`check_union` on the result.
    engine : {'auto', 'geos', 'clipper'}
        Union engine (see the module notes): ``clipper`` is tens of times
        faster than ``geos``, which is robust; ``auto`` (the default) unites
        with Clipper2, then checks that every region of the union is covered
        by a piece (a Clipper2 difference: a hole it filled would show) and
        only if one is not, unites again with GEOS.

    Returns
    -------
    SweptRegion

    Examples
    --------
    A segment of length 1 turning a quarter turn about its end, in 91 steps:

    >>> import numpy as np
    >>> a = np.linspace(0, np.pi / 2, 91)
    >>> seg = np.zeros((91, 1, 2, 2))
    >>> seg[:, 0, 1] = np.column_stack([np.cos(a), np.sin(a)])
    >>> round(swept_region(seg).area, 6)  # the chords' fan: 45 sin(pi / 180), just under pi / 4
    0.785358
    """
    if (segments is None) == (links is None):
        raise GeometryError("give exactly one of segments (an (n_samples, n_links, 2, 2) array) and links=[...]")
    edges, first = _as_edges(_segments_as_links(segments) if links is None else list(links))
    if edges.shape[0] < 2:
        raise GeometryError(f"a swept region needs at least 2 samples, got {edges.shape[0]}")
    if not np.all(np.isfinite(edges)):
        raise GeometryError("outline coordinates must be finite")
    return _region([edges], first, engine=engine, check=check)


def _frame(edge_sets: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """Centre (2,) and extent of the bounding box of all edges, checked against what float64 can hold."""
    flat = np.concatenate([e.reshape(-1) for e in edge_sets])
    x, y = flat[0::2], flat[1::2]  # reduced as flat strided views: several times faster than along an axis
    lo, hi = np.array([x.min(), y.min()]), np.array([x.max(), y.max()])
    centre, extent = 0.5 * (lo + hi), float(np.max(hi - lo))
    if extent == 0:
        return centre, 0.0
    offset = float(np.max(np.abs(centre))) / extent
    if not EXTENT_RANGE[0] <= extent <= EXTENT_RANGE[1] or offset > OFFSET_MAX:
        raise GeometryError(f"the links span {extent:.3g} m at {float(np.max(np.abs(centre))):.3g} m from the "
                            f"origin; swept areas need a span in [{EXTENT_RANGE[0]:g}, {EXTENT_RANGE[1]:g}] m and "
                            f"at most {OFFSET_MAX:g} spans from the origin (float64 resolution)")
    return centre, extent


def _sweep(edge_sets, engine: str) -> tuple[np.ndarray, list | None]:
    """The sweep pieces of edge sets, and for ``clipper`` their ribbon paths (see :func:`sweep_paths`)."""
    if engine == "clipper":
        return sweep_paths(edge_sets)  # every set in one vectorised pass
    return np.concatenate([sweep_pieces(edges) for edges in edge_sets]), None


def _unite(pieces, paths, first, engine: str, grid: float):
    """Union rings, area, rounding bound and perimeter of sweep pieces in unit coordinates, on one grid."""
    rings = [np.asarray(r) for r in union_rings(pieces, first, engine=engine, paths=paths, grid=grid)]
    areas = [float(signed_area(r)) for r in rings]
    area = float(sum(areas))
    limit = 1e-12 * abs(area)  # as drop_slits: zero-area rings are slits where pieces only touch
    rings = [r for r, a in zip(rings, areas) if abs(a) > limit]
    perimeter = sum(ring_perimeter(r) for r in rings)
    bound = 2.0 * perimeter / grid
    if area == 0 and len(pieces):  # everything snapped away: the pieces' own area is what may be lost
        bound = max(bound, float(np.abs(signed_area(pieces)).sum()))
    return rings, area, bound, perimeter


def _check_region(pieces, first, rings, area: float, grid: float, perimeter: float) -> None:
    """:func:`check_union` on the sweep pieces and the triangulated first poses of polygon links."""
    all_pieces = pieces if not first else np.concatenate([pieces] + [_tri_fan(r) for r in first])
    check_union(all_pieces, rings, area, grid, perimeter=perimeter)


@dataclass(frozen=True, eq=False)
class _UnitUnion:
    """A union in unit coordinates (relative to the bounding box, scaled by its extent) and what made it."""

    pieces: np.ndarray
    paths: list | None
    first: list
    rings: list
    area: float
    bound: float
    grid: float
    perimeter: float


def _unit_union(unit_sets, unit_first, engine: str, pieces=None, paths=None) -> _UnitUnion:
    """Unite on a grid refined until the rounding bound meets :data:`RESOLUTION_RTOL` of the area or the limit.

    ``pieces`` (and for ``clipper`` their ``paths``) may be given, made by :func:`_sweep` from ``unit_sets``.
    """
    if pieces is None or (engine == "clipper" and paths is None):
        pieces, paths = _sweep(unit_sets, engine)  # independent of the grid: made once
    elif engine != "clipper":
        paths = None
    grid = CLIPPER_SCALE
    while True:
        rings, area, bound, perimeter = _unite(pieces, paths, unit_first, engine, grid)
        if bound <= RESOLUTION_RTOL * area or grid >= GRID_MAX[engine]:
            break
        need = grid * bound / (RESOLUTION_RTOL * area) if area > 0 else GRID_MAX[engine]
        grid = float(min(GRID_MAX[engine], 10 ** math.ceil(math.log10(need))))
    if area == 0 and len(pieces):
        raise GeometryError(f"the swept pieces are too small to resolve: the union resolves 1/{GRID_MAX[engine]:g} "
                            "of the motion's span")
    return _UnitUnion(pieces, paths, unit_first, rings, area, bound, grid, perimeter)


def _region(edge_sets: list[np.ndarray], first: list[np.ndarray], *, engine: str, check: bool) -> SweptRegion:
    """Unite the sweeps of several edge sets (N_i, E_i, 2, 2), each sampled on its own times, and check.

    Works in unit coordinates on a grid refined for tiny motions (see
    :func:`_unit_union`).  With ``engine='auto'`` the Clipper2 union is
    accepted only if no region of it is left uncovered by the pieces beyond
    the rounding bound; otherwise GEOS unites them again.
    """
    return _regions([(edge_sets, first)], engine=engine, check=check)[0]


def _regions(groups: list[tuple[list[np.ndarray], list[np.ndarray]]], *, engine: str,
             check: bool) -> list[SweptRegion]:
    """:func:`_region` of several groups of edge sets and first poses (e.g. the levels of a refinement).

    One frame for all (the area does not depend on it) and, for Clipper2, their pieces and ribbons made
    in one vectorised pass; each group united and checked on its own.
    """
    if engine not in UNION_ENGINES:
        raise FlatarmError(f"engine = {engine!r} must be one of {UNION_ENGINES}")
    centre, extent = _frame([e for sets, first in groups for e in sets + [r[None, :, None, :] for r in first]])
    if extent == 0:
        return [SweptRegion(area=0.0, rings=[], n_pieces=0, engine=engine) for _ in groups]
    unit = [([(e - centre) / extent for e in sets], [(r - centre) / extent for r in first]) for sets, first in groups]
    used = "clipper" if engine == "auto" else engine
    swept = [(None, None)] * len(unit)
    if used == "clipper":
        swept = grouped_sweep_paths([e for sets, _ in unit for e in sets],
                                    [g for g, (sets, _) in enumerate(unit) for _ in sets])
    out = []
    for (unit_sets, unit_first), (pieces, paths) in zip(unit, swept):
        union, engine_used = _unit_union(unit_sets, unit_first, used, pieces, paths), used
        if (engine == "auto"
                and uncovered_area(union.rings, union.paths + list(unit_first), union.grid) > 2 * union.bound):
            union, engine_used = _unit_union(unit_sets, unit_first, "geos", pieces=union.pieces), "geos (fallback)"
        if check:  # on the final grid only: a coarser one may legitimately snap tiny pieces away
            _check_region(union.pieces, unit_first, union.rings, union.area, union.grid, union.perimeter)
        out.append(SweptRegion(area=union.area * extent ** 2, rings=[r * extent + centre for r in union.rings],
                               n_pieces=len(union.pieces), rounding_error=union.bound * extent ** 2,
                               engine=engine_used))
    return out


def _tri_fan(ring: np.ndarray) -> np.ndarray:
    """Triangulated (ear-clipped by shapely) pieces of a CCW ring, shape (T, 4, 2), for checks."""
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(shapely.Polygon(ring)))
    out = np.array([np.asarray(t.exterior.coords)[:3] for t in tris])
    out = np.concatenate([out, out[:, 2:3]], axis=1)
    area = signed_area(out)
    out[area < 0] = out[area < 0, ::-1]
    return out


def swept_area(segments=None, *, links=None, check: bool = True, engine: str = "auto") -> float:
    """Area swept by links sampled at given poses (m^2); see :func:`swept_region`.

    ``segments`` of shape (n_samples, n_links, 2, 2) are segment links:
    sample, link, start/end point, x/y, in metres (an array or nested
    lists); per-link outlines go in ``links=[...]``.  This is the paper's
    algorithm on exactly these samples; use :func:`converged_swept_area`
    for the area of the continuous motion.
    """
    return swept_region(segments, links=links, check=check, engine=engine).area
