"""Probing a motion: outline accelerations against closed forms, a probe that resolves fast motions, placement by
chord height.

References: a point at radius r turning at a constant rate w accelerates by r w^2 (so the sample density,
sqrt of the acceleration, is sqrt(r) w); a rotation by phi per step has chord height r (1 - cos(phi / 2)).
"""

import numpy as np
import pytest

from flatarm.geometry.probes import PROBE_TURN, CurvatureProbe

ROD = 0.3  # m


def _spinning_rod(rate):
    """A rod of length ROD turning about the origin at ``rate`` (rad/s): outlines and its angle."""
    def outlines(t):
        a = rate * t
        return [np.stack([np.zeros((t.size, 2)), ROD * np.column_stack([np.cos(a), np.sin(a)])], axis=1)]
    return outlines, lambda t: (rate * t)[:, None]


def test_density_is_the_square_root_of_the_acceleration():
    """r w^2 from second differences: 2 r (1 - cos phi) / h^2 = r w^2 (1 - phi^2 / 12 + ...), phi = w h."""
    rate = 5.0
    outlines, theta = _spinning_rod(rate)
    probe = CurvatureProbe(theta, outlines, 0.0, 1.0)
    phi = rate * (probe.coarse[1] - probe.coarse[0])
    # the density is the square root: its relative deficit is half that of the second difference
    np.testing.assert_allclose(probe.density[:, 0], np.sqrt(ROD) * rate, rtol=phi ** 2 / 24 * 1.01)
    assert probe.extent == pytest.approx(2 * ROD, rel=1e-3)  # a full turn: the disc's diameter


@pytest.mark.parametrize("rate", [300.0, 3000.0])
def test_probe_is_refined_until_the_links_turn_little_between_its_points(rate):
    """Issue 23: with a fixed probe a fast link's accelerations alias; the probe grows until they are measured."""
    outlines, theta = _spinning_rod(rate)
    probe = CurvatureProbe(theta, outlines, 0.0, 1.0)
    assert probe.resolved
    assert rate * (probe.coarse[1] - probe.coarse[0]) <= PROBE_TURN  # between the points the outlines are taken
    phi = rate * (probe.coarse[1] - probe.coarse[0])
    np.testing.assert_allclose(probe.density[:, 0], np.sqrt(ROD) * rate, rtol=phi ** 2 / 24 * 1.01)


def test_a_motion_too_fast_to_resolve_is_placed_by_rotation():
    """Beyond PROBE_MAX points the probe cannot resolve the motion: samples are then placed by rotation."""
    outlines, theta = _spinning_rod(1e6)
    probe = CurvatureProbe(theta, outlines, 0.0, 1.0)
    assert not probe.resolved
    total = probe.placement(0)[2]
    assert total == pytest.approx(1.5 * probe.rotation(1), rel=1e-12)  # rotation blended with time, as RotationProbe


def _smooth_swing(angle):
    """A rod swinging from rest to rest through ``angle`` (rad) over [0, 1] (a quintic smoothstep)."""
    def theta(t):
        u = np.asarray(t, float)
        return (angle * u ** 3 * (10 - 15 * u + 6 * u * u))[:, None]

    def outlines(t):
        a = theta(t)[:, 0]
        return [np.stack([np.zeros((a.size, 2)), ROD * np.column_stack([np.cos(a), np.sin(a)])], axis=1)]
    return outlines, theta


#: Chord heights of the placed steps may exceed the target by what the probe's piecewise-constant density misses.
CHORD_HEIGHT_SLACK = 1.1


def test_samples_equally_spaced_in_the_placement_cap_every_chord_height():
    """Every step's chord height (exact: ROD (1 - cos(dtheta / 2)) for a rotation) is at most that of a rotation of
    the motion's extent by the angle step, extent step^2 / 8; and the steps spend nothing: each one's bound
    max |p''| h^2 / 8 (|p''| = ROD sqrt(theta'^4 + theta''^2), exact) is near that cap."""
    angle = 2.0
    outlines, theta = _smooth_swing(angle)
    probe = CurvatureProbe(theta, outlines, 0.0, 1.0)
    step = 0.02
    times, s, total = probe.placement(0)
    n = int(np.ceil(total / step))
    t = np.interp(np.arange(n + 1) / n, s, times)
    target = probe.extent * step ** 2 / 8
    heights = ROD * (1 - np.cos(np.abs(np.diff(theta(t)[:, 0])) / 2))
    assert heights.max() <= CHORD_HEIGHT_SLACK * target
    sub = t[:-1, None] + np.linspace(0.0, 1.0, 33) * np.diff(t)[:, None]  # 33 points in every step
    rate = angle * 30 * sub ** 2 * (1 - sub) ** 2
    accel = angle * 60 * sub * (1 - sub) * (1 - 2 * sub)
    bound = ROD * np.sqrt(rate ** 4 + accel ** 2).max(axis=1) * np.diff(t) ** 2 / 8
    assert bound.max() <= CHORD_HEIGHT_SLACK * target
    assert np.median(bound) >= 0.8 * target
