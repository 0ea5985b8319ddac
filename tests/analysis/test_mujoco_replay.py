"""MuJoCo, driven by flatarm's torques at every RK4 stage on the exported MJCF, follows flatarm's closed form."""

import json
from dataclasses import replace

import numpy as np
import pytest

import flatarm
from flatarm import load_preset
from flatarm.analysis import mujoco_replay
from flatarm.analysis.mujoco_replay import replay
from flatarm.base.errors import FlatarmError
from flatarm.cli import main
from flatarm.dynamics.gravity import STANDARD_GRAVITY
from flatarm.files.scenario_file import Scenario
from flatarm.model.arm import Arm
from flatarm.model.limits import Limits

mujoco = pytest.importorskip("mujoco")

#: The issue's goal for the replay of a plan: MuJoCo's joint angles within 1e-9 rad of the closed form.
REPLAY_RAD = 1e-9
#: Coulomb friction's rest angle: MuJoCo's hardest frictionloss (time constant two steps, impedance 0.9999,
#: noslip) ends within 1e-3 of the dead band of the exact stick-slip rest angle (measured 8e-4 on the prototype;
#: MuJoCo's default soft constraint is 0.2 off and creeps).
FRICTION_REST_SHARE = 2e-3
#: A stuck joint under noslip does not creep: its velocity at the end is zero to rounding (rad/s).
STUCK_RAD_S = 1e-12


def four_link():
    """A 4-link arm with 2 passive joints and its move (tests/planning/test_plans.py's)."""
    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], damping_ratio=0.05, lengths=[0.1] * 4,
                            name="four-link")
    return Scenario("four-link", "", arm, (0.0, 0.2, 0.0, 0.0), (1.0, -0.5, 0.0, 0.0), 0.8, damping_ratio=0.05,
                    smoothness=(7, 2))


def test_paper_arm_replays_within_1e_9():
    result = replay(load_preset("paper"), t_after=1.0)
    assert result.max_joint_difference_rad <= REPLAY_RAD
    s = result.summary()
    assert s["reference"] == "closed-form" and s["mujoco_integrator"] == "RK4"
    assert s["t_end_s"] == pytest.approx(1.6, abs=s["mujoco_timestep_s"])
    assert s["mujoco_steps"] * s["mujoco_timestep_s"] == pytest.approx(s["t_end_s"], rel=1e-12)
    assert abs(s["final_passive_q_mujoco_rad"][0] - s["final_passive_q_flatarm_rad"][0]) <= REPLAY_RAD
    assert s["mujoco_wall_s"] > 0 and s["flatarm_wall_s"] > 0 and s["mujoco_options"]["gravity"] == [0, 0, -9.81]
    # the motion is a real one: joint 1 turns by pi and the passive joint swings
    assert np.ptp(result.q_mujoco[:, 0]) == pytest.approx(np.pi, rel=1e-12)
    assert np.abs(result.q_mujoco[:, 2]).max() > 0.1


def test_four_link_arm_with_two_passive_joints_replays_within_1e_9():
    result = replay(four_link(), t_after=0.4)
    assert result.max_joint_difference_rad <= REPLAY_RAD
    assert np.abs(result.q_flatarm[:, 2:]).max() > 1e-2  # both passive joints move


@pytest.mark.parametrize("damping_model", ["exact", "paper"])
def test_balanced_vertical_arm_replays_within_1e_9(vertical_paper, damping_model):
    """Also the paper's damping model, whose residual swing after tf moves the passive joint under gravity: with two
    motors joint 1 does not feel it, so the compensated torques stay exact and the closed form is the reference."""
    result = replay(vertical_paper.with_changes(damping_model=damping_model), t_after=0.5)
    assert result.max_joint_difference_rad <= REPLAY_RAD and result.reference == "closed-form"
    assert result.summary()["mujoco_options"]["gravity"] == [0.0, -vertical_paper.gravity_m_s2, 0.0]
    if damping_model == "paper":
        assert np.abs(result.q_mujoco[result.t > vertical_paper.tf, 2]).max() > 1e-4  # it does swing


def test_torques_held_over_each_step_miss_by_far_more():
    """What the stage-wise callback buys: the same MJCF and timestep, the torque set once per step (MuJoCo's ctrl
    without a callback), is first-order in the step and misses the closed form by orders of magnitude more."""
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.files.mjcf import default_timestep, mjcf_text

    scenario = load_preset("prototype")
    plan = flatarm.plan(scenario)
    h = plan.tf / np.ceil(plan.tf / default_timestep(scenario.arm, plan))
    model = mujoco.MjModel.from_xml_string(mjcf_text(scenario.arm, timestep=h))
    data = mujoco.MjData(model)
    steps = round(plan.tf / h)
    q = np.empty((steps, 2))
    for k, tau in enumerate(plan.torque(np.arange(steps) * h)):
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
        q[k] = data.qpos
    held = np.abs(q - ClosedFormMotion(plan).q(np.arange(1, steps + 1) * h)).max()
    assert held > 1e4 * REPLAY_RAD
    assert replay(scenario, t_after=0.0).max_joint_difference_rad < 1e-3 * held


