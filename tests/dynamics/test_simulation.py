"""Simulation: closed form against solve_ivp, final errors, residual vibration, figures of merit."""

import itertools
import warnings

import numpy as np
import pytest
from scipy import integrate

import flatarm
from flatarm import Arm, figures_of_merit, plan_motion, simulate, simulate_ode
from flatarm.dynamics.simulation import SpringRangeWarning

from ..conftest import TABLE3_K, TABLE4_TF

#: Closed form and ODE path must agree to this (issue 2), in rad.
CLOSED_FORM_VS_ODE_RAD = 1e-9
#: A rest-to-rest motion planned with the exact model ends within this of the target (issue 2), in rad.
EXACT_FINAL_ERROR_RAD = 1e-8

CASES = [dict(stiffness=k) for k in TABLE3_K] + [dict(stiffness=2.6e-3, tf=tf) for tf in TABLE4_TF]


@pytest.mark.parametrize("model", ["exact", "paper"])
def test_closed_form_matches_ode(paper, model):
    plan = flatarm.plan(paper.with_changes(damping_model=model))
    cf = simulate(plan, samples=400, t_after=1.0)
    ode = simulate_ode(plan, cf.t)
    assert ode.success
    assert np.abs(cf.q - ode.q).max() < CLOSED_FORM_VS_ODE_RAD
    assert cf.final_joint_error == pytest.approx(ode.final_joint_error, abs=CLOSED_FORM_VS_ODE_RAD)
    assert cf.residual_amplitude == pytest.approx(ode.residual_amplitude, abs=CLOSED_FORM_VS_ODE_RAD)


@pytest.mark.parametrize("case", CASES, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()))
def test_exact_model_ends_at_target(paper, case):
    res = simulate(flatarm.plan(paper.with_changes(**case)), samples=50)
    assert np.abs(res.final_joint_error).max() < EXACT_FINAL_ERROR_RAD
    assert res.residual_amplitude < EXACT_FINAL_ERROR_RAD


def test_paper_model_final_error_is_reported(paper):
    res = simulate(flatarm.plan(paper.with_changes(damping_model="paper")), samples=50)
    # the Taylor model leaves q2, q3 off by about a milliradian to a centiradian at tf = 0.6 s
    assert 1e-4 < abs(res.final_joint_error[2]) < 5e-2
    assert abs(res.final_joint_error[0]) < 1e-9  # q1 is not affected (eq. 19 is exact in q1)
    assert res.residual_amplitude > 1e-4
    assert res.final_tip_error > 1e-5


def test_free_vibration_after_tf_matches_closed_form_amplitude(paper):
    """The residual amplitude is the envelope of the damped free response: check against the samples."""
    plan = flatarm.plan(paper.with_changes(damping_model="paper"))
    T = plan.arm.natural_period
    res = simulate(plan, t=np.linspace(plan.tf, plan.tf + T, 4001))
    zeta = plan.arm.damping_ratios[0]
    peak = np.abs(res.q[:, 2]).max()
    # within one period the envelope decays by at most exp(-2 pi zeta)
    assert res.residual_amplitude * np.exp(-2 * np.pi * zeta) * 0.999 <= peak <= res.residual_amplitude * 1.0001


def test_multi_passive_closed_form_matches_ode():
    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], damping=[2e-5, 1e-5], lengths=[0.1] * 4)
    plan = plan_motion(arm, [0, 0.2, 0, 0], [1.0, -0.5, 0, 0], 0.8, smoothness=(7, 2))
    cf = simulate(plan, samples=300, t_after=0.5)
    ode = simulate_ode(plan, cf.t)
    assert np.abs(cf.q - ode.q).max() < CLOSED_FORM_VS_ODE_RAD
    assert np.abs(cf.final_joint_error).max() < EXACT_FINAL_ERROR_RAD


