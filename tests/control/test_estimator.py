"""Encoders and the Kalman filter: the rounding, the gains' limit, the spring the filter learns."""

import numpy as np
import pytest
from scipy import linalg

import flatarm
from flatarm.control import ClosedLoopMotion, Controller
from flatarm.control.estimator import Encoders, kalman_gains


def test_encoders_round_to_the_nearest_count():
    enc = Encoders([16384, 1024])
    step = 2 * np.pi / np.array([16384, 1024])
    q = np.array([3.4, -2.4]) * step
    np.testing.assert_array_equal(enc.read(q), np.array([3.0, -2.0]) * step)
    np.testing.assert_array_equal(enc.read(q + 0.2 * step), np.array([4.0, -2.0]) * step)  # the nearest, either way
    np.testing.assert_allclose(enc.variance, step ** 2 / 12, rtol=1e-15)
    noisy = Encoders([16384], noise_rad=1e-3, seed=4)
    again = Encoders([16384], noise_rad=1e-3, seed=4)
    readings = np.array([noisy.read([0.2])[0] for _ in range(200)])
    np.testing.assert_array_equal(readings, [again.read([0.2])[0] for _ in range(200)])  # seeded
    assert np.std(readings) == pytest.approx(1e-3, rel=0.2)  # 200 draws: 10 % std of the std


def test_gains_converge_to_the_steady_kalman_filter():
    F = np.array([[1.0, 1e-3], [-0.05, 0.999]])
    W, R = np.diag([1e-10, 1e-6]), np.array([[1e-8]])
    H = np.array([[1.0, 0.0]])
    gains = kalman_gains(F[None], W, R, np.eye(2) * 1e-8, min_samples=1, max_samples=200000)
    P = linalg.solve_discrete_are(F.T, H.T, W, R)  # the predicted covariance's fixed point
    steady = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    np.testing.assert_allclose(gains[-1], steady, rtol=1e-6)


def test_the_filter_learns_the_real_spring(paper):
    plan = flatarm.plan(paper)
    c = Controller(plan, limits=(0.7, 0.3))
    arm = plan.arm.with_spring(0.7 * plan.arm.stiffness[0])
    motion = ClosedLoopMotion(plan, c, arm=arm, t_after=0.0)
    n = plan.arm.n_links
    dk = motion.loop.estimates[-1, 3 * n]
    assert dk == pytest.approx(-0.3 * plan.arm.stiffness[0], rel=0.01)  # learnt during the motion, within 1 %
