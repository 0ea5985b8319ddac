"""Minimum motion time within the limits: the shortest smooth plan, and the bang-bang bound beside it.

The usage of a plan is, for each limit, its continuous peak over the limit
(torque, joint speed, passive deflection); a plan is feasible when every
usage is <= 1.  :func:`min_time` scans tf on a geometric grid (peaks need
not fall monotonically with tf: a spring can make a longer motion swing
more), brackets the shortest feasible tf and bisects it to ``tol``.

Without free coefficients the plan is the scenario's own polynomial.  With
``extra_terms`` the flat outputs get free coefficients, the torques (and
speeds, and deflections) are linear in them, and for a given tf the plan
using the least of its limits is a linear program (HiGHS); bisection on tf
then gives the shortest plan of that degree.  :func:`bang_bang_bound` is the
time-optimal zero-vibration bound for the same torque limits: a linear
program over piecewise-constant torques on the exact linear arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import FlatarmError
from .extrema import max_abs
from .limits import Limits
from .parameters import TIME_SCALE_RANGE

#: Samples of the motion the linear program constrains (the continuous peak is checked after).
LP_SAMPLES = 256
#: Grid of the scan of tf before bisection.
SCAN_POINTS = 40


@dataclass(frozen=True, eq=False)  # holds a plan: compare by identity
class MinTime:
    """The shortest feasible motion found.

    Attributes
    ----------
    tf : float
        Shortest feasible motion time (s); ``tf - tol`` is infeasible.
    stiffness : tuple of float
        Passive joint stiffness of the plan (N m/rad).
    plan : Plan
    usage : dict
        Peak over limit per limit name ('torque_nm', 'speed_rad_s', 'passive_range_rad'), at ``tf``.
    limiting : str
        The limit with the largest usage (the active one).
    usage_below : float
        Largest usage at ``tf - tol`` (> 1: a shorter motion violates a limit).
    evaluations : int
        Plans made during the search.
    """

    tf: float
    stiffness: tuple[float, ...]
    plan: object
    usage: dict
    limiting: str
    usage_below: float
    evaluations: int

    @property
    def peak_torque(self) -> np.ndarray:
        """Continuous peak abs(torque) per motor at ``tf`` (N m)."""
        return max_abs(self.plan.torque, 0.0, self.plan.tf)

    def summary(self, bound_tf: float | None = None) -> dict:
        """JSON keys: ``tf_s``, the stiffness, ``peak_torque_nm``, ``limiting``, usages, the bound and the ratio."""
        from .parameters import with_legacy_keys

        k = list(self.stiffness)
        out = {"tf_s": self.tf, "stiffness_nm_per_rad": k[0] if len(k) == 1 else k,
               "peak_torque_nm": self.peak_torque.tolist(), "limiting": self.limiting, "usage": self.usage,
               "usage_below": self.usage_below, "evaluations": self.evaluations}
        if bound_tf is not None:
            out.update(bound_tf_s=bound_tf, ratio_to_bound=self.tf / bound_tf)
        return with_legacy_keys(out)


def usage(plan, limits: Limits) -> dict:
    """Peak over limit of each limit the plan is subject to (continuous peaks over [0, tf]), largest per limit."""
    out = {}
    if limits.torque_nm is not None:
        out["torque_nm"] = float(np.max(max_abs(plan.torque, 0.0, plan.tf) / np.asarray(limits.torque_nm)))
    if limits.speed_rad_s is not None:
        speed = max_abs(lambda t: plan.q(t, 1), 0.0, plan.tf)
        out["speed_rad_s"] = float(np.max(speed / np.asarray(limits.speed_rad_s)))
    if limits.passive_range_rad is not None:
        passive = max_abs(lambda t: plan.q(t)[:, plan.arm.n_motors:], 0.0, plan.tf)
        out["passive_range_rad"] = float(np.max(passive / np.asarray(limits.passive_range_rad)))
    if not out:
        raise FlatarmError("minimum time needs a torque, speed or passive-range limit (--torque-limit or [limits])")
    return out


def _planner(scenario, tf: float, extra_terms: int):
    from .planning import flat_planner
    from .via import add_via_conditions, free_terms

    free = free_terms(scenario.arm, scenario.via, extra_terms)
    planner = flat_planner(scenario.arm, scenario.q_start, scenario.q_end, tf, damping_model=scenario.damping_model,
                           smoothness=scenario.smoothness, free=free)
    add_via_conditions(planner, scenario.arm, scenario.via)
    return planner


def _linear_rows(planner, limits: Limits, t: np.ndarray):
    """The limited quantities at ``t`` as ``base + G w`` over the free coefficients, each row over its limit."""
    from .planning import linearised

    def quantities(plan):
        parts = []
        if limits.torque_nm is not None:
            parts.append(plan.torque(t) / np.asarray(limits.torque_nm))
        if limits.speed_rad_s is not None:
            parts.append(plan.q(t, 1) / np.asarray(limits.speed_rad_s))
        if limits.passive_range_rad is not None:
            parts.append(plan.q(t)[:, planner.spec["arm"].n_motors:] / np.asarray(limits.passive_range_rad))
        return np.hstack(parts).reshape(-1)

    return linearised(planner, quantities)


def least_usage_plan(scenario, tf: float, limits: Limits, extra_terms: int):
    """The plan of ``tf`` whose largest sampled abs(quantity) / limit is least (a linear program), and its usage."""
    from scipy.optimize import linprog

    from .planning import plan_from

    planner = _planner(scenario, tf, extra_terms)
    t = np.linspace(0.0, tf, LP_SAMPLES)[1:-1]
    base, G = _linear_rows(planner, limits, t)
    k = planner.size
    scale = np.maximum(np.abs(G).max(axis=0), 1e-300)  # columns of unit size, for HiGHS
    ones = np.ones((len(base), 1))
    A_ub = np.vstack([np.hstack([G / scale, -ones]), np.hstack([-G / scale, -ones])])
    b_ub = np.concatenate([-base, base])
    A_eq = np.array([np.r_[c.row / scale, 0.0] for c in planner.conditions]).reshape(-1, k + 1)
    b_eq = np.array([c.value for c in planner.conditions])
    res = linprog(np.r_[np.zeros(k), 1.0], A_ub=A_ub, b_ub=b_ub, A_eq=A_eq if len(b_eq) else None,
                  b_eq=b_eq if len(b_eq) else None, bounds=[(None, None)] * k + [(0, None)], method="highs")
    if res.status != 0:
        raise FlatarmError(f"minimum time: the linear program at tf = {tf:.6g} s failed: {res.message}")
    plan = plan_from(planner, res.x[:k] / scale)
    return plan, usage(plan, limits)


def _evaluate(scenario, tf: float, limits: Limits, extra_terms: int):
    if extra_terms == 0:
        plan = scenario.with_changes(tf=tf).plan()
        return plan, usage(plan, limits)
    return least_usage_plan(scenario, tf, limits, extra_terms)


def min_time(scenario, limits: Limits | None = None, *, extra_terms: int = 0, tol: float = 1e-4) -> MinTime:
    """The shortest tf whose plan stays within ``limits`` (default: the scenario's), to ``tol`` seconds.

    Parameters
    ----------
    scenario : Scenario
        The arm, the motion and its via points; its spring is kept.
    limits : Limits, optional
        Torque, speed and passive-range limits (clearance is not used here).
    extra_terms : int
        Free coefficients per flat output: 0 for the scenario's own
        polynomial, more for the least-usage plan of that degree.
    tol : float
        Width of the final bracket (s).

    Returns
    -------
    MinTime

    Raises
    ------
    FlatarmError
        If no motion time in flatarm's range meets the limits.
    """
    limits = scenario.limits if limits is None else limits
    limits.check_arm(scenario.arm)
    period = scenario.arm.natural_period
    lo_bound, hi_bound = TIME_SCALE_RANGE[0] * period, TIME_SCALE_RANGE[1] * period
    count = [0]

    def worst(tf):
        count[0] += 1
        plan, use = _evaluate(scenario, tf, limits, extra_terms)
        return plan, use, max(use.values())

    hi = min(max(scenario.tf, lo_bound * 10), hi_bound)
    while worst(hi)[2] > 1.0:
        if hi >= hi_bound:
            raise FlatarmError(f"no motion time up to {hi_bound:.6g} s ({TIME_SCALE_RANGE[1]:g} natural periods) meets "
                               "the limits")
        hi = min(hi * 2.0, hi_bound)
    grid = np.geomspace(max(hi / 50.0, lo_bound), hi, SCAN_POINTS)
    feasible = [worst(tf)[2] <= 1.0 for tf in grid]
    first = feasible.index(True)
    if first == 0:
        raise FlatarmError(f"the limits hold down to tf = {grid[0]:.6g} s, the shortest motion searched "
                           f"({grid[0] / period:.3g} natural periods): they do not bound the motion time")
    a, b = float(grid[first - 1]), float(grid[first])  # a infeasible, b feasible
    while b - a > tol:
        mid = 0.5 * (a + b)
        a, b = (a, mid) if worst(mid)[2] <= 1.0 else (mid, b)
    plan, use, _ = worst(b)
    below = worst(max(b - tol, lo_bound))[2]
    return MinTime(b, scenario.arm.stiffness, plan, use, max(use, key=use.get), below, count[0])


def min_time_over_stiffness(scenario, stiffness_range: tuple[float, float], limits: Limits | None = None, *,
                            extra_terms: int = 0, tol: float = 1e-4, points: int = 9) -> MinTime:
    """The shortest feasible tf with the stiffness free in ``stiffness_range`` (N m/rad): a scan, then refinement."""
    from scipy.optimize import minimize_scalar

    lo, hi = (float(x) for x in stiffness_range)
    if not (0 < lo < hi and math.isfinite(hi)):
        raise FlatarmError(f"stiffness range = {list(stiffness_range)} must be two finite numbers 0 < low < high")
    best: dict = {}

    def solve(log_k):
        k = float(np.exp(log_k))
        try:
            result = min_time(scenario.with_changes(stiffness=k), limits, extra_terms=extra_terms, tol=tol)
        except FlatarmError:
            return math.inf
        if "result" not in best or result.tf < best["result"].tf:
            best["result"] = result
        best["evaluations"] = best.get("evaluations", 0) + result.evaluations
        return result.tf

    grid = np.linspace(math.log(lo), math.log(hi), points)
    times = [solve(x) for x in grid]
    if not np.isfinite(min(times)):
        raise FlatarmError(f"no stiffness in [{lo:g}, {hi:g}] N m/rad gives a motion within the limits")
    i = int(np.argmin(times))
    minimize_scalar(solve, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, points - 1)]), method="bounded",
                    options={"xatol": 1e-3})
    result = best["result"]
    return MinTime(result.tf, result.stiffness, result.plan, result.usage, result.limiting, result.usage_below,
                   best["evaluations"])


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
