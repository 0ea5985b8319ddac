"""Swept areas against closed forms, a raster membership test, and properties (hypothesis)."""

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from flatarm import plan
from flatarm.geometry import UnionCheckError, converged_swept_area, swept_area, swept_region
from flatarm.geometry.swept import _as_edges, quad_pieces, sweep_pieces
from flatarm.geometry.union import CLIPPER_SCALE, check_union

#: Chord sampling under-estimates a rotation by dtheta^2/6 per step; these tests use fine steps.
CLOSED_FORM_RTOL = 1e-6


def rotating_segment(L, a, theta, n, centre=(0.0, 0.0)):
    """A segment of length L rotating by theta about a point a from its first end; (n, 1, 2, 2)."""
    ang = np.linspace(0.0, theta, n)
    u = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    seg = np.stack([-a * u, (L - a) * u], axis=1) + np.asarray(centre)
    return seg[:, None]


@pytest.mark.parametrize("a", [0.0, 0.01, 0.05, 0.1])
@pytest.mark.parametrize("theta", [0.3, 1.0, math.pi])
def test_rotation_about_a_point(a, theta):
    """(a^2 + (L-a)^2) theta / 2 for theta <= pi; chord error dtheta^2/6 per step (corrected)."""
    L, n = 0.2, 2001
    exact = (a * a + (L - a) ** 2) * theta / 2
    dtheta = theta / (n - 1)
    got = swept_area(rotating_segment(L, a, theta, n))
    assert got == pytest.approx(exact * (1 - dtheta ** 2 / 6), rel=CLOSED_FORM_RTOL)


def test_pivot_near_end_loses_nothing():
    """The case where make_valid + unary_union lost ~11 %: pivot 0.01 m from the end, through pi."""
    L, a = 0.2, 0.01
    got = swept_area(rotating_segment(L, a, math.pi, 400))
    exact = (a * a + (L - a) ** 2) * math.pi / 2
    assert got == pytest.approx(exact, rel=(math.pi / 399) ** 2 / 6 * 1.01)


def test_full_turn():
    L, a = 0.2, 0.05
    got = swept_area(rotating_segment(L, a, 2 * math.pi, 4001))
    assert got == pytest.approx(math.pi * max(a, L - a) ** 2, rel=1e-5)


def test_translation():
    """A segment of length L translated by d at angle phi sweeps L d |sin phi|."""
    L, d, phi = 0.2, 0.3, 0.7
    s = np.linspace(0, 1, 5)[:, None, None] * d * np.array([math.cos(phi), math.sin(phi)])
    seg = (np.array([[0.0, 0.0], [L, 0.0]]) + s)[:, None]
    # vertices are rounded to Clipper's 1 nm grid: ~1e-9 m * perimeter / area relative
    assert swept_area(seg) == pytest.approx(L * d * math.sin(phi), rel=1e-7)


def test_back_and_forth_counted_once():
    fwd = rotating_segment(0.2, 0.02, 1.2, 301)
    both = np.concatenate([fwd, fwd[::-1], fwd])
    # equal up to snap rounding on the 1 nm grid: ~1e-9 m * perimeter / area
    assert swept_area(both) == pytest.approx(swept_area(fwd), rel=1e-7)


def test_bow_tie_is_split_into_ccw_triangles():
    a = np.array([[[-1.0, 0.0], [1.0, 0.0]]])
    b = np.array([[[-math.cos(0.2), -math.sin(0.2)], [math.cos(0.2), math.sin(0.2)]]])
    pieces = quad_pieces(a, b)
    assert len(pieces) == 2
    x, y = pieces[..., 0], pieces[..., 1]
    signed = 0.5 * np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1)
    assert np.all(signed > 0)
    assert signed.sum() == pytest.approx(math.sin(0.2), rel=1e-12)  # two triangles of area sin(0.2)/2


def test_union_check_catches_dropped_area():
    seg = rotating_segment(0.2, 0.01, math.pi, 200)
    region = swept_region(seg)
    edges, _ = _as_edges([seg[:, i] for i in range(seg.shape[1])])
    pieces = sweep_pieces(edges)
    # a union that lost the part at x < 0 must be caught
    kept = shapely.intersection(region.geometry, shapely.box(0, -1, 1, 1))
    kept = max(shapely.get_parts(kept), key=lambda g: g.area)
    half = np.asarray(shapely.orient_polygons(kept).exterior.coords)[:-1]
    with pytest.raises(UnionCheckError, match="outside the union"):
        check_union(pieces, [half], float(kept.area))
    with pytest.raises(UnionCheckError, match="exceeds"):
        check_union(pieces, region.rings, region.area * 1.01)


