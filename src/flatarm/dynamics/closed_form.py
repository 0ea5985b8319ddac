"""The closed-form motion: the exact response of eq. (1) to a plan's polynomial torques, at any time.

Equation (1), generalised to n links::

    M q'' + C q' + K q = B tau(t)

with constant ``M``, diagonal ``C`` and ``K`` acting only on the passive
joints.  Partition ``q = (q_a, q_p)`` into motor and passive joints.
Eliminating ``q_a''`` with the first rows gives a non-singular second-order
system for the passive joints alone (the Schur complement of ``M_aa``)::

    S q_p'' + C_p q_p' + K_p q_p = -M_pa M_aa^-1 tau(t),   S = M_pp - M_pa M_aa^-1 M_ap

With polynomial torques its solution is a polynomial particular solution
(found by back-substitution, the state matrix being invertible) plus a
modal homogeneous part; the motor joints then follow by integrating
``q_a'' = M_aa^-1 (tau - M_ap q_p'')`` twice, exactly.  After ``tf`` the
torques are zero and only the free response remains.  This closed form is
exact and vectorised; :func:`flatarm.dynamics.simulation.simulate_ode`
integrates the full equation (1) with scipy's ``solve_ivp`` as an
independent check, and :class:`flatarm.dynamics.ode.OdeMotion` adds the
nonlinear variants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError, check_nonnegative
from ..base.polynomials import polyint_rows, power_rows, powers_at
from ..planning.plans import Plan
from .base import MotionMethods
from .linear_response import PolynomialResponse, polynomial_response

#: Largest rounding bound allowed in a closed-form motion (rad), and relative to the passive swing (the l1 norm
#: of its coefficients).  The bounds are worst cases, typically 100-1000 times the actual error: these catch a
#: method that fails (the 50 rad errors of a cancelling particular solution), not the last digits.
CLOSED_FORM_ATOL = 1e-9
CLOSED_FORM_RTOL = 1e-8
#: Largest end-state error of an exact-model plan's simulated motion (rad): it must end at the target.
END_STATE_ATOL = 1e-7
#: And relative to the move (the largest joint travel): the motors' end angles are double integrals of the
#: torque polynomials, rounded in proportion to the travel (6e-15 of a 2.4e7 rad move seen; 1e-12 is 4500 eps).
END_STATE_MOVE_RTOL = 1e-12


class NumericalError(FlatarmError):
    """A computation would return a result known to be off (ill-conditioned at these parameters)."""


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class _PassiveSystem:
    """First-order form y' = A y + F(v) of the passive joints in normalised time v, y = (q_p, dq_p/dv)."""

    A: np.ndarray  # (2m, 2m)
    Maa_inv: np.ndarray  # (n_a, n_a)
    Map: np.ndarray  # (n_a, m)
    forcing_gain: np.ndarray  # (2m, n_a): F = forcing_gain @ tau


#: The arm-dependent matrices of the passive systems of arms simulated recently (bounded: cleared when full).
_ARM_MATRICES: dict = {}
_ARM_MATRICES_MAX = 256


def _arm_matrices(arm) -> tuple[np.ndarray, ...]:
    """``Maa^-1, Map, Mpa, S^-1, K_p, C_p`` of ``arm`` (read-only), made once per arm: every plan of it needs them."""
    key = (arm.inertias, arm.n_passive, arm.stiffness, arm.damping)
    matrices = _ARM_MATRICES.get(key)  # one lookup: safe if another thread clears the cache meanwhile
    if matrices is None:
        n_a = arm.n_motors
        M = arm.mass_matrix
        Maa, Map, Mpa, Mpp = M[:n_a, :n_a], M[:n_a, n_a:], M[n_a:, :n_a], M[n_a:, n_a:]
        Maa_inv = np.linalg.inv(Maa)
        matrices = (Maa_inv, Map, Mpa, np.linalg.inv(Mpp - Mpa @ Maa_inv @ Map), np.diag(arm.stiffness),
                    np.diag(arm.damping))
        for matrix in matrices:
            matrix.flags.writeable = False
        if len(_ARM_MATRICES) >= _ARM_MATRICES_MAX:
            _ARM_MATRICES.clear()
        _ARM_MATRICES[key] = matrices
    return matrices


#: The passive systems of the (arm, motion time) pairs simulated recently (bounded: cleared when full).
_SYSTEMS: dict = {}


