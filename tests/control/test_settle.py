"""Settle time and tracking error on the continuous motion, against dense independent sampling."""

import numpy as np
import pytest

import flatarm
from flatarm.control import settle_time, tracking_error
from flatarm.dynamics.closed_form import ClosedFormMotion

#: Dense sampling step of the independent check (s): 1/50 of the probe step the settle time uses.
DENSE_STEP = 2e-5
#: The crossing is bisected to 2^-60 of a probe step; the dense check sees it within its own step.
CROSSING_ATOL = 2 * DENSE_STEP


@pytest.fixture(scope="module")
def soft_open_loop(paper):
    plan = flatarm.plan(paper)
    return plan, ClosedFormMotion(plan, arm=plan.arm.with_spring(0.7 * plan.arm.stiffness[0]))


def test_settle_time_is_the_last_exit_from_the_band(soft_open_loop):
    plan, motion = soft_open_loop
    st = settle_time(motion, 1e-2, t_end=plan.tf + 30.0)
    t = np.arange(plan.tf + st - 0.5, plan.tf + st + 0.5, DENSE_STEP)  # half a period either side
    off = np.abs(motion.q(t) - plan.q_end).max(axis=1)
    outside = t[off > 1e-2]
    assert outside.max() == pytest.approx(plan.tf + st, abs=CROSSING_ATOL)
    later = np.linspace(plan.tf + st + 1e-6, plan.tf + 30.0, 400001)
    assert np.abs(motion.q(later) - plan.q_end).max() <= 1e-2


def test_not_settled_by_the_end_is_inf(soft_open_loop):
    plan, motion = soft_open_loop
    assert settle_time(motion, 1e-3, t_end=plan.tf + 5.0) == float("inf")


def test_within_the_band_from_tf_is_zero(paper):
    plan = flatarm.plan(paper)
    assert settle_time(ClosedFormMotion(plan), 1e-6, t_end=plan.tf + 2.0) == 0.0


def test_tracking_error_is_the_refined_peak(soft_open_loop):
    plan, motion = soft_open_loop
    t = np.arange(0.0, plan.tf, DENSE_STEP)
    dense = np.abs(motion.q(t) - plan.q(t)).max()
    assert tracking_error(motion) == pytest.approx(dense, rel=1e-7)
    assert tracking_error(motion) >= dense
