"""Exact Coulomb friction (issue 19): the hybrid stick-slip motion against independent integrations and closed forms."""

import json
from dataclasses import replace

import numpy as np
import pytest
from numpy.polynomial import polynomial as P
from scipy import integrate

import flatarm
from flatarm import Arm, evaluate
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.joint_torques import coulomb_friction
from flatarm.dynamics.ode import OdeMotion
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.dynamics.stick_slip import negligible_friction

from .test_settling import stick_slip

FRICTION_NM = 2e-4  # the prototype: a dead band of 2e-4 / 2.6e-3 = 0.077 rad
#: The issue's goal: the last sample of the motion at the predicted rest angle (rad).
REST_ATOL = 1e-6
#: Against the independent event ODE of tests/test_settling.py (rtol 1e-11): both integrate to rtol <= 1e-10 with
#: velocities up to 20 rad/s, and the motion after tf is the closed form here; measured 1e-9 to 2.5e-9 rad.
EVENT_ODE_ATOL = 2e-8
#: The tanh friction of smoothing eps differs from the exact one only while |dq| is within a few eps (tanh 3 =
#: 0.995): in a stick, where the smoothed joint creeps at eps atanh(lambda / tau_c), and around each reversal.  The
#: velocities then differ by a few eps and the angles drift apart at most at that rate over the span: 2 eps per
#: second (measured 0.23 eps / s on the prototype, 1.1 eps / s with two passive joints), shrinking with eps.
SMOOTHED_RATE = 2.0
#: A friction of 1e-14 N m against the frictionless closed form: measured 1.4e-9 (prototype), 2.3e-9 (paper) and
#: 3e-8 rad (two passive joints: a 1e-9 rad/s error in the motor's velocity at tf, 2e-12 of its peak, drifts 30 s).
TINY_FRICTION_ATOL = 1e-7
#: Two motions that should be the same to the integrator's tolerance (rtol 1e-10, velocities of 10-400 rad/s).
INTEGRATOR_ATOL = 1e-8


def with_friction(**torques):
    return {"coulomb_friction": {"torque_nm": FRICTION_NM, **torques}}


@pytest.fixture(scope="module")
def two_passive(paper):
    """The paper's inertias with one motor and two passive joints (springs 2.6e-3 and 4e-3 N m/rad)."""
    arm = Arm.from_inertias(paper.arm.inertias, [2.6e-3, 4e-3], damping_ratio=0.03, lengths=paper.arm.lengths,
                            n_passive=2)
    return replace(paper, arm=arm, q_start=(0.0, 0.0, 0.0), q_end=(paper.q_end[0], 0.0, 0.0))


def test_duration_thirty_seconds_after_the_motion_rest_at_the_predicted_offset(prototype, tmp_path, capsys):
    """`flatarm simulate --config <prototype with friction> --t-after 30` ran out of evaluations (exit 2)."""
    from flatarm.cli import main
    from flatarm.files.scenario_file import scenario_to_toml

    path = tmp_path / "friction.toml"
    text = scenario_to_toml(prototype).replace("[spring]\n", f"[spring]\ncoulomb_friction_nm = {FRICTION_NM}\n")
    path.write_text(text)
    assert main(["simulate", "--config", str(path), "--t-after", "30", "--json", "--no-area"]) == 0
    offset = json.loads(capsys.readouterr().out)["final_passive_offset_rad"]
    ev = evaluate(prototype, area=False, equivalent=False, motion="ode", joint_torques=with_friction(),
                  t_after=30.0)
    assert ev.summary()["final_passive_offset_rad"] == offset
    assert ev.result.t[-1] == prototype.tf + 30.0
    assert abs(ev.result.q[-1, 1] - offset[0]) <= REST_ATOL and ev.result.dq[-1, 1] == 0.0
    assert abs(offset[0]) <= FRICTION_NM / prototype.arm.stiffness[0]  # in the dead band
    assert abs(offset[0]) > 1e-2  # and well off zero: the friction holds it there


