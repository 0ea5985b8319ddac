"""The least-usage plan of one motion time: linear programs over a plan's free coefficients.

What a plan uses of its limits (:func:`usage`, the motors' torque with gravity's: :func:`motor_torque`); the
limited quantities as rows over the planner's free coefficients (its free terms evaluated as Chebyshev series,
gravity's torque linearised); the linear programs (HiGHS) and the exchange of their samples that makes their
level the continuous peak (:func:`least_usage_plan`).  :mod:`flatarm.analysis.min_time` searches the motion time.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from ...base.errors import FlatarmError
from ...base.extrema import local_extrema, max_abs
from ...dynamics.gravity import drive_torque, gravity_torque
from ...model.limits import Limits, line_peaks
from ...planning.plans import flat_planner, plan_from
from ...planning.robust import EXTRA_TERMS, add_robust_conditions
from ...planning.via import add_via_conditions, free_terms

#: Samples of the motion the first linear program constrains (the exchange adds the peaks it misses).
LP_SAMPLES = 256
#: Linear programs per motion time at most: rounds of the exchange of samples (and of gravity's linearisation).
LP_ROUNDS = 12
#: The exchange stops when the continuous peak is within this of the linear program's level (relative): far
#: below what the bisection's width (1e-4 s) changes in the usage (about 4e-4).
EXCHANGE_RTOL = 1e-6
#: The second linear program's level may exceed the first's by this (relative): room for HiGHS's tolerances.
LEVEL_SLACK = 1e-7
#: With gravity, a level this far above the threshold (relative) decides a tf infeasible before the
#: linearisation settles, once its last move is under a GRAVITY_CLEAR_STEPS-th of the distance: the level
#: would have to turn back by more than ten moves.  Nearer the threshold, only a settled level decides.
GRAVITY_CLEAR = 1.05
GRAVITY_CLEAR_STEPS = 10.0
#: Step of the central differences of gravity's torque in the joint angles (rad).
GRAVITY_STEP_RAD = 1e-6
#: Probe points of the continuous quantities in the exchange (their extrema are refined on the plan).
PROBE_POINTS = 2049
#: The screen of a motion time (:func:`exchange` with ``screen``) keeps every SCREEN_STRIDE-th sample of the first
#: linear program: fewer samples relax it, so its level still bounds every plan's continuous peak from below, at a
#: third of the program's cost (32 samples against 254: 9 ms against 27 ms at degree 14).  Far-infeasible times, most
#: of the scan's, are ruled out by it alone; nearer ones go on to the full program.
SCREEN_STRIDE = 8
#: The screen rules a time out only this far (relative) above the threshold: HiGHS's tolerances (1e-7) cannot then
#: make the full program's level, or its plan's peak, come out within the threshold.
SCREEN_MARGIN = 1e-6


def motor_torque(plan, scenario):
    """``torque(t) -> (N, n_motors)``: what the motors apply along ``plan`` (N m), gravity's included in a vertical
    plane (:func:`flatarm.dynamics.gravity.drive_torque`)."""

    return drive_torque(plan, g=scenario.gravity_m_s2, links=scenario.arm.links)


def usage(plan, limits: Limits, torque=None) -> dict:
    """Peak over limit of each limit the plan is subject to (continuous peaks over [0, tf]), largest per limit.

    ``torque(t) -> (N, n_motors)`` is the motors' torque along the plan (default ``plan.torque``; see
    :func:`motor_torque` for a vertical arm).
    """
    out = {}
    torque = plan.torque if torque is None else torque
    if limits.torque_nm is not None:
        peak = max_abs(torque, 0.0, plan.tf)
        out["torque_nm"] = float(np.max(peak / np.asarray(limits.torque_nm)))
    if limits.motors is not None:  # max (|tau| + s |omega|) / T, refined on the plan
        n_a = plan.arm.n_motors
        peak = line_peaks(limits.motors, torque, lambda t: plan.q(t, 1)[:, :n_a], 0.0, plan.tf)
        out["motors"] = float(np.max(peak / limits.line_torque_nm))
    if limits.speed_rad_s is not None:
        speed = max_abs(lambda t: plan.q(t, 1), 0.0, plan.tf)
        out["speed_rad_s"] = float(np.max(speed / np.asarray(limits.speed_rad_s)))
    if limits.passive_range_rad is not None:
        passive = max_abs(lambda t: plan.q(t)[:, plan.arm.n_motors:], 0.0, plan.tf)
        out["passive_range_rad"] = float(np.max(passive / np.asarray(limits.passive_range_rad)))
    if not out:
        raise FlatarmError("minimum time needs a torque, speed or passive-range limit, or motor lines (--torque-limit "
                           "or [limits])")
    return out


def end_error(plan) -> float:
    """Largest miss of the plan's end (rad, rad/s): angles off the target and speeds off zero at tf."""
    return float(max(np.abs(plan.q([plan.tf])[0] - plan.q_end).max(), np.abs(plan.q([plan.tf], 1)).max()))