def test_figures_of_merit_against_quadrature(paper):
    plan = flatarm.plan(paper)
    res = simulate(plan, samples=200)
    merit = figures_of_merit(plan, res)
    t = np.linspace(0, plan.tf, 20001)
    tau = plan.torque(t)
    assert merit.torque_cost == pytest.approx(integrate.trapezoid((tau ** 2).sum(axis=1), t), rel=1e-7)
    assert merit.peak_torque == pytest.approx(np.abs(tau).max(axis=0), rel=1e-6)
    omega = plan.q(t, 1)[:, :2]
    assert merit.energy == pytest.approx(integrate.trapezoid(np.abs(tau * omega), t, axis=0), rel=1e-6)
    assert merit.rms_torque == pytest.approx(np.sqrt(integrate.trapezoid(tau ** 2, t, axis=0) / plan.tf), rel=1e-7)


def test_spring_range_warning(paper):
    with pytest.warns(SpringRangeWarning, match="linear range"):
        simulate(flatarm.plan(paper), samples=100, linear_range=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(flatarm.plan(paper), samples=100, linear_range=3.0)


def test_stiffness_trend_section3(paper):
    """Section 3: q3's range grows as k3 falls; q1 does not depend on k3."""
    peaks, q1 = [], []
    for k in TABLE3_K:
        res = simulate(flatarm.plan(paper.with_changes(stiffness=k)), samples=200)
        peaks.append(np.abs(res.q[:, 2]).max())
        q1.append(res.q[:, 0])
    assert all(a > b for a, b in itertools.pairwise(peaks))
    assert np.abs(q1[0] - q1[-1]).max() < 1e-9


def test_ode_path_takes_extra_torques(paper):
    """The ODE path's extra-torque hook (for nonlinear variants), checked with a linear extra spring.

    An extra torque -dk q3 must give exactly the closed-form motion of the same torques driving an arm whose
    spring is k3 + dk.
    """
    from dataclasses import replace

    from flatarm.dynamics.simulation import ClosedFormMotion

    plan = flatarm.plan(paper)
    t = np.linspace(0, plan.tf + 0.5, 80)
    k3 = plan.arm.stiffness[0]
    extra = simulate_ode(plan, t, extra_torque=lambda time, q, dq: np.array([0.0, 0.0, -0.2 * k3 * q[2]]))
    stiffer = replace(plan.arm, stiffness=(1.2 * k3,))
    assert extra.success
    assert np.abs(extra.q - ClosedFormMotion(plan, arm=stiffer).q(t)).max() < CLOSED_FORM_VS_ODE_RAD
    # and the mismatch leaves a final error that the plan for the nominal spring does not have
    assert np.abs(extra.final_joint_error).max() > 1e-3


def test_passive_excursion_does_not_depend_on_output_samples(paper):
    """Issue 9: --samples 2 gave max |q3| = 3e-14 instead of 2.10; the merit is the continuous motion's."""
    plan = flatarm.plan(paper)
    dense = simulate(plan, samples=200_001)
    reference = np.abs(dense.q[:, 2]).max()  # a dense independent sampling, ~3e-6 s apart
    for samples in (2, 7, 1000):
        merit = figures_of_merit(plan, simulate(plan, samples=samples))
        assert merit.max_abs_passive[0] == pytest.approx(reference, rel=1e-9)
        assert merit.max_abs_passive[0] >= reference  # refined on the motion: never below any sample


def test_output_samples_bounded_by_memory(paper):
    from flatarm.base.errors import FlatarmError

    with pytest.raises(FlatarmError, match=r"samples = 100000000 must be an integer in \[2, \d+\]"):
        simulate(flatarm.plan(paper), samples=100_000_000)


def test_a_huge_move_ends_on_target_to_the_rounding_of_its_travel(paper):
    # found by the hostile property test: a 2.4e7 rad motor move ends 1.5e-7 rad off by rounding alone (6e-15 of it)
    from flatarm import plan_motion, simulate

    plan = plan_motion(paper.arm, paper.q_start, [0.0, 24206526.0, 0.0], 997.0)
    error = np.abs(simulate(plan, samples=20).final_joint_error).max()
    assert error <= 1e-13 * 24206526.0


# ---------------------------------------------------------------------------
# issue 23: the samples from one product with the powers of v, against a plain evaluation

#: Two evaluations of the same polynomials (Horner's rule against the Vandermonde product, expm against the
#: modes) differ by round-off: a few eps per term of the l1 norm of what is summed (45 eps).
EVALUATION_RTOL = 1e-14


def _reference_samples(motion, t):
    """q, dq (N, n), torques (N, n_a) of a closed-form motion on [0, tf], evaluated plainly: Horner's rule
    (numpy.polynomial) on each polynomial, the free part by expm, the motors from q_a'' = M_aa^-1 (tau - M_ap q_p'')."""
    from numpy.polynomial import polynomial as P
    from scipy import linalg

    plan, arm, resp = motion.plan, motion.arm, motion.response
    n_a, m, half = arm.n_motors, arm.n_passive, plan.half
    v, M = plan.normalised_time(t), arm.mass_matrix
    Maa_inv, Map = np.linalg.inv(M[:n_a, :n_a]), M[:n_a, n_a:]
    x0 = resp.free(np.zeros(1))[0]
    y = P.polyval(v, resp.Y.T).T + np.array([linalg.expm(resp.A * (vi + 1.0)) @ x0 for vi in v])
    qp, dqp = y[:, :m], y[:, m:] / half
    tau = plan.torque_poly()
    twice, once = (P.polyval(v, (P.polyint(tau, k, lbnd=-1, axis=1) * half ** k).T).T for k in (2, 1))
    qa = plan.q_start[:n_a] + (twice - (qp - plan.q_start[n_a:]) @ Map.T) @ Maa_inv.T
    dqa = (once - dqp @ Map.T) @ Maa_inv.T
    scale = np.abs(resp.Y).sum(axis=1).max() + np.abs(twice).max() + np.abs(tau).sum(axis=1).max()
    return np.hstack([qa, qp]), np.hstack([dqa, dqp]), P.polyval(v, tau.T).T, scale


@pytest.mark.parametrize("change", [dict(), dict(damping_model="paper"), dict(stiffness=5e-3, tf=0.45),
                                    dict(damping=5.8e-4), dict(stiffness=1e-6)], ids=str)
def test_simulation_samples_are_the_plain_evaluation(paper, change):
    """q, dq, torques, tip and back end of simulate() against the plain evaluation of the same closed form."""
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.model.kinematics import joint_positions

    plan = flatarm.plan(paper.with_changes(**change))
    result = simulate(plan, samples=201)
    q, dq, torque, scale = _reference_samples(ClosedFormMotion(plan), result.t)
    for ours, reference, unit in ((result.q, q, 1.0), (result.dq, dq, 1.0 / plan.half), (result.torque, torque, 1.0)):
        np.testing.assert_allclose(ours, reference, rtol=0, atol=EVALUATION_RTOL * scale * unit)
    joints = joint_positions(plan.arm.lengths, np.cumsum(result.q, axis=1))
    np.testing.assert_array_equal(result.tip, joints[:, -1])  # the same sums, link by link


def test_samples_past_the_motion_are_the_state_and_the_torques(paper):
    """sampled() past tf (the free vibration) is state() and the plan's torques (zero after tf)."""
    from flatarm.dynamics.simulation import ClosedFormMotion

    motion = ClosedFormMotion(flatarm.plan(paper))
    t = np.linspace(0.0, 2.0 * paper.tf, 301)
    q, dq, torque = motion.sampled(t)
    state = motion.state(t)
    np.testing.assert_array_equal(q, state[0])
    np.testing.assert_array_equal(dq, state[1])
    np.testing.assert_array_equal(torque, flatarm.plan(paper).torque(t))
    inside = t <= paper.tf
    q_in, _dq_in, _torque_in = motion.sampled(t[inside])
    np.testing.assert_array_equal(q_in, q[inside])
    assert np.all(torque[~inside] == 0.0)
