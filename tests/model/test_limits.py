"""Work-cell limits: DC motor lines at the joint through the gear, and their margins on the continuous motion."""

from dataclasses import replace

import numpy as np
import pytest

from flatarm.analysis.evaluate import evaluate
from flatarm.base.errors import FlatarmError
from flatarm.model.limits import Limits, MotorLine, line_peaks, margins

#: The paper arm's motors: 20 mN m / 600 rad/s through 25:1 (T = 0.5 N m, W = 24 rad/s at joint 1), 5 mN m /
#: 800 rad/s through 30:1 (T = 0.15 N m, W = 26.7 rad/s at joint 2).  Small DC motors of that class.
PAPER_LINES = (MotorLine(0.02, 600.0, 25.0), MotorLine(0.005, 800.0, 30.0))
#: Dense samples of the brute-force check: the motion's torques and speeds change on a scale of 10 ms, so on a
#: 1.5 us grid the sampled peak of a smooth extremum is within 1e-10 N m of it, and within |slope| h ~ 1e-6 N m of
#: a kink of |tau| + s |omega| (where tau or omega crosses zero).
DENSE = 400_001
#: How far the refined line peak may lie below the dense samples' (rounding) and above them (a kink between
#: samples, see DENSE).
BELOW_ATOL, ABOVE_ATOL = 1e-12, 2e-6


def test_a_motor_line_at_the_joint_is_the_shaft_line_through_the_gear():
    line = MotorLine(stall_torque_nm=0.02, no_load_speed_rad_s=600.0, gear_ratio=25.0)
    assert line.load_stall_torque_nm == pytest.approx(0.5, rel=1e-15)  # gear * stall
    assert line.load_no_load_speed_rad_s == pytest.approx(24.0, rel=1e-15)  # no_load / gear
    assert line.slope_nm_s_per_rad == pytest.approx(25.0 ** 2 * 0.02 / 600.0, rel=1e-15)
    np.testing.assert_allclose(line.peak_torque_nm([0.0, 6.0, -12.0, 24.0, 30.0]), [0.5, 0.375, 0.25, 0.0, 0.0],
                               rtol=1e-15, atol=1e-16)
    # the four inequalities hold exactly where |tau| <= T (1 - |omega| / W)
    rng = np.random.default_rng(0)
    x = rng.uniform([-0.6, -30.0], [0.6, 30.0], (20000, 2))
    A, b = line.inequalities()
    inside = np.all(x @ A.T <= b, axis=1)
    assert np.array_equal(inside, np.abs(x[:, 0]) <= 0.5 * (1 - np.abs(x[:, 1]) / 24.0))
    assert 0.2 < inside.mean() < 0.5  # both sides of the line were drawn


@pytest.mark.parametrize("field, value, shown", [
    ("stall_torque_nm", -0.02, "-0.02"), ("no_load_speed_rad_s", 0.0, "0.0"), ("gear_ratio", float("nan"), "nan"),
    ("stall_torque_nm", float("inf"), "inf"), ("gear_ratio", True, "True"), ("no_load_speed_rad_s", "fast", "'fast'"),
])
def test_bad_motor_lines_are_refused_in_one_line_naming_field_value_and_range(field, value, shown):
    good = {"stall_torque_nm": 0.02, "no_load_speed_rad_s": 600.0, "gear_ratio": 25.0}
    with pytest.raises(FlatarmError) as info:
        MotorLine(**{**good, field: value})
    message = str(info.value)
    assert f"{field} = {shown} must be a finite number > 0" in message and "\n" not in message
    with pytest.raises(FlatarmError, match=rf"limits: motors #2: {field} = "):  # in Limits: which motor
        Limits(motors=(good, {**good, field: value}))


