"""The closed-loop study: each real arm's closed loop and open loop, their figures on the continuous motion."""

from dataclasses import replace

import numpy as np
import pytest

from flatarm import plan
from flatarm.analysis.closed_loop_study import (
    OPEN_LOOP_SPAN_S,
    PEAK_PROBES,
    closed_loop_study,
    peak_torque,
    real_arm,
)
from flatarm.base.errors import FlatarmError
from flatarm.base.extrema import max_abs
from flatarm.control import ClosedLoopMotion, Controller, ControlSettings, settle_time
from flatarm.dynamics.closed_form import ClosedFormMotion
from flatarm.model.limits import Limits

#: The issue's torque limits (N m).
LIMITS = (0.7, 0.3)
#: The peak torque of a sampled-data motion, probed PEAK_PROBES times a sample, against 200 probes a sample: equal
#: to the smooth feed-forward's rise between probes, tau'' (h / 16)^2 / 2 (2e-7 N m on the paper arm at 1 kHz).
PEAK_ATOL_NM = 2e-7
#: Two refined maxima of one smooth torque on different probe grids: O(h^6) in value, 1e-10 of it here.
PEAK_RTOL = 1e-9


@pytest.fixture(scope="module")
def limited(paper):
    return replace(paper, limits=Limits(torque_nm=LIMITS))


@pytest.fixture(scope="module")
def study(limited):
    return closed_loop_study(limited, stiffness_errors=[-0.3, 0.3], damping_errors=[1.0], area=False)


def test_each_case_is_the_closed_loop_and_the_closed_form_on_that_arm(limited, study):
    planned = plan(limited)
    controller = Controller(planned, limited.control, limits=LIMITS)
    np.testing.assert_array_equal(study.controller.gains, controller.gains)
    for case, (k, c) in zip(study.cases, [(-0.3, 0.0), (0.3, 0.0), (0.0, 1.0)], strict=True):
        arm = planned.arm.with_spring((1 + k) * planned.arm.stiffness[0], damping=(1 + c) * planned.arm.damping[0])
        closed = ClosedLoopMotion(planned, controller, arm=arm)
        assert case.figures["settle_time_s"] == closed.settle_time()
        open_ = ClosedFormMotion(planned, arm=arm)
        assert case.open_figures["settle_time_s"] == settle_time(open_, 1e-3, t_end=planned.tf + OPEN_LOOP_SPAN_S)
        np.testing.assert_array_equal(case.open.q(np.linspace(0, 3, 7)), open_.q(np.linspace(0, 3, 7)))
    summary = study.summary()
    assert summary["varied"] == ["stiffness", "stiffness", "damping"]
    assert summary["stiffness_error"] == [-0.3, 0.3, 0.0] and summary["damping_error"] == [0.0, 0.0, 1.0]
    # the goal of issue 21 at the ends of the band, against the open loop's 26 s (the settle module's example)
    assert max(summary["settle_time_s"]) <= 0.3 and round(summary["open_loop_settle_time_s"][0], 1) == 26.3
    assert summary["within_torque_limit"] and summary["worst_settle_time_s"] == max(summary["settle_time_s"])


def test_the_peak_torque_sees_the_feedbacks_steps(study):
    """Probed per controller sample, to its end: a smooth maximum would not see the held corrections' steps."""
    motion = study.cases[0].closed
    dense = (np.arange(motion.samples)[:, None] + np.linspace(0.0, 1.0 - 1e-7, 200)) * motion.period  # to the end
    brute = np.abs(motion.motor_torque(np.minimum(dense, motion.t_end).reshape(-1))).max(axis=0)
    probed = peak_torque(motion, motion.t_end)
    np.testing.assert_allclose(probed, brute, rtol=0, atol=PEAK_ATOL_NM)
    assert np.all(probed <= np.array(LIMITS) * (1 + 1e-9))  # saturated at the limits, never beyond
    assert len(PEAK_PROBES) == 9 and PEAK_PROBES[-1] < 1.0


