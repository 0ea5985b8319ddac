"""Robustness studies: their work bounded (errors counted against a time budget), the PD servo at stiff gains."""

import json

import numpy as np
import pytest

import flatarm
from flatarm.analysis.sensitivity import RESIDUAL_SECONDS, STUDY_BUDGET_S, error_budget, rigid_motor, sensitivity
from flatarm.base.errors import FlatarmError
from flatarm.cli import main
from flatarm.dynamics.servo import PDServoMotion, PolynomialMotor
from flatarm.planning.plans import rest_to_rest_polynomial

#: The PD loop's tracking error at kp = 1e6 N m/rad is ~1e-8 of the swing: V within 1e-6 (relative) of the ideal
#: servo's, far below the 1e-4 at kp = 1e3.
STIFF_V_RTOL = 1e-6
#: Two evaluations of one degree-5 polynomial (in u and in v): equal to rounding.
POLY_ATOL = 1e-12


def refusal(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1  # one line
    return err


def test_duration_the_number_of_errors_is_bounded_by_the_time_they_take(paper, capsys):
    # the plain plan and the rigid reference, each one integration of the servo-driven arm per error
    limit, each = error_budget(paper, {"plain": flatarm.plan(paper)})
    assert each == pytest.approx(2 * RESIDUAL_SECONDS["integrated"]) and limit == int(STUDY_BUDGET_S // each) == 200
    err = refusal(capsys, ["robustness", "--stiffness-error=-0.3:0.3:2000"])
    assert f"--stiffness-error = '-0.3:0.3:2000': N = 2000 must be in [1, {limit}]" in err
    assert f"{STUDY_BUDGET_S:g} s budget" in err
    # refused before the values are made (this many would not fit in memory)
    assert f"N = 1000000000000 must be in [1, {limit}]" in refusal(
        capsys, ["robustness", "--stiffness-error=-0.3:0.3:1000000000000"])
    # the damping errors share the budget with the stiffness errors
    err = refusal(capsys, ["robustness", "--stiffness-error=-0.3:0.3:150", "--damping-error=-0.3:0.3:51"])
    assert "--damping-error = '-0.3:0.3:51': N = 51 must be in [1, 50]" in err and "15 s of it left" in err
    # a PD servo solves plans and the rigid reference in closed form: far more errors fit
    assert error_budget(paper, {"plain": flatarm.plan(paper)}, servo_gains=(1e6, 1e3))[0] == int(
        STUDY_BUDGET_S // (2 * RESIDUAL_SECONDS["closed form"]))


def test_duration_stiff_servo_gains_run_in_closed_form_and_give_the_ideal_servos_v(paper, capsys):
    """``--servo-gains 1e6,1e3`` integrated each perturbed arm for 40 s; both commands are polynomials: exact."""
    plan, rigid = flatarm.plan(paper), rigid_motor(paper)
    assert PDServoMotion(plan, kp=1e6, kd=1e3).solver == "closed-form"
    assert PDServoMotion(arm=paper.arm, motor=rigid, tf=paper.tf, q_start=paper.q_start, kp=1e6,
                         kd=1e3).solver == "closed-form"
    assert main(["robustness", "--servo-gains", "1e6,1e3", "--stiffness-error=-0.3:0.3:7", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    errors = out["stiffness_error"]
    ideal = [r["residual_pct"] for r in sensitivity(paper, {"p": plan}, errors, drive="servo")["p"]]
    nonzero = np.abs(errors) > 0  # V = 0 on the nominal arm, to rounding
    assert np.asarray(out["residual_pct"])[nonzero] == pytest.approx(np.asarray(ideal)[nonzero], rel=STIFF_V_RTOL)


def test_the_rigid_reference_is_the_degree_5_profile_as_a_polynomial_in_v(paper):
    rigid = rigid_motor(paper)
    assert isinstance(rigid, PolynomialMotor)
    t = np.linspace(-0.1, paper.tf + 0.1, 97)
    u = np.clip(t / paper.tf, 0.0, 1.0)
    q0, q1 = np.asarray(paper.q_start[:2]), np.asarray(paper.q_end[:2])
    coef = rest_to_rest_polynomial(2)  # eq. (22) in u = t / tf
    for order in range(3):
        s = np.polynomial.polynomial.polyval(u, np.polynomial.polynomial.polyder(coef, order)) / paper.tf ** order
        expected = (q0 if order == 0 else 0.0) + s[:, None] * (q1 - q0)
        assert np.abs(rigid(t, order) - expected).max() <= POLY_ATOL * 10 ** (2 * order)  # rad/s^order


def test_duration_monte_carlo_arms_are_bounded_by_what_the_errors_leave(paper, tmp_path, capsys):
    from flatarm.analysis.sensitivity import AREA_SECONDS, check_samples

    table = tmp_path / "u.toml"
    table.write_text("[uncertainty]\nstiffness_rel = 0.03\n")
    left = STUDY_BUDGET_S - 25 * 2 * RESIDUAL_SECONDS["integrated"]  # the default 25 errors, plan and reference
    limit = int(left // (RESIDUAL_SECONDS["integrated"] + AREA_SECONDS))  # one servo-driven arm and its area each
    err = refusal(capsys, ["robustness", "--monte-carlo", "100000", "--uncertainty", str(table)])
    assert f"--monte-carlo = 100000 must be an integer in [1, {limit}]" in err and f"{left:.0f} s" in err
    check_samples(limit, budget_s=left)  # the edge is allowed
    torque = int(STUDY_BUDGET_S // (RESIDUAL_SECONDS["closed form"] + AREA_SECONDS))  # closed form, area: 0.08 s
    check_samples(torque, drive="torque")
    with pytest.raises(FlatarmError, match=rf"--monte-carlo = {torque + 1} must be an integer in \[1, {torque}\]"):
        check_samples(torque + 1, drive="torque")


#: Samples of the dense grid that checks the refined maxima: its maximum is below the continuous one by at most
#: h^2/8 max|f''| (h = tf / 200000), about 1e-10 of the peaks here.
DENSE_SAMPLES = 200_001
DENSE_RTOL = 1e-8


def test_the_summary_holds_the_plans_continuous_peaks_and_every_commands_band(paper, capsys):
    """``flatarm robustness`` computed the peak torque and the passive swing itself; now the summary function does,
    and the command prints it."""
    from flatarm.analysis.sensitivity import band, residual_curves, sensitivity_summary

    plan = flatarm.plan(paper)
    errors = [-0.1, 0.0, 0.1]
    rows = sensitivity(paper, {"plain": plan}, errors, drive="servo")
    damping = sensitivity(paper, {"plain": plan}, [-0.2, 0.2], drive="servo", parameter="damping")["plain"]
    summary = sensitivity_summary(rows, "plain", plan, drive="servo", others={"damping": damping})
    t = np.linspace(0.0, plan.tf, DENSE_SAMPLES)
    dense_torque = np.abs(plan.torque(t)).max(axis=0)
    dense_swing = np.abs(plan.q(t)[:, 2]).max()
    assert np.all(dense_torque <= np.array(summary["peak_torque_nm"]) * (1 + 1e-14))
    assert summary["peak_torque_nm"] == pytest.approx(dense_torque, rel=DENSE_RTOL)
    assert dense_swing <= summary["max_passive_rad"] * (1 + 1e-14)
    assert summary["max_passive_rad"] == pytest.approx(dense_swing, rel=DENSE_RTOL)
    assert summary["stiffness_error"] == errors and summary["band_5pct"] == band(rows["plain"])
    assert summary["damping"]["damping_error"] == [-0.2, 0.2] and summary["compared"] == {}
    assert residual_curves(rows) == {"plain": summary["residual_pct"]}
    assert main(["robustness", "--stiffness-error=-0.1:0.1:3", "--damping-error=-0.2:0.2:2", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(json.dumps(summary))


@pytest.mark.parametrize("study", ["sensitivity", "monte_carlo"])
def test_the_closed_loop_is_refused_where_its_study_is(paper, study):
    """Issue 21: the open-loop studies take a drive; ``'closed-loop'`` is refused in one line that says where the
    closed loop's errors are studied (the Monte Carlo used to run the torque drive's closed form for it)."""
    from flatarm.analysis.sensitivity import monte_carlo
    from flatarm.files.schema import UncertaintyTable
    from flatarm.planning import plan

    planned = plan(paper)
    run = {"sensitivity": lambda: sensitivity(paper, {"plain": planned}, [0.0], drive="closed-loop"),
           "monte_carlo": lambda: monte_carlo(paper, planned, UncertaintyTable(stiffness_rel=0.1), 2,
                                              drive="closed-loop", area=False)}[study]
    message = r"drive = 'closed-loop' must be one of \('servo', 'torque'\): the open loop's drives; the closed loop " \
              r"over arm errors is flatarm control"
    with pytest.raises(FlatarmError, match=message) as info:
        run()
    assert "\n" not in str(info.value)