def test_limits_read_mappings_and_check_one_line_per_motor(paper):
    lines = Limits(motors=[{"stall_torque_nm": 0.02, "no_load_speed_rad_s": 600.0, "gear_ratio": 25.0}] * 2)
    assert lines.motors == (PAPER_LINES[0], PAPER_LINES[0]) and bool(lines)
    lines.check_arm(paper.arm)
    with pytest.raises(FlatarmError, match=r"limits: motors has 3 motor line\(s\), needs 2 \(one per motor"):
        Limits(motors=PAPER_LINES + PAPER_LINES[:1]).check_arm(paper.arm)
    with pytest.raises(FlatarmError, match=r"limits: motors #1 = \['gear_ratio', 'stall_torque_nm'\] must be a "
                                           r"MotorLine or a table of exactly"):
        Limits(motors=[{"stall_torque_nm": 0.02, "gear_ratio": 25.0}])
    with pytest.raises(FlatarmError, match=r"motors = \[\] needs one motor line per motor"):
        Limits(motors=())


def dense_line_peak(motion, lines, tf):
    """max over dense samples of |tau| + s |omega| per motor (N m): the brute force."""
    t = np.linspace(0.0, tf, DENSE)
    s = np.array([m.slope_nm_s_per_rad for m in lines])
    n_a = len(lines)
    return np.max(np.abs(motion.motor_torque(t)) + s * np.abs(motion.dq(t)[:, :n_a]), axis=0)


def test_the_line_margin_is_the_continuous_motions_against_a_fine_sampling(paper):
    """The margin is T - max_t (|tau| + s |omega|), refined on the motion, not taken from its output samples."""
    ev = evaluate(replace(paper, limits=Limits(motors=PAPER_LINES)), area=False, samples=50)
    summary = ev.summary()
    T = np.array([m.load_stall_torque_nm for m in PAPER_LINES])
    dense = dense_line_peak(ev.motion, PAPER_LINES, paper.tf)
    margin = np.asarray(summary["motor_line_margin_nm"])
    assert np.all(T - margin >= dense - BELOW_ATOL) and np.all(T - margin <= dense + ABOVE_ATOL)
    # at 0.6 s the paper's motion is beyond these motors: measured peaks 0.634 and 0.213 N m against 0.5 and 0.15
    assert summary["limits_ok"] is False and summary["limiting"] == "motors"
    # the 50 output samples would miss it: their peak lies below the continuous one
    s = np.array([m.slope_nm_s_per_rad for m in PAPER_LINES])
    sampled = np.max(np.abs(ev.result.torque) + s * np.abs(ev.result.dq[:, :2]), axis=0)
    assert np.all(sampled < dense - 1e-4)


def test_the_line_margin_of_a_vertical_arm_counts_gravitys_torque(vertical_paper):
    lines = (MotorLine(0.05, 600.0, 25.0), MotorLine(0.01, 800.0, 30.0))
    ev = evaluate(replace(vertical_paper, limits=Limits(motors=lines)), area=False, samples=50)
    dense = dense_line_peak(ev.motion, lines, vertical_paper.tf)
    peak = np.array([m.load_stall_torque_nm for m in lines]) - np.asarray(ev.summary()["motor_line_margin_nm"])
    assert np.all(peak >= dense - BELOW_ATOL) and np.all(peak <= dense + ABOVE_ATOL)
    plan_only = line_peaks(lines, ev.plan.torque, lambda t: ev.plan.q(t, 1)[:, :2], 0.0, vertical_paper.tf)
    assert np.abs(peak - plan_only).max() > 0.1  # gravity's torque is in it (measured 0.979 against 0.554 N m, motor 1)


def test_margins_of_motor_lines_beside_the_torque_limit():
    lines = Limits(torque_nm=(0.45, 0.2), motors=PAPER_LINES)
    m = margins(lines, peak_torque_nm=[0.3, 0.1], line_peak_nm=[0.4, 0.18])
    np.testing.assert_allclose(m["motor_line_margin_nm"], [0.1, -0.03], rtol=1e-12)
    assert m["limiting"] == "motors" and m["limits_ok"] is False
    assert "motor_line_margin_nm" not in margins(lines, peak_torque_nm=[0.3, 0.1])  # no peak given: not checked