@pytest.mark.parametrize("preset, friction_nm", [("prototype", 2e-5), ("prototype", 2e-4), ("prototype", 1e-3),
                                                 ("paper", 2e-4)])
def test_against_an_independent_event_driven_integration(preset, friction_nm):
    from flatarm import load_preset

    plan = flatarm.plan(load_preset(preset))
    motion = OdeMotion(plan, joint_torques={"coulomb_friction": {"torque_nm": friction_nm}}, t_after=30.0)
    truth = stick_slip(plan, friction_nm, plan.tf + 30.0)  # the whole way by solve_ivp, events at stick and slip
    q, dq = motion.state([plan.tf + 30.0])
    assert np.abs(np.concatenate([q[0], dq[0]]) - truth).max() <= EVENT_ODE_ATOL


def test_the_smoothed_friction_converges_to_the_exact_one(prototype):
    """The old model (tanh, eps = 1e-4 rad/s) where it works, t_after = 1 s, and at eps = 1e-2 and 1e-3."""
    plan, t_after = flatarm.plan(prototype), 1.0
    t = np.linspace(0.0, plan.tf + t_after, 4001)
    exact = OdeMotion(plan, joint_torques=with_friction(), t_after=t_after)
    errors = []
    for eps in (1e-2, 1e-3, 1e-4):
        # the tanh is stiff once the joint sticks (DOP853's steps shrink to eps / |q''|: 3.4 s at eps = 1e-4): LSODA,
        # within 2e-9 rad of DOP853 at every eps, four orders below the errors checked (0.14 s)
        smooth = OdeMotion(plan, joint_torques=with_friction(smoothing_rad_s=eps), t_after=t_after, integrator="LSODA")
        errors.append(np.abs(smooth.q(t) - exact.q(t)).max())
        assert errors[-1] <= SMOOTHED_RATE * eps * (plan.tf + t_after)
    assert 0.03 < errors[1] / errors[0] < 0.3 and 0.03 < errors[2] / errors[1] < 0.3  # first order in eps
    frictionless = ClosedFormMotion(plan)
    assert np.abs(frictionless.q(t) - exact.q(t)).max() > 100 * errors[2]  # the check sees the friction


@pytest.mark.parametrize("friction_nm", [1e-300, 1e-14])
def test_duration_tiny_friction_is_the_frictionless_motion(paper, prototype, two_passive, friction_nm):
    """A friction that never holds a joint: its velocity only touches zero (1e-14 N m stalled the two-passive arm
    there once; 1e-300 N m, below the integrator's resolution there, is integrated as none)."""
    for scenario in (paper, prototype, two_passive):
        plan = flatarm.plan(scenario)
        t = np.linspace(0.0, plan.tf + 30.0, 3001)
        motion = OdeMotion(plan, joint_torques={"coulomb_friction": {"torque_nm": friction_nm}}, t_after=30.0)
        assert np.abs(motion.q(t) - ClosedFormMotion(plan).q(t)).max() <= TINY_FRICTION_ATOL
    assert negligible_friction(two_passive.arm, 1e-300, plan.tf + 30.0, 1e-12)
    assert not negligible_friction(two_passive.arm, 1e-14, plan.tf + 30.0, 1e-12)


def _holding_torque_when_locked(plan, t):
    """Torque the friction must give to hold the one passive joint at rest (locked arm), (N,) (N m)."""
    M_inv = np.linalg.inv(plan.arm.mass_matrix)
    return -(plan.torque(t) @ M_inv[-1, : plan.arm.n_motors]) / M_inv[-1, -1]  # makes (M^-1 (B tau + e lambda))_p = 0


