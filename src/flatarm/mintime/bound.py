"""The bang-bang bound: no torque within the limits moves the linear arm rest to rest faster."""

from __future__ import annotations

import numpy as np

from ..errors import FlatarmError


def bang_bang_bound(arm, q_start, q_end, torque_nm, *, intervals: int = 120, tol: float = 1e-4,
                    tf_high: float | None = None) -> float:
    """Shortest tf of any piecewise-constant torque within ``torque_nm`` that ends at rest, without vibration.

    A linear program per tf (HiGHS): ``intervals`` constant torques per
    motor, bounded by the limits, whose exact (zero-order-hold) response of
    the linear arm ends at ``q_end`` with every joint at rest; bisection on
    tf to ``tol``.  No input within the limits is faster (to the resolution
    of the intervals), so it bounds every smooth plan from below.
    """
    from scipy.linalg import expm
    from scipy.optimize import linprog

    n, n_a = arm.n_links, arm.n_motors
    limit = np.broadcast_to(np.asarray(torque_nm, dtype=float), (n_a,))
    M_inv = np.linalg.inv(arm.mass_matrix)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-M_inv @ arm.stiffness_matrix, -M_inv @ arm.damping_matrix]])
    B = np.vstack([np.zeros((n, n_a)), M_inv[:, :n_a]])
    x0 = np.r_[np.asarray(q_start, float), np.zeros(n)]
    x1 = np.r_[np.asarray(q_end, float), np.zeros(n)]

    def feasible(tf):
        h = tf / intervals
        E = expm(np.block([[A, B], [np.zeros((n_a, 2 * n + n_a))]]) * h)
        Phi, Gam = E[:2 * n, :2 * n], E[:2 * n, 2 * n:]
        cols, power = [], np.eye(2 * n)
        for _ in range(intervals):  # x_N = Phi^N x0 + sum_k Phi^(N-1-k) Gam u_k, built from the last interval back
            cols.append(power @ Gam)
            power = power @ Phi
        G = np.hstack(cols[::-1])
        res = linprog(np.zeros(G.shape[1]), A_eq=G, b_eq=x1 - power @ x0,
                      bounds=[(-lim, lim) for _ in range(intervals) for lim in limit], method="highs")
        return res.status == 0

    hi = tf_high or 1.0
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