def _passive_system(arm, half: float) -> _PassiveSystem:
    """The passive joints' first-order system in the normalised time v (``t = half * (v + 1)``), read-only.

    Made once per arm and motion time: every plan of a scenario (and each motion of one plan) has the same.
    """
    key = (arm.inertias, arm.n_passive, arm.stiffness, arm.damping, float(half))
    system = _SYSTEMS.get(key)
    if system is not None:
        return system
    n_a, m = arm.n_motors, arm.n_passive
    Maa_inv, Map, Mpa, S_inv, Kp, Cp = _arm_matrices(arm)
    A = np.zeros((2 * m, 2 * m))  # [[0, 1], [-half^2 S^-1 K_p, -half S^-1 C_p]]
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -half * half * S_inv @ Kp
    A[m:, m:] = -half * S_inv @ Cp
    gain = np.zeros((2 * m, n_a))
    gain[m:] = -half * half * S_inv @ Mpa @ Maa_inv
    A.flags.writeable = gain.flags.writeable = False
    if len(_SYSTEMS) >= _ARM_MATRICES_MAX:
        _SYSTEMS.clear()
    _SYSTEMS[key] = system = _PassiveSystem(A, Maa_inv, Map, gain)
    return system


def _modal_amplitude(response: PolynomialResponse, y: np.ndarray, m: int) -> float:
    """Largest envelope amplitude of the passive joints' free vibration from state y (rad)."""
    if response.modes is None:
        return float(np.max(np.abs(y[:m])))
    contrib = np.abs(response.modes[:m] * (response.modes_inv @ y))  # (m, 2m): each pair counted twice
    return float(np.max(contrib.sum(axis=1)))


def free_vibration_amplitude(arm, half: float, y: np.ndarray) -> float:
    """Largest envelope amplitude of the passive joints' free (linear) vibration from state y = (q_p, dq_p/dv) (rad)."""
    system = _passive_system(arm, half)
    m = arm.n_passive
    return _modal_amplitude(polynomial_response(system.A, np.zeros((2 * m, 1)), np.zeros(2 * m)), y, m)


