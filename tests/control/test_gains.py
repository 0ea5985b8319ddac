"""The LQR gains: the prescribed decay rate, the Riccati recursion, Bryson's weights."""

import numpy as np
import pytest

import flatarm
from flatarm.control.gains import (
    PASSIVE_WEIGHT,
    VELOCITY_RATE,
    bryson_weights,
    closed_loop_radius,
    lqr_gain,
    lqr_gains,
    torque_headroom,
)
from flatarm.control.linearised import hold, linear_drive, make_drive, with_delay


@pytest.fixture(scope="module")
def model(paper):
    A, B, _ = linear_drive(paper.arm, make_drive(flatarm.plan(paper)))
    return with_delay(*hold(A, B, 1e-3), 1)


def test_prescribed_decay_places_every_mode_inside_its_circle(paper, model):
    Q, R = bryson_weights(paper.arm, 1e-3, [0.13, 0.13])
    plain = closed_loop_radius(*model, lqr_gain(*model, Q, R)[0])
    for rate in (5.0, 15.0, 40.0):
        K = lqr_gain(*model, Q, R, decay_rate=rate, period=1e-3)[0]
        assert closed_loop_radius(*model, K) <= np.exp(-rate * 1e-3) * (1 + 1e-12)
    assert plain > np.exp(-20.0 * 1e-3)  # Bryson alone leaves a mode slower than 20/s (18/s): the passive one


def test_riccati_recursion_holds_the_steady_gain(paper, model):
    Q, R = bryson_weights(paper.arm, 1e-3, [0.13, 0.13])
    K, P = lqr_gain(*model, Q, R, decay_rate=15.0, period=1e-3)
    A, B = (np.broadcast_to(x, (50, *x.shape)) for x in model)
    gains = lqr_gains(A, B, Q, R, decay_rate=15.0, period=1e-3, terminal=P)
    np.testing.assert_allclose(gains, np.broadcast_to(K, gains.shape), rtol=1e-7, atol=1e-9 * np.abs(K).max())
    early = lqr_gains(A, B, Q, R, decay_rate=15.0, period=1e-3, terminal=np.zeros_like(P))
    assert np.abs(early[-1]).max() < 1e-3 * np.abs(K).max()  # no cost to go: no feedback at the last sample


def test_bryson_weights_are_the_tolerances_of_the_link_angles(paper):
    Q, R = bryson_weights(paper.arm, 1e-3, [0.1, 0.2])
    q, dq = np.array([1e-3, -2e-3, 5e-4]), np.array([0.03, 0.0, -0.01])
    theta, dtheta = np.cumsum(q), np.cumsum(dq)
    weight = np.array([1.0, 1.0, PASSIVE_WEIGHT]) / 1e-6
    expected = theta @ (weight * theta) + dtheta @ (weight * dtheta) / VELOCITY_RATE ** 2
    x = np.r_[q, dq]
    assert x @ Q @ x == pytest.approx(expected, rel=1e-13)
    np.testing.assert_allclose(np.diag(R), [100.0, 25.0], rtol=1e-15)


def test_headroom_is_what_the_limit_leaves_above_the_plan(paper):
    plan = flatarm.plan(paper)
    t = np.linspace(0, plan.tf, 2001)
    peak = np.abs(plan.torque(t)).max(axis=0)
    np.testing.assert_allclose(torque_headroom(plan, (0.7, 0.3), t), [0.7, 0.3] - peak, rtol=1e-15)
    np.testing.assert_allclose(torque_headroom(plan, None, t), peak, rtol=1e-15)
    np.testing.assert_allclose(torque_headroom(plan, (0.5, 0.3), t)[0], 0.05 * peak[0], rtol=1e-15)  # no headroom
