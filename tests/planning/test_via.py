"""Via points: passed exactly (joint angles to 1e-9 rad, tips to 1e-9 m), named in every error."""

from dataclasses import replace

import numpy as np
import pytest

import flatarm
from flatarm import Arm, evaluate, load_scenario, plan_motion
from flatarm.base.errors import ConfigError, FlatarmError, ReachError
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.files.scenario_file import scenario_to_toml
from flatarm.model.kinematics import tip_and_back_end
from flatarm.planning.planner import ConditionError
from flatarm.planning.via import Via

VIA_ATOL = 1e-9


@pytest.mark.parametrize("model", ["exact", "paper"])
def test_joint_via_points_are_planned_exactly(paper, model):
    vias = [Via(0.2, q=(0.8, -0.3, 0.1)), Via(0.4, q=(2.0, 0.5))]
    plan = plan_motion(paper.arm, paper.q_start, paper.q_end, paper.tf, damping_model=model, via=vias)
    assert np.max(np.abs(plan.q([0.2])[0] - [0.8, -0.3, 0.1])) < VIA_ATOL
    assert np.max(np.abs(plan.q([0.4])[0, :2] - [2.0, 0.5])) < VIA_ATOL
    assert np.max(np.abs(plan.q([0.0, paper.tf]) - [paper.q_start, paper.q_end])) < 1e-12  # ends untouched
    if model == "exact":  # the simulated arm passes them too
        motion = ClosedFormMotion(plan)
        assert np.max(np.abs(motion.q([0.2])[0] - [0.8, -0.3, 0.1])) < VIA_ATOL
        assert np.max(np.abs(motion.q([paper.tf])[0] - paper.q_end)) < 1e-9


def test_via_velocities(paper):
    plan = plan_motion(paper.arm, paper.q_start, paper.q_end, paper.tf, via=[Via(0.3, q=(1.5, 0.2), dq=(6.0, 0.0))])
    motion = ClosedFormMotion(plan)
    assert np.max(np.abs(motion.dq([0.3])[0, :2] - [6.0, 0.0])) < 1e-8


def test_tip_via_point_to_1e_9_m(paper):
    tip = (0.05, 0.28)
    s = replace(paper, via=(Via(0.35, tip=tip),))
    motion = ClosedFormMotion(flatarm.plan(s))
    got = tip_and_back_end(s.arm, motion.q([0.35]))[0][0]
    assert np.hypot(*(got - tip)) < VIA_ATOL
    summary = evaluate(s, area=False).summary()
    assert summary["via_tip_error_m"] < VIA_ATOL and summary["via_error_rad"] < VIA_ATOL


def test_two_passive_joints():
    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-2, 1e-2], damping_ratio=0.05, lengths=[0.1] * 4)
    q0, q1 = [0, 0.2, 0, 0], [1.0, -0.5, 0, 0]
    free = plan_motion(arm, q0, q1, tf=0.8, smoothness=(7, 2))
    first = tuple(free.q([0.3])[0] + [0.05, -0.05, 0.02, -0.01])  # every joint, passive ones too
    second = tuple(free.q([0.5])[0, :2] + [0.05, 0.05])  # the motors only
    plan = plan_motion(arm, q0, q1, tf=0.8, smoothness=(7, 2), via=[Via(0.3, q=first), Via(0.5, q=second)])
    motion = ClosedFormMotion(plan)
    assert np.max(np.abs(motion.q([0.3])[0] - first)) < VIA_ATOL
    assert np.max(np.abs(motion.q([0.5])[0, :2] - second)) < VIA_ATOL
    assert np.max(np.abs(motion.q([0.8])[0] - q1)) < 1e-9