def test_a_callers_control_callback_is_set_back(monkeypatch):
    """MuJoCo's callbacks are global: whatever was set before a replay is set again after it, also when MuJoCo
    raises inside the replay."""
    sentinel = lambda m, d: None
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(sentinel)
    try:
        replay(load_preset("prototype"), t_after=0.0, samples=11)
        assert mujoco.get_mjcb_control() is sentinel
        monkeypatch.setattr(mujoco_replay, "_torque_table", lambda *a: np.zeros((1, 5)))  # 5 torques for 1 motor
        with pytest.raises(ValueError):
            replay(load_preset("prototype"), t_after=0.0, samples=11)
        assert mujoco.get_mjcb_control() is sentinel
    finally:
        mujoco.set_mjcb_control(previous)


def test_coulomb_friction_rests_near_the_exact_stick_slip_angle():
    scenario = replace(load_preset("prototype"), joint_torques=(("coulomb_friction", (("torque_nm", 2e-4),)),))
    result = replay(scenario, t_after=3.0)
    s = result.summary()
    assert s["reference"] == "ode" and s["dead_band_rad"] == [pytest.approx(2e-4 / 2.6e-3, rel=1e-15)]
    assert s["rest_difference_share_of_dead_band"][0] <= FRICTION_REST_SHARE
    assert abs(s["final_passive_dq_mujoco_rad_s"][0]) <= STUCK_RAD_S and s["final_passive_dq_flatarm_rad_s"] == [0.0]
    assert abs(s["rest_flatarm_rad"][0]) > 0.2 * s["dead_band_rad"][0]  # it sticks well off zero
    assert s["mujoco_options"]["noslip_iterations"] > 0 and s["mujoco_options"]["frictionloss_nm"] == 2e-4


def test_a_torque_limit_the_plan_exceeds_is_reported():
    scenario = replace(load_preset("prototype"), limits=Limits(torque_nm=(1e-3,)))
    with pytest.warns(UserWarning, match="ctrlrange clips them"):
        result = replay(scenario, t_after=0.0, samples=11)
    assert result.summary()["ctrl_clamped"] and result.max_joint_difference_rad > 1e-3


@pytest.mark.parametrize("change, options, match", [
    (dict(joint_torques=(("stiffening_spring", (("beta_per_rad2", 1.0),)),)), {}, r"\['stiffening_spring'\] cannot"),
    (dict(joint_torques=(("coulomb_friction", (("torque_nm", 1e-4), ("smoothing_rad_s", 1e-3))),)), {},
     "smoothing_rad_s = 0.001"),
    ({}, dict(drive="servo"), "drive = 'servo'"),
    ({}, dict(t_after=-1.0), "t_after = -1.0 must be"),
    ({}, dict(samples=1), r"samples = 1 must be an integer in \[2, "),
    ({}, dict(timestep=-1e-3), r"timestep = -0.001 s must be in \(0, 0.1\]"),
    ({}, dict(t_after=1e4), r"needs \d+ MuJoCo steps .*\(at most 500000\)"),
])
def test_what_the_replay_cannot_honour_is_refused(change, options, match):
    with pytest.raises(FlatarmError, match=match):
        replay(replace(load_preset("prototype"), **change), **options)


def one_motor_vertical():
    """A one-motor arm in a vertical plane: Table 1's links 2 and 3, the first without its counterbalance (its
    centre off joint 1, so gravity loads the motor), the second balanced."""
    from ..conftest import balanced_table1_links

    links = balanced_table1_links()[1:]
    links[0] = replace(links[0], counterbalance_mass=0.0)
    arm = Arm.from_links(links, 2.6e-3, damping_ratio=0.03, name="one-motor")
    return replace(load_preset("prototype"), arm=arm, gravity_m_s2=STANDARD_GRAVITY)


