"""A servo-driven arm: the motors' joints follow a trajectory exactly (position control), the passive joints respond.

The passive joints obey their rows of eq. (1) with the motor accelerations
as a prescribed input, ``M_pp q_p'' + C_p q_p' + K_p q_p = -M_pa q_a''``;
after the motion the motors hold their end angles, so the residual swing is
the free vibration of the passive joints with the motors locked (unlike the
torque-driven arm, whose motors are free after tf).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from .dynamics import MotionMethods
from .errors import FlatarmError, check_nonnegative
from .integration import PiecewiseSolution


def locked_amplitude(arm, q_p: np.ndarray, dq_p: np.ndarray) -> float:
    """Envelope amplitude of the passive joints' free vibration with the motors locked, from ``(q_p, dq_p)`` (rad).

    The sum over the modes of each mode's amplitude in every passive joint,
    the largest over the joints (exact for one passive joint).
    """
    n_a = arm.n_motors
    M = arm.mass_matrix[n_a:, n_a:]
    A = np.block([[np.zeros_like(M), np.eye(len(M))],
                  [-np.linalg.solve(M, np.diag(arm.stiffness)), -np.linalg.solve(M, np.diag(arm.damping))]])
    lam, V = np.linalg.eig(A)
    modal = np.linalg.solve(V, np.concatenate([q_p, dq_p]).astype(complex))
    return float(np.max(np.sum(np.abs(V[: len(M)] * modal), axis=1)))


class ServoMotion(MotionMethods):
    """The passive joints' response to motor joints that follow ``motor(t, order)`` exactly.

    Parameters
    ----------
    plan : Plan, optional
        The plan whose motor joints are followed (default ``motor``), and the arm.
    arm : Arm, optional
        The arm that really moves (default the plan's): a perturbed spring, damper or inertia.
    motor : callable, optional
        ``motor(t, order) -> (N, n_motors)``: motor joint angles (order 0) and
        their time derivatives (rad, rad/s, rad/s^2), at rest outside [0, tf];
        instead of a plan's (e.g. an input-shaped command).
    tf : float, optional
        Motion time of ``motor`` (s); default the plan's.
    t_after : float
        How long past tf the motion is integrated (s).
    """

    method = "servo"

    def __init__(self, plan=None, *, arm=None, motor: Callable | None = None, tf: float | None = None,
                 q_start=None, t_after: float = 0.0, rtol: float = 1e-11, atol: float = 1e-13):
        if plan is None and (motor is None or tf is None or arm is None or q_start is None):
            raise FlatarmError("a servo motion needs a plan, or a motor trajectory with its tf, arm and q_start")
        self.plan = plan
        self.arm = arm if arm is not None else plan.arm
        n_a, n = self.arm.n_motors, self.arm.n_links
        self.motor = motor or (lambda t, order=0: plan.q(t, order)[:, :n_a])
        self.tf = float(plan.tf if tf is None else tf)
        self.t_end = self.tf + check_nonnegative("t_after", t_after, unit="s")
        self.q_start = np.asarray(plan.q_start if q_start is None else q_start, float)
        M = self.arm.mass_matrix
        Mpp_inv, Mpa = np.linalg.inv(M[n_a:, n_a:]), M[n_a:, :n_a]
        K, C = np.diag(self.arm.stiffness), np.diag(self.arm.damping)
        m = n - n_a

        def rhs(time, x):
            acc = self.motor(np.array([time]), 2)[0] if time < self.tf else np.zeros(n_a)
            return np.concatenate([x[m:], -Mpp_inv @ (Mpa @ acc + C @ x[m:] + K @ x[:m])])

        x0 = np.concatenate([self.q_start[n_a:], np.zeros(m)])
        self._solution = PiecewiseSolution(rhs, x0, self.tf, self.t_end, rtol=rtol, atol=atol, what="servo motion")
        self._x_tf = self._solution.x_split

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times ``t`` (N,) in [0, tf + t_after]; each (N, n) (rad, rad/s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x = self._solution(t)
        m = self.arm.n_passive
        tm = np.clip(t, 0.0, self.tf)
        q = np.column_stack([self.motor(tm, 0), x[:, :m]])
        dq = np.column_stack([np.where((t < self.tf)[:, None], self.motor(tm, 1), 0.0), x[:, m:]])
        return q, dq

    @property
    def q_end(self) -> np.ndarray:
        """Joint angles at tf (rad)."""
        return self.state([self.tf])[0][0]

    @property
    def dq_end(self) -> np.ndarray:
        """Joint velocities at tf (rad/s); the motors at rest."""
        dq = self.state([self.tf])[1][0]
        dq[: self.arm.n_motors] = 0.0
        return dq

    @property
    def residual_amplitude(self) -> float:
        """Envelope amplitude of the passive joints' free vibration after tf, the motors holding (rad)."""
        m = self.arm.n_passive
        return locked_amplitude(self.arm, self._x_tf[:m], self._x_tf[m:])