@pytest.mark.parametrize("preset", ["prototype", "paper"])
def test_duration_a_large_friction_locks_the_joint_and_a_smaller_one_does_not(preset):
    from flatarm import load_preset

    scenario = load_preset(preset)
    plan = flatarm.plan(scenario)
    t = np.linspace(0.0, plan.tf + 30.0, 60001)
    peak = np.abs(_holding_torque_when_locked(plan, t)).max()
    # a locked joint leaves the motors driving a rigid arm: M_aa q_a'' = tau, whose torques bring it to the planned end
    # at rest (integrated once: it is the same for every friction that locks the joint)
    rigid = integrate.solve_ivp(lambda tt, x: np.r_[x[len(x) // 2:], np.linalg.solve(
        plan.arm.mass_matrix[:-1, :-1], plan.torque([tt])[0])], (0.0, plan.tf),
        np.r_[plan.q_start[:-1], np.zeros(plan.arm.n_motors)], rtol=1e-12, atol=1e-14, dense_output=True)
    inside = t <= plan.tf
    for friction_nm in (1.01 * peak, 1e3, 1e300):
        motion = OdeMotion(plan, joint_torques={"coulomb_friction": {"torque_nm": friction_nm}}, t_after=30.0)
        q, dq = motion.state(t)
        assert np.all(q[:, -1] == plan.q_start[-1]) and np.all(dq[:, -1] == 0.0)  # never moves, exactly
        assert np.abs(q[inside, :-1] - rigid.sol(t[inside])[: plan.arm.n_motors].T).max() <= INTEGRATOR_ATOL
    slipping = OdeMotion(plan, joint_torques={"coulomb_friction": {"torque_nm": 0.99 * peak}}, t_after=1.0)
    assert np.abs(slipping.q(t[t <= plan.tf + 1.0])[:, -1] - plan.q_start[-1]).max() > 0.0


def _momentum_error(plan, motion, t):
    """The motors' momenta (M dq)_a minus the motors' impulse int_0^t tau dt, (N, n_a), and their peak (N m s)."""
    n_a = plan.arm.n_motors
    momentum = motion.dq(t) @ plan.arm.mass_matrix[:n_a].T
    impulse = np.stack([P.polyval(np.clip(plan.normalised_time(t), -1, 1), P.polyint(c, lbnd=-1)) * plan.half
                        for c in plan.torque_poly()], axis=1)
    return momentum - impulse, np.abs(momentum).max()


def _energy_balance(plan, motion, t0, t1, samples=200_001):
    """Energy gained on [t0, t1] minus the work of motors, dampers and friction, and the friction's work (J).

    Simpson's rule on one side of tf at a time: the motor torque stops there (from -346 N m in the two-passive
    plan), and is zero on a span that starts at tf.
    """
    arm, n_a = plan.arm, plan.arm.n_motors
    t = np.linspace(t0, t1, samples)
    q, dq = motion.state(t)
    energy = 0.5 * np.einsum("ni,ij,nj->n", dq, arm.mass_matrix, dq) + 0.5 * (q[:, n_a:] ** 2 @ arm.stiffness)
    friction = motion.joint_torques["coulomb_friction"]["torque_nm"] * np.abs(dq[:, n_a:]).sum(axis=1)  # tau_c |dq|
    motors = np.sum(plan.torque(t) * dq[:, :n_a], axis=1) if t0 < plan.tf else 0.0
    power = motors - dq[:, n_a:] ** 2 @ arm.damping - friction
    return energy[-1] - energy[0] - integrate.simpson(power, x=t), integrate.simpson(friction, x=t)


