"""Motions: the ODE motion with nonlinear joint torques feeds everything the closed form does."""

import numpy as np
import pytest

import flatarm
from flatarm import evaluate
from flatarm.analysis.study import STATUS_OK, Study, run_study
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.base import Motion
from flatarm.dynamics.joint_torques import joint_torque
from flatarm.dynamics.models import make_motion
from flatarm.dynamics.ode import OdeMotion
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.geometry.obstacles import Obstacle

FRICTION = {"coulomb_friction": {"torque_nm": 2e-4}}
BOX = Obstacle(((0.17, 0.22), (0.21, 0.22), (0.21, 0.26), (0.17, 0.26)))


def test_both_motions_are_motions(paper):
    plan = flatarm.plan(paper)
    assert isinstance(ClosedFormMotion(plan), Motion) and isinstance(OdeMotion(plan), Motion)


def test_linear_ode_motion_is_the_closed_form(paper):
    plan = flatarm.plan(paper)
    t = np.linspace(0, plan.tf + 0.5, 301)
    ode, exact = OdeMotion(plan, t_after=0.5), ClosedFormMotion(plan)
    assert np.abs(ode.q(t) - exact.q(t)).max() < 1e-8
    assert ode.residual_amplitude == pytest.approx(exact.residual_amplitude, abs=1e-8)


def test_nonlinear_ode_motion_through_evaluate(paper):
    """Issue 10: an ODE motion with a nonlinear joint torque flows into a swept area and a collision check."""
    linear = evaluate(paper, obstacles=(BOX,), equivalent=False)
    rough = evaluate(paper, obstacles=(BOX,), equivalent=False, motion="ode", joint_torques=FRICTION)
    assert rough.result.method == "ode"
    # friction in the passive joint: the plan no longer cancels the swing, the arm ends off target
    assert np.abs(rough.result.final_joint_error).max() > 1e-3
    assert rough.area.rel_error <= 1e-4 and rough.area.area != pytest.approx(linear.area.area, rel=1e-4)
    assert rough.collision.min_clearance != pytest.approx(linear.collision.min_clearance, rel=1e-6)
    # an independent check of the clearance on the ODE motion, densely sampled
    from flatarm.geometry.clearance import distances
    from flatarm.model.kinematics import link_outlines

    t = np.linspace(0, paper.tf, 20001)
    dense = distances(lambda tt: link_outlines(paper.arm, rough.motion.q(tt)), BOX.geometry, t).min()
    assert dense - 1e-7 <= rough.collision.min_clearance <= dense + 1e-9


def test_nonlinear_ode_motion_in_a_two_point_study(paper, tmp_path):
    study = Study(scenario=paper, parameters={"tf": (0.55, 0.7)}, outputs=("swept_area_m2", "final_joint_error_rad"),
                  motion="ode", joint_torques=(("coulomb_friction", (("torque_nm", 2e-4),)),))
    ds = run_study(study, tmp_path / "s.nc", workers=1)
    assert (ds["status"].values == STATUS_OK).all()
    direct = evaluate(paper.with_changes(tf=0.7), motion="ode", joint_torques=FRICTION, equivalent=False)
    assert float(ds["swept_area_m2"].sel(tf=0.7)) == pytest.approx(direct.area.area, rel=1e-12)
    linear = Study(scenario=paper, parameters={"tf": (0.55, 0.7)}, outputs=("swept_area_m2",))
    from flatarm.analysis.study import fingerprint

    assert fingerprint(linear) != fingerprint(study)


def test_stiffening_spring_against_its_closed_form_limit(paper):
    """beta -> 0 gives the linear motion; a real beta changes it (the plan no longer cancels the swing)."""
    plan = flatarm.plan(paper)
    t = np.linspace(0, plan.tf, 201)
    soft = OdeMotion(plan, extra_torque=joint_torque(plan.arm, {"stiffening_spring": {"beta_per_rad2": 1e-9}}))
    stiff = OdeMotion(plan, extra_torque=joint_torque(plan.arm, {"stiffening_spring": {"beta_per_rad2": 0.5}}))
    exact = ClosedFormMotion(plan)
    assert np.abs(soft.q(t) - exact.q(t)).max() < 1e-6
    assert np.abs(stiff.q(t) - exact.q(t)).max() > 1e-2 and np.abs(stiff.q_end - plan.q_end).max() > 1e-3