class ClosedFormMotion(MotionMethods):
    """The exact response of eq. (1) to a plan's torques, evaluable at any times.

    Built once per plan (the modal data and the polynomial particular
    solution), then :meth:`state` costs a few vectorised operations per call,
    which is what the swept-area refinement needs.

    Parameters
    ----------
    plan : Plan
        Its torques drive the arm from rest at ``plan.q_start``; after ``tf``
        the torques are zero.
    arm : Arm, optional
        Drive this arm (same links and joints, other springs, dampers or
        inertias) with the plan's torques instead of the planned arm: what a
        real arm whose parameters differ from the model does.
    """

    method = "closed-form"
    options = frozenset({"arm", "t_after"})

    @classmethod
    def from_options(cls, plan: Plan, *, arm=None, t_after: float = 0.0) -> ClosedFormMotion:
        """The closed-form motion of ``plan`` (on ``arm``): it answers at every ``t >= 0``, so any ``t_after``
        (s, >= 0) is honoured as it is."""
        check_nonnegative("t_after", t_after, unit="s")
        return cls(plan, arm)

    def __init__(self, plan: Plan, arm=None):
        arm = plan.arm if arm is None else arm
        if (arm.n_links, arm.n_passive) != (plan.arm.n_links, plan.arm.n_passive):
            raise FlatarmError("the driven arm must have the plan's links and passive joints")
        half = plan.half
        self.plan = plan
        self.arm = arm
        n_a, m = arm.n_motors, arm.n_passive
        self._n_a, self._m = n_a, m
        self.system = _passive_system(arm, half)
        tau_v = plan.torque_poly()  # (n_a, d), coefficients in v
        self._y0 = np.concatenate([plan.q_start[n_a:], np.zeros(m)])  # at rest at v = -1
        self.response = polynomial_response(self.system.A, self.system.forcing_gain @ tau_v, self._y0)
        self._Y = self.response.Y
        self._coupling = self.system.Map.T @ self.system.Maa_inv.T  # (m, n_a)
        # every polynomial a sample needs, as rows of one array (one product with the powers of v): the passive
        # state's polynomial part (2m), the motor torques integrated twice (int_0^t int_0^t tau) and once, the torques
        integral = polyint_rows(tau_v)
        rows = [self._Y, polyint_rows(integral) * half * half, integral * half, tau_v]
        self._rows = np.zeros((sum(len(r) for r in rows), max(r.shape[1] for r in rows)))
        self._slices, start = [], 0
        for r in rows:
            self._rows[start:start + len(r), :r.shape[1]] = r
            self._slices.append(slice(start, start + len(r)))
            start += len(r)
        self._rows.flags.writeable = False
        q_end, dq_end, y_end, _ = self._forced(np.array([1.0]), powers_at(1.0, self._rows.shape[1]).T)
        self.q_end, self.dq_end, self._y_end = q_end[:, 0], dq_end[:, 0], y_end[:, 0]
        self._check(plan.q_end if arm is plan.arm else None)

    @property
    def error_bound(self) -> float:
        """Bound on the rounding error of the passive joint angles over the motion (rad)."""
        coupling = 1.0 + float(np.max(np.abs(self._coupling))) if self._coupling.size else 1.0
        return self.response.error_bound * coupling

    def _check(self, target) -> None:
        """Refuse a motion whose rounding bound or (exact model, planned arm) end state is off."""
        swing = float(np.abs(self._Y[: self._m]).sum(axis=1).max()) if self._Y.size else 0.0  # l1, as the bound
        limit = CLOSED_FORM_ATOL + CLOSED_FORM_RTOL * swing
        where = lambda: (f"k = {list(self.arm.stiffness)} N m/rad, c = {list(self.arm.damping)} N m s/rad, "
                         f"tf = {self.plan.tf:g} s")  # formatted only for a message: it costs more than the checks
        if not (np.isfinite(self.q_end).all() and np.isfinite(self._Y).all()):
            raise NumericalError(f"closed-form simulation overflows at {where()}")
        bound = self.error_bound
        if not bound <= limit:
            raise NumericalError(f"closed-form simulation is ill-conditioned at {where()}: rounding error up to "
                                 f"{bound:.3g} rad > {limit:.3g} rad")
        if target is not None and self.plan.damping_model == "exact":
            off = float(np.abs(self.q_end - target).max())
            move = float(np.abs(np.asarray(target) - self.plan.q_start).max())
            if not off <= END_STATE_ATOL + 1e-2 * CLOSED_FORM_RTOL * swing + END_STATE_MOVE_RTOL * move:
                raise NumericalError(f"closed-form simulation ends {off:.3g} rad from the planned target at {where()}")

    def _forced(self, v: np.ndarray, powers: np.ndarray | None = None):
        """Joint angles and velocities (n, N), passive state (2m, N), motor torques (n_a, N), for -1 <= v <= 1.

        Rows, not columns: every step below is then a contiguous product over the N samples.  ``powers`` are
        :func:`power_rows` of v, if already made.
        """
        half, m, n_a = self.plan.half, self._m, self._n_a
        values = self._rows @ (power_rows(v, self._rows.shape[1] - 1) if powers is None else powers)
        polys, angle2, angle1, torque = (values[rows] for rows in self._slices)
        y = polys + self.response.free_rows(v + 1.0)
        q, dq = np.empty((n_a + m, v.size)), np.empty((n_a + m, v.size))
        q[n_a:], dq[n_a:] = y[:m], y[m:] / half
        coupling_T, Maa_inv = self._coupling.T, self.system.Maa_inv
        q[:n_a] = self.plan.q_start[:n_a, None] + Maa_inv @ angle2 - coupling_T @ (q[n_a:] - self._y0[:m, None])
        dq[:n_a] = Maa_inv @ angle1 - coupling_T @ dq[n_a:]
        return q, dq, y, torque

    def sampled(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint angles, velocities (N, n) and motor torques (N, n - m) at times ``t`` (N,) >= 0: what
        :func:`simulate` records, from one product with the powers of v (rad, rad/s, N m)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        v = self.plan.normalised_time(t)
        if t.size and v.max() <= 1.0:  # the common case: every sample within the motion
            q, dq, _, torque = self._forced(v)
            return q.T, dq.T, torque.T
        q, dq = self.state(t)
        return q, dq, self.motor_torque(t)

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times ``t`` (N,) >= 0; each (N, n) (rad, rad/s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        half, m, n_a = self.plan.half, self._m, self._n_a
        v = self.plan.normalised_time(t)
        q = np.empty((t.size, self.arm.n_links))
        dq = np.empty_like(q)
        inside = v <= 1.0
        if np.all(inside):
            q, dq = self._forced(v)[:2]
            return q.T, dq.T
        q[inside], dq[inside] = (x.T for x in self._forced(v[inside])[:2])
        if not np.all(inside):
            dv = v[~inside] - 1.0
            y = self.response.free(dv, start=self._y_end)
            qp, dqp = y[:, :m], y[:, m:] / half
            elapsed = dv[:, None] * half
            qe, dqe = self.q_end, self.dq_end
            qa = qe[:n_a] + dqe[:n_a] * elapsed - (qp - qe[n_a:] - dqe[n_a:] * elapsed) @ self._coupling
            dqa = dqe[:n_a] - (dqp - dqe[n_a:]) @ self._coupling
            q[~inside], dq[~inside] = np.hstack([qa, qp]), np.hstack([dqa, dqp])
        return q, dq

    @property
    def residual_amplitude(self) -> float:
        """Largest envelope amplitude of the passive joints' free vibration after ``tf`` (rad)."""
        return _modal_amplitude(self.response, self._y_end, self._m)


__all__ = ["CLOSED_FORM_ATOL", "CLOSED_FORM_RTOL", "END_STATE_ATOL", "END_STATE_MOVE_RTOL", "ClosedFormMotion",
           "NumericalError", "free_vibration_amplitude"]
