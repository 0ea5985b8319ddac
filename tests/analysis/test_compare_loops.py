"""The open and closed loop of one scenario on one real arm: each the motion it names, followed until both settle."""

import math

import numpy as np
import pytest

import flatarm
from flatarm.analysis.compare_loops import MAX_AFTER_S, SETTLED_SHOWN_S, compare_loops
from flatarm.analysis.settle_study import pd_servo_gains
from flatarm.base.errors import FlatarmError
from flatarm.control import ClosedLoopMotion, Controller, settle_time
from flatarm.dynamics.closed_form import ClosedFormMotion
from flatarm.dynamics.servo import PDServoMotion

#: Motions built twice from the same inputs are the same computation: equal.
SAME = dict(rtol=0, atol=0)


def _soft(paper, error=-0.3):
    return paper.arm.with_spring((1 + error) * paper.arm.stiffness[0], damping=paper.arm.damping[0])


def test_a_soft_spring_is_shown_until_the_cap_with_both_loops_on_the_real_arm(paper):
    loops = compare_loops(paper, stiffness_error=-0.3)
    plan, arm = flatarm.plan(paper), _soft(paper)
    t = np.linspace(0.0, plan.tf + loops.t_after, 501)
    open_ref = ClosedFormMotion(plan, arm=arm)
    closed_ref = ClosedLoopMotion(plan, Controller(plan), arm=arm, t_after=MAX_AFTER_S)
    np.testing.assert_allclose(loops.motions[0].q(t), open_ref.q(t), **SAME)
    np.testing.assert_allclose(loops.motions[1].q(t), closed_ref.q(t), **SAME)
    assert loops.settle_s[0] == settle_time(open_ref, 1e-3, t_end=plan.tf + 60.0)  # 26.3 s: past the cap
    assert loops.settle_s[1] < 0.3  # the goal (0.271 s measured, no torque limits in the preset)
    assert loops.t_after == MAX_AFTER_S and loops.capped
    assert "settles in 26.3 s" in loops.labels[0] and "real spring -30%" in loops.labels[1]


def test_the_nominal_arm_is_shown_settled_for_a_moment_and_a_given_span_is_kept(paper):
    loops = compare_loops(paper)
    assert loops.settle_s == (0.0, 0.0) and loops.t_after == SETTLED_SHOWN_S and not loops.capped
    given = compare_loops(paper, stiffness_error=0.2, t_after=0.25)
    assert given.t_after == 0.25 and not given.capped
    assert math.isfinite(given.settle_s[1]) and given.settle_s[1] > 0  # still measured over its own span


def test_the_servo_drive_is_the_same_pd_servo_in_both_loops(paper):
    loops = compare_loops(paper, stiffness_error=-0.3, drive="servo", t_after=0.2)
    plan, arm = flatarm.plan(paper), _soft(paper)
    kp, kd = pd_servo_gains(paper.arm)
    t = np.linspace(0.0, plan.tf + 0.2, 301)
    np.testing.assert_allclose(loops.motions[0].q(t), PDServoMotion(plan, kp=kp, kd=kd, arm=arm, t_after=60).q(t),
                               **SAME)
    assert loops.motions[1].controller.drive.kind == "servo"
    assert loops.settle_s[1] < 0.3 < loops.settle_s[0]  # the outer loop settles what the servo alone leaves


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(stiffness_error=-1.0), "stiffness error = -1.0 must be a relative error in [-0.9, 9]"),
    (dict(drive="current"), "drive = 'current' must be one of"),
    (dict(t_after=-1.0), "t_after = -1.0 s must be >= 0"),
])
def test_bad_arguments_are_one_line(paper, kwargs, message):
    with pytest.raises(FlatarmError) as info:
        compare_loops(paper, **kwargs)
    assert message in str(info.value) and "\n" not in str(info.value)
