"""The bang-bang bound: no torque within the limits (a torque bound, DC motor lines) moves the linear arm rest to rest
faster.

:func:`bang_bang_bound` is a linear program over piecewise-constant torques
on the exact linear arm; with motor lines the torque of each interval also
keeps ``|tau| + s |omega| <= T`` at the motor joint's mean speed over its
interval (the speeds at the nodes are linear in the torques).  :func:`line_rest_to_rest_time`
is the closed form of one inertia under one line, the bound's check in the
rigid limit.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm
from scipy.optimize import linprog
from scipy.special import lambertw

from ...base.errors import FlatarmError

#: Newton steps polishing the Lambert-W root of :func:`line_rest_to_rest_time` (each doubles its digits; the
#: Lambert W itself loses digits near its branch point, i.e. for short moves).
NEWTON_STEPS = 3


def line_rest_to_rest_time(inertia_kg_m2: float, angle_rad: float, line) -> float:
    """Shortest rest-to-rest move of one inertia ``J`` by ``angle`` under ``|tau| <= T (1 - |omega| / W)`` (s).

    ``line`` is a :class:`flatarm.model.limits.MotorLine` (its joint-side ``T`` and
    ``W``).  The acceleration bound depends on the speed alone and is the
    same both ways, so the time-optimal law is bang-bang: accelerate along
    the line, ``J omega' = T (1 - omega / W)``, so ``omega = W (1 - exp(-t / tau))``
    with ``tau = J W / T`` and ``theta = W (t - tau (1 - exp(-t / tau)))``;
    then decelerate along it, the time reverse of the acceleration, which
    ends at rest after the same time and angle.  The switch is at half the
    angle: ``x - 1 + exp(-x) = c`` with ``x = t1 / tau`` and
    ``c = angle T / (2 J W^2)``, whose root is ``x = 1 + c + W0(-exp(-1 - c))``
    (Lambert's W), and ``tf = 2 tau x``.  Without the line (``W`` large)
    ``x ~ sqrt(2 c)`` and ``tf = 2 sqrt(angle J / T)``, the double integrator's.

    Parameters
    ----------
    inertia_kg_m2 : float
        The load's inertia about the joint (kg m^2), > 0.
    angle_rad : float
        The move (rad); its sign does not matter.
    line : MotorLine

    Returns
    -------
    float
        The motion time (s); 0 for no move.
    """

    if not (math.isfinite(inertia_kg_m2) and inertia_kg_m2 > 0 and math.isfinite(angle_rad)):
        raise FlatarmError(f"line_rest_to_rest_time: inertia = {inertia_kg_m2!r} kg m^2 must be finite and > 0, "
                           f"angle = {angle_rad!r} rad finite")
    T, W = line.load_stall_torque_nm, line.load_no_load_speed_rad_s
    tau, c = inertia_kg_m2 * W / T, abs(angle_rad) * T / (2.0 * inertia_kg_m2 * W ** 2)
    if c == 0.0:
        return 0.0
    x = max(1.0 + c + float(lambertw(-math.exp(-1.0 - c)).real), math.sqrt(2.0 * c))
    for _ in range(NEWTON_STEPS):  # x + expm1(-x) = c, without the cancellation of x - 1 + exp(-x)
        x -= (x + math.expm1(-x) - c) / -math.expm1(-x)
    return 2.0 * tau * x


def _zero_order_hold(arm, h: float):
    """``x_{k+1} = Phi x_k + Gam u_k`` of the linear arm (state ``(q, dq)``, 2n) with torques held over ``h`` (s)."""

    n, n_a = arm.n_links, arm.n_motors
    M_inv = np.linalg.inv(arm.mass_matrix)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-M_inv @ arm.stiffness_matrix, -M_inv @ arm.damping_matrix]])
    B = np.vstack([np.zeros((n, n_a)), M_inv[:, :n_a]])
    E = expm(np.block([[A, B], [np.zeros((n_a, 2 * n + n_a))]]) * h)
    return E[:2 * n, :2 * n], E[:2 * n, 2 * n:]


def _node_states(Phi, Gam, x0, intervals: int, n_a: int):
    """The state at every node as ``const + rows @ u`` (u: ``intervals`` x n_a torques, interval-major):
    const (K + 1, 2n), rows (K + 1, 2n, K n_a).  Built forward, one interval at a time (a recursion)."""
    X, c = np.zeros((len(x0), intervals * n_a)), np.asarray(x0, float)
    consts, rows = [c], [X]
    for k in range(intervals):
        X = Phi @ X
        X[:, k * n_a:(k + 1) * n_a] += Gam
        c = Phi @ c
        consts.append(c), rows.append(X)
    return np.stack(consts), np.stack(rows)


def _line_rows(consts, rows, n: int, n_a: int, torque, slope):
    """``+-u_k +- s omega_k <= T`` for each interval k and motor, ``omega_k`` the mean of the motor joint's speeds at
    the interval's ends: A (4 K n_a, K n_a), b (4 K n_a,).

    The midpoint rule: the piecewise-constant torque that follows the line at
    each interval's middle speed converges to the continuous one as h^2 (at
    both ends instead, a restriction, it converges as h: on the paper arm
    0.5664, 0.5639, 0.5627 s at 60, 120, 240 intervals, against 0.56170,
    0.56155, 0.56152 s by the midpoint).
    """
    K = rows.shape[0] - 1
    U = np.eye(K * n_a).reshape(K, n_a, K * n_a)  # u_{k, i}
    speed_rows = 0.5 * (rows[:-1, n:n + n_a] + rows[1:, n:n + n_a]) * slope[:, None]  # s omega_k (K, n_a, K n_a)
    speed = 0.5 * (consts[:-1, n:n + n_a] + consts[1:, n:n + n_a]) * slope
    A = [(su * U + sw * speed_rows).reshape(-1, K * n_a) for su in (1.0, -1.0) for sw in (1.0, -1.0)]
    b = [(torque - sw * speed).reshape(-1) for _ in (1.0, -1.0) for sw in (1.0, -1.0)]
    return np.vstack(A), np.concatenate(b)


def bang_bang_bound(arm, q_start, q_end, torque_nm=None, *, motors=None, intervals: int = 120, tol: float = 1e-4,
                    tf_high: float | None = None) -> float:
    """Shortest tf of any piecewise-constant torque within the limits that ends at rest, without vibration (s).

    A linear program per tf (HiGHS): ``intervals`` constant torques per
    motor, bounded by ``torque_nm`` (and by each motor line's ``T``), whose
    exact (zero-order-hold) response of the linear arm ends at ``q_end`` with
    every joint at rest; with ``motors`` (a :class:`flatarm.model.limits.MotorLine`
    per motor) each interval's torque also keeps ``|tau| + s |omega| <= T``
    at the motor joint's mean speed over its interval (the midpoint rule:
    it converges as h^2 in the intervals' width h).  Bisection on
    tf to ``tol``.  No input within the limits is faster (to the resolution
    of the intervals), so it bounds every smooth plan from below.
    """

    n, n_a = arm.n_links, arm.n_motors
    if torque_nm is None and motors is None:
        raise FlatarmError("bang-bang bound: give a torque limit or motor lines (one per motor)")
    limit = np.full(n_a, np.inf) if torque_nm is None else np.broadcast_to(np.asarray(torque_nm, float), (n_a,))
    if motors is not None:
        if len(motors) != n_a:
            raise FlatarmError(f"bang-bang bound: motors has {len(motors)} motor line(s), needs {n_a} (one per motor)")
        line_torque = np.array([m.load_stall_torque_nm for m in motors])
        slope = np.array([m.slope_nm_s_per_rad for m in motors])
        limit = np.minimum(limit, line_torque)
    x0 = np.r_[np.asarray(q_start, float), np.zeros(n)]
    x1 = np.r_[np.asarray(q_end, float), np.zeros(n)]

    def feasible(tf):
        consts, rows = _node_states(*_zero_order_hold(arm, tf / intervals), x0, intervals, n_a)
        a_ub, b_ub = _line_rows(consts, rows, n, n_a, line_torque, slope) if motors is not None else (None, None)
        res = linprog(np.zeros(rows.shape[2]), A_ub=a_ub, b_ub=b_ub, A_eq=rows[-1], b_eq=x1 - consts[-1],
                      bounds=[(-lim, lim) for _ in range(intervals) for lim in limit], method="highs")
        return res.status == 0

    return _shortest(feasible, tf_high or 1.0, tol)


def _shortest(feasible, hi: float, tol: float) -> float:
    """The shortest feasible tf (s), to ``tol``: doubled up from ``hi`` until feasible, halved down, bisected."""
    while not feasible(hi):
        hi *= 2.0
        if hi > 1e4:
            raise FlatarmError("bang-bang bound: no motion time up to 1e4 s reaches the target within the limits")
    lo = hi / 2.0
    while feasible(lo) and lo > 1e-6:
        hi, lo = lo, lo / 2.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi
