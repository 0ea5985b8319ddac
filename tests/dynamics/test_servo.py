"""The PD servo drive: its closed form against independent integrations, its stiff limit, its bounded integration."""

import re

import numpy as np
import pytest
from scipy import integrate

import flatarm
from flatarm.analysis.sensitivity import perturbed_arm, rigid_motor, shaped_motor
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.servo import PD_MAX_EVALUATIONS, REFUSAL_DAMPING_RATIO, PDServoMotion, ServoMotion

#: An independent integration at rtol 1e-11 is good to ~1e-12 rad and 1e-9 rad/s here (measured 4e-13 rad and
#: 5e-10 rad/s against the closed form; 5e-14 and 6e-11 at rtol 1e-12, in 45 % more evaluations): far inside these
#: tolerances, as is the closed form's rounding bound.
CLOSED_FORM_ATOL_RAD = 1e-8
#: The PD loop's tracking error is the disturbance torque over kp: ~1e-8 rad at kp = 1e6 N m/rad on this arm.
STIFF_LIMIT_ATOL_RAD = 1e-6


def joint_space_pd(arm, rows, kp, kd, q_start, tf, t_end):
    """The PD-driven arm in joint coordinates, ``M q'' = -C q' - K q + (feed + kp (r - q_a) + kd (r' - q_a'), 0)``.

    ``rows``: the reference ``r``, its velocity ``r'`` and the feed-forward torque, each (n_motors, d) polynomial
    coefficients in ``v = 2 t / tf - 1`` (what the motor trajectory and the plan's torques are made of), evaluated
    here with one matrix product per time: the integration calls the right-hand side some 50 000 times, and the
    plan's own evaluation (0.1 ms a call) made the test take 5 to 7 s.
    """
    n, n_a = arm.n_links, arm.n_motors
    M_inv, K, C = np.linalg.inv(arm.mass_matrix), arm.stiffness_matrix, arm.damping_matrix
    width = max(r.shape[1] for r in rows)
    R = np.vstack([np.pad(r, ((0, 0), (0, width - r.shape[1]))) for r in rows])  # (3 n_a, d)
    held = np.r_[R[:n_a].sum(axis=1), np.zeros(2 * n_a)]  # after tf: r at v = 1, at rest, no feed-forward
    degrees = np.arange(width)

    def rhs(t, x):
        u = R @ (2.0 * t / tf - 1.0) ** degrees if t < tf else held  # r, r' and the feed-forward
        force = -C @ x[n:] - K @ x[:n]
        force[:n_a] += kp * (u[:n_a] - x[:n_a]) + kd * (u[n_a:2 * n_a] - x[n:n + n_a]) + u[2 * n_a:]
        return np.concatenate([x[n:], M_inv @ force])

    x0 = np.r_[np.asarray(q_start, float), np.zeros(n)]
    first = integrate.solve_ivp(rhs, (0, tf), x0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
    after = integrate.solve_ivp(rhs, (tf, t_end), first.y[:, -1], method="DOP853", rtol=1e-11, atol=1e-13,
                                dense_output=True)
    return lambda t: np.where(t[:, None] <= tf, first.sol(np.minimum(t, tf)).T, after.sol(np.maximum(t, tf)).T)


@pytest.mark.parametrize("command", ["plan", "rigid"])
def test_pd_servo_closed_form_is_the_joint_space_integration(paper, command):
    arm = perturbed_arm(paper.arm, stiffness_error=0.2)
    kp, kd, t_after = 30.0, 0.6, 0.4  # soft enough for an explicit integrator, stiff enough to matter
    plan, n_a = flatarm.plan(paper), arm.n_motors
    if command == "plan":
        motion = PDServoMotion(plan, arm=arm, kp=kp, kd=kd, t_after=t_after)
        rows = plan.q_poly()[:n_a], plan.q_poly(1)[:n_a], plan.torque_poly()
    else:
        motor = rigid_motor(paper)
        motion = PDServoMotion(arm=arm, motor=motor, tf=paper.tf, q_start=paper.q_start, kp=kp, kd=kd, t_after=t_after)
        rows = motor.poly(0), motor.poly(1), arm.mass_matrix[:n_a, :n_a] @ motor.poly(2)
    assert motion.solver == "closed-form"
    reference = joint_space_pd(arm, rows, kp, kd, paper.q_start, paper.tf, paper.tf + t_after)
    t = np.linspace(0.0, paper.tf + t_after, 301)
    q, dq = motion.state(t)
    x = reference(t)
    assert np.abs(q - x[:, :3]).max() < CLOSED_FORM_ATOL_RAD
    assert np.abs(dq - x[:, 3:]).max() < 10 * CLOSED_FORM_ATOL_RAD / paper.tf  # per second
    assert motion.q_end == pytest.approx(reference(np.array([paper.tf]))[0, :3], abs=CLOSED_FORM_ATOL_RAD)


def test_stiff_gains_are_solved_exactly_and_approach_the_ideal_servo(paper):
    """At kp = 1e6 the integration took 40 s per motion; the closed form is exact at any gains."""
    arm = perturbed_arm(paper.arm, stiffness_error=0.2)
    plan = flatarm.plan(paper)
    ideal = ServoMotion(plan, arm=arm, rtol=1e-13, atol=1e-15)
    t = np.linspace(0.0, paper.tf, 201)
    gaps = []
    for kp, kd in ((1e5, 1e2), (1e6, 1e3), (1e10, 1e5)):
        motion = PDServoMotion(plan, arm=arm, kp=kp, kd=kd)
        assert motion.solver == "closed-form"
        gaps.append(np.abs(motion.q(t) - ideal.q(t)).max())
        assert motion.residual_amplitude == pytest.approx(ideal.residual_amplitude, abs=STIFF_LIMIT_ATOL_RAD)
    assert gaps[1] < STIFF_LIMIT_ATOL_RAD
    assert gaps[0] / gaps[1] == pytest.approx(10.0, rel=0.05)  # the tracking error falls as 1 / kp
    assert gaps[2] < 1e-9


def test_duration_a_shaped_command_under_a_lightly_damped_stiff_loop_is_refused_with_the_kd_that_damps_it(paper):
    s = paper.with_changes(tf=1.2)
    zv = shaped_motor(s, "zv")
    with pytest.raises(FlatarmError) as refused:
        PDServoMotion(arm=s.arm, motor=zv, tf=s.tf, q_start=s.q_start, kp=1e6, kd=1.0)
    message = str(refused.value)
    assert message.startswith("servo gains kp = [1000000.0, 1000000.0] N m/rad, kd = [1.0, 1.0] N m s/rad")
    assert f"within {PD_MAX_EVALUATIONS} evaluations" in message and "\n" not in message
    kd = float(re.search(r"give kd >= ([0-9.e+]+) N m s/rad", message).group(1))
    # that kd damps every motor mode of the loop (M s^2 + (C + Kd) s + K + Kp, joint space) to the ratio asked
    n, n_a = s.arm.n_links, s.arm.n_motors
    M, K, C = s.arm.mass_matrix, s.arm.stiffness_matrix.copy(), s.arm.damping_matrix.copy()
    K[:n_a, :n_a] += 1e6 * np.eye(n_a)
    C[:n_a, :n_a] += kd * np.eye(n_a)
    lam = np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]]))
    motor_modes = lam[np.abs(lam) > 100.0]  # the arm's own swing is at 9 rad/s, the motors' above 1e3
    least = (-motor_modes.real / np.abs(motor_modes)).min()
    assert REFUSAL_DAMPING_RATIO <= least <= 1.01 * REFUSAL_DAMPING_RATIO  # kd rounded up to its 3 digits shown
    damped = PDServoMotion(arm=s.arm, motor=zv, tf=s.tf, q_start=s.q_start, kp=1e6, kd=kd)
    assert damped.solver == "ode"
    ideal = ServoMotion(arm=s.arm, motor=zv, tf=s.tf, q_start=s.q_start, rtol=1e-12, atol=1e-14)
    assert damped.residual_amplitude == pytest.approx(ideal.residual_amplitude, abs=STIFF_LIMIT_ATOL_RAD)