def _linear_interval(c0, c1, lo, hi):
    """The z with ``lo <= c0 + c1 z <= hi``, elementwise: (z_lo, z_hi), empty where z_lo > z_hi."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = (lo - c0) / c1, (hi - c0) / c1
    inside = (lo <= c0) & (c0 <= hi)  # where c1 == 0: every z or none
    flat = c1 == 0
    return (np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(a, b)),
            np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(a, b)))


def _capsule_rows(a, b, ys, r):
    """Each (segment, grid row) pair whose row ``ys[row]`` meets the segment a-b dilated by r, and the x interval
    (lo, hi) of that row inside it (lo > hi: none): the dilated segment is convex, so its slice is one interval,
    from the disks about the two ends and the band between them."""
    first = np.searchsorted(ys, np.minimum(a[:, 1], b[:, 1]) - r, "left")
    count = np.maximum(np.searchsorted(ys, np.maximum(a[:, 1], b[:, 1]) + r, "right") - first, 0)
    k = np.repeat(np.arange(len(a)), count)
    row = np.repeat(first, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    ax, ay, yc = a[k, 0], a[k, 1], ys[row]
    lo, hi = np.full(len(k), np.inf), np.full(len(k), -np.inf)
    for px, py in ((ax, ay), (b[k, 0], b[k, 1])):  # the disks about the ends
        half2 = r * r - (yc - py) ** 2
        half = np.sqrt(np.maximum(half2, 0.0))
        lo = np.where(half2 >= 0, np.minimum(lo, px - half), lo)
        hi = np.where(half2 >= 0, np.maximum(hi, px + half), hi)
    length = np.hypot(b[k, 0] - ax, b[k, 1] - ay)
    ux, uy = (b[k, 0] - ax) / length, (b[k, 1] - ay) / length
    # the band: |offset across| <= r and 0 <= distance along <= length, both linear in z = x - ax
    e_lo, e_hi = _linear_interval((yc - ay) * ux, -uy, -r, r)
    f_lo, f_hi = _linear_interval((yc - ay) * uy, ux, 0.0, length)
    z_lo, z_hi = np.maximum(e_lo, f_lo), np.minimum(e_hi, f_hi)
    band = z_lo <= z_hi
    return row, np.where(band, np.minimum(lo, ax + z_lo), lo), np.where(band, np.maximum(hi, ax + z_hi), hi)


def raster_area(segments_at, t, box, h):
    """Independent reference: a grid point (spacing h) is swept if some sample's link passes within h/2.

    Returns the area of the grid cells whose centre is within h/2 of the sampled motion, which converges
    to the swept area as the sampling and h are refined; its resolution error is ~ perimeter * h / 2; and the
    grid's hits, shape (rows, columns).  Row by row, exactly (no GEOS): each sampled link dilated by h/2 covers one
    interval of a row, and a point is hit when it lies in one of them (``dwithin``'s ``distance <= h/2``).
    """
    xs = np.arange(box[0], box[2], h) + h / 2
    ys = np.arange(box[1], box[3], h) + h / 2
    seg = segments_at(t).reshape(-1, 2, 2)  # (N L, 2, 2)
    row, lo, hi = _capsule_rows(seg[:, 0], seg[:, 1], ys, h / 2)
    j0, j1 = np.searchsorted(xs, lo, "left"), np.searchsorted(xs, hi, "right")  # the points xs[j0:j1] of the row
    keep = j0 < j1
    marks = np.zeros((len(ys), len(xs) + 1), np.int32)  # +1 where an interval starts, -1 past its end
    np.add.at(marks, (row[keep], j0[keep]), 1)
    np.add.at(marks, (row[keep], j1[keep]), -1)
    hit = np.cumsum(marks, axis=1)[:, :-1] > 0
    return hit.sum() * h * h, hit


def test_raster_agrees_with_geos_distance_near_the_boundary():
    """The row-by-row raster marks exactly the points GEOS puts within h/2 of some segment (``dwithin``), checked
    on every point of a grid about random segments, a horizontal and a vertical one among them."""
    rng = np.random.default_rng(1)
    seg = rng.uniform(-0.05, 0.05, (40, 1, 2, 2))
    seg[3, 0, 1] = seg[3, 0, 0] + [0.03, 0.0]  # horizontal and vertical segments: the band's degenerate cases
    seg[4, 0, 1] = seg[4, 0, 0] + [0.0, 0.03]
    h, box = 2e-3, (-0.06, -0.06, 0.06, 0.06)
    _, hit = raster_area(lambda _t: seg, None, box, h)
    xs, ys = np.arange(box[0], box[2], h) + h / 2, np.arange(box[1], box[3], h) + h / 2
    X, Y = np.meshgrid(xs, ys)
    pts = shapely.points(X.ravel(), Y.ravel())
    near = shapely.STRtree(shapely.linestrings(seg.reshape(-1, 2, 2))).query(pts, predicate="dwithin",
                                                                              distance=h / 2)[0]
    geos = np.zeros(pts.size, bool)
    geos[near] = True
    assert 0 < hit.sum() < hit.size and np.array_equal(hit.ravel(), geos)


@pytest.mark.slow
def test_paper_trajectory_against_raster(paper):
    """A 3-link paper trajectory: converged engine vs a 1 mm raster of the densely sampled motion."""
    from flatarm.analysis.evaluate import motion_swept_area
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.model.kinematics import link_segments

    scenario = paper.with_changes(stiffness=1.5e-3)
    motion = ClosedFormMotion(plan(scenario))
    conv = motion_swept_area(scenario.arm, motion)
    h = 1e-3
    t = np.linspace(0, scenario.tf, 3000)
    ref, _ = raster_area(lambda tt: link_segments(scenario.arm, motion.q(tt)), t, (-0.36, -0.36, 0.36, 0.36), h)
    perimeter = conv.region.geometry.length
    # the raster dilates the region by h/2 on every side: subtract that band, tolerance = one cell of band
    assert abs(ref - perimeter * h / 2 - conv.area) < perimeter * h / 2


def test_converged_rotation_meets_tolerance():
    """Refining from the continuous motion reaches the closed form within the requested rtol."""
    L, a, theta = 0.2, 0.03, 2.5
    exact = (a * a + (L - a) ** 2) * theta / 2

    def outlines_at(t):
        u = np.stack([np.cos(t * theta), np.sin(t * theta)], axis=-1)
        return np.stack([-a * u, (L - a) * u], axis=1)[:, None]

    res = converged_swept_area(outlines_at, lambda t: (t * theta)[:, None], 0.0, 1.0, rtol=1e-5)
    assert res.rel_error <= 1e-5
    assert res.area == pytest.approx(exact, rel=3e-6)
    assert len(res.levels) >= 2


def test_polygon_link_sweep():
    """A square of side s translated by d along x sweeps s^2 + s d (first pose united with its edges' sweep)."""
    s, d = 0.05, 0.2
    sq = np.array([[0, 0], [s, 0], [s, s], [0, s]], float)
    poses = sq[None] + np.linspace(0, d, 7)[:, None, None] * np.array([1.0, 0.0])
    assert swept_area(links=[poses]) == pytest.approx(s * s + s * d, rel=1e-9)
    # rotating a square about its centre by 90 degrees sweeps the circle of its half-diagonal... partly:
    # it stays inside that circle and covers the square
    ang = np.linspace(0, math.pi / 2, 400)
    c = sq - s / 2
    rot = np.einsum("nij,kj->nki", np.stack([np.stack([np.cos(ang), -np.sin(ang)], -1),
                                             np.stack([np.sin(ang), np.cos(ang)], -1)], 1), c)
    area = swept_area(links=[rot])
    assert s * s < area < math.pi * (s / math.sqrt(2)) ** 2


def _random_motion(draw_seed, n_links, n):
    rng = np.random.default_rng(draw_seed)
    lengths = rng.uniform(0.05, 0.2, n_links)
    backs = rng.uniform(0.0, 0.05, n_links)
    t = np.linspace(0, 1, n)[:, None]
    theta = (rng.uniform(-3, 3, n_links) * t + rng.uniform(-1, 1, n_links) * np.sin(3 * np.pi * t)
             + rng.uniform(-3, 3, n_links))
    e = np.stack([np.cos(theta), np.sin(theta)], -1)
    joints = np.concatenate([np.zeros((n, 1, 2)), np.cumsum(e * lengths[:, None], axis=1)], axis=1)
    seg = np.stack([joints[:, :-1] - e * backs[:, None], joints[:, :-1] + e * lengths[:, None]], axis=2)
    return seg


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n_links=st.integers(1, 3), n=st.integers(3, 60),
       angle=st.floats(-math.pi, math.pi), shift=st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
def test_properties(seed, n_links, n, angle, shift):
    seg = _random_motion(seed, n_links, n)
    area = swept_area(seg)
    # never above the sum of per-link areas
    per_link = sum(swept_area(seg[:, [i]]) for i in range(n_links))
    assert area <= per_link * (1 + 1e-9) + 1e-15
    # never below any single step's union (a union of a superset of pieces)
    step = max(swept_area(seg[i:i + 2]) for i in range(n - 1))
    assert area >= step * (1 - 1e-9) - 1e-15
    # invariant under a rigid motion of the whole work cell
    c, s = math.cos(angle), math.sin(angle)
    moved = seg @ np.array([[c, s], [-s, c]]) + np.asarray(shift)
    # snap rounding moves the boundary by up to one grid unit (1 nm): area changes by <= perimeter * 1 nm
    perimeter = swept_region(seg).geometry.length
    assert abs(swept_area(moved) - area) <= 2 * perimeter / CLIPPER_SCALE + 1e-12 * area


@pytest.mark.parametrize("change", [dict(stiffness=1.5e-3), dict(stiffness=2.6e-3), dict(stiffness=5.0e-3),
                                    dict(period=1.2, tf=0.3), dict(period=0.4, tf=1.0),
                                    dict(period=0.9, tf=0.45, damping_model="paper")], ids=str)
def test_clipper_engine_agrees_with_geos_on_fine_samplings(paper, change):
    """Clipper2 can fill pinched-off holes (upstream #1109); on the samplings convergence uses it is harmless."""
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.geometry.convergence import RotationProbe
    from flatarm.model.kinematics import link_outlines

    s = paper.with_changes(**change)
    motion = ClosedFormMotion(plan(s))
    t = RotationProbe(motion.theta, 0, s.tf).grid(0.06)
    outlines = link_outlines(s.arm, motion.q(t))
    clip = swept_area(links=outlines, engine="clipper")
    geos = swept_area(links=outlines, engine="geos")
    assert clip == pytest.approx(geos, rel=1e-6)
    assert clip >= geos * (1 - 1e-8)  # the defect only ever adds area


def test_bad_input():
    from flatarm import GeometryError

    with pytest.raises(GeometryError, match="at least 2 samples"):
        swept_area(np.zeros((1, 1, 2, 2)))
    with pytest.raises(GeometryError, match="finite"):
        swept_area(np.full((3, 1, 2, 2), np.nan))
    with pytest.raises(GeometryError, match="shape"):
        swept_area(np.zeros((3, 1, 2)))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(2, 30), width=st.floats(0.002, 0.05))
def test_polygon_links_never_below_a_single_pose(seed, n, width):
    """With polygon links, the swept area is at least the footprint of any single configuration."""
    seg = _random_motion(seed, 2, n)  # (n, 2 links, 2, 2)
    d = seg[:, :, 1] - seg[:, :, 0]
    normal = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.linalg.norm(d, axis=-1, keepdims=True) * width / 2
    bars = [np.stack([seg[:, i, 0] - normal[:, i], seg[:, i, 1] - normal[:, i], seg[:, i, 1] + normal[:, i],
                      seg[:, i, 0] + normal[:, i]], axis=1) for i in range(2)]
    area = swept_area(links=bars)
    footprint = max(shapely.union_all([shapely.Polygon(b[k]) for b in bars]).area for k in range(n))
    assert area >= footprint * (1 - 1e-7)


def _square_loop(side=1.0, width=0.1, steps=41):
    """A radial segment of length ``width`` carried once around a square of side ``side``: a frame with a hole."""
    corners = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0]], float)
    path = np.vstack([np.linspace(a, b, steps)[:-1] for a, b in itertools.pairwise(corners)] + [corners[-1:]])
    seg = np.zeros((len(path), 1, 2, 2))
    seg[:, 0, 0] = path
    seg[:, 0, 1] = path + width * np.array([1.0, 1.0]) / np.sqrt(2)  # a diagonal brush, always the same
    return seg


