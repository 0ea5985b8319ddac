"""Converged swept areas: turning points, an error estimate that bounds the error, tiny and huge scales.

References: closed forms (a rod swinging out and back sweeps a sector, a
rigid rotation sweeps an area linear in the angle) and a dense uniform
sampling (chord error below 1e-7; the union engine itself is checked
against a raster in test_swept.py).
"""

import numpy as np
import pytest

import flatarm
from flatarm.base.errors import FlatarmError, GeometryError
from flatarm.geometry import converged_swept_area, swept_area
from flatarm.geometry.convergence import RotationProbe


def _chain(lengths, backs, theta):
    """Segment outlines (N, L, 2, 2) of a serial chain with absolute angles theta (N, L)."""
    e = np.stack([np.cos(theta), np.sin(theta)], -1)
    joints = np.concatenate([np.zeros((theta.shape[0], 1, 2)), np.cumsum(e * lengths[:, None], axis=1)], axis=1)
    return np.stack([joints[:, :-1] - e * backs[:, None], joints[:, :-1] + e * lengths[:, None]], axis=2)


def _reversing_motion(seed):
    """Random chain whose links swing out and back (several reversals each)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 4))
    lengths, backs = rng.uniform(0.05, 0.2, n), rng.uniform(0.0, 0.05, n)
    amp, freq, phase = rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.5, n), rng.uniform(0, 2 * np.pi, n)
    drift = rng.uniform(-1, 1, n)

    def theta(t):
        t = np.asarray(t, float)[:, None]
        return np.cumsum(drift * t + amp * np.sin(np.pi * freq * t + phase), axis=1)

    return lengths, backs, theta


def test_out_and_back_swing_hits_the_sector():
    """Issue 9: a rod swinging out and back as sin(pi t) (exact 0.02 m^2) was 2.95e-4 low claiming 7.4e-5."""
    L = 0.2

    def rod(t):
        a = np.sin(np.pi * t)
        return [np.stack([np.zeros((t.size, 2)), L * np.column_stack([np.cos(a), np.sin(a)])], axis=1)]

    res = converged_swept_area(rod, lambda t: np.sin(np.pi * t)[:, None], 0.0, 1.0)
    exact = 0.5 * L * L * 1.0
    assert abs(res.area / exact - 1) <= res.rel_error <= 1e-4


def test_turning_points_are_in_every_grid():
    probe = RotationProbe(lambda t: np.column_stack([np.sin(np.pi * t), np.cos(3 * t)]), 0.0, 2.0)
    expected = np.sort(np.r_[0.5, 1.5, np.pi / 3])  # theta_1' = 0 at t = 1/2, 3/2; theta_2' = 0 at t = pi/3
    # located on the function's values, where it is flat: to about sqrt(eps) of the time scale
    np.testing.assert_allclose(probe.turning, expected, atol=1e-7)
    for links in (1, 2):
        grid = probe.grid(0.2, links)
        assert all(np.min(np.abs(grid - tp)) == 0 for tp in probe.turning)


def _dense_reference(lengths, backs, theta, n=40001):
    """The motion on a dense uniform sampling (chord error below 1e-7), united by Clipper2 (GEOS takes minutes
    here; on samplings this dense the two agree to 1e-6, see test_swept.py)."""
    t = np.linspace(0.0, 1.0, n)
    return swept_area(_chain(lengths, backs, theta(t)), engine="clipper")


@pytest.mark.parametrize("seed", range(6))
def test_error_estimate_bounds_the_error_on_reversing_motions(seed):
    """Issue 9: 4 of 8 random motions were outside their estimate; the estimate must be a bound."""
    lengths, backs, theta = _reversing_motion(seed)
    res = converged_swept_area(lambda t: _chain(lengths, backs, theta(t)), theta, 0.0, 1.0, rtol=1e-4)
    reference = _dense_reference(lengths, backs, theta)
    # the dense reference's own chord error: < (max turn per step)^2 / 6, far below 1e-4
    assert abs(res.area / reference - 1) <= res.rel_error + 1e-6


QUARTER = np.linspace(0, np.pi / 2, 2001)


def _quarter_disc():
    seg = np.zeros((QUARTER.size, 1, 2, 2))
    seg[:, 0, 1] = np.column_stack([np.cos(QUARTER), np.sin(QUARTER)])
    return seg


@pytest.mark.parametrize("offset", [1e5, 1e6, 1e7])
def test_translation_invariance(offset):
    """Issue 9: a quarter disc moved 1e7 m returned 0.0, 1e5-1e6 m raised UnionCheckError."""
    seg = _quarter_disc()
    assert swept_area(seg + offset) == pytest.approx(swept_area(seg), rel=1e-8)


@pytest.mark.parametrize("scale", [1e-8, 1e-50, 1e50])
def test_scale_invariance(scale):
    """Issue 9: scaled by 1e-8 the area was 31 % low."""
    seg = _quarter_disc()
    assert swept_area(seg * scale) == pytest.approx(swept_area(seg) * scale * scale, rel=1e-9)


def test_out_of_float_range_is_refused():
    with pytest.raises(GeometryError, match=r"spans from the origin \(float64 resolution\)"):
        swept_area(_quarter_disc() + 1e10)
    with pytest.raises(GeometryError, match=r"need a span in \[1e-100, 1e\+100\] m"):
        swept_area(_quarter_disc() * 1e-120)


def test_two_link_segments_as_nested_lists():
    """Issue 9: swept_area(segments.tolist()) of a 2-link arm returned 0.0 (read as one outline per link)."""
    theta = np.column_stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50)])
    seg = _chain(np.array([0.1, 0.1]), np.array([0.0, 0.02]), theta)
    assert swept_area(seg.tolist()) == swept_area(seg) > 0.01


def test_ambiguous_list_of_arrays_is_refused():
    seg = _chain(np.array([0.1, 0.1]), np.array([0.0, 0.0]), np.zeros((5, 2)))
    with pytest.raises(GeometryError, match="ambiguous"):
        swept_area([seg[:, 0], seg[:, 1]])
    assert swept_area(links=[seg[:, 0], seg[:, 1]]) == swept_area(seg)


@pytest.mark.parametrize("move", [1e-7, 1e-8, 1e-9])
def test_tiny_motion_error_is_honest(paper, move):
    """Issue 9: q1 moving 1e-7 rad was 2 % wrong with rel_error 0.0.

    A rigid rotation by a small angle d sweeps an area linear in d (d times
    the integral of r over the arm's radial cover) up to where links pass
    closer than d: a relative O(d) term, about 1e-7 at d = 1e-6.  So the
    area over d must match that of a 1e-6 rad move within the claimed errors.
    """
    from dataclasses import replace

    from flatarm import evaluate

    def area(d):
        q0 = (0.0, -1.0, 0.0)
        return evaluate(replace(paper, q_start=q0, q_end=(d, -1.0, 0.0)), equivalent=False).area

    big, small = area(1e-6), area(move)
    assert abs(small.area / move / (big.area / 1e-6) - 1) <= small.rel_error + big.rel_error + 2e-7


def test_vanishing_motion_gives_a_clear_error(paper):
    """Issue 9: 1e-12 rad failed with 'union is empty but the pieces are not'."""
    from dataclasses import replace

    from flatarm import evaluate

    # the rounding floor (0.19 relative) is above every valid rtol: advising "a larger rtol" would be untrue
    with pytest.raises(FlatarmError, match=r"did not converge .* rounding floor .* no rtol in \[1e-12, 0.1\] helps"):
        evaluate(replace(paper, q_start=(0.0, -1.0, 0.0), q_end=(1e-12, -1.0, 0.0)), equivalent=False)


#: Samples a level may hold in the advice test: the rod's sixth level (2513 samples) is refused, the fifth is not.
SMALL_SAMPLE_CAP = 2000


def _quarter_turn_rod(t):
    a = np.pi / 2 * t
    return [np.stack([np.zeros((t.size, 2)), np.column_stack([np.cos(a), np.sin(a)])], axis=1)]


def test_the_rtol_advised_when_samples_run_out_converges(monkeypatch):
    """Issue 19: the advice names the rtol that stops at the error reached, and that rtol does (area pi/4)."""
    import re

    from flatarm.geometry import convergence

    monkeypatch.setattr(convergence, "MAX_SAMPLES", SMALL_SAMPLE_CAP)
    theta = lambda t: (np.pi / 2 * t)[:, None]
    with pytest.raises(FlatarmError, match="more than 2000; an rtol >= ") as info:
        converged_swept_area(_quarter_turn_rod, theta, 0.0, 1.0, rtol=1e-12)
    advised = float(re.search(r"an rtol >= (\S+) ", str(info.value)).group(1))
    res = converged_swept_area(_quarter_turn_rod, theta, 0.0, 1.0, rtol=advised)
    assert res.rel_error <= advised
    assert abs(res.area / (np.pi / 4) - 1) <= res.rel_error


def test_no_rtol_is_advised_when_none_helps(paper):
    """Issue 19: tf = 0.01 s spins the passive link ~4800 turns; the first level alone is over the sample cap,
    whatever the rtol, so "give a larger rtol" (at rtol = 0.1, the largest) was untrue."""
    from flatarm import evaluate

    with pytest.raises(FlatarmError, match=r"rtol = 0.1: the links turn .* turns\).* no rtol in \[1e-12, 0.1\] "
                                           r"helps: skip the swept area") as info:
        evaluate(paper.with_changes(tf=0.01), equivalent=False, rtol=0.1)
    assert "larger rtol" not in str(info.value)


#: Uniform samplings of the dense references below, Richardson-extrapolated: their own error (the two samplings'
#: difference over 3) is below 1e-7 on these motions, far below the 1e-4 tolerance.
REFERENCE_SAMPLES = (20001, 40001)
#: What the dense reference itself may be off by (relative): ten times its own error estimate at most.
REFERENCE_RTOL = 1e-6


def _smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10 - 15 * u + 6 * u * u)


def _stop_and_go_motion(seed):
    """Random chain whose links move one after another, resting between: the motion turns in pose space (one
    link's rotation, then another's, carrying the first along) where a link's own rotation is zero."""
    rng = np.random.default_rng(1000 + seed)
    n = int(rng.integers(2, 4))
    lengths, backs = rng.uniform(0.05, 0.2, n), rng.uniform(0.0, 0.05, n)
    k = int(rng.integers(2, 5))
    starts = np.sort(rng.uniform(0, 0.8, (n, k)), axis=1)
    durations, amplitudes = rng.uniform(0.05, 0.3, (n, k)), rng.uniform(-2.5, 2.5, (n, k))

    def theta(t):
        return np.sum(amplitudes * _smoothstep((np.asarray(t, float)[:, None, None] - starts) / durations), axis=2)

    return lengths, backs, theta


def _bars(lengths, backs, theta, width):
    """Polygon outlines (bars of ``width`` around each link's segment) of a chain, per link (N, 4, 2)."""
    def outlines(t):
        seg = _chain(lengths, backs, theta(t))
        d = seg[:, :, 1] - seg[:, :, 0]
        normal = np.stack([-d[..., 1], d[..., 0]], -1) / np.linalg.norm(d, axis=-1, keepdims=True) * width / 2
        return [np.stack([seg[:, i, 0] - normal[:, i], seg[:, i, 1] - normal[:, i], seg[:, i, 1] + normal[:, i],
                          seg[:, i, 0] + normal[:, i]], axis=1) for i in range(seg.shape[1])]
    return outlines


def _richardson_reference(outlines_at):
    """The motion on the dense uniform samplings of REFERENCE_SAMPLES over [0, 1], Richardson-extrapolated."""
    areas = []
    for n in REFERENCE_SAMPLES:
        outl = outlines_at(np.linspace(0.0, 1.0, n))
        areas.append(swept_area(links=outl, engine="clipper") if isinstance(outl, list) else
                     swept_area(outl, engine="clipper"))
    return areas[1] + (areas[1] - areas[0]) / 3


@pytest.mark.parametrize("seed", [2, 24, 29, 38])
def test_error_estimate_bounds_the_error_on_stop_and_go_motions(seed):
    """Issue 23: sampled by rotation (and blended with time) these were 1.3 to 4.6 times outside their estimate;
    placed by every link's chord height the estimate bounds the error."""
    lengths, backs, theta = _stop_and_go_motion(seed)
    outlines_at = lambda t: _chain(lengths, backs, theta(t))
    res = converged_swept_area(outlines_at, theta, 0.0, 1.0, rtol=1e-4)
    assert abs(res.area / _richardson_reference(outlines_at) - 1) <= res.rel_error + REFERENCE_RTOL


@pytest.mark.parametrize("seed", [5, 20])
def test_error_estimate_bounds_the_error_on_polygon_links(seed):
    """Bars 3 cm wide on stop-and-go chains (their first poses united too); within 0.96 of the estimate before."""
    lengths, backs, theta = _stop_and_go_motion(500 + seed)
    outlines_at = _bars(lengths, backs, theta, 0.03)
    res = converged_swept_area(outlines_at, theta, 0.0, 1.0, rtol=1e-4)
    assert abs(res.area / _richardson_reference(outlines_at) - 1) <= res.rel_error + REFERENCE_RTOL


def test_each_sample_time_is_evaluated_once():
    """Issue 23: every level's grid holds the one before it; its outlines are evaluated only at its new times, all
    links in one call, and level 0's come with level 1's (a refinement needs both)."""
    lengths, backs, theta = _reversing_motion(3)
    calls = []

    def outlines_at(t):
        calls.append(np.asarray(t).copy())
        return _chain(lengths, backs, theta(t))

    res = converged_swept_area(outlines_at, theta, 0.0, 1.0, rtol=1e-6)
    levels = len(res.levels)
    assert levels >= 3
    _probe, *grids = calls  # the probe's outlines, then one call for levels 0 and 1, one for each level after
    assert len(grids) == levels - 1
    for i, earlier in enumerate(grids):  # no level evaluates a time an earlier one did
        for later in grids[i + 1:]:
            assert np.intersect1d(earlier, later).size == 0
    assert sum(g.size for g in grids) >= res.samples  # every sample of the finest grid was evaluated


#: Clipper2 against GEOS on the refinement's coarsest grid: equal to rounding (measured 8e-9 on 18 paper and map
#: motions); the filled-hole defect (upstream #1109) reached 2e-3 only on 20-sample grids.
CLIPPER_GEOS_RTOL = 1e-7


@pytest.mark.parametrize("change", [dict(stiffness=1.5e-3), dict(stiffness=5.0e-3), dict(natural_period=1.2, tf=0.3)],
                         ids=str)
def test_clipper_agrees_with_geos_on_the_first_level(paper, change):
    """The refinement unites with Clipper2 alone; on its first (coarsest) level GEOS finds the same area."""
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.geometry.convergence import INITIAL_ANGLE_STEP, _NestedSampling
    from flatarm.geometry.probes import CurvatureProbe
    from flatarm.geometry.swept import _as_edges, _region
    from flatarm.model.kinematics import link_outlines

    s = paper.with_changes(**change)
    motion = ClosedFormMotion(flatarm.plan(s))
    outlines_at = lambda t: link_outlines(s.arm, motion.q(t))
    sampling = _NestedSampling(outlines_at, CurvatureProbe(motion.theta, outlines_at, 0.0, s.tf),
                               INITIAL_ANGLE_STEP, True)
    edge_sets = [_as_edges(outlines)[0] for _, outlines in sampling.outlines(0)]
    clip, geos = (_region(edge_sets, [], engine=engine, check=True).area for engine in ("clipper", "geos"))
    assert clip == pytest.approx(geos, rel=CLIPPER_GEOS_RTOL)