def test_via_errors_name_the_via_point(paper):
    plan = lambda *v: plan_motion(paper.arm, paper.q_start, paper.q_end, paper.tf, via=v)
    with pytest.raises(ConditionError, match=r"via 1: t = 0\.7 s must be inside the motion, in \(0, tf = 0\.6\)"):
        plan(Via(0.7, q=(1.0, 0.0)))
    with pytest.raises(ReachError, match=r"over the top: tip = \[0\.5, 0\.5\] m"):
        plan(Via(0.3, tip=(0.5, 0.5), label="over the top"))
    with pytest.raises(ConditionError, match=r"'via 2: q1 at t = 0\.3 s' contradicts"):
        plan(Via(0.3, q=(1.0, 0.0)), Via(0.3, q=(1.2, 0.0)))
    with pytest.raises(FlatarmError, match=r"via 1: q = \[1\.0\] needs 3 joint angles \(every joint\) or 2"):
        plan(Via(0.3, q=(1.0,)))
    with pytest.raises(FlatarmError, match="give exactly one of q and tip"):
        Via(0.3)


def test_via_and_limits_in_the_scenario_file(paper, tmp_path, capsys):
    text = scenario_to_toml(paper) + ('\n[[motion.via]]\nt_s = 0.3\nq_rad = [1.2, 0.4]\nname = "gap"\n'
                                      "[limits]\ntorque_nm = [1.0, 0.5]\nspeed_rad_s = 30.0\n")
    path = tmp_path / "cell.toml"
    path.write_text(text)
    s = load_scenario(path)
    assert s.via[0].label == "gap" and s.limits.torque_nm == (1.0, 0.5)
    assert load_scenario(_written(tmp_path, s)) == s  # written back and read again
    import json

    from flatarm.cli import main

    assert main(["simulate", "--config", str(path), "--json", "--no-area"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["via_error_rad"] < VIA_ATOL
    peak = np.asarray(out["peak_torque_nm"])
    assert out["torque_margin_nm"] == pytest.approx((np.array([1.0, 0.5]) - peak).tolist(), abs=1e-12)
    assert out["limits_ok"] == bool(np.all(peak <= [1.0, 0.5]) and np.all(np.asarray(out["speed_margin_rad_s"]) >= 0))


def _written(tmp_path, scenario):
    path = tmp_path / "again.toml"
    path.write_text(scenario_to_toml(scenario))
    return path


@pytest.mark.parametrize("table, message", [
    ("[[motion.via]]\nt_s = 0.3\n", r"\[motion.via #1\]: give exactly one of q_rad, tip_m"),
    ("[[motion.via]]\nt_s = 0.9\nq_rad = [1.0, 0.0]\n", r"via 1: t = 0\.9 s must be inside the motion"),
    ("[limits]\ntorque_nm = [1.0, 0.5, 0.2]\n", r"\[limits\]: torque_nm = \[1\.0, 0\.5, 0\.2\] needs 1 or 2 values"),
    ("[limits]\ntorque_nm = -1\n", r"\[limits\]: torque_nm item 1 = -1 must be > 0"),
])
def test_bad_via_and_limits_tables(paper, tmp_path, table, message):
    path = tmp_path / "bad.toml"
    text = scenario_to_toml(paper)
    path.write_text(text + "\n" + table if table.startswith("[limits]") else text.replace("[motion]\n", "[motion]\n", 1)
                    + "\n" + table)
    with pytest.raises(ConfigError, match=message):
        flatarm.plan(load_scenario(path))  # the via time when planned, naming the file; the rest when read


def test_margins_against_dense_sampling(paper):
    from flatarm.model.limits import Limits

    s = replace(paper, limits=Limits(torque_nm=(0.3,), speed_rad_s=(15.0,), passive_range_rad=(1.0,)))
    ev = evaluate(s, area=False)
    out = ev.summary()
    t = np.linspace(0, s.tf, 200001)
    assert out["torque_margin_nm"] == pytest.approx(0.3 - np.abs(ev.plan.torque(t)).max(axis=0), abs=1e-9)
    assert out["speed_margin_rad_s"] == pytest.approx(15.0 - np.abs(ev.motion.dq(t)).max(axis=0), abs=1e-6)
    assert out["passive_range_margin_rad"] == pytest.approx([1.0 - np.abs(ev.motion.q(t)[:, 2]).max()], abs=1e-8)