def family_planner(scenario, tf: float, extra_terms: int):
    """The planner of ``tf``: the via points' and the robustness order's conditions, ``extra_terms`` more each."""

    k_z, k_y = free_terms(scenario.arm, scenario.via, extra_terms)
    order = scenario.robust_order
    planner = flat_planner(scenario.arm, scenario.q_start, scenario.q_end, tf, damping_model=scenario.damping_model,
                           smoothness=scenario.smoothness, free=(k_z + (2 * order + EXTRA_TERMS if order else 0), k_y))
    add_via_conditions(planner, scenario.arm, scenario.via)
    if order:
        add_robust_conditions(planner, scenario.arm, order, scenario.robust_drive)
    return planner


def _gravity_rows(scenario, q_rows, q_const, w0):
    """Gravity's motor torques linearised about ``w0``: rows (N, n_motors, size) and constants (N, n_motors)."""

    links, g, n_a = scenario.arm.links, scenario.gravity_m_s2, scenario.arm.n_motors
    q0 = q_const + q_rows @ w0
    steps = GRAVITY_STEP_RAD * np.eye(q0.shape[1])
    slope = np.stack([(gravity_torque(links, q0 + h, g) - gravity_torque(links, q0 - h, g))[:, :n_a]
                      / (2 * GRAVITY_STEP_RAD) for h in steps], axis=2)  # (N, n_motors, n): d tau_i / d q_j
    rows = np.einsum("nij,njk->nik", slope, q_rows)
    return rows, gravity_torque(links, q0, g)[:, :n_a] + np.einsum("nij,nj->ni", slope, q_const - q0)


def _limit_rows(planner, scenario, limits: Limits, t: np.ndarray, w0: np.ndarray):
    """The limited quantities at ``t`` (N,) over their limits as ``base + G w``: (M,) and (M, size).

    Built from the planner's rows (its free terms evaluated as Chebyshev series), not from plans' monomials;
    gravity's torque is linearised about the free coefficients ``w0``.
    """
    arm = scenario.arm
    n, n_a = arm.n_links, arm.n_motors
    need_angles = scenario.gravity_m_s2 or limits.passive_range_rad is not None
    joints = [planner.joint_row(j, t, 0, series=True) for j in range(n)] if need_angles else None
    rows, consts = [], []
    if limits.torque_nm is not None or limits.motors is not None:  # tau_i = sum over links l >= i of J_l theta_l''
        acc = [planner.link_row(link, t, 2, series=True) for link in range(n)]
        R = np.cumsum(np.stack([a[0] * J for a, J in zip(acc, arm.link_inertias)], 1)[:, ::-1], axis=1)[:, ::-1]
        c = np.cumsum(np.stack([a[1] * J for a, J in zip(acc, arm.link_inertias)], 1)[:, ::-1], axis=1)[:, ::-1]
        R, c = R[:, :n_a], c[:, :n_a]
        if scenario.gravity_m_s2:
            gr, gc = _gravity_rows(scenario, np.stack([j[0] for j in joints], 1), np.stack([j[1] for j in joints], 1),
                                   w0)
            R, c = R + gr, c + gc
    if limits.torque_nm is not None:
        limit = np.asarray(limits.torque_nm)
        rows.append(R / limit[:, None]), consts.append(c / limit)
    if limits.speed_rad_s is not None or limits.motors is not None:
        speed = [planner.joint_row(j, t, 1, series=True) for j in range(n)]
    if limits.motors is not None:  # the four lines +-tau +- s omega <= T as |tau + s omega| / T and |tau - s omega| / T
        T, slope = limits.line_torque_nm, limits.line_slope_nm_s_per_rad
        S = np.stack([s[0] for s in speed[:n_a]], 1) * slope[:, None]  # (N, n_motors, size): s omega
        d = np.stack([s[1] for s in speed[:n_a]], 1) * slope
        rows += [(R + S) / T[:, None], (R - S) / T[:, None]]
        consts += [(c + d) / T, (c - d) / T]
    if limits.speed_rad_s is not None:
        limit = np.broadcast_to(np.asarray(limits.speed_rad_s), (n,))
        rows.append(np.stack([s[0] for s in speed], 1) / limit[:, None])
        consts.append(np.stack([s[1] for s in speed], 1) / limit)
    if limits.passive_range_rad is not None:
        limit = np.broadcast_to(np.asarray(limits.passive_range_rad), (n - n_a,))
        rows.append(np.stack([j[0] for j in joints[n_a:]], 1) / limit[:, None])
        consts.append(np.stack([j[1] for j in joints[n_a:]], 1) / limit)
    return np.concatenate(consts, 1).reshape(-1), np.concatenate(rows, 1).reshape(-1, planner.size)


