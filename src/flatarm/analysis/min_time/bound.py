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
from scipy import sparse
from scipy.linalg import expm
from scipy.optimize import linprog
from scipy.special import lambertw

from ...base.errors import FlatarmError
from .bracket import guided_bisect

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


def _torque_program(Phi, Gam, x0, x1, intervals: int, limit):
    """The linear program of one tf under torque limits alone: least scale ``lam`` of the limits at which
    piecewise-constant torques move the arm from ``x0`` to rest at ``x1``; the tf is feasible when ``lam <= 1``.

    Its variables are the torques ``u_k`` (``intervals`` x n_a, interval-major) and ``lam``: the end state is
    ``Phi^K x0 + sum_k Phi^(K-1-k) Gam u_k``, 2n dense equality rows, and ``|u_k| <= lam limit`` two terms a row.
    Returns (c, A_ub, b_ub, A_eq, b_eq, bounds) for ``linprog``.
    """
    K, n_a = intervals, Gam.shape[1]
    rows, block, end = np.empty((Gam.shape[0], K * n_a)), Gam, np.asarray(x0, float)
    for k in range(K - 1, -1, -1):  # Phi^(K-1-k) Gam, from the last interval back
        rows[:, k * n_a:(k + 1) * n_a] = block
        block, end = Phi @ block, Phi @ end
    scale = sparse.csr_matrix(-np.tile(limit, K)[:, None])
    a_ub = sparse.vstack([sparse.hstack([sparse.identity(K * n_a), scale]),
                          sparse.hstack([-sparse.identity(K * n_a), scale])], format="csc")
    c = np.zeros(K * n_a + 1)
    c[-1] = 1.0
    return (c, a_ub, np.zeros(2 * K * n_a), np.hstack([rows, np.zeros((rows.shape[0], 1))]), x1 - end,
            [(None, None)] * (K * n_a) + [(0, None)])


def _program(Phi, Gam, x0, x1, intervals: int, n: int, limit, lines):
    """The linear program of one tf with DC motor lines: least scale ``lam`` of the torque limits and the lines'
    ``T`` at which piecewise-constant torques move the arm from ``x0`` to rest at ``x1``; the tf is feasible when
    ``lam <= 1``.

    Its variables are the torques ``u_k`` (``intervals`` x n_a, interval-major), the states at the inner nodes
    (``intervals - 1`` x 2n) and ``lam``: the dynamics ``x_{k+1} = Phi x_k + Gam u_k`` are equality rows of a few
    terms each and every line row ``+-u_k +- s omega_k <= lam T`` holds three (``omega_k``, the mean of the motor
    joint's speeds at the interval's ends), a sparse program where the torques alone made the states, and so the
    rows, dense (2.5 times faster at 120 intervals).  Returns (c, A_ub, b_ub, A_eq, b_eq, bounds) for ``linprog``.

    The midpoint rule: the piecewise-constant torque that follows the line at
    each interval's middle speed converges to the continuous one as h^2 (at
    both ends instead, a restriction, it converges as h: on the paper arm
    0.5664, 0.5639, 0.5627 s at 60, 120, 240 intervals, against 0.56170,
    0.56155, 0.56152 s by the midpoint).
    """
    K, N, n_a = intervals, 2 * n, Gam.shape[1]
    nu, nx = K * n_a, (K - 1) * N
    nodes = sparse.kron(sparse.eye(K, K - 1, k=-1), sparse.identity(N)) - sparse.kron(sparse.eye(K, K - 1), Phi)
    a_eq = sparse.hstack([sparse.kron(sparse.identity(K), -Gam), nodes, sparse.csr_matrix((K * N, 1))])
    b_eq = np.zeros(K * N)
    b_eq[:N], b_eq[-N:] = Phi @ x0, -x1  # x_1 - Gam u_0 = Phi x_0 and Phi x_{K-1} + Gam u_{K-1} = x_K
    torque = sparse.hstack([sparse.identity(nu), sparse.csr_matrix((nu, nx))])
    rows, b_ub, scale = [], [], np.tile(limit, K)
    finite = np.isfinite(scale)
    for sign in (1.0, -1.0):  # |u_k| <= lam limit
        rows.append(sparse.hstack([sign * torque, sparse.csr_matrix(-np.where(finite, scale, 0.0)[:, None])])
                    .tocsr()[finite])
        b_ub.append(np.zeros(int(finite.sum())))
    if lines is not None:
        T, slope = (np.tile(v, K) for v in lines)
        pick = np.zeros((n_a, N))
        pick[np.arange(n_a), n + np.arange(n_a)] = 1.0  # the motor joints' speeds of a state
        mean = sparse.kron(0.5 * (sparse.eye(K, K - 1) + sparse.eye(K, K - 1, k=-1)), pick)  # (K n_a, nx)
        end_speeds = np.zeros(nu)
        end_speeds[:n_a] += 0.5 * x0[n:n + n_a]
        end_speeds[-n_a:] += 0.5 * x1[n:n + n_a]
        speed = sparse.hstack([sparse.csr_matrix((nu, nu)), sparse.diags(slope) @ mean])
        for su in (1.0, -1.0):
            for sw in (1.0, -1.0):
                rows.append(sparse.hstack([su * torque + sw * speed, sparse.csr_matrix(-T[:, None])]))
                b_ub.append(-sw * slope * end_speeds)
    c = np.zeros(nu + nx + 1)
    c[-1] = 1.0
    bounds = [(None, None)] * (nu + nx) + [(0, None)]
    return c, sparse.vstack(rows, format="csc"), np.concatenate(b_ub), a_eq.tocsc(), b_eq, bounds


