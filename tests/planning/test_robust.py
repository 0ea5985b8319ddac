"""Servo drive, input shapers and robust flat plans: checked against textbook bands and independent integrations."""

from dataclasses import replace

import numpy as np
import pytest
from scipy import integrate

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.servo import ServoMotion
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.planning.robust import RobustBand, band_robust_plan, robust_plan
from flatarm.planning.shapers import impulses, residual_vibration, shaped_profile, shaper_band


@pytest.mark.parametrize("name, width", [("zv", 0.064), ("zvd", 0.287), ("ei", 0.400)])
def test_textbook_5_percent_bands_of_an_undamped_mode(name, width):
    low, high = shaper_band(name)
    assert high - low == pytest.approx(width, abs=1e-3) and low < 1 < high


def test_shapers_cancel_their_own_damped_mode():
    for name in ("zv", "zvd"):
        A, t = impulses(name, 3.0, 0.1)
        assert residual_vibration(A, t, [3.0], 0.1)[0] < 1e-12 and A.sum() == pytest.approx(1.0)


def perturbed(arm, error):
    """The arm with its stiffness off by ``error`` (relative), the damping coefficient kept."""
    return arm.with_spring(arm.stiffness[0] * (1 + error), damping=arm.damping)


def independent_servo_residual(plan, arm):
    """The passive link J q'' + c q' + k q = -J a(t), a the previous link's planned acceleration, by LSODA."""
    J, k, c = arm.link_inertias[-1], arm.stiffness[0], arm.damping[0]
    accel = lambda t: np.cumsum(plan.q(np.array([t]), 2)[0])[-2]
    sol = integrate.solve_ivp(lambda t, x: [x[1], -accel(t) - (c * x[1] + k * x[0]) / J], (0, plan.tf), [0.0, 0.0],
                              method="LSODA", rtol=1e-11, atol=1e-13)
    q, dq = sol.y[:, -1]
    s, wd = c / (2 * J), np.sqrt(k / J - (c / (2 * J)) ** 2)
    return float(np.hypot(q, (dq + s * q) / wd))


@pytest.mark.parametrize("error", [-0.1, 0.03])
def test_servo_and_torque_residuals_against_independent_integrations(paper, error):
    plan, arm = flatarm.plan(paper), perturbed(paper.arm, error)
    assert ServoMotion(plan, arm=arm).residual_amplitude == pytest.approx(independent_servo_residual(plan, arm),
                                                                        rel=1e-6)
    from flatarm.dynamics.ode import OdeMotion

    torque = ClosedFormMotion(plan, arm=arm)
    ode = OdeMotion(replace(plan, arm=arm, _cache={}), rtol=1e-12, atol=1e-14)  # the plan's torques, the real arm
    assert torque.q([plan.tf]) == pytest.approx(ode.q([plan.tf]), abs=1e-8)


def test_servo_follows_the_plan_on_the_nominal_arm(paper):
    plan = flatarm.plan(paper)
    motion = ServoMotion(plan)
    t = np.linspace(0, plan.tf, 21)
    assert np.abs(motion.q(t) - plan.q(t)).max() < 1e-9 and motion.residual_amplitude < 1e-9


@pytest.mark.parametrize("order", [1, 2])
def test_robust_plans_end_at_rest_and_flatten_the_residual(paper, order):
    plan = robust_plan(paper, order)
    swing = np.abs(plan.q(np.linspace(0, paper.tf, 2001))[:, 2]).max()
    assert np.abs(plan.q([paper.tf])[0] - paper.q_end).max() < 1e-11 * max(1.0, swing)  # the plan's own rounding
    # the nominal torque-driven arm ends at rest, to 1e-9 of the passive swing (order 2 swings ~100 rad at tf = 0.6 s)
    assert np.abs(ClosedFormMotion(plan).q([paper.tf])[0] - paper.q_end).max() < 1e-9 * max(1.0, swing)
    assert ServoMotion(plan).residual_amplitude < 1e-9
    plain = flatarm.plan(paper)
    small, double = (ServoMotion(plan, arm=perturbed(paper.arm, e)).residual_amplitude for e in (0.01, 0.02))
    plain_small = ServoMotion(plain, arm=perturbed(paper.arm, 0.01)).residual_amplitude
    assert small < 0.1 * plain_small  # insensitive: far below the plain plan's residual
    assert double / small == pytest.approx(2 ** (order + 1), rel=0.15)  # the residual grows as error^(order + 1)