def _quantities(plan, scenario, limits: Limits):
    """``f(t) -> (N, M)``: the limited quantities of the plan over their limits, gravity's torque exact."""
    torque = motor_torque(plan, scenario)

    def f(t):
        parts = []
        if limits.torque_nm is not None:
            parts.append(torque(t) / np.asarray(limits.torque_nm))
        if limits.motors is not None:
            tau, s_omega = torque(t), plan.q(t, 1)[:, :plan.arm.n_motors] * limits.line_slope_nm_s_per_rad
            parts += [(tau + s_omega) / limits.line_torque_nm, (tau - s_omega) / limits.line_torque_nm]
        if limits.speed_rad_s is not None:
            parts.append(plan.q(t, 1) / np.asarray(limits.speed_rad_s))
        if limits.passive_range_rad is not None:
            parts.append(plan.q(t)[:, plan.arm.n_motors:] / np.asarray(limits.passive_range_rad))
        return np.hstack(parts)

    return f


def _solve_lp(planner, base: np.ndarray, G: np.ndarray, level: float | None = None) -> tuple[np.ndarray, float]:
    """Free coefficients minimising ``max abs(base + G w)`` under the planner's conditions, and that level.

    With ``level`` (the least one, from a first call), the polish instead: within ``level (1 + LEVEL_SLACK)``,
    the least sum of the abs quantities, so that only the samples the level needs sit at it (the first
    program's vertex can hold many more there, and the continuous peak between them above the level).
    Returns ``None, level`` if HiGHS's tolerances left the level a hair too low for the polish.
    """

    k, m = planner.size, len(base)
    scale = np.maximum(np.abs(G).max(axis=0, initial=0.0), 1e-300)  # columns of unit size, for HiGHS
    Gs = sparse.csc_matrix(G / scale)
    polish = level is not None
    extra = sparse.identity(m, format="csc") if polish else sparse.csc_matrix(np.ones((m, 1)))  # |base + G w| <= it
    rows = [(c.row / scale, c.value) for c in planner.conditions]
    a_eq = sparse.hstack([sparse.csc_matrix(np.array([r for r, _ in rows]).reshape(-1, k)),
                          sparse.csc_matrix((len(rows), extra.shape[1]))], format="csc")
    res = linprog(np.r_[np.zeros(k), np.ones(extra.shape[1])],
                  A_ub=sparse.vstack([sparse.hstack([Gs, -extra]), sparse.hstack([-Gs, -extra])], format="csc"),
                  b_ub=np.concatenate([-base, base]), A_eq=a_eq if rows else None,
                  b_eq=np.array([v for _, v in rows]) if rows else None,
                  bounds=[(None, None)] * k + ([(0, level * (1 + LEVEL_SLACK))] * m if polish else [(0, None)]),
                  method="highs")
    if res.status != 0:
        if polish:
            return None, level
        raise FlatarmError(f"minimum time: the linear program at tf = {planner.tf:.6g} s failed: {res.message}")
    return _meet_conditions(planner, res.x[:k] / scale), (level if polish else float(res.x[k]))


def _meet_conditions(planner, w: np.ndarray) -> np.ndarray:
    """``w`` moved the least that makes the planner's conditions hold to round-off, not to HiGHS's 1e-7."""
    if not planner.conditions:
        return w
    A = np.array([c.row for c in planner.conditions])
    b = np.array([c.value for c in planner.conditions])
    return w + np.linalg.lstsq(A, b - A @ w, rcond=None)[0]


def _samples(tf: float) -> np.ndarray:
    """The first linear program's sample times (LP_SAMPLES - 2,), inside (0, tf): Chebyshev-Lobatto points.

    Denser near the ends, where a high-degree plan turns fastest: on them the sampled peak of a degree-d
    polynomial is within ``sec(pi d / (2 LP_SAMPLES))`` of its continuous peak (Ehlich and Zeller).
    """
    return 0.5 * tf * (1.0 - np.cos(np.pi * np.arange(1, LP_SAMPLES - 1) / (LP_SAMPLES - 1)))


