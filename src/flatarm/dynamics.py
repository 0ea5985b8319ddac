"""Equations of motion, closed-form and ODE simulation, result records.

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
exact and vectorised; :func:`simulate_ode` integrates the full equation (1)
with scipy's ``solve_ivp`` as an independent check and for nonlinear
variants.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from collections.abc import Callable

import numpy as np
from numpy.polynomial import polynomial as P
from scipy import integrate, linalg

from .errors import FlatarmError, check_nonnegative, check_positive
from .kinematics import tip_and_back_end
from .planning import Plan, polyint_rows, polyval_rows, powers

#: Condition number of the modal matrix above which the closed form falls
#: back to matrix exponentials (near-critical damping makes modes defective).
MODAL_CONDITION_LIMIT = 1e8


class SpringRangeWarning(UserWarning):
    """The passive joint rotates beyond the spring's linear range (section 6.3)."""


@dataclass(frozen=True)
class SimulationResult:
    """Simulated joint motion under the planned torques.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times (s).
    q, dq : ndarray, shape (N, n)
        Joint angles (rad) and velocities (rad/s).
    torque : ndarray, shape (N, n - m)
        Motor torques applied (N m); zero after ``tf``.
    tip, back_end : ndarray, shape (N, 2)
        Positions of the last link's tip and back-end (m).
    final_joint_error : ndarray, shape (n,)
        Simulated minus target joint angles at ``tf`` (rad).
    final_velocity : ndarray, shape (n,)
        Joint velocities at ``tf`` (rad/s); zero for a perfect rest-to-rest motion.
    final_tip_error : float
        Distance between simulated and target tip at ``tf`` (m).
    residual_amplitude : float
        Largest amplitude of the passive joints' free vibration after ``tf`` (rad).
    method : str
        ``closed-form`` or ``ode``.
    success : bool
    status : int
        0 on success, -1 if the integrator failed.
    message : str
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    torque: np.ndarray
    tip: np.ndarray
    back_end: np.ndarray
    final_joint_error: np.ndarray
    final_velocity: np.ndarray
    final_tip_error: float
    residual_amplitude: float
    method: str
    success: bool = True
    status: int = 0
    message: str = "ok"


# ---------------------------------------------------------------------------
# closed form


@dataclass(frozen=True)
class _PassiveSystem:
    """First-order form y' = A y + F(v) of the passive joints in normalised time v, y = (q_p, dq_p/dv)."""

    A: np.ndarray  # (2m, 2m)
    eigvals: np.ndarray  # (2m,) complex
    modes: np.ndarray | None  # (2m, 2m) complex, None if defective
    modes_inv: np.ndarray | None
    Maa_inv: np.ndarray  # (n_a, n_a)
    Map: np.ndarray  # (n_a, m)
    forcing_gain: np.ndarray  # (2m, n_a): F = forcing_gain @ tau


def _passive_system(arm, half: float) -> _PassiveSystem:
    """The passive joints' first-order system in the normalised time v (``t = half * (v + 1)``)."""
    n_a, m = arm.n_motors, arm.n_passive
    M = arm.mass_matrix
    Maa, Map, Mpa, Mpp = M[:n_a, :n_a], M[:n_a, n_a:], M[n_a:, :n_a], M[n_a:, n_a:]
    Maa_inv = np.linalg.inv(Maa)
    S = Mpp - Mpa @ Maa_inv @ Map
    S_inv = np.linalg.inv(S)
    Kp, Cp = np.diag(arm.stiffness), np.diag(arm.damping)
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-half * half * S_inv @ Kp, -half * S_inv @ Cp]])
    gain = np.vstack([np.zeros((m, n_a)), -half * half * S_inv @ Mpa @ Maa_inv])
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) > MODAL_CONDITION_LIMIT:
        V = V_inv = None
    else:
        V_inv = np.linalg.inv(V)
    return _PassiveSystem(A, lam, V, V_inv, Maa_inv, Map, gain)


