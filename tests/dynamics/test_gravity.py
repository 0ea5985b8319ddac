"""A vertical plane: the general Lagrangian chain against the paper's model, gravity-compensated flat plans."""

import tomllib
from dataclasses import replace

import numpy as np
import pytest

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.gravity import compensated_torque, gravity_torque, joint_space_model, simulate_lagrangian
from flatarm.files.scenario_file import preset_path
from flatarm.model.arm import Arm, LinkMass, required_counterbalance_masses
from flatarm.planning.plans import plan_motion


def test_mass_conditions_make_the_general_model_the_papers(balanced):
    links, arm = balanced
    q = np.random.default_rng(0).uniform(-3, 3, (20, 3))
    M, _S, G = joint_space_model(links, q, 9.81)
    assert np.abs(M - arm.mass_matrix).max() <= 1e-12 * np.abs(arm.mass_matrix).max()  # constant, eq. (1)
    assert np.abs(G[:, 1:]).max() <= 1e-15  # gravity loads the first joint only
    first_moment = sum(x.mass * x.cog_distance - x.counterbalance_mass * x.counterbalance_distance for x in links[:1]) \
        + sum(x.mass + x.counterbalance_mass for x in links[1:]) * links[0].length
    assert G[:, 0] == pytest.approx(9.81 * first_moment * np.cos(q[:, 0]), rel=1e-12)


def test_compensated_flat_plan_moves_the_vertical_arm_exactly_as_planned(balanced, paper):
    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    x = simulate_lagrangian(plan, links)
    assert np.abs(x[:3] - np.asarray(paper.q_end)).max() < 1e-8  # the bound; measured 8e-12
    assert np.abs(x[3:]).max() < 1e-8
    t = 0.37
    mid = simulate_lagrangian(plan, links, t_end=t)
    assert mid[:3] == pytest.approx(plan.q([t])[0], abs=1e-8)
    # the same torques without gravity's: far off
    plain = simulate_lagrangian(plan, links, torque=lambda tt: plan.torque(np.clip(np.atleast_1d(tt), 0, plan.tf)))
    assert np.abs(plain[:3] - np.asarray(paper.q_end)).max() > 1.0


def test_a_centre_of_mass_offset_leaves_a_residual_that_grows_with_it(balanced, paper):
    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    errors = []
    for offset in (2.5e-4, 5e-4, 1e-3):
        off = links[:2] + [replace(links[2], cog_distance=links[2].cog_distance + offset)]
        errors.append(abs(simulate_lagrangian(plan, off)[2]))
    assert errors[0] > 1e-4  # measured 0.037 rad at 1 mm
    assert errors[1] / errors[0] == pytest.approx(2.0, rel=0.15)
    assert errors[2] / errors[1] == pytest.approx(2.0, rel=0.15)
    with pytest.raises(FlatarmError, match="links: 2 given for an arm of 3 links"):
        simulate_lagrangian(plan, links[:2])


def _vertical_toml(links, tmp_path, name="vertical.toml", extra=""):
    """A scenario file of ``links`` in a vertical plane, the paper's move."""
    import math

    rows = "".join(f"[[arm.links]]\nmass_kg = {x.mass!r}\ncounterbalance_mass_kg = {x.counterbalance_mass!r}\n"
                   f"inertia_cog_kg_m2 = {x.inertia_cog!r}\nlength_m = {x.length!r}\n"
                   f"cog_distance_m = {x.cog_distance!r}\n"
                   f"counterbalance_distance_m = {x.counterbalance_distance!r}\n" for x in links)
    path = tmp_path / name
    path.write_text(f"name = 'vertical'\n[arm]\n{extra}{rows}[spring]\nstiffness_nm_per_rad = 2.6e-3\n"
                    f"damping_ratio = 0.03\n[motion]\ntf_s = 0.6\nstart_rad = [0.0, {-math.pi / 3!r}, 0.0]\n"
                    f"end_rad = [{math.pi!r}, {math.pi / 4!r}, 0.0]\n[environment]\nplane = 'vertical'\n")
    return path


