"""Settle time against the spring's error: each method's motion checked against an independent integration or the
closed-form envelope of the free vibration, the closed loop against its goal and limits, shapers where they fit."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flatarm
from flatarm.analysis.settle_study import (
    SettleMethod,
    friction_result,
    pd_servo_gains,
    settle_comparison,
)
from flatarm.base.errors import FlatarmError
from flatarm.control import ClosedLoopMotion, Controller, tracking_error
from flatarm.dynamics.servo import ServoMotion

#: The issue's torque limits (N m) and goal (s after tf).
LIMITS, GOAL_S = (0.7, 0.3), 0.3
#: The settle tolerance (rad).
TOL = 1e-3
#: Grid step of the independent search for the last time outside the tolerance (s); the settle time agrees within
#: it (the integration's 1e-10 rad moves the crossing by 1e-10 / (A w) ~ 1e-8 s).
GRID_S = 2e-4
#: A limit is met within the rounding of the clipped sum.
LIMIT_RTOL = 1e-9


def _soft_by(scenario, error):
    return scenario.arm.with_spring((1 + error) * scenario.arm.stiffness[0], damping=scenario.arm.damping[0])


def test_open_loop_torque_drive_settle_time_is_an_independent_integrations(paper):
    """The plain plan's torques on an arm 30 % soft, integrated by solve_ivp from rest (M q'' + C q' + K q = tau,
    tau = 0 after tf): the last time a joint is outside 1 mrad, found on a 0.2 ms grid."""
    c = settle_comparison(paper, [-0.3], methods=[SettleMethod("plain", "torque")], costs=False)
    settle = c.curves[0].settle_s[0]
    plan, arm = flatarm.plan(paper), _soft_by(paper, -0.3)
    M_inv, K, C, n = np.linalg.inv(arm.mass_matrix), arm.stiffness_matrix, arm.damping_matrix, arm.n_links

    def rhs(t, x):
        force = -C @ x[n:] - K @ x[:n]
        if t < plan.tf:
            force[: arm.n_motors] += plan.torque(np.array([t]))[0]
        return np.concatenate([x[n:], M_inv @ force])

    x0 = np.r_[plan.q_start, np.zeros(n)]
    first = solve_ivp(rhs, (0, plan.tf), x0, method="DOP853", rtol=1e-12, atol=1e-13)
    end = plan.tf + 30.0
    after = solve_ivp(rhs, (plan.tf, end), first.y[:, -1], method="DOP853", rtol=1e-11, atol=1e-13,
                      dense_output=True)
    t = np.arange(plan.tf, end, GRID_S)
    outside = np.any(np.abs(after.sol(t)[:n].T - plan.q_end) > TOL, axis=1)
    last = t[np.nonzero(outside)[0][-1]] - plan.tf
    assert 20.0 < settle < 30.0  # the "about 28 s" order; measured 26.29 s
    assert settle == pytest.approx(last, abs=2 * GRID_S)


def test_open_loop_servo_settle_time_is_the_free_vibrations_envelope(paper):
    """The ideal servo holds the motors after tf: the passive joint is a damped oscillator J q'' + c q' + k q = 0,
    |q| <= A exp(-s t) with s = c / 2J; so the last time |q| > tol lies within half a damped period before the
    envelope's crossing ln(A / tol) / s."""
    c = settle_comparison(paper, [-0.3], methods=[SettleMethod("plain", "servo")], costs=False)
    settle = c.curves[0].settle_s[0]
    arm = _soft_by(paper, -0.3)
    amplitude = ServoMotion(flatarm.plan(paper), arm=arm).residual_amplitude
    J = arm.mass_matrix[-1, -1]
    s = arm.damping[0] / (2 * J)
    half_period = math.pi / math.sqrt(arm.stiffness[0] / J - s * s)
    envelope = math.log(amplitude / TOL) / s
    assert envelope - half_period <= settle <= envelope + 1e-9


def test_the_closed_loop_meets_the_goal_within_its_limits_and_costs_what_the_motion_shows(paper):
    plan = flatarm.plan(paper)
    methods = [SettleMethod("closed-loop", "torque"), SettleMethod("plain", "torque")]
    c = settle_comparison(paper, [-0.3, 0.3], methods=methods, limits=LIMITS)
    curve, open_loop = c.curves
    assert np.all(open_loop.feedback_torque_nm == 0.0)  # the open loop applies the plan's torques exactly
    assert np.all(curve.settle_s < GOAL_S)  # measured 0.281 s and 0.168 s
    motion = ClosedLoopMotion(plan, Controller(plan, limits=LIMITS), arm=_soft_by(paper, -0.3))
    assert curve.settle_s[0] == motion.settle_time(TOL)
    assert curve.tracking_error_rad[0] == tracking_error(motion)
    assert np.all(curve.peak_torque_nm <= np.asarray(LIMITS) * (1 + LIMIT_RTOL))
    assert curve.peak_torque_nm[0, 1] == pytest.approx(LIMITS[1], rel=LIMIT_RTOL)  # it needs the whole torque
    t = np.linspace(0.0, plan.tf + 1.0, 12801)  # the cost grid: 8 probes per 1 ms sample
    beyond = np.abs(motion.motor_torque(t) - plan.torque(t)).max(axis=0)
    np.testing.assert_allclose(curve.feedback_torque_nm[0], beyond, rtol=0, atol=0)
    # the open loop on the same arms needs about 26 s (the first test): the loop is two orders faster
    assert curve.swept_area_m2.shape == (2,) and np.all(curve.swept_area_m2 > 0.1)