def bang_bang_bound(arm, q_start, q_end, torque_nm=None, *, motors=None, intervals: int = 120, tol: float = 1e-4,
                    tf_high: float | None = None) -> float:
    """Shortest tf of any piecewise-constant torque within the limits that ends at rest, without vibration (s).

    A linear program per tf (HiGHS): ``intervals`` constant torques per
    motor, bounded by ``torque_nm`` (and by each motor line's ``T``), whose
    exact (zero-order-hold) response of the linear arm ends at ``q_end`` with
    every joint at rest; with ``motors`` (a :class:`flatarm.model.limits.MotorLine`
    per motor) each interval's torque also keeps ``|tau| + s |omega| <= T``
    at the motor joint's mean speed over its interval (the midpoint rule:
    it converges as h^2 in the intervals' width h).  Each program finds the
    least scale of the limits that reaches the target in tf, a smooth
    function of tf whose crossing of 1 regula falsi finds, guiding the
    bisection on tf to ``tol``.  No input within the limits is faster (to the
    resolution of the intervals), so it bounds every smooth plan from below.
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
    lines = (line_torque, slope) if motors is not None else None
    scales: dict = {}

    def scale(tf):  # the least scale of the limits that reaches the target at rest in tf; inf if the program fails
        if tf not in scales:
            Phi, Gam = _zero_order_hold(arm, tf / intervals)
            c, a_ub, b_ub, a_eq, b_eq, bounds = (_program(Phi, Gam, x0, x1, intervals, n, limit, lines) if lines
                                                 else _torque_program(Phi, Gam, x0, x1, intervals, limit))
            res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
            scales[tf] = float(res.x[-1]) if res.status == 0 else math.inf
        return scales[tf]

    return _shortest(scale, tf_high or 1.0, tol)


def _shortest(scale, hi: float, tol: float) -> float:
    """The shortest tf (s) with ``scale(tf) <= 1``, to ``tol``: doubled up from ``hi`` until feasible, halved down,
    then bisected, guided by regula falsi on the scale (:func:`~flatarm.analysis.min_time.bracket.guided_bisect`)."""
    while not scale(hi) <= 1.0:
        hi *= 2.0
        if hi > 1e4:
            raise FlatarmError("bang-bang bound: no motion time up to 1e4 s reaches the target within the limits")
    lo = hi / 2.0
    while scale(lo) <= 1.0 and lo > 1e-6:
        hi, lo = lo, lo / 2.0
    return guided_bisect(scale, lo, hi, tol)[1]