def test_an_open_loop_peak_is_the_continuous_one(study, limited):
    case = study.cases[0]
    np.testing.assert_allclose(case.open_figures["peak_torque_nm"], max_abs(plan(limited).torque, 0.0, 0.6),
                               rtol=PEAK_RTOL)


def test_the_scenarios_control_settings_and_limits_build_the_controller(limited):
    slow = replace(limited, control=ControlSettings(rate_hz=500.0, delay_samples=2))
    result = closed_loop_study(slow, stiffness_errors=[0.0], area=False, t_after=0.2)
    c = result.summary()["controller"]
    assert (c["rate_hz"], c["period_s"], c["delay_samples"], c["torque_limit_nm"]) == (500.0, 0.002, 2, [0.7, 0.3])
    assert result.controller.state_size == 6 + 2 * 2  # two inputs in flight


def test_the_servo_drive_is_the_outer_loop_beside_the_pd_servo_alone(limited):
    inertia = np.diag(limited.arm.mass_matrix)[:2]
    omega = 2 * np.pi * 5.0  # 5 Hz PD loops on each motor's own inertia, damping ratio 0.7 (the benchmark's)
    gains = (tuple(inertia * omega**2), tuple(1.4 * inertia * omega))
    result = closed_loop_study(limited, stiffness_errors=[-0.3], drive="servo", servo_gains=gains, area=False)
    case = result.cases[0]
    assert case.open.method == "servo-pd" and result.controller.drive.kind == "servo"
    assert case.figures["settle_time_s"] < 0.5 < case.open_figures["settle_time_s"]


def test_areas_of_the_motion_and_of_its_settling(limited):
    result = closed_loop_study(limited, stiffness_errors=[0.0], t_after=0.5)
    figures = result.cases[0].figures
    nominal = 0.1533  # the paper preset's swept area (flatarm.analysis.evaluate's example): the loop stays on plan
    assert figures["swept_area_m2"] == pytest.approx(nominal, abs=2e-4)
    assert figures["swept_area_settling_m2"] >= figures["swept_area_m2"] * (1 - 1e-4)


@pytest.mark.parametrize("kwargs, message", [
    ({"stiffness_errors": [-1.0]}, r"stiffness error = -1.0 must be finite and > -1 \(a relative error"),
    ({"damping_errors": [float("nan")]}, r"damping error = nan must be finite and >= -1"),
    ({"stiffness_errors": [], "damping_errors": []}, r"0 stiffness and damping errors given: give 1 to 201"),
    ({"drive": "closed-loop"}, r"drive = 'closed-loop' must be one of \('torque', 'servo'\)"),
    ({"drive": "servo"}, r"drive = 'servo': the outer loop needs the servo's finite PD gains"),
])
def test_bad_requests_are_refused_in_one_line(limited, kwargs, message):
    with pytest.raises(FlatarmError, match=message) as info:
        closed_loop_study(limited, **kwargs)
    assert "\n" not in str(info.value)


def test_the_real_arm_scales_every_passive_joint(paper):
    arm = real_arm(paper.arm, -0.3, 0.5)
    assert arm.stiffness == pytest.approx((0.7 * paper.arm.stiffness[0],))
    assert arm.damping == pytest.approx((1.5 * paper.arm.damping[0],))
    assert real_arm(paper.arm) is paper.arm


def test_long_work_is_refused_before_it_starts(limited):
    """201 errors of the exact arm fit the budget at 1 kHz over tf + 1 s (75 s); the same with the arm integrated
    between samples (the servo drive at its limits, 5.4 s each) would take 18 minutes: refused with what fits."""
    import time

    gains = ((0.523089,) * 2, (0.0233106,) * 2)
    started = time.perf_counter()
    with pytest.raises(FlatarmError, match=r"^30 stiffness and damping errors take about 163 s here \(5.4 s each at "
                                           r"1000 Hz over tf \+ 1 s\): at most 22 fit the 120 s budget") as info:
        closed_loop_study(limited, stiffness_errors=np.linspace(-0.3, 0.3, 30), drive="servo", servo_gains=gains)
    assert "\n" not in str(info.value) and time.perf_counter() - started < 2.0  # refused before any loop ran