@pytest.mark.parametrize("damping_model, reference", [("exact", "closed-form"), ("paper", "vertical-torque")])
def test_one_motor_arm_in_a_vertical_plane(damping_model, reference):
    """With one motor the passive spring acts on joint 1, which gravity loads: the paper model's residual then moves
    the motor off the plan, gravity's torque differs from the compensation, and the closed form is not the arm's
    motion (1e-2 rad off); the vertical motion's own is the reference."""
    from flatarm.dynamics.simulation import ClosedFormMotion

    scenario = one_motor_vertical().with_changes(damping_model=damping_model)
    result = replay(scenario, t_after=1.0)
    assert result.reference == reference and result.max_joint_difference_rad <= REPLAY_RAD
    closed_form_off = np.abs(result.q_mujoco - ClosedFormMotion(flatarm.plan(scenario)).q(result.t)).max()
    assert closed_form_off > 1e-3 if damping_model == "paper" else closed_form_off <= REPLAY_RAD


def test_the_default_step_holds_where_gravity_amplifies_the_error():
    """Held against gravity after tf, the one-motor arm's error grows over the default span (tf + 3 periods): the
    default step's error constant is set from this arm (1.2e-9 rad with the other arms' constant, 8.8e-11 now)."""
    assert replay(one_motor_vertical()).max_joint_difference_rad <= REPLAY_RAD


def test_coulomb_friction_in_a_vertical_plane_is_compared_with_the_exact_vertical_motion(vertical_paper):
    scenario = replace(vertical_paper, joint_torques=(("coulomb_friction", (("torque_nm", 2e-4),)),))
    s = replay(scenario, t_after=2.0).summary()
    assert s["reference"] == "vertical-torque" and s["final_passive_dq_flatarm_rad_s"] == [0.0]
    assert s["rest_flatarm_rad"] == s["final_passive_q_flatarm_rad"]  # no closed form of the rest under gravity
    assert s["rest_difference_share_of_dead_band"][0] <= FRICTION_REST_SHARE


def test_an_unbalanced_vertical_arm_is_refused(vertical_paper):
    unbalanced = replace(vertical_paper, arm=load_preset("paper-table1").arm)
    with pytest.raises(FlatarmError, match=r"links \[2, 3\] .* break the flatness mass conditions"):
        replay(unbalanced)


# --------------------------------------------------------------------------- the command line


def run(capsys, *argv):
    status = main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


def test_export_model_loads_in_mujoco_with_flatarms_mass_matrix(tmp_path, capsys):
    path = tmp_path / "arm.xml"
    status, out, _ = run(capsys, "export-model", "--preset", "paper", "--format", "mjcf", "--out", str(path))
    assert status == 0 and out.strip() == f"wrote {path}"
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    data.qpos[:] = [0.3, -1.2, 0.7]
    mujoco.mj_forward(model, data)
    full = np.zeros((3, 3))
    mujoco.mj_fullM(model, data, full)
    arm = load_preset("paper").arm
    np.testing.assert_allclose(full, arm.mass_matrix, rtol=0, atol=1e-12 * arm.inertias[0])


def test_replay_json_reports_within_1e_9(capsys):
    status, out, _ = run(capsys, "replay", "--engine", "mujoco", "--preset", "paper", "--json", "--t-after", "0.5")
    assert status == 0
    summary = json.loads(out)
    assert summary["engine"] == "mujoco" and summary["max_joint_difference_rad"] <= REPLAY_RAD


def test_replay_prints_a_short_table(capsys):
    status, out, _ = run(capsys, "replay", "--engine", "mujoco", "--preset", "prototype", "--t-after", "0")
    assert status == 0
    lines = out.splitlines()
    assert lines[0].startswith("prototype: flatarm closed-form against MuJoCo RK4 (") and len(lines) == 6
    assert float(lines[1].split(":")[1].split()[0]) <= REPLAY_RAD and lines[-1].startswith("wall time (s)")


@pytest.mark.parametrize("argv, match", [
    (["replay", "--engine", "bullet"], "argument --engine: invalid choice: 'bullet'"),
    (["replay", "--engine", "mujoco", "--t-after", "-1"], "--t-after = -1.0 s must be a finite time >= 0"),
    (["replay", "--engine", "mujoco", "--samples", "1"], "--samples = 1 must be an integer >= 2"),
    (["replay", "--preset", "paper"], "the following arguments are required: --engine"),
    (["export-model", "--format", "urdf", "--stiffness", "-1", "--out", "x.urdf"],
     "stiffness[0] = -1.0 must be finite and > 0"),
    (["export-model", "--format", "step", "--out", "x.step"], "argument --format: invalid choice: 'step'"),
    (["export-model", "--preset", "paper", "--format", "mjcf"], "the following arguments are required: --out"),
])
def test_bad_input_one_line_exit_2(capsys, tmp_path, argv, match):
    status, _out, err = run(capsys, *argv)
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flatarm: error: ") and match in lines[0] and "Traceback" not in err
    assert not (tmp_path / "x.urdf").exists()