def test_bad_motion_requests(paper):
    plan = flatarm.plan(paper)
    with pytest.raises(FlatarmError, match="motion = 'euler' must be one of"):
        make_motion(plan, "euler")
    with pytest.raises(FlatarmError, match="joint torque 'magic' is not one of"):
        joint_torque(plan.arm, {"magic": {}})
    with pytest.raises(FlatarmError, match="joint torque 'coulomb_friction'"):
        joint_torque(plan.arm, {"coulomb_friction": {"force": 1}})
    with pytest.raises(FlatarmError, match="need motion = 'ode'"):  # the class itself: no stand-in (the name has one)
        make_motion(plan, ClosedFormMotion, joint_torques=FRICTION)
    with pytest.raises(FlatarmError, match=r"t must be within \[0, 0.6\] s"):
        OdeMotion(plan).q([0.7])


def test_motions_evaluate_at_times_all_after_tf(paper):
    """A request wholly past tf (the free vibration) is answered, not refused by an empty first piece."""
    from flatarm.dynamics.servo import ServoMotion

    plan = flatarm.plan(paper)
    for motion in (OdeMotion(plan, t_after=0.5), ServoMotion(plan, t_after=0.5)):
        q = motion.q([paper.tf + 0.25, paper.tf + 0.5])
        assert q.shape == (2, 3) and np.abs(q - paper.q_end).max() < 1e-8


def test_hard_stops_hold_the_passive_swing_near_the_stop(paper, tmp_path, capsys):
    import json

    from flatarm.cli import main
    from flatarm.dynamics.joint_torques import STOP_STIFFNESS_FACTOR, hard_stops
    from flatarm.files.scenario_file import load_scenario, scenario_to_toml

    plan = flatarm.plan(paper)
    free = make_motion(plan, "ode")
    stopped = make_motion(plan, "ode", joint_torques={"hard_stops": {"stops_rad": 1.0}})
    t = np.linspace(0.0, paper.tf, 20001)
    swing_free, swing = np.abs(free.q(t)[:, 2]).max(), np.abs(stopped.q(t)[:, 2]).max()
    assert swing_free == pytest.approx(2.0956, abs=1e-3)  # the plan swings 2.1 rad: it reaches the stops
    # an elastic contact of stiffness f k: the joint reaches the stop, and its overshoot shrinks as the contact's
    # compliance, 1 / sqrt(f) (measured 0.119 rad at f = 1e3, 0.035 rad at the default 1e4)
    assert 1.0 < swing < 1.05
    softer = make_motion(plan, "ode", joint_torques={"hard_stops": {"stops_rad": 1.0, "stiffness_factor": 1e3}})
    ratio = (np.abs(softer.q(t)[:, 2]).max() - 1.0) / (swing - 1.0)
    assert np.sqrt(10) * 0.8 < ratio < np.sqrt(10) * 1.3
    torque = hard_stops(paper.arm, stops_rad=1.0)
    assert torque(0.0, np.array([0, 0, 1.2]), np.zeros(3))[2] == pytest.approx(-STOP_STIFFNESS_FACTOR
                                                                             * paper.arm.stiffness[0] * 0.2)
    assert torque(0.0, np.array([0, 0, -0.5]), np.zeros(3))[2] == 0.0
    with pytest.raises(FlatarmError, match=r"stops_rad = -1\.0 must be a positive angle"):
        hard_stops(paper.arm, stops_rad=-1.0)
    path = tmp_path / "stops.toml"
    path.write_text(scenario_to_toml(paper).replace("[spring]\n", "[spring]\nstops_rad = 1.0\n", 1))
    assert load_scenario(path).torque_spec == {"hard_stops": {"stops_rad": 1.0}}
    assert main(["simulate", "--stops", "1.0", "--json", "--no-area"]) == 0
    assert json.loads(capsys.readouterr().out)["max_abs_passive_rad"] == pytest.approx(swing, rel=1e-3)
