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
from .dynamics import FullStateMethods, MotionMethods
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


def _follow(motion, plan, arm, motor, tf, q_start, t_after) -> None:
    """Set what a servo motion follows: the plan's motor joints, or ``motor`` with its ``tf``, ``arm``, ``q_start``."""
    if plan is None and (motor is None or tf is None or arm is None or q_start is None):
        raise FlatarmError("a servo motion needs a plan, or a motor trajectory with its tf, arm and q_start")
    motion.plan = plan
    motion.arm = arm if arm is not None else plan.arm
    n_a = motion.arm.n_motors
    motion.motor = motor or (lambda t, order=0: plan.q(t, order)[:, :n_a])
    motion.tf = float(plan.tf if tf is None else tf)
    motion.t_end = motion.tf + check_nonnegative("t_after", t_after, unit="s")
    motion.q_start = np.asarray(plan.q_start if q_start is None else q_start, float)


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
        _follow(self, plan, arm, motor, tf, q_start, t_after)
        n_a, m = self.arm.n_motors, self.arm.n_passive

        def rhs(time, x):
            acc = self.motor(np.array([time]), 2) if time < self.tf else np.zeros((1, n_a))
            return np.concatenate([x[m:], self._passive_acceleration(acc, x[None, :m], x[None, m:])[0]])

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

    def _passive_acceleration(self, accel, q_p, dq_p) -> np.ndarray:
        """``q_p''`` (N, n_p) from the passive rows ``M_pp q_p'' + C_p q_p' + K_p q_p = -M_pa q_a''``."""
        n_a, M = self.arm.n_motors, self.arm.mass_matrix
        force = accel @ M[n_a:, :n_a].T + dq_p * np.asarray(self.arm.damping) + q_p * np.asarray(self.arm.stiffness)
        return -np.linalg.solve(M[n_a:, n_a:], force.T).T

    applies_plan_torque = False

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the drive delivers at times ``t`` (N m): the real arm's inverse dynamics.

        ``M_aa q_a'' + M_ap q_p''`` with the passive acceleration from its own
        rows; on the nominal arm, the plan's torques.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n_a, M = self.arm.n_motors, self.arm.mass_matrix
        q, dq = self.state(t)
        accel = np.where((t < self.tf)[:, None], self.motor(np.clip(t, 0.0, self.tf), 2), 0.0)
        passive = self._passive_acceleration(accel, q[:, n_a:], dq[:, n_a:])
        return accel @ M[:n_a, :n_a].T + passive @ M[:n_a, n_a:].T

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


def _gain_vector(name: str, value, n_a: int) -> np.ndarray:
    try:
        g = np.broadcast_to(np.asarray(value, dtype=float), (n_a,)).copy()
    except ValueError:  # not a number, or neither one nor one per motor
        g = None
    if g is None or not (np.all(np.isfinite(g)) and np.all(g >= 0)):
        raise FlatarmError(f"{name} = {value!r} must be one non-negative gain or one per motor ({n_a})")
    return g