def test_shapers_fit_at_two_periods_not_at_the_papers_tf(paper):
    shapers = [SettleMethod("zvd", "servo"), SettleMethod("ei", "servo")]
    short = settle_comparison(paper, [0.0], methods=shapers, costs=False)
    for curve in short.curves:
        assert not curve.fits and np.all(np.isnan(curve.settle_s))
        assert "lasts 0.7293 s" in curve.note and "longer than tf = 0.6 s" in curve.note
    slow = paper.with_changes(tf=2 * paper.arm.natural_period)
    zvd, ei = settle_comparison(slow, [0.0], methods=shapers, costs=False).curves
    assert zvd.settle_s[0] == 0.0  # ZVD leaves no vibration of the mode it is tuned to (the locked one)
    # EI is designed to leave 5 % of the step's vibration at its own frequency: it decays as its envelope says
    from flatarm.analysis.sensitivity import residual, shaped_motor

    amplitude = residual(shaped_motor(slow, "ei"), slow.arm, "servo", slow)
    J = slow.arm.mass_matrix[-1, -1]
    s = slow.arm.damping[0] / (2 * J)
    half_period = math.pi / math.sqrt(slow.arm.stiffness[0] / J - s * s)
    envelope = math.log(amplitude / TOL) / s
    assert envelope - half_period <= ei.settle_s[0] <= envelope + 1e-9


def test_pd_servo_gains_make_a_loop_of_the_bandwidth_and_damping_asked(paper):
    kp, kd = pd_servo_gains(paper.arm, 5.0, 0.7)
    inertia = np.diag(paper.arm.mass_matrix)[:2]
    np.testing.assert_allclose(np.sqrt(np.asarray(kp) / inertia), 2 * math.pi * 5.0, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(kd) / (2 * np.sqrt(np.asarray(kp) * inertia)), 0.7, rtol=1e-12)


#: The closed loop with friction ends 1.3 mrad off 4 s after tf, against the open loop's 31 mrad for good: it must end
#: at least this many times closer than the open loop.
FRICTION_GAIN = 5.0


def test_friction_leaves_the_open_loop_stuck_within_the_dead_band_and_the_loop_works_it_in(paper):
    r = friction_result(paper, 2e-4, limits=LIMITS, open_span_s=5.0)  # the closed loop followed 4 s
    assert r.dead_band_rad == pytest.approx(2e-4 / 2.6e-3, rel=1e-12)
    stuck = r.tail_error_rad["open loop"][-1]
    assert 0.1 * r.dead_band_rad < stuck <= r.dead_band_rad  # held by the spring inside the band, far off
    assert r.settle_s["open loop"] == math.inf
    assert r.tail_error_rad["closed loop"][-1] < stuck / FRICTION_GAIN
    # but it still sticks and slips about the target, over 1 mrad in the span's last 0.5 s: not settled, although
    # the span's last probe happens to be within the tolerance (a settle time over the span alone says 3.955 s)
    assert max(r.tail_error_rad["closed loop"]) > TOL and r.settle_s["closed loop"] == math.inf


@pytest.mark.parametrize(("call", "message"), [
    (lambda s: SettleMethod("zvd", "torque"), "the ZVD shaper is a position command: drive = 'servo', not 'torque'"),
    (lambda s: SettleMethod("lqg", "torque"), "method command = 'lqg' must be one of"),
    (lambda s: settle_comparison(s, [-1.5], methods=[SettleMethod("plain", "torque")]),
     "stiffness_errors = [-1.5] must be one or more finite relative errors > -1"),
    (lambda s: settle_comparison(s, [0.0], open_span_s=0.0), "open_span_s = 0.0 s must be > 0"),
    (lambda s: settle_comparison(s, [0.0], limits=(0.7, -1.0)), "limits.torque_nm = (0.7, -1.0) must be one"),
    (lambda s: friction_result(s, 0.0), "friction_nm = 0.0 N m must be > 0"),
])
def test_bad_arguments_are_one_line_naming_the_value_and_range(paper, call, message):
    with pytest.raises(FlatarmError) as info:
        call(paper)
    assert message in str(info.value) and "\n" not in str(info.value)
