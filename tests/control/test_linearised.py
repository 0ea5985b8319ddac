"""The controller's model: the held input against an integration, the delay line, the Jacobians against the
linear arm."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flatarm
from flatarm.control.linearised import hold, linear_drive, make_drive, plan_jacobians, with_delay
from flatarm.model.arm import Arm
from tests.conftest import balanced_table1_links

#: Agreement of the held model with a tight integration (relative to the state's size).
HOLD_RTOL = 1e-10
#: Central differences of step 6e-6 (relative): truncation ~4e-11, rounding ~1e-16/6e-6 of the rhs's scale.
JACOBIAN_RTOL = 1e-6


def test_hold_is_the_integrated_held_input(paper):
    arm = paper.arm
    A, B, _ = linear_drive(arm, make_drive(flatarm.plan(paper)))
    x0, u, h = np.array([0.1, -0.2, 0.3, 1.0, -2.0, 3.0]), np.array([0.05, -0.02]), 1e-3
    A_d, B_d = hold(A, B, h)
    ref = solve_ivp(lambda t, x: A @ x + B @ u, (0, h), x0, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
    np.testing.assert_allclose(A_d @ x0 + B_d @ u, ref, rtol=HOLD_RTOL, atol=HOLD_RTOL * np.abs(x0).max())


def test_delay_applies_each_input_d_samples_later(paper):
    A, B, _ = linear_drive(paper.arm, make_drive(flatarm.plan(paper)))
    A_d, B_d = hold(A, B, 1e-3)
    d, rng = 3, np.random.default_rng(0)
    A_z, B_z = with_delay(A_d, B_d, d)
    inputs = rng.normal(size=(10, 2))
    z, x = np.zeros(A_z.shape[0]), np.zeros(6)
    for k, u in enumerate(inputs):
        applied = inputs[k - d] if k >= d else np.zeros(2)
        x = A_d @ x + B_d @ applied
        z = A_z @ z + B_z @ u
    np.testing.assert_allclose(z[:6], x, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(z[6:], inputs[-d:].reshape(-1), rtol=0, atol=0)  # the inputs in flight, oldest first


@pytest.mark.parametrize("kind, gains", [("torque", None), ("servo", ((3.0, 0.4), (0.05, 0.004)))])
def test_jacobians_of_the_general_chain_are_the_linear_arm(kind, gains):
    links = balanced_table1_links()  # mass conditions hold: the general chain at g = 0 is eq. (1)
    arm = Arm.from_links(links, 2.6e-3, damping_ratio=0.03)
    from flatarm.planning.plans import plan_motion

    plan = plan_motion(arm, [0.0, -np.pi / 3, 0.0], [np.pi, np.pi / 4, 0.0], 0.6)
    drive = make_drive(plan, kind, servo_gains=gains)
    A, B, G = linear_drive(arm, drive)
    A_k, B_k, G_k = plan_jacobians(arm, drive, [0.0, 0.17, 0.42])
    for exact, numeric in ((A, A_k), (B, B_k), (G, G_k)):
        np.testing.assert_allclose(numeric, np.broadcast_to(exact, numeric.shape), rtol=JACOBIAN_RTOL,
                                   atol=JACOBIAN_RTOL * np.abs(exact).max())


def test_gravity_loads_the_first_joint_along_the_plan():
    links = balanced_table1_links()
    arm = Arm.from_links(links, 2.6e-3, damping_ratio=0.03)
    from flatarm.dynamics.gravity import gravity_torque
    from flatarm.planning.plans import plan_motion

    plan = plan_motion(arm, [0.0, -np.pi / 3, 0.0], [np.pi, np.pi / 4, 0.0], 0.6)
    drive = make_drive(plan, "torque", gravity_m_s2=9.81)
    t = np.array([0.0, 0.3])
    A_k = plan_jacobians(arm, drive, t)[0]
    q = plan.q(t)
    step = 1e-6  # d(-G_1)/dq_1, the only new entry: gravity's torque on joint 1 (balanced links)
    dq1 = np.array([step, 0.0, 0.0])
    dG = (gravity_torque(links, q + dq1, 9.81) - gravity_torque(links, q - dq1, 9.81))[:, 0] / (2 * step)
    M_inv = np.linalg.inv(arm.mass_matrix)
    A_lin = linear_drive(arm, make_drive(plan))[0]
    extra = A_k - A_lin
    np.testing.assert_allclose(extra[:, 3:, 0], -np.outer(dG, M_inv[:, 0]), rtol=1e-5, atol=1e-9)
    assert np.abs(np.delete(extra, 0, axis=2)).max() < 1e-6 * np.abs(A_lin).max()