class PDServoMotion(FullStateMethods):
    """A position-controlled drive with finite gains: torque feed-forward plus PD on the motor joints.

    The motors get ``tau_ff(t) + kp (q_ref - q_a) + kd (dq_ref - dq_a)`` and
    the whole arm responds (eq. (1) of the real arm).  ``tau_ff`` is the
    plan's torque (the nominal model's inverse dynamics), or for a motor
    trajectory ``M_aa q_ref''``; after tf the references hold their end
    values and the feed-forward stops.  Zero gains give the torque-driven
    arm; infinite gains the ideal servo (:class:`ServoMotion`).

    Parameters
    ----------
    plan : Plan, optional
        The plan followed (or ``motor`` with ``tf``, ``arm`` and ``q_start``, as :class:`ServoMotion`).
    kp : float or sequence of float
        Proportional gain per motor (N m/rad, >= 0).
    kd : float or sequence of float
        Derivative gain per motor (N m s/rad, >= 0).
    arm : Arm, optional
        The arm that really moves (default the plan's).
    """

    method = "servo-pd"

    def __init__(self, plan=None, *, kp, kd, arm=None, motor: Callable | None = None, tf: float | None = None,
                 q_start=None, t_after: float = 0.0, rtol: float = 1e-10, atol: float = 1e-12):
        _follow(self, plan, arm, motor, tf, q_start, t_after)
        n_a, n = self.arm.n_motors, self.arm.n_links
        self.kp, self.kd = _gain_vector("kp", kp, n_a), _gain_vector("kd", kd, n_a)
        M_inv, K, C = np.linalg.inv(self.arm.mass_matrix), self.arm.stiffness_matrix, self.arm.damping_matrix
        self._nominal_Maa = (plan.arm if plan is not None else self.arm).mass_matrix[:n_a, :n_a]
        self._feed_from_plan = motor is None

        def rhs(time, x):
            q, dq = x[:n], x[n:]
            force = -C @ dq - K @ q
            force[:n_a] += self._drive_torque(np.array([time]), q[None, :n_a], dq[None, :n_a])[0]
            return np.concatenate([dq, M_inv @ force])

        self._solution = PiecewiseSolution(rhs, np.concatenate([self.q_start, np.zeros(n)]), self.tf, self.t_end,
                                           rtol=rtol, atol=atol, method="LSODA", what="PD servo motion")  # stiff gains
        x_tf = self._solution.x_split
        self.q_end, self.dq_end = x_tf[:n], x_tf[n:]

    applies_plan_torque = False

    def _drive_torque(self, t, q_a, dq_a) -> np.ndarray:
        """``tau_ff + kp (q_ref - q_a) + kd (dq_ref - dq_a)`` (N, n_a) at times ``t`` (N,) and motor states (N, n_a).

        The feed-forward is the plan's torque (or ``M_aa q_ref''`` for a motor
        trajectory) and stops at tf, where the references hold their end values.
        """
        tm = np.minimum(t, self.tf)
        moving = (t < self.tf)[:, None]
        feed = self.plan.torque(tm) if self._feed_from_plan else self.motor(tm, 2) @ self._nominal_Maa.T
        return (self.kp * (self.motor(tm, 0) - q_a) + self.kd * (np.where(moving, self.motor(tm, 1), 0.0) - dq_a)
                + np.where(moving, feed, 0.0))

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the PD drive applies at times ``t`` (N m): feed-forward plus feedback."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, dq = self.state(t)
        n_a = self.arm.n_motors
        return self._drive_torque(t, q[:, :n_a], dq[:, :n_a])

    @property
    def residual_amplitude(self) -> float:
        """Envelope amplitude of the passive joints' free vibration after tf, the motors on their PD loops (rad).

        The sum over the closed loop's modes of each mode's amplitude in the
        passive joints (the largest over them), from the state at tf relative
        to the rest pose.
        """
        arm, n_a, n = self.arm, self.arm.n_motors, self.arm.n_links
        M_inv = np.linalg.inv(arm.mass_matrix)
        K = arm.stiffness_matrix + np.diag(np.r_[self.kp, np.zeros(n - n_a)])
        C = arm.damping_matrix + np.diag(np.r_[self.kd, np.zeros(n - n_a)])
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-M_inv @ K, -M_inv @ C]])
        lam, V = np.linalg.eig(A)
        rest = np.r_[self.motor(np.array([self.tf]), 0)[0], np.zeros(n - n_a)]
        modal = np.linalg.solve(V, np.r_[self.q_end - rest, self.dq_end].astype(complex))
        amplitude = np.abs(V[:n] * modal)
        if np.any(np.abs(lam) < 1e-12):  # zero gains: the motors' rigid modes carry no passive swing
            amplitude[:, np.abs(lam) < 1e-12] = 0.0
        return float(np.max(np.sum(amplitude[n_a:], axis=1)))