def _screened(planner, scenario, limits: Limits, times: np.ndarray, w: np.ndarray, threshold: float) -> float | None:
    """The level of the first program on every :data:`SCREEN_STRIDE`-th of ``times`` when it already exceeds
    ``threshold`` (by :data:`SCREEN_MARGIN`): no plan of this tf is within it.  Else (or if that program fails) None.
    """
    try:
        _, level = _solve_lp(planner, *_limit_rows(planner, scenario, limits, times[::SCREEN_STRIDE], w))
    except FlatarmError:  # let the full program say why
        return None
    return level if level > threshold * (1 + SCREEN_MARGIN) else None


def exchange(planner, scenario, limits: Limits, warm: dict, threshold: float | None = None, screen: bool = False):
    """The least-usage plan of one tf: linear programs whose samples gain the peaks they miss.

    Each program's level bounds every plan's continuous peak from below (exactly without gravity), each
    plan's peak is an upper bound: the rounds stop when they meet (to :data:`EXCHANGE_RTOL`), or once either
    decides the question "is the least peak within ``threshold``?".  Returns the plan of least continuous
    peak found and that peak.  ``warm`` carries what the next tf starts from: the sample times added (as
    fractions of tf, key ``fractions``) and the free coefficients gravity was linearised about (``w``).
    With ``screen`` (and a ``threshold``, without gravity) a program on a subset of the samples is solved first;
    when its level alone is above the threshold, no plan is made: returns ``None`` and that level, ``warm`` left as
    the full program would have left it (the same decision, for a third of the cost).
    """

    tf = planner.tf
    base = _samples(tf)
    times = np.unique(np.r_[base, np.asarray(warm.get("fractions", ()), dtype=float) * tf])
    w = warm.get("w")  # where gravity is linearised: the last tf's plan, or the smoothest
    w = (planner.solve() if scenario.gravity_m_s2 else np.zeros(planner.size)) if w is None else w
    if screen and threshold is not None and not scenario.gravity_m_s2:
        level = _screened(planner, scenario, limits, times, w, threshold)
        if level is not None:
            warm["fractions"] = np.setdiff1d(times, base) / tf  # what the full program's early return leaves
            return None, level
    probe = np.linspace(0.0, tf, PROBE_POINTS)
    best, missed = (math.inf, None), np.zeros(0)

    def judge(w_new, level):  # the plan's continuous peak, and the times of its extrema above the level
        plan = plan_from(planner, w_new)
        f = _quantities(plan, scenario, limits)
        y = f(probe)
        at, _, values = local_extrema(f, probe, y)
        peak = max(float(np.abs(y).max()), float(np.abs(values).max(initial=0.0)))
        return (peak, plan), at[(np.abs(values) > level * (1 + EXCHANGE_RTOL)) & (at > 0) & (at < tf)]

    previous = math.nan
    for _ in range(LP_ROUNDS):
        rows = _limit_rows(planner, scenario, limits, times, w)
        w_new, level = _solve_lp(planner, *rows)
        if threshold is not None and level > threshold and not scenario.gravity_m_s2:
            warm["fractions"] = np.setdiff1d(times, base) / tf
            return judge(w_new, level)[0][1], level  # certainly above: the LP's least level already is
        found, missed = judge(w_new, level)
        if found[0] > level * (1 + EXCHANGE_RTOL) and (threshold is None or found[0] > threshold >= level):
            polished = _solve_lp(planner, *rows, level=level)[0]  # the first vertex overshoots between samples
            if polished is not None:
                w_new = polished
                found, missed = min((judge(polished, level), (found, missed)), key=lambda x: x[0][0])
        best = min(best, found, key=lambda b: b[0])
        if threshold is not None and best[0] <= threshold:
            break  # a plan within the limits: this tf is feasible
        # gravity's linearisation has settled when the level stops moving
        step = abs(level - previous)
        settled = not scenario.gravity_m_s2 or step <= EXCHANGE_RTOL * level
        above = threshold is not None and level > threshold and (settled or (
            level > GRAVITY_CLEAR * threshold and step < (level - threshold) / GRAVITY_CLEAR_STEPS))
        if above or (settled and best[0] <= level * (1 + EXCHANGE_RTOL)):
            break
        w, previous = w_new, level
        times = np.unique(np.r_[times, missed])
    warm.update(fractions=np.setdiff1d(times, base) / tf, w=w_new)
    return best[1], best[0]


def least_usage_plan(scenario, tf: float, limits: Limits, extra_terms: int):
    """The plan of ``tf`` whose largest continuous abs(quantity) / limit is least, and its usage.

    A linear program over the free coefficients (the via points' and the robustness order's conditions, plus
    ``extra_terms`` per flat output), its samples exchanged until its level is the continuous peak.
    """
    plan, _ = exchange(family_planner(scenario, tf, extra_terms), scenario, limits, {})
    return plan, usage(plan, limits, motor_torque(plan, scenario))
