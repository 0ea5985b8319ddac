"""Minimum time: plans that touch their active limit, a shorter tf that breaks it, and the bang-bang bound."""

import json
from dataclasses import replace

import numpy as np
import pytest

from flatarm import load_scenario
from flatarm.cli import main
from flatarm.errors import FlatarmError
from flatarm.limits import Limits
from flatarm.mintime import bang_bang_bound, least_usage_plan, min_time

LIMITS = Limits(torque_nm=(0.3, 0.1))
#: A minimum-time plan's peak may sit this far below its limit (the bisection's width, 1e-4 s, in usage).
TOUCH_RTOL = 1e-3


def dense_peak(plan):
    t = np.linspace(0.0, plan.tf, 400001)
    return np.abs(plan.torque(t)).max(axis=0)


@pytest.mark.parametrize("degree", [0, 4])
def test_min_time_plans_touch_their_limit_and_a_shorter_one_breaks_it(paper, degree):
    result = min_time(paper, LIMITS, extra_terms=degree)
    usage = dense_peak(result.plan) / np.asarray(LIMITS.torque_nm)
    assert 1 - TOUCH_RTOL < usage.max() <= 1 + 1e-9  # an independent dense check of the continuous peak
    shorter = (paper.with_changes(tf=result.tf - 1e-4).plan() if degree == 0 else
               least_usage_plan(paper, result.tf - 1e-4, LIMITS, degree)[0])
    assert (dense_peak(shorter) / np.asarray(LIMITS.torque_nm)).max() > 1.0
    assert result.limiting == "torque_nm" and result.usage_below > 1.0


def test_more_free_coefficients_come_within_10_percent_of_the_bound(paper):
    fixed, free = min_time(paper, LIMITS), min_time(paper, LIMITS, extra_terms=8)
    bound = bang_bang_bound(paper.arm, paper.q_start, paper.q_end, LIMITS.torque_nm, tf_high=fixed.tf)
    assert bound < free.tf < fixed.tf
    assert free.tf / bound < 1.10 < fixed.tf / bound


def test_bang_bang_bound_of_a_nearly_rigid_arm_is_the_double_integrator_time(prototype):
    """With a stiff spring the prototype is one rigid body of inertia I1*: t = 2 sqrt(angle I1* / torque)."""
    arm = prototype.arm.with_spring(5.0)
    angle = abs(prototype.q_end[0] - prototype.q_start[0])
    rigid = 2 * np.sqrt(angle * arm.inertias[0] / 0.05)
    bound = bang_bang_bound(arm, prototype.q_start, prototype.q_end, (0.05,), intervals=200, tf_high=2 * rigid)
    assert bound == pytest.approx(rigid, rel=0.01)


def test_speed_and_passive_limits(paper):
    result = min_time(paper, Limits(speed_rad_s=(12.0,), passive_range_rad=(0.5,)))
    t = np.linspace(0, result.tf, 200001)
    speed = np.abs(result.plan.q(t, 1)).max() / 12.0
    passive = np.abs(result.plan.q(t)[:, 2]).max() / 0.5
    assert 1 - TOUCH_RTOL < max(speed, passive) <= 1 + 1e-9
    assert result.limiting == ("speed_rad_s" if speed > passive else "passive_range_rad")


def test_min_time_command_writes_a_design_that_reproduces(tmp_path, capsys):
    assert main(["min-time", "--torque-limit", "0.3,0.1", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"tf_s", "k3_nm_per_rad", "peak_torque_nm", "limiting", "bound_tf_s"} <= set(out)
    design = load_scenario(tmp_path / "design.toml")
    assert design.tf == out["tf_s"]
    assert dense_peak(design.plan()).tolist() == pytest.approx(out["peak_torque_nm"], rel=1e-9)
    rows = [line for line in (tmp_path / "drive.csv").read_text().splitlines() if not line.startswith("#")][1:]
    drive = np.array([[float(v) for v in row.split(",")] for row in rows])
    # the torque columns; their rows are for linear interpolation (10 kHz): at most 1e-6 N m off the torque
    assert np.abs(drive[:, 1:3]).max(axis=0).max() <= 0.3 + 1e-6


@pytest.mark.parametrize("argv, message", [
    (["--torque-limit", "soft"], "--torque-limit = 'soft' must be numbers"),
    (["--torque-limit", "0.3,0.1,0.2"], "torque_nm = [0.3, 0.1, 0.2] needs 1 or 2 values"),
    (["--torque-limit", "-1"], "torque_nm = [-1.0] must be finite numbers > 0"),
    ([], "minimum time needs a torque, speed or passive-range limit"),
    (["--torque-limit", "0.3", "--stiffness-range", "1e-3"], "must be LOW:HIGH"),
])
def test_bad_min_time_input(capsys, argv, message):
    assert main(["min-time", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_stiffness_free_is_no_slower_than_the_scenario_spring(paper):
    from flatarm.mintime import min_time_over_stiffness

    fixed = min_time(paper, LIMITS)
    free = min_time_over_stiffness(paper, (1e-3, 1e-2), LIMITS)
    assert free.tf <= fixed.tf + 1e-4 and 1e-3 <= free.stiffness[0] <= 1e-2


def test_unbounded_limits_are_refused(paper):
    with pytest.raises(FlatarmError, match="do not bound the motion time"):
        min_time(replace(paper, via=()), Limits(torque_nm=(1e30,)))