def test_shaped_profile_and_its_errors():
    s = shaped_profile("zvd", omega=2 * np.pi, zeta=0.0, tf=1.5)
    t = np.linspace(0, 1.5, 7)
    assert s(t)[0] == 0 and s(t)[-1] == pytest.approx(1.0)
    with pytest.raises(FlatarmError, match=r"shaper zvd lasts 1 s .* longer than tf = 0\.6 s"):
        shaped_profile("zvd", omega=2 * np.pi, zeta=0.0, tf=0.6)
    with pytest.raises(FlatarmError, match="robustness order = 4 must be 1, 2 or 3"):
        robust_plan(None, 4)


def test_robustness_command(tmp_path, capsys):
    import json

    from flatarm.cli import main

    assert main(["robustness", "--robust", "1", "--shaper", "zv", "--stiffness-error=-0.2:0.2:9", "--json",
                 "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"stiffness_error", "residual_amplitude_rad", "residual_pct", "band_5pct", "peak_torque_nm"} <= set(out)
    plain = out["compared"]["plain"]["band_5pct"]
    assert plain[0] > -0.05 and plain[1] < 0.05  # the plain flat plan tolerates a few percent
    assert out["band_5pct"][0] < -0.15 and out["band_5pct"][1] > 0.15  # robust order 1: about +-20 %
    assert (tmp_path / "robustness.png").stat().st_size > 1000 and (tmp_path / "robustness.csv").exists()


@pytest.mark.parametrize("argv, message", [
    (["--robust", "4"], "--robust = 4 must be an order in [0, 3]"),
    (["--robust", "3"], "robustness order 3 needs a longer motion than tf = 0.6 s"),
    (["--shaper", "zvd"], "shaper zvd lasts"),
    (["--stiffness-error", "0.1"], "must be START:STOP:N"),
    (["--stiffness-error=-1.5:0.1:3"], "stiffness_error = -1.5 must be a finite relative error > -1"),
])
def test_bad_robustness_input(capsys, argv, message):
    from flatarm.cli import main

    assert main(["robustness", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_servo_drive_wherever_a_motion_is_simulated(paper, tmp_path, capsys):
    import json

    from flatarm import evaluate
    from flatarm.analysis.study import Study, run_study
    from flatarm.cli import main

    ev = evaluate(paper, motion="servo", area=False)
    assert ev.motion.method == "servo" and ev.summary()["residual_amplitude_rad"] < 1e-9
    ds = run_study(Study(paper, {"tf": (0.5, 0.6)}, outputs=("residual_amplitude_rad",), motion="servo"),
                   tmp_path / "s.nc", workers=1)
    assert (ds.status == 1).all() and float(ds.residual_amplitude_rad.max()) < 1e-9
    assert main(["simulate", "--drive", "servo", "--no-area", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["residual_amplitude_rad"] < 1e-9
    assert main(["simulate", "--drive", "servo", "--motion", "ode", "--no-area"]) == 2
    assert "--drive servo is its own motion model" in capsys.readouterr().err


def test_robustness_and_friction_from_the_scenario_file(paper, tmp_path):
    from flatarm import evaluate, load_scenario
    from flatarm.dynamics.joint_torques import joint_torque
    from flatarm.dynamics.ode import OdeMotion
    from flatarm.files.scenario_file import scenario_to_toml

    text = scenario_to_toml(paper).replace("[motion]\n", "[motion]\nrobustness = { order = 1 }\n", 1)
    text = text.replace("[spring]\n", "[spring]\ncoulomb_friction_nm = 2e-4\n", 1)
    path = tmp_path / "arm.toml"
    path.write_text(text)
    s = load_scenario(path)
    assert s.robust_order == 1 and s.torque_spec == {"coulomb_friction": {"torque_nm": 2e-4}}
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s))
    assert load_scenario(again) == s
    ev = evaluate(replace(s, robust_order=0), area=False, t_after=1.0)
    assert ev.motion.method == "ode"  # the friction in the file makes the ODE carry it
    offset = ev.summary()["final_passive_offset_rad"][0]
    dead_band = 2e-4 / s.arm.stiffness[0]
    # the tanh friction (1e-4 rad/s) as a smooth torque: stiff once the joint sticks, so LSODA (DOP853 took 3.3 s,
    # stability-bound at any rtol; the two end within 4e-11 rad of each other)
    independent = OdeMotion(flatarm.plan(replace(s, robust_order=0)), extra_torque=joint_torque(s.arm, s.torque_spec),
                            t_after=1.0, rtol=1e-11, atol=1e-13, integrator="LSODA")
    assert abs(offset) <= 1.05 * dead_band
    assert offset == pytest.approx(independent.q([s.tf + 1.0])[0, 2], abs=0.05 * dead_band)


def test_monte_carlo_over_uncertain_arms(paper, tmp_path, capsys):
    import json

    from flatarm.analysis.sensitivity import monte_carlo
    from flatarm.cli import main
    from flatarm.files.schema import UncertaintyTable

    plan = flatarm.plan(paper)
    exact = monte_carlo(paper, plan, UncertaintyTable(), 3, area=False)
    assert exact["residual_p95_rad"] < 1e-9  # no uncertainty: the nominal arm every time
    peak = np.abs(plan.torque(np.linspace(0.0, paper.tf, 20001))).max(axis=0)
    assert exact["peak_torque_p95_nm"] == pytest.approx(peak, rel=1e-6)  # and the servo delivers the plan's torques
    spread = monte_carlo(paper, plan, UncertaintyTable(stiffness_rel=0.03, seed=2), 40, area=False)
    assert 0 < spread["residual_p50_rad"] < spread["residual_p95_rad"]
    assert spread["peak_torque_p95_nm"][0] != pytest.approx(peak[0], rel=1e-4)  # another spring: other torques
    # a 3 % standard deviation: the median |error| is 0.67 sigma = 2 %, whose residual is about 0.07 rad
    assert 0.03 < spread["residual_p50_rad"] < 0.12
    f = tmp_path / "u.toml"
    f.write_text("[uncertainty]\nstiffness_rel = 0.03\nsed = 1\n")
    assert main(["robustness", "--monte-carlo", "5", "--uncertainty", str(f), "--stiffness-error=-0.1:0.1:3"]) == 2
    assert "unknown key 'sed'" in capsys.readouterr().err
    assert main(["robustness", "--monte-carlo", "5", "--stiffness-error=-0.1:0.1:3"]) == 2
    assert "--monte-carlo needs --uncertainty FILE" in capsys.readouterr().err
    f.write_text("[uncertainty]\nstiffness_rel = 0.03\n")
    assert main(["robustness", "--monte-carlo", "5", "--uncertainty", str(f), "--stiffness-error=-0.1:0.1:3",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["monte_carlo"]
    assert {"residual_p50_rad", "residual_p95_rad", "swept_area_p95_m2"} <= set(out) and len(out["residual_rad"]) == 5


#: The band LP holds each cap at the continuous peaks to ``flatarm.planning.robust.CAP_TOLERANCE`` (1e-9 relative); the
#: peaks found below (roots of the derivative) agree with the LP's own (probes and Newton) to ~1e-12.
CAP_RTOL = 1e-9 + 1e-11
#: And the caps bind: refined at the peaks, not tightened by a margin (the sampled LP of issue 19 ended the torque
#: 0.2 % over its cap, a margin for the gap between samples would have left as much under it).
CAP_BINDS = 1e-6


def continuous_peak(rows) -> float:
    """Largest ``|p|`` over v in [-1, 1] of polynomial rows (k, d) in v, at the real roots of p' and at the ends.

    The roots are the Chebyshev colleague matrix's eigenvalues (well conditioned on [-1, 1]): independent of
    the probes and Newton steps the band LP finds its peaks with.
    """
    P = np.polynomial
    peaks = []
    for row in np.atleast_2d(rows):
        roots = P.Polynomial(row).deriv().convert(kind=P.Chebyshev).roots()
        v = np.r_[roots.real[(np.abs(roots.imag) < 1e-6) & (np.abs(roots.real) <= 1.0)], -1.0, 1.0]
        peaks.append(np.abs(P.polynomial.polyval(v, row)).max())
    return float(max(peaks))


@pytest.mark.parametrize("band, drive", [
    (RobustBand(-0.075, 0.075), "servo"),  # issue 19: 0.85919 N m against a cap of 1.5 x 0.57166 = 0.85748 N m
    (RobustBand(-0.075, 0.075), "torque"),
    (RobustBand(-0.2, 0.25, swing_factor=1.2, torque_factor=2.0), "servo"),
    (RobustBand(-0.1, 0.1), "torque"),
])
def test_band_plans_hold_their_caps_on_the_continuous_motion(paper, band, drive):
    plan, _ = band_robust_plan(paper, band, drive=drive)
    plain = flatarm.plan(paper)
    # the caps are factors of the plain plan's continuous peaks, and hold at the band plan's continuous peaks
    torque_cap = band.torque_factor * continuous_peak(plain.torque_poly())
    swing_cap = band.swing_factor * continuous_peak(plain.q_poly()[2:])
    torque, swing = continuous_peak(plan.torque_poly()), continuous_peak(plan.q_poly()[2:])
    assert torque_cap * (1 - CAP_BINDS) <= torque <= torque_cap * (1 + CAP_RTOL)
    assert swing_cap * (1 - CAP_BINDS) <= swing <= swing_cap * (1 + CAP_RTOL)
    assert np.abs(plan.q([paper.tf])[0] - paper.q_end).max() < 1e-9  # still exactly at rest on the nominal arm


def test_band_robust_plan_meets_its_caps_and_its_worst_v_on_an_independent_integration(paper):
    from flatarm.analysis.sensitivity import band, sensitivity

    plan, worst = band_robust_plan(paper, RobustBand(-0.08, 0.08))
    plain = flatarm.plan(paper)
    assert np.abs(plan.q([paper.tf])[0] - paper.q_end).max() < 1e-9  # still exactly at rest on the nominal arm
    # the caps hold between the linear program's samples too
    assert continuous_peak(plan.q_poly()[2:]) <= continuous_peak(plain.q_poly()[2:]) * (1 + CAP_RTOL)
    assert continuous_peak(plan.torque_poly()) <= 1.5 * continuous_peak(plain.torque_poly()) * (1 + CAP_RTOL)
    rows = sensitivity(paper, {"band": plan, "plain": plain}, np.linspace(-0.08, 0.08, 9), drive="servo")
    v = [r["residual_pct"] for r in rows["band"]]
    assert max(v) <= worst * 1.03 + 0.05  # the polygon bounds the amplitude within 1 %, the quadrature far better
    assert max(v) >= 0.9 * worst  # and the program's value is what the arm does
    assert band(rows["band"])[1] > 1.7 * band(rows["plain"])[1]  # a wider 5 % band than the plain plan's
    with pytest.raises(FlatarmError, match=r"band = \[0.1, 0.3\] must be stiffness errors"):
        RobustBand(0.1, 0.3)


@pytest.mark.parametrize("error", [-0.45, -0.2, 0.0, 0.3, 1.0])
def test_rigid_residual_quadrature_against_the_servo_ode(paper, error):
    from flatarm.analysis.sensitivity import perturbed_arm, residual, rigid_motor
    from flatarm.planning.robust import rigid_residuals

    arm = perturbed_arm(paper.arm, stiffness_error=error)
    ode = residual(rigid_motor(paper), arm, "servo", paper)
    quadrature = rigid_residuals(paper.arm, paper.q_start, paper.q_end, paper.tf, [error])[0]
    assert quadrature == pytest.approx(ode, rel=1e-8)


def test_band_robust_plan_from_the_scenario_file_and_the_command_line(paper, tmp_path, capsys):
    import json

    from flatarm import load_scenario
    from flatarm.cli import main
    from flatarm.files.scenario_file import scenario_to_toml
    from flatarm.planning.robust import RobustBand, band_robust_plan

    band = RobustBand(-0.2, 0.25, swing_factor=1.2, torque_factor=2.0)
    text = scenario_to_toml(paper).replace(
        "[motion]\n", "[motion]\nrobustness = { band = [-0.2, 0.25], swing_factor = 1.2, torque_factor = 2.0 }\n", 1)
    path = tmp_path / "band.toml"
    path.write_text(text)
    s = load_scenario(path)
    assert s.robust_band == band and s.robust_order == 0
    expected, _ = band_robust_plan(paper, band)
    assert np.array_equal(flatarm.plan(s).theta_coef, expected.theta_coef)
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s))
    assert load_scenario(again) == s
    # the option keeps the file's caps and sets the band; the plain plan is the comparison
    assert main(["robustness", "--config", str(path), "--robust-band=-0.1:0.1", "--stiffness-error=-0.1:0.1:5",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    _plan, worst = band_robust_plan(paper, RobustBand(-0.1, 0.1, swing_factor=1.2, torque_factor=2.0))
    assert out["plan"] == "band-robust flat plan, -10% to +10%"
    assert max(out["residual_pct"]) == pytest.approx(worst, rel=0.05)
    assert max(out["compared"]["plain"]["residual_pct"]) > 2 * worst
    assert main(["simulate", "--robust-band=-0.3:0.3", "--no-area", "--json"]) == 0
    assert max(json.loads(capsys.readouterr().out)["final_joint_error_rad"]) < 1e-9


@pytest.mark.parametrize("robustness, message", [
    ("{ order = 1, band = [-0.1, 0.1] }", "give exactly one of order, band"),
    ("{ band = [0.1, 0.3] }", "band = [0.1, 0.3] must be stiffness errors [low, high] with -0.9 < low < 0 < high"),
    ("{ order = 1, torque_factor = 3.0 }", "go with band, not with order"),
    ("{ band = [-0.1, 0.1], swing_factor = 0 }", "swing_factor"),
])
def test_bad_band_robustness_in_a_file(paper, tmp_path, capsys, robustness, message):
    from flatarm.cli import main
    from flatarm.files.scenario_file import scenario_to_toml

    path = tmp_path / "bad.toml"
    path.write_text(scenario_to_toml(paper).replace("[motion]\n", f"[motion]\nrobustness = {robustness}\n", 1))
    assert main(["simulate", "--config", str(path), "--no-area"]) == 2
    err = capsys.readouterr().err
    assert message in err and "robustness" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv, message", [
    (["--robust-band", "0.3"], "--robust-band = '0.3' must be LOW:HIGH"),
    (["--robust-band=-0.3:-0.1"], "band = [-0.3, -0.1] must be stiffness errors"),
    (["--robust-band=-0.3:0.3", "--robust", "1"], "not allowed with argument"),
])
def test_bad_robust_band_option(capsys, argv, message):
    from flatarm.cli import main

    assert main(["simulate", "--no-area", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize("order", [1, 2])
def test_torque_drive_robust_plans_flatten_the_torque_driven_residual(paper, order):
    plan = robust_plan(paper, order, drive="torque")
    swing = np.abs(plan.q(np.linspace(0, paper.tf, 2001))[:, 2]).max()  # order 2 swings 86 rad at tf = 0.6 s
    assert np.abs(ClosedFormMotion(plan).q([paper.tf])[0] - paper.q_end).max() < 1e-9 * max(1.0, swing)
    # the closed form of the whole perturbed arm (motors free) is independent of the reduced oscillator behind the plan
    small, double = (ClosedFormMotion(plan, arm=perturbed(paper.arm, e)).residual_amplitude for e in (0.01, 0.02))
    plain_small = ClosedFormMotion(flatarm.plan(paper), arm=perturbed(paper.arm, 0.01)).residual_amplitude
    servo_small = ClosedFormMotion(robust_plan(paper, order), arm=perturbed(paper.arm, 0.01)).residual_amplitude
    assert small < 0.1 * plain_small and small < 0.5 * servo_small  # the drive's own plan is the flatter one
    assert double / small == pytest.approx(2 ** (order + 1), rel=0.15)


@pytest.mark.parametrize("drive", ["servo", "torque"])
def test_rigid_residuals_in_closed_form_for_both_drives(paper, drive):
    from flatarm.analysis.sensitivity import perturbed_arm, residual, rigid_motor
    from flatarm.planning.robust import rigid_residuals

    for error in (-0.3, 0.25):
        ode = residual(rigid_motor(paper), perturbed_arm(paper.arm, stiffness_error=error), drive, paper)
        assert rigid_residuals(paper.arm, paper.q_start, paper.q_end, paper.tf, [error], drive)[0] == pytest.approx(
            ode, rel=1e-8)


def test_torque_drive_band_plan_and_its_scenario_key(paper, tmp_path, capsys):
    import json

    from flatarm import load_scenario
    from flatarm.analysis.sensitivity import sensitivity
    from flatarm.cli import main
    from flatarm.files.scenario_file import scenario_to_toml
    from flatarm.planning.robust import RobustBand, band_robust_plan

    plan, worst = band_robust_plan(paper, RobustBand(-0.1, 0.1), drive="torque")
    rows = sensitivity(paper, {"band": plan}, np.linspace(-0.1, 0.1, 9), drive="torque")["band"]
    assert worst * 0.9 <= max(r["residual_pct"] for r in rows) <= worst * 1.03 + 0.05
    path = tmp_path / "t.toml"
    robustness = "[motion]\nrobustness = { order = 1, drive = 'torque' }\n"
    path.write_text(scenario_to_toml(paper).replace("[motion]\n", robustness, 1))
    s = load_scenario(path)
    assert s.robust_drive == "torque" and np.array_equal(flatarm.plan(s).theta_coef,
                                                         robust_plan(paper, 1, drive="torque").theta_coef)
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s))
    assert load_scenario(again) == s
    # --robust on a command plans for that command's --drive
    assert main(["robustness", "--drive", "torque", "--robust", "1", "--stiffness-error=-0.1:0.1:3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plan"] == "robust flat plan, order 1 (torque drive)"


def test_damping_and_inertia_errors_on_the_command_line(paper, capsys):
    import json

    from flatarm.analysis.sensitivity import perturbed_arm
    from flatarm.cli import main

    assert main(["robustness", "--stiffness-error=-0.1:0.1:3", "--damping-error=-0.5:0.5:3",
                 "--inertia-error=-0.1:0.1:3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    plan = flatarm.plan(paper)
    assert out["damping"]["damping_error"] == [-0.5, 0.0, 0.5]
    for parameter in ("damping", "inertia"):
        rows = out[parameter]
        for e, r in zip(rows[f"{parameter}_error"], rows["residual_amplitude_rad"]):
            arm = perturbed_arm(paper.arm, **{f"{parameter}_error": e})
            assert r == pytest.approx(independent_servo_residual(plan, arm), rel=1e-5, abs=1e-9)
    # the plain plan shrugs off a damping error (c is small) far more than an inertia error
    assert out["damping"]["band_5pct"] == [-0.5, 0.5] and out["inertia"]["band_5pct"][1] < 0.1
    assert main(["robustness", "--inertia-error=-1.5:0.1:3"]) == 2
    assert "inertia_error = -1.5 must be a finite relative error > -1" in capsys.readouterr().err


def test_finite_servo_gains_bracket_the_torque_drive_and_the_ideal_servo(paper):
    from flatarm.analysis.sensitivity import perturbed_arm, residual, rigid_motor
    from flatarm.dynamics.servo import PDServoMotion

    plan, arm = flatarm.plan(paper), perturbed_arm(paper.arm, stiffness_error=0.05)
    t = np.linspace(0.0, paper.tf, 31)
    nominal = PDServoMotion(plan, kp=1.0, kd=0.05)  # the feed-forward is exact on the nominal arm: no tracking error
    assert np.abs(nominal.q(t) - plan.q(t)).max() < 1e-8 and nominal.residual_amplitude < 1e-8
    loose = PDServoMotion(plan, kp=0.0, kd=0.0, arm=arm)  # no feedback: the torque-driven arm
    torque = ClosedFormMotion(plan, arm=arm)
    assert loose.q_end == pytest.approx(torque.q_end, abs=1e-8)
    assert loose.residual_amplitude == pytest.approx(torque.residual_amplitude, rel=1e-7)
    stiff = PDServoMotion(plan, kp=1000.0, kd=10.0, arm=arm)  # stiff loops: the ideal servo
    assert stiff.residual_amplitude == pytest.approx(ServoMotion(plan, arm=arm).residual_amplitude, rel=1e-4)
    rigid = rigid_motor(paper)  # a motor command: feed-forward M_aa q'' plus PD; zero gains: the torque drive's
    assert residual(rigid, arm, "servo", paper, servo_gains=(0.0, 0.0)) == pytest.approx(
        residual(rigid, arm, "torque", paper), rel=1e-7)


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--servo-gains", "1,0.05"], "--servo-gains needs --drive servo"),
    (["simulate", "--drive", "servo", "--servo-gains", "1"], "--servo-gains = '1' must be KP,KD"),
    (["robustness", "--servo-gains=-1,0.05"], "--servo-gains = '-1,0.05' must be KP,KD"),
])
def test_bad_servo_gains(capsys, argv, message):
    from flatarm.cli import main

    assert main([*argv, "--no-area"] if argv[0] == "simulate" else argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_an_order_the_motion_time_cannot_support(paper, tmp_path, capsys):
    from flatarm.cli import main
    from flatarm.files.scenario_file import scenario_to_toml
    from flatarm.planning.robust import END_TOLERANCE

    with pytest.raises(FlatarmError, match=r"order 3 needs a longer motion than tf = 0.6 s: .* order 2 fits this tf"):
        robust_plan(paper, 3)
    longer = paper.with_changes(tf=1.2)  # and a longer motion supports it, ending at rest as promised
    plan = robust_plan(longer, 3)
    assert np.abs(plan.q([1.2])[0] - longer.q_end).max() <= END_TOLERANCE
    path = tmp_path / "order3.toml"
    path.write_text(scenario_to_toml(paper).replace("[motion]\n", "[motion]\nrobustness = { order = 3 }\n", 1))
    assert main(["simulate", "--config", str(path), "--no-area"]) == 2
    err = capsys.readouterr().err
    assert "order3.toml [motion]: robustness order 3 needs a longer motion" in err and err.count("\n") == 1


def test_a_band_plan_meets_v_5_percent_over_the_goals_range_in_the_textbook_convention(paper):
    from flatarm.analysis.sensitivity import sensitivity, shaped_motor
    from flatarm.planning.robust import RobustBand, band_robust_plan

    s = paper.with_changes(tf=2 * paper.arm.natural_period)
    t = np.linspace(0.0, s.tf, 20001)
    ei = shaped_motor(s, "ei")
    cap = 2.0 * float(np.abs(ei(t, 2)).max())  # twice the EI command's peak motor acceleration
    band = (0.70 ** 2 - 1, 1.30 ** 2 - 1)  # frequency ratio 0.70-1.30
    plan, worst = band_robust_plan(s, RobustBand(*band, swing_factor=10.0, torque_factor=10.0, accel_cap=cap,
                                                 reference="step"))
    assert np.abs(plan.q([s.tf])[0] - s.q_end).max() < 1e-9
    assert continuous_peak(plan.q_poly(2)[:2]) <= cap * (1 + CAP_RTOL)  # the motors' accelerations, continuously
    errors = np.linspace(*band, 15)
    rows = sensitivity(s, {"band": plan, "ei": ei}, errors, drive="servo", reference="step")
    v = [r["residual_pct"] for r in rows["band"]]
    assert max(v) <= 5.0 and max(v) == pytest.approx(worst, rel=0.05)  # the ODE agrees with the program
    assert max(r["residual_pct"] for r in rows["ei"]) > 5.0  # which EI, at half the acceleration, does not reach


def test_robustness_against_the_step(paper, capsys):
    import json

    from flatarm.cli import main
    from flatarm.planning.robust import reference_residuals

    assert main(["robustness", "--reference", "step", "--stiffness-error=-0.2:0.2:3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    step = reference_residuals(paper, out["stiffness_error"], "step")
    assert out["reference"] == "step"
    assert out["residual_pct"] == pytest.approx(list(100 * np.asarray(out["residual_amplitude_rad"]) / step), rel=1e-9)


def test_the_servo_drives_torques_are_the_real_arms_inverse_dynamics(paper):
    from flatarm.analysis.sensitivity import perturbed_arm
    from flatarm.dynamics.ode import OdeMotion

    plan, arm = flatarm.plan(paper), perturbed_arm(paper.arm, stiffness_error=0.1)
    servo = ServoMotion(plan, arm=arm)
    t = np.linspace(0.0, paper.tf, 401)
    assert np.abs(ServoMotion(plan).motor_torque(t) - plan.torque(t)).max() < 1e-9  # the nominal arm: the plan's
    # those torques applied open loop to the perturbed arm reproduce the servo's motion
    def beyond_plan(tt, q, dq):  # the servo's torques less the plan's, which the ODE motion applies itself
        if tt > plan.tf:
            return np.zeros(3)
        return np.r_[servo.motor_torque([tt])[0] - plan.torque([tt])[0], 0.0]

    ode = OdeMotion(replace(plan, arm=arm, _cache={}), rtol=1e-11, atol=1e-13, extra_torque=beyond_plan)
    assert ode.q([paper.tf])[0] == pytest.approx(servo.q_end, abs=1e-7)


@pytest.mark.parametrize("drive, reference", [("servo", "rigid"), ("torque", "rigid"), ("servo", "step")])
def test_the_closed_form_v_curve_is_the_integrated_one(paper, drive, reference):
    from flatarm.analysis.sensitivity import sensitivity
    from flatarm.planning.robust import residual_curve

    errors = np.array([-0.3, -0.05, 0.0, 0.1, 0.4])
    for plan in (flatarm.plan(paper), robust_plan(paper, 1, drive=drive)):
        ode = [r["residual_pct"] for r in sensitivity(paper, {"p": plan}, errors, drive=drive,
                                                      reference=reference)["p"]]
        assert residual_curve(plan, errors, drive=drive, reference=reference) == pytest.approx(ode, rel=1e-6,
                                                                                                abs=1e-6)


@pytest.mark.parametrize("drive", ["servo", "torque"])
def test_the_rows_at_every_node_in_one_call_are_the_rows_one_time_at_a_time(paper, drive):
    """drive_rows and swing_cost ask the planner for every node at once: the rows it gives one time at a time."""
    from flatarm.planning.plans import flat_planner
    from flatarm.planning.robust import _nodes, drive_rows, swing_cost

    arm, n = paper.arm, paper.arm.n_links
    planner = flat_planner(arm, paper.q_start, paper.q_end, paper.tf, free=(7, 2))
    t, w = _nodes(paper.tf)

    def one(row, index, *order):  # the planner's row and constant one node at a time, stacked
        pairs = [row(index, float(ti), *order) for ti in t]
        return np.array([r for r, _ in pairs]), np.array([c for _, c in pairs])

    R, const = one(planner.link_row, n - 2, 2)
    if drive == "torque":
        J_h, k, c = arm.link_inertias[-2], arm.stiffness[0], arm.damping[0]
        for order, coef in ((0, k), (1, c)):
            pr, pc = one(planner.joint_row, n - 1, order)
            R, const = R - coef / J_h * pr, const - coef / J_h * pc
    assert all(np.array_equal(a, b) for a, b in zip(drive_rows(planner, arm, t, drive), (R, const)))
    Q, q_const = one(planner.joint_row, n - 1)
    assert all(np.array_equal(a, b) for a, b in zip(swing_cost(planner, arm), ((Q.T * w) @ Q, (Q.T * w) @ q_const)))