def test_two_passive_joints_stick_and_slip_each_on_its_own(two_passive):
    plan = flatarm.plan(two_passive)
    motion = OdeMotion(plan, joint_torques=with_friction(), t_after=30.0)
    t = np.linspace(0.0, plan.tf + 30.0, 100_001)
    momentum_error, peak = _momentum_error(plan, motion, t)
    # (M dq)_motor = int tau dt whatever the friction (internal): to the integrator's rtol (measured 2.4e-12)
    assert np.abs(momentum_error).max() <= 1e-10 * peak
    for span in ((0.0, plan.tf), (plan.tf, plan.tf + 30.0)):
        # the balance closes to Simpson's error: measured 1e-8 (during) and 1.2e-6 (after) of the friction's work
        residual, friction_work = _energy_balance(plan, motion, *span)
        assert abs(residual) <= 1e-4 * friction_work and friction_work > 1e-6
    dq_end = motion.dq([plan.tf + 30.0])[0]
    assert np.all(dq_end[1:] == 0.0)  # both came to rest, each in its dead band
    assert np.all(np.abs(motion.q([plan.tf + 30.0])[0, 1:]) <= FRICTION_NM / np.asarray(plan.arm.stiffness))
    stuck = motion.dq(t[t < plan.tf])[:, 1:] == 0.0
    assert stuck.any(axis=0).all() and not stuck.all(axis=1).all()  # each joint sticks at times, not both always
    for eps in (1e-3, 1e-4):  # against the smoothed model, which works over the motion itself
        smooth = OdeMotion(plan, joint_torques=with_friction(smoothing_rad_s=eps))
        tt = np.linspace(0.0, plan.tf, 2001)
        assert np.abs(smooth.q(tt) - motion.q(tt)).max() <= SMOOTHED_RATE * eps * plan.tf


@pytest.mark.parametrize("extra", [{"stiffening_spring": {"beta_per_rad2": 0.5}}, {"hard_stops": {"stops_rad": 1.0}}])
def test_friction_with_a_smooth_joint_torque(prototype, extra):
    plan, t_after = flatarm.plan(prototype), 1.0
    spec = {**with_friction(), **extra}
    long = OdeMotion(plan, joint_torques=spec, t_after=30.0)
    assert long.dq([plan.tf + 30.0])[0, 1] == 0.0  # at rest, as the hybrid integration has it
    exact = OdeMotion(plan, joint_torques=spec, t_after=t_after)
    t = np.linspace(0.0, plan.tf + t_after, 4001)
    assert np.abs(long.q(t) - exact.q(t)).max() <= INTEGRATOR_ATOL
    eps = 1e-3
    smooth = OdeMotion(plan, joint_torques={**spec, "coulomb_friction": {"torque_nm": FRICTION_NM,
                                                                          "smoothing_rad_s": eps}}, t_after=t_after)
    assert np.abs(smooth.q(t) - exact.q(t)).max() <= SMOOTHED_RATE * eps * (plan.tf + t_after)
    assert np.abs(exact.q(t) - OdeMotion(plan, joint_torques=extra, t_after=t_after).q(t)).max() > 1e-2


def test_a_smoothing_asks_for_the_smoothed_model(prototype):
    plan = flatarm.plan(prototype)
    t = np.linspace(0.0, plan.tf, 501)
    asked = OdeMotion(plan, joint_torques=with_friction(smoothing_rad_s=1e-2))
    smooth = OdeMotion(plan, extra_torque=coulomb_friction(plan.arm, torque_nm=FRICTION_NM, smoothing_rad_s=1e-2))
    exact = OdeMotion(plan, joint_torques=with_friction(smoothing_rad_s=0.0))
    assert np.abs(asked.q(t) - smooth.q(t)).max() == 0.0
    assert np.abs(exact.q(t) - OdeMotion(plan, joint_torques=with_friction()).q(t)).max() == 0.0
    assert np.abs(asked.q(t) - exact.q(t)).max() > 1e-4
    with pytest.raises(FlatarmError, match=r"smoothing_rad_s = -1\.0 must be finite and >= 0"):
        OdeMotion(plan, joint_torques=with_friction(smoothing_rad_s=-1.0))


def test_duration_too_many_switches_are_refused_with_the_way_out(two_passive, monkeypatch):
    from flatarm.dynamics import stick_slip

    monkeypatch.setattr(stick_slip, "MAX_SWITCHES", 5)
    with pytest.raises(FlatarmError, match=r"more than 5 times by t = [\d.]+ s \(of 30.6 s\): a shorter t_after"):
        OdeMotion(flatarm.plan(two_passive), joint_torques=with_friction(), t_after=30.0)