def test_vertical_plane_from_the_scenario_file_and_in_simulate_json(balanced, tmp_path, capsys):
    import json

    from flatarm.cli import main
    from flatarm.files.scenario_file import load_scenario, scenario_to_toml

    links, _ = balanced
    path = _vertical_toml(links, tmp_path)
    s = load_scenario(path)
    assert s.gravity_m_s2 == pytest.approx(9.80665) and s.arm.links == tuple(links)
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s))
    assert load_scenario(again) == s and load_scenario(again).gravity_m_s2 == s.gravity_m_s2
    assert main(["simulate", "--config", str(path), "--json", "--no-area"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vertical_final_joint_error_rad"] < 1e-8
    # the motor torques reported are the ones the vertical arm needs: the plan's plus gravity's, on a fine raster
    t = np.linspace(0.0, s.tf, 200_001)
    needed = np.abs(compensated_torque(flatarm.plan(s), links, s.gravity_m_s2)(t)).max(axis=0)
    assert out["peak_torque_nm"] == pytest.approx(needed.tolist(), rel=1e-8)  # raster step 3e-6 s: 1e-10 off a peak
    # gravity loads the first motor
    assert out["peak_torque_nm"][0] > 1.3 * np.abs(flatarm.plan(s).torque(t)[:, 0]).max()
    assert "gravity_peak_torque_nm" not in out  # one set of keys for the motor torques
    # Table 1 as printed breaks the mass conditions: gravity then moves the passive joint, a residual is reported
    doc = tomllib.loads(preset_path("paper-table1").read_text())
    printed = [LinkMass(x["mass_kg"], x["counterbalance_mass_kg"], x["inertia_cog_kg_m2"], x["length_m"],
                        x["cog_distance_m"], x["counterbalance_distance_m"]) for x in doc["arm"]["links"]]
    bad = _vertical_toml(printed, tmp_path, "printed.toml", extra="enforce_mass_conditions = false\n")
    assert main(["simulate", "--config", str(bad), "--json", "--no-area"]) == 0
    assert json.loads(capsys.readouterr().out)["vertical_final_joint_error_rad"] > 1e-3


def test_a_vertical_plane_needs_the_links_masses(paper, tmp_path, capsys):
    from flatarm.cli import main
    from flatarm.files.scenario_file import scenario_to_toml

    path = tmp_path / "inertias.toml"
    path.write_text(scenario_to_toml(paper) + "\n[environment]\nplane = 'vertical'\n")
    assert main(["simulate", "--config", str(path), "--no-area"]) == 2
    err = capsys.readouterr().err
    assert "[environment]: plane = 'vertical' needs the links' masses" in err and err.count("\n") == 1
    path.write_text(scenario_to_toml(paper) + "\n[environment]\nplane = 'slanted'\n")
    assert main(["simulate", "--config", str(path), "--no-area"]) == 2
    assert "plane" in capsys.readouterr().err


def _offset(links, metres=1e-3):
    """The links with the passive link's centre of mass ``metres`` beyond its joint's counterbalanced point."""
    return links[:2] + [replace(links[2], cog_distance=links[2].cog_distance + metres)]


@pytest.mark.parametrize("drive", ["torque", "servo"])
def test_vertical_motion_is_the_plan_under_the_mass_conditions(balanced, paper, drive):
    from flatarm.analysis.evaluate import motion_swept_area
    from flatarm.dynamics.gravity import VerticalMotion
    from flatarm.dynamics.simulation import ClosedFormMotion

    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    motion = VerticalMotion(plan, links, drive=drive, t_after=0.3)
    t = np.linspace(0.0, paper.tf + 0.3, 701)
    assert np.abs(motion.q(t) - ClosedFormMotion(plan).q(np.minimum(t, paper.tf))).max() < 1e-8
    assert motion.residual_amplitude < 1e-8 and motion.rest_offset == pytest.approx([0.0], abs=1e-15)
    vertical, plain = motion_swept_area(arm, motion), motion_swept_area(arm, ClosedFormMotion(plan))
    assert vertical.area == pytest.approx(plain.area, rel=vertical.rel_error + plain.rel_error)


def test_servo_in_a_vertical_plane_inverse_then_forward_dynamics_agree(balanced, paper):
    from flatarm.dynamics.gravity import VerticalMotion

    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    off = _offset(links)
    servo = VerticalMotion(plan, off, drive="servo")
    assert servo.q_end[:2] == pytest.approx(paper.q_end[:2], abs=1e-12)  # the motors are on the plan
    assert abs(servo.q_end[2]) > 1e-3  # and the passive joint is not
    # the torques the servo takes, applied open loop to the torque-driven general model, make the same motion
    x = simulate_lagrangian(plan, off, torque=lambda t: servo.motor_torque(np.minimum(np.atleast_1d(t), plan.tf)))
    assert x[:3] == pytest.approx(servo.q_end, abs=1e-8) and x[3:] == pytest.approx(servo.dq_end, abs=1e-7)
    torque = VerticalMotion(plan, off, drive="torque")
    assert torque.q_end == pytest.approx(simulate_lagrangian(plan, off)[:3], abs=1e-9)


def test_the_rest_offset_is_where_a_damped_servo_arm_settles(balanced, paper):
    from flatarm.dynamics.gravity import VerticalMotion

    links, _ = balanced
    off = _offset(links)
    arm = Arm.from_links(off, 2.6e-3, damping_ratio=0.5, enforce_mass_conditions=False)
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    motion = VerticalMotion(plan, off, drive="servo", t_after=12.0)
    rest = motion.rest_offset
    assert abs(rest[0]) > 1e-3
    assert motion.q([paper.tf + 12.0])[0, 2] == pytest.approx(rest[0], abs=1e-6)


def test_a_vertical_arm_off_its_mass_conditions_is_evaluated_on_its_own_motion(balanced, tmp_path, capsys):
    import json

    from flatarm import evaluate, load_scenario
    from flatarm.analysis.evaluate import motion_swept_area
    from flatarm.analysis.study import Study, run_study
    from flatarm.cli import main
    from flatarm.dynamics.simulation import ClosedFormMotion

    links, _ = balanced
    path = _vertical_toml(_offset(links), tmp_path, extra="enforce_mass_conditions = false\n")
    s = load_scenario(path)
    ev = evaluate(s, equivalent=False)
    summary = ev.summary()
    assert ev.motion.method == "vertical-torque"
    assert summary["final_joint_error_rad"] == pytest.approx((ev.motion.q_end - s.q_end).tolist(), abs=1e-12)
    assert np.abs(summary["final_joint_error_rad"]).max() == pytest.approx(summary["vertical_final_joint_error_rad"])
    assert summary["final_passive_offset_rad"] == pytest.approx(ev.motion.rest_offset.tolist())
    planned = motion_swept_area(s.arm, ClosedFormMotion(flatarm.plan(s))).area
    assert abs(summary["swept_area_m2"] - planned) > 10 * summary["swept_area_rel_error"] * planned
    ds = run_study(Study(s, {"tf": (0.6, 0.8)}, outputs=("final_joint_error_rad",)), tmp_path / "v.nc", workers=1)
    assert (ds.status == 1).all() and float(abs(ds.final_joint_error_rad).max()) > 1e-3
    assert main(["simulate", "--config", str(path), "--drive", "servo", "--json", "--no-area"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["final_joint_error_rad"][0]) < 1e-12 and abs(out["final_joint_error_rad"][2]) > 1e-3


def test_robustness_refuses_a_vertical_arm_off_its_mass_conditions(balanced, tmp_path, capsys):
    from flatarm.cli import main

    links, _ = balanced
    path = _vertical_toml(_offset(links), tmp_path, extra="enforce_mass_conditions = false\n")
    assert main(["robustness", "--config", str(path), "--stiffness-error=-0.1:0.1:3"]) == 2
    err = capsys.readouterr().err
    assert "robustness in a vertical plane needs the mass conditions" in err and "link(s) 3" in err
    balanced_path = _vertical_toml(links, tmp_path, "balanced.toml")
    assert main(["robustness", "--config", str(balanced_path), "--stiffness-error=-0.1:0.1:3", "--json"]) == 0


def test_drive_vertical_limits_are_checked_on_the_torques_with_gravity(balanced, tmp_path, capsys):
    """The issue's probe: a 0.6 N m limit reported as met while the arm needs 0.80 N m with gravity."""
    import json

    from flatarm.cli import main

    links, _ = balanced
    path = _vertical_toml(links, tmp_path)
    path.write_text(path.read_text() + "[limits]\ntorque_nm = [0.6, 0.5]\n")
    assert main(["simulate", "--config", str(path), "--json", "--no-area"]) == 0
    out = json.loads(capsys.readouterr().out)
    plan = flatarm.plan(load_scenario_from(path))
    t = np.linspace(0.0, plan.tf, 200_001)
    needed = np.abs(compensated_torque(plan, links, 9.80665)(t)).max(axis=0)
    assert needed[0] > 0.6 > np.abs(plan.torque(t)[:, 0]).max()  # only gravity breaks the limit
    assert out["limits_ok"] is False and "torque_nm" in out["limiting"]
    assert out["peak_torque_nm"][0] == pytest.approx(needed[0], rel=1e-8)


def load_scenario_from(path):
    from flatarm.files.scenario_file import load_scenario

    return load_scenario(path)


@pytest.mark.parametrize("where", ["api", "cli", "robustness"])
def test_drive_servo_gains_in_a_vertical_plane_are_refused_in_one_line(balanced, tmp_path, capsys, where):
    """Finite gains are a horizontal model; a vertical arm used to drop them silently (identical results)."""
    from flatarm.cli import main
    from flatarm.dynamics.models import make_motion

    links, _ = balanced
    path = _vertical_toml(links, tmp_path)
    if where == "api":
        with pytest.raises(FlatarmError, match=r"servo gains = \(10.0, 1.0\) with gravity_m_s2 = 9.8"):
            make_motion(flatarm.plan(load_scenario_from(path)), "servo", gravity_m_s2=9.81, servo_gains=(10.0, 1.0))
        return
    command = "simulate" if where == "cli" else "robustness"
    argv = [command, "--config", str(path), "--drive", "servo", "--servo-gains", "10,1"]
    assert main(argv + (["--no-area"] if where == "cli" else [])) == 2
    err = capsys.readouterr().err
    assert "servo gains = (10.0, 1.0) with gravity_m_s2 = 9.80665" in err and err.count("\n") == 1


# ---------------------------------------------------------------------------
# issue 19: gravity only where it acts, and only as much as the motion can be resolved under

#: End error of the vertical arm's independent check at 10 g, the top of GRAVITY_RANGE: the bound at 1 g above
#: (measured 4e-9 rad at 10 g; 8e-7 rad at 20 g and 2e-3 rad at 50 g, which is why the range stops at 10 g).
EDGE_GRAVITY_END_ERROR_RAD = 1e-8


def test_duration_gravity_is_bounded_to_where_the_compensated_motion_is_resolved(balanced, tmp_path, capsys):
    import json

    from flatarm.cli import main
    from flatarm.model.parameters import GRAVITY_RANGE

    links, _ = balanced
    path = _vertical_toml(links, tmp_path)
    vertical = path.read_text()
    path.write_text(vertical + f"gravity_m_s2 = {GRAVITY_RANGE[1]!r}\n")
    assert main(["simulate", "--config", str(path), "--json", "--no-area"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["gravity_m_s2"] == GRAVITY_RANGE[1] == pytest.approx(10 * 9.80665, rel=1e-15)
    assert out["vertical_final_joint_error_rad"] < EDGE_GRAVITY_END_ERROR_RAD
    for g in (100.0, 1e6):  # 1e6 m/s^2 integrated for minutes
        path.write_text(vertical + f"gravity_m_s2 = {g!r}\n")
        assert main(["simulate", "--config", str(path), "--json", "--no-area"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert f"{path} [environment]: gravity_m_s2 = {g!r} must be in (0, 98.0665] m/s² (up to 10 g" in err


def test_gravity_in_a_horizontal_plane_is_refused(paper, tmp_path, capsys):
    from flatarm.cli import main
    from flatarm.files.scenario_file import scenario_to_toml

    path = tmp_path / "flat.toml"
    for table in ("[environment]\ngravity_m_s2 = 9.81\n", "[environment]\nplane = 'horizontal'\ngravity_m_s2 = 9.81\n"):
        path.write_text(scenario_to_toml(paper) + "\n" + table)
        assert main(["simulate", "--config", str(path), "--no-area", "--json"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert (f"{path} [environment]: gravity_m_s2 = 9.81 does nothing in plane = 'horizontal' (gravity is normal to "
                "it): remove it, or set plane = 'vertical'") in err
    path.write_text(scenario_to_toml(paper) + "\n[environment]\nplane = 'horizontal'\n")
    assert main(["simulate", "--config", str(path), "--no-area", "--json"]) == 0


def test_duration_friction_on_a_balanced_vertical_arm_is_exact_for_any_time(balanced, paper):
    """The smoothed friction took 127 s for 1 s after the motion; the stick-slip integration takes any span.

    Under the mass conditions link 1's equation holds no friction and gravity is compensated along the plan, so
    the vertical arm moves exactly as the horizontal one with the same friction (to the integrations' tolerance).
    """
    import time

    from flatarm.dynamics.gravity import VerticalMotion
    from flatarm.dynamics.ode import OdeMotion

    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    friction = {"coulomb_friction": {"torque_nm": 2e-4}}
    start = time.perf_counter()
    vertical = VerticalMotion(plan, links, joint_torques=friction, t_after=30.0)
    assert time.perf_counter() - start < 30.0  # a bound against the minutes of the smoothed model, not a timing
    flat = OdeMotion(plan, joint_torques=friction, t_after=30.0)
    t = np.linspace(0.0, plan.tf + 30.0, 3001)
    assert np.abs(vertical.q(t) - flat.q(t)).max() < 1e-7
    assert vertical.dq([plan.tf + 30.0])[0, 2] == 0.0  # stuck in its dead band by then
    with pytest.raises(FlatarmError, match="not for the servo drive"):
        VerticalMotion(plan, links, drive="servo", joint_torques=friction)
    with pytest.raises(FlatarmError, match=r"link\(s\) 3 break the mass conditions"):
        VerticalMotion(plan, _offset(links), joint_torques=friction)
    heavier = links[:2] + [replace(links[2], mass=1.5 * links[2].mass, counterbalance_mass=1.5 * links[2].mass)]
    need = required_counterbalance_masses(heavier)  # balanced again: the mass conditions hold, the inertias differ
    heavier = [x if i == 0 else replace(x, counterbalance_mass=float(need[i])) for i, x in enumerate(heavier)]
    with pytest.raises(FlatarmError, match="not for links other than the plan's arm's"):  # balanced, but not the plan's
        VerticalMotion(plan, heavier, joint_torques=friction)


@pytest.mark.parametrize("g", [0.0, -9.81, 1e6, float("nan")])
def test_duration_the_api_bounds_gravity_as_the_file_does(balanced, paper, g):
    from flatarm.dynamics.models import make_motion

    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    from flatarm.dynamics.gravity import VerticalMotion

    with pytest.raises(FlatarmError, match=r"g = .* must be in \(0, 98.0665\] m/s²"):
        VerticalMotion(plan, links, g=g)
    if g:  # 0 is the horizontal plane for make_motion
        with pytest.raises(FlatarmError, match=r"must be in \(0, 98.0665\] m/s²"):
            make_motion(plan, gravity_m_s2=g)


def test_gravity_torque_is_the_models_own_bit_for_bit(balanced):
    """gravity_torque forms joint_space_model's gravity part alone (without the mass matrix), the same values."""
    links, _ = balanced
    q = np.random.default_rng(1).uniform(-3, 3, (50, 3))
    for chain in (links, _offset(links)):
        assert np.array_equal(gravity_torque(chain, q, 9.81), joint_space_model(chain, q, 9.81)[2])
