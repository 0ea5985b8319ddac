"""Sweep pieces and their ribbons, vectorised over every link: against the per-link pieces, piece by piece.

References: :func:`flatarm.geometry.swept.sweep_pieces` (quadrilaterals joining an edge's consecutive positions,
bow-ties split at their crossing point), run link by link; shapely's area and containment.
"""

import numpy as np
import pytest
import shapely

from flatarm.geometry.pieces import grouped_sweep_paths, sweep_paths, sweep_pieces
from flatarm.geometry.union import _interior_points, rings_area, signed_area, union_rings

#: Clipper2 snaps to 1e-9 of the unit: unions of these pieces (about 1 across) agree to their perimeter over that.
UNION_RTOL = 1e-7


def _random_edges(seed, n, links, flip=0.3):
    """Edge sets (n, links, 2, 2) of random moves, a fraction of steps turning an edge about a point on it."""
    rng = np.random.default_rng(seed)
    pos = np.cumsum(rng.normal(scale=0.05, size=(n, links, 2, 2)), axis=0)
    turn = rng.random(n) < flip
    pos[turn] = pos[turn][:, :, ::-1] + rng.normal(scale=0.005, size=(int(turn.sum()), links, 2, 2))  # bow-ties
    return pos


def _canonical(pieces):
    """Pieces (P, 4, 2) as sorted rows, each vertex cycle started at its smallest vertex: comparable as sets."""
    rows = []
    for p in np.asarray(pieces):
        k = min(range(4), key=lambda i: (p[i, 0], p[i, 1], p[(i + 1) % 4, 0], p[(i + 1) % 4, 1]))
        rows.append(np.roll(p, -k, axis=0).ravel())
    rows = np.array(rows).reshape(-1, 8)
    return rows[np.lexsort(rows.T[::-1])]


@pytest.mark.parametrize("seed", range(6))
def test_pieces_of_all_links_at_once_are_the_per_link_pieces(seed):
    sets = [_random_edges(seed, 40 + 7 * seed, 1), _random_edges(seed + 100, 25, 3), _random_edges(seed + 200, 2, 2)]
    pieces, paths = sweep_paths(sets)
    expected = np.concatenate([sweep_pieces(e) for e in sets])
    np.testing.assert_array_equal(_canonical(pieces), _canonical(expected))
    # the ribbons' NonZero union (Clipper2) is the pieces' union (GEOS)
    ribbons = rings_area(union_rings(pieces, engine="clipper", paths=paths))
    assert ribbons == pytest.approx(shapely.union_all(shapely.polygons(expected)).area, rel=UNION_RTOL)


def test_groups_are_each_their_own_sweep():
    """Two levels swept in one pass: each group's pieces and paths are those of its sets alone."""
    level0, level1 = [_random_edges(1, 30, 2)], [_random_edges(2, 59, 2), _random_edges(3, 10, 1)]
    grouped = grouped_sweep_paths(level0 + level1, [0, 1, 1])
    for (pieces, paths), sets in zip(grouped, (level0, level1)):
        alone_pieces, alone_paths = sweep_paths(sets)
        np.testing.assert_array_equal(_canonical(pieces), _canonical(alone_pieces))
        assert len(paths) == len(alone_paths)
        for a, b in zip(paths, alone_paths):
            np.testing.assert_array_equal(a, b)


def test_every_check_point_is_inside_its_piece():
    """The union's check looks for one point strictly inside every piece: convex, non-convex and triangles."""
    rng = np.random.default_rng(7)
    centre = rng.normal(size=(300, 1, 2))
    ang = np.arange(4) * np.pi / 2 + rng.uniform(-0.6, 0.6, (300, 4))  # star-shaped about the centre: simple, CCW
    radius = rng.uniform(0.1, 1.0, (300, 4))
    radius[::3, 2] *= 0.05  # a reflex vertex: non-convex quads
    pieces = centre + radius[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    pieces[1::5, 3] = pieces[1::5, 2]  # triangles stored with a repeated vertex
    pieces = pieces[signed_area(pieces) > 0]  # a triangle spanning more than a half turn about the centre is not CCW
    assert len(pieces) > 250
    x, y, total = _interior_points(pieces, grid=1e9)
    assert x.size == len(pieces)
    assert total == pytest.approx(shapely.area(shapely.polygons(pieces)).sum(), rel=1e-12)
    assert all(shapely.contains_xy(shapely.Polygon(p), px, py) for p, px, py in zip(pieces, x, y))
    np.testing.assert_allclose(signed_area(pieces), shapely.area(shapely.polygons(pieces)), rtol=1e-12)