def test_pd_servo_motor_torques_drive_the_arm_as_the_loop_does(paper):
    """``motor_torque`` is what the PD drive applies: fed open loop to eq. (1), it makes the same motion."""
    plan = flatarm.plan(paper)
    motion = PDServoMotion(plan, kp=5.0, kd=0.05, t_after=0.3)
    arm, n_a = paper.arm, paper.arm.n_motors
    M_inv, K, C = np.linalg.inv(arm.mass_matrix), arm.stiffness_matrix, arm.damping_matrix

    def rhs(t, x):
        q, dq = x[:3], x[3:]
        force = -K @ q - C @ dq
        force[:n_a] += motion.motor_torque([t])[0]
        return np.concatenate([dq, M_inv @ force])

    t_end = plan.tf + 0.3
    sol = integrate.solve_ivp(rhs, (0.0, t_end), np.r_[plan.q_start, np.zeros(3)], method="DOP853", rtol=1e-11,
                              atol=1e-13, max_step=0.01)
    assert sol.y[:3, -1] == pytest.approx(motion.q([t_end])[0], abs=1e-8)
    from flatarm import evaluate

    summary = evaluate(paper, motion="servo", servo_gains=(5.0, 0.05), area=False).summary()
    t = np.linspace(0.0, plan.tf, 100_001)
    assert summary["peak_torque_nm"] == pytest.approx(np.abs(motion.motor_torque(t)).max(axis=0).tolist(), rel=1e-7)


def test_the_integrations_fast_evaluations_are_the_motors_own_bit_for_bit(paper):
    """A plan's or a polynomial command's accelerations at one time, and a shaped profile at one time, are formed
    without the array machinery inside the integration: the motions equal those of the same motors called as any
    motor is (and the profile its array evaluation), exactly."""
    from flatarm.planning.shapers import shaped_profile

    arm, plan, rigid = perturbed_arm(paper.arm, stiffness_error=0.2), flatarm.plan(paper), rigid_motor(paper)
    n_a, t = arm.n_motors, np.linspace(0.0, paper.tf + 0.2, 41)
    for fast, motor in ((ServoMotion(plan, arm=arm, t_after=0.2), lambda tt, order=0: plan.q(tt, order)[:, :n_a]),
                        (ServoMotion(arm=arm, motor=rigid, tf=paper.tf, q_start=paper.q_start, t_after=0.2),
                         lambda tt, order=0: rigid(tt, order))):
        called = ServoMotion(arm=arm, motor=motor, tf=paper.tf, q_start=paper.q_start, t_after=0.2)
        assert all(np.array_equal(a, b) for a, b in zip(fast.state(t), called.state(t)))
        assert fast.residual_amplitude == called.residual_amplitude
    s = paper.with_changes(tf=1.2)
    profile = shaped_profile("zvd", 2 * np.pi / s.arm.locked_period, s.arm.locked_damping_ratio, s.tf)
    times = np.linspace(-0.1, s.tf + 0.1, 53)
    for order in (0, 1, 2):
        assert np.array_equal([profile(np.array([x]), order)[0] for x in times], profile(times, order))