def test_auto_engine_is_clipper_when_nothing_is_filled():
    from flatarm.geometry.swept import swept_region

    seg = _square_loop()
    auto, geos = swept_region(seg), swept_region(seg, engine="geos")
    assert auto.engine == "clipper" and auto.area == pytest.approx(geos.area, rel=1e-9)
    holes = [r for r in geos.rings if np.sum(r[:-1, 0] * r[1:, 1] - r[1:, 0] * r[:-1, 1]) < 0]
    assert holes, "the square loop leaves a hole"


def test_auto_engine_falls_back_to_geos_where_clipper_fills_a_hole(monkeypatch):
    """A Clipper2 union that fills the hole (upstream #1109, simulated) is caught and redone by GEOS."""
    import flatarm.geometry.swept as swept
    from flatarm.geometry.union import signed_area

    real = swept.union_rings

    def filling(pieces, extra=(), *, engine="geos", paths=None, grid=swept.CLIPPER_SCALE):
        rings = real(pieces, extra, engine=engine, paths=paths, grid=grid)
        return [r for r in rings if signed_area(np.asarray(r)) > 0] if engine == "clipper" else rings

    monkeypatch.setattr(swept, "union_rings", filling)
    seg = _square_loop()
    filled = swept.swept_region(seg, engine="clipper", check=False)
    auto = swept.swept_region(seg)
    truth = swept.swept_region(seg, engine="geos")
    assert filled.area > truth.area * 1.5  # the simulated defect adds the hole
    assert auto.engine == "geos (fallback)" and auto.area == pytest.approx(truth.area, rel=1e-12)