def _particular(A: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Polynomial solution Y(v) = sum_k Y_k v^k of Y' = A Y + F(v); F and result (2m, d)."""
    d = F.shape[1]
    Y = np.zeros((A.shape[0], d))
    A_inv = np.linalg.inv(A)  # 2m x 2m, invertible: the springs make the passive system non-singular
    nxt = np.zeros(A.shape[0])
    for k in range(d - 1, -1, -1):  # (k+1) Y_{k+1} = A Y_k + F_k
        Y[:, k] = A_inv @ ((k + 1) * nxt - F[:, k])
        nxt = Y[:, k]
    return Y


def _free_response(system: _PassiveSystem, y0: np.ndarray, u: np.ndarray) -> np.ndarray:
    """expm(A w) y0 for every w (N,), shape (N, 2m)."""
    if system.modes is not None:
        coeff = system.modes_inv @ y0
        return np.real((np.exp(np.outer(u, system.eigvals)) * coeff) @ system.modes.T)
    return np.einsum("nij,j->ni", linalg.expm(u[:, None, None] * system.A), y0)


def _modal_amplitude(system: _PassiveSystem, y: np.ndarray, m: int) -> float:
    """Largest envelope amplitude of the passive joints' free vibration from state y (rad)."""
    if system.modes is None:
        return float(np.max(np.abs(y[:m])))
    contrib = np.abs(system.modes[:m] * (system.modes_inv @ y))  # (m, 2m): each pair counted twice
    return float(np.max(contrib.sum(axis=1)))


class ClosedFormMotion:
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
        self._Y = _particular(self.system.A, self.system.forcing_gain @ tau_v)
        self._y0 = np.concatenate([plan.q_start[n_a:], np.zeros(m)])  # at rest at v = -1
        self._Y_start = polyval_rows(self._Y, np.array([-1.0]))[0]
        self._int1 = polyint_rows(tau_v) * half  # int_0^t tau dt
        self._int2 = polyint_rows(polyint_rows(tau_v)) * half * half  # twice
        self._coupling = self.system.Map.T @ self.system.Maa_inv.T  # (m, n_a)
        q_end, dq_end, y_end = self._forced(np.array([1.0]))
        self.q_end, self.dq_end, self._y_end = q_end[0], dq_end[0], y_end[0]

    def _forced(self, v: np.ndarray):
        """Joint angles and velocities (N, n), passive state (N, 2m), for -1 <= v <= 1."""
        half, m, n_a = self.plan.half, self._m, self._n_a
        V = powers(v, max(self._Y.shape[1], self._int2.shape[1]) - 1)
        y = polyval_rows(self._Y, v, V) + _free_response(self.system, self._y0 - self._Y_start, v + 1.0)
        qp, dqp = y[:, :m], y[:, m:] / half
        qa0 = self.plan.q_start[:n_a]
        Maa_inv_T = self.system.Maa_inv.T
        qa = qa0 + polyval_rows(self._int2, v, V) @ Maa_inv_T - (qp - self._y0[:m]) @ self._coupling
        dqa = polyval_rows(self._int1, v, V) @ Maa_inv_T - dqp @ self._coupling
        return np.hstack([qa, qp]), np.hstack([dqa, dqp]), y

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times ``t`` (N,) >= 0; each (N, n) (rad, rad/s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        half, m, n_a = self.plan.half, self._m, self._n_a
        v = self.plan.normalised_time(t)
        q = np.empty((t.size, self.arm.n_links))
        dq = np.empty_like(q)
        inside = v <= 1.0
        q[inside], dq[inside], _ = self._forced(v[inside])
        if not np.all(inside):
            dv = v[~inside] - 1.0
            y = _free_response(self.system, self._y_end, dv)
            qp, dqp = y[:, :m], y[:, m:] / half
            elapsed = dv[:, None] * half
            qe, dqe = self.q_end, self.dq_end
            qa = qe[:n_a] + dqe[:n_a] * elapsed - (qp - qe[n_a:] - dqe[n_a:] * elapsed) @ self._coupling
            dqa = dqe[:n_a] - (dqp - dqe[n_a:]) @ self._coupling
            q[~inside], dq[~inside] = np.hstack([qa, qp]), np.hstack([dqa, dqp])
        return q, dq

    def q(self, t) -> np.ndarray:
        """Joint angles at times ``t``, shape (N, n) (rad)."""
        return self.state(t)[0]

    def theta(self, t) -> np.ndarray:
        """Absolute link angles at times ``t``, shape (N, n) (rad)."""
        return np.cumsum(self.state(t)[0], axis=1)

    @property
    def residual_amplitude(self) -> float:
        """Largest envelope amplitude of the passive joints' free vibration after ``tf`` (rad)."""
        return _modal_amplitude(self.system, self._y_end, self._m)


def simulate(
    plan: Plan,
    t: np.ndarray | None = None,
    *,
    samples: int = 1000,
    t_after: float = 0.0,
    linear_range: float | None = None,
    motion: ClosedFormMotion | None = None,
) -> SimulationResult:
    """Simulate eq. (1) under the planned torques from the planned start state, in closed form.

    Parameters
    ----------
    plan : Plan
    t : ndarray, shape (N,), optional
        Times (s), ascending, >= 0.  Default: ``samples`` points on
        ``[0, tf + t_after]``.
    samples : int
        Number of samples if ``t`` is not given (>= 2).
    t_after : float
        How long to continue past ``tf`` with zero torque (s).
    linear_range : float, optional
        Spring's linear range (rad); a :class:`SpringRangeWarning` is issued
        when a passive joint exceeds it.
    motion : ClosedFormMotion, optional
        The plan's motion if already built (it is then not built again).

    Returns
    -------
    SimulationResult
    """
    t = _time_grid(plan, t, samples, t_after)
    motion = ClosedFormMotion(plan) if motion is None else motion
    q, dq = motion.state(t)
    return _result(plan, t, q, dq, motion.q_end, motion.dq_end, motion.residual_amplitude, "closed-form",
                   linear_range)


def _time_grid(plan: Plan, t, samples: int, t_after: float) -> np.ndarray:
    if t is None:
        if not isinstance(samples, (int, np.integer)) or samples < 2:
            raise FlatarmError(f"samples = {samples!r} must be an integer >= 2")
        t_after = check_nonnegative("t_after", t_after, unit="s")
        return np.linspace(0.0, plan.tf + t_after, int(samples))
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.size < 1 or not np.all(np.isfinite(t)) or np.any(t < 0) or np.any(np.diff(t) < 0):
        raise FlatarmError("t must be finite, non-negative and ascending (s)")
    return t


def _result(plan, t, q, dq, q_end, dq_end, amplitude, method, linear_range) -> SimulationResult:
    arm = plan.arm
    tips, backs = tip_and_back_end(arm, np.vstack([q, q_end, plan.q_end]))
    tip, back, tip_end, tip_target = tips[:-2], backs[:-2], tips[-2:-1], tips[-1:]
    if linear_range is not None:
        check_positive("linear_range", linear_range, unit="rad")
        peak = float(np.max(np.abs(q[:, arm.n_motors:])))
        if peak > linear_range:
            warnings.warn(f"passive joint reaches |q| = {peak:.3f} rad, beyond the spring's linear range "
                          f"{linear_range:.3f} rad", SpringRangeWarning, stacklevel=3)
    torque = plan.torque(t)
    return SimulationResult(
        t=t, q=q, dq=dq, torque=torque, tip=tip, back_end=back,
        final_joint_error=q_end - plan.q_end, final_velocity=dq_end,
        final_tip_error=float(np.linalg.norm(tip_end[0] - tip_target[0])),
        residual_amplitude=amplitude, method=method,
    )


# ---------------------------------------------------------------------------
# ODE path


def simulate_ode(
    plan: Plan,
    t: np.ndarray | None = None,
    *,
    samples: int = 1000,
    t_after: float = 0.0,
    extra_torque: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-14,
    method: str = "DOP853",
    linear_range: float | None = None,
) -> SimulationResult:
    """Integrate eq. (1) with ``scipy.integrate.solve_ivp``: the independent check of :func:`simulate`.

    Parameters
    ----------
    extra_torque : callable, optional
        ``extra_torque(t, q, dq) -> (n,)`` generalised joint torques added to
        the right-hand side (N m): gravity, a nonlinear spring correction,
        Coulomb friction.
    rtol, atol : float
        Integrator tolerances.
    """
    t = _time_grid(plan, t, samples, t_after)
    arm = plan.arm
    n, n_a = arm.n_links, arm.n_motors
    M_inv = np.linalg.inv(arm.mass_matrix)
    K, C = arm.stiffness_matrix, arm.damping_matrix
    tau_poly = plan.torque_poly()

    def rhs(time, x):
        q, dq = x[:n], x[n:]
        force = -C @ dq - K @ q
        if time <= plan.tf:
            force[:n_a] += polyval_rows(tau_poly, plan.normalised_time([time]))[0]
        if extra_torque is not None:
            force = force + np.asarray(extra_torque(time, q, dq), dtype=float)
        return np.concatenate([dq, M_inv @ force])

    x0 = np.concatenate([plan.q_start, np.zeros(n)])
    t_end = max(t[-1], plan.tf)
    # integrate in two pieces so the torque switch-off at tf is a step boundary
    first = integrate.solve_ivp(rhs, (0.0, plan.tf), x0, method=method, rtol=rtol, atol=atol,
                                dense_output=True)
    ok, msg = first.success, first.message
    x_tf = first.y[:, -1]
    second = None
    if t_end > plan.tf:
        second = integrate.solve_ivp(rhs, (plan.tf, t_end), x_tf, method=method, rtol=rtol, atol=atol,
                                     dense_output=True)
        ok, msg = ok and second.success, second.message if not second.success else msg
    x = np.empty((t.size, 2 * n))
    inside = t <= plan.tf
    x[inside] = first.sol(t[inside]).T
    if np.any(~inside):
        x[~inside] = second.sol(t[~inside]).T
    amplitude = _modal_amplitude(_passive_system(arm, plan.half),
                                 np.concatenate([x_tf[n_a:n], x_tf[n + n_a:] * plan.half]), arm.n_passive)
    res = _result(plan, t, x[:, :n], x[:, n:], x_tf[:n], x_tf[n:], amplitude, "ode", linear_range)
    if not ok:
        return replace(res, success=False, status=-1, message=str(msg))
    return res


# ---------------------------------------------------------------------------
# figures of merit


@dataclass(frozen=True)
class Merit:
    """Figures of merit of a planned and simulated motion.

    Attributes
    ----------
    torque_cost : float
        ``sum_i int_0^tf tau_i^2 dt`` (N^2 m^2 s), section 5.
    peak_torque, rms_torque : ndarray, shape (n - m,)
        Per motor (N m).
    energy : ndarray, shape (n - m,)
        ``int_0^tf |tau_i q_i'| dt`` per motor along the planned motion (J).
    max_abs_passive : ndarray, shape (m,)
        Largest |q| of each passive joint in the simulation (rad).
    """

    torque_cost: float
    peak_torque: np.ndarray
    rms_torque: np.ndarray
    energy: np.ndarray
    max_abs_passive: np.ndarray


def _abs_integral(coef: np.ndarray) -> float:
    """Exact ``int_{-1}^{1} |p(v)| dv`` of a polynomial: split at its real roots in (-1, 1)."""
    coef = np.trim_zeros(coef, "b")
    if coef.size == 0:
        return 0.0
    roots = P.polyroots(coef) if coef.size > 1 else np.array([])
    real = np.sort(roots.real[(np.abs(roots.imag) < 1e-9) & (roots.real > -1) & (roots.real < 1)])
    knots = np.concatenate([[-1.0], real, [1.0]])
    antider = P.polyint(coef)
    return float(np.sum(np.abs(np.diff(P.polyval(knots, antider)))))


def _abs_max(coef: np.ndarray) -> float:
    """Exact ``max_{-1<=v<=1} |p(v)|``: at the ends or a root of p' in (-1, 1)."""
    d = P.polyder(coef)
    roots = P.polyroots(d) if np.any(d) and d.size > 1 else np.array([])
    inside = (np.abs(roots.imag) < 1e-9) & (roots.real > -1) & (roots.real < 1)
    cand = np.concatenate([[-1.0, 1.0], roots.real[inside]])
    return float(np.max(np.abs(P.polyval(cand, coef))))


def figures_of_merit(plan: Plan, result: SimulationResult) -> Merit:
    """Torque cost, peak and RMS torques, energy and passive-joint excursion.

    Torque cost, peaks, RMS and energy are exact (polynomial roots and
    integrals over the plan); the passive excursion is read off ``result``.
    """
    tau = plan.torque_poly()
    dq = plan.q_poly(1)[: plan.arm.n_motors]
    cost = plan.torque_integrals()
    return Merit(
        torque_cost=float(cost.sum()),
        peak_torque=np.array([_abs_max(r) for r in tau]),
        rms_torque=np.sqrt(cost / plan.tf),
        energy=np.array([_abs_integral(P.polymul(a, b)) for a, b in zip(tau, dq)]) * plan.half,
        max_abs_passive=np.max(np.abs(result.q[:, plan.arm.n_motors:]), axis=0),
    )


__all__ = ["ClosedFormMotion", "SimulationResult", "Merit", "SpringRangeWarning", "simulate", "simulate_ode",
           "figures_of_merit"]
