"""Minimum motion time within the limits: the shortest smooth plan, and the bang-bang bound beside it.

The usage of a plan is, for each limit, its continuous peak over the limit
(the motors' torque, gravity's included on a vertical arm; joint speed;
passive deflection); a plan is feasible when every usage is <= 1.
:func:`min_time` scans tf on a geometric grid (peaks need not fall
monotonically with tf: a spring can make a longer motion swing more),
brackets the shortest feasible tf and bisects it to ``tol``; for the
scenario's own plan, whose usage is a function of tf alone, regula falsi
first finds the crossing and the bisection reads most of its midpoints off
it (:mod:`~flatarm.analysis.min_time.bracket`: the bisection's tf, from
about half its plans).

Without free coefficients the plan is the scenario's own (robust, through
its via points, if it asks).  With ``extra_terms`` the flat outputs get free
coefficients, the torques (and speeds, and deflections) are linear in them,
and for a given tf the plan using the least of its limits is a linear
program (HiGHS) whose samples are exchanged until its level is the
continuous peak (the times of the peaks it misses are added); gravity's
torque, not linear in the plan, is linearised about the last solution until
the solution stops moving, and every plan is judged on its exact continuous
torques; a time whose program on an eighth of the samples already exceeds
the limits (a lower bound) is ruled out without the full program.  The
families are nested, so a higher degree is never slower.
A motion time at which the plan cannot be made (a robustness order it does
not support, a plan that would not end at its target to
:data:`END_TOLERANCE_RAD`) counts as infeasible; when such times, not the
limits, bound the search, the search is refused naming the order and degree.
:func:`bang_bang_bound` is the time-optimal zero-vibration bound for the same
torque limits and DC motor lines: a linear program over piecewise-constant
torques on the exact linear arm (:func:`line_rest_to_rest_time`, one
inertia under one line, its closed form in the rigid limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ... import planning
from ...base.errors import FlatarmError
from ...base.extrema import max_abs
from ...model.limits import Limits
from ...model.parameters import TIME_SCALE_RANGE, with_legacy_keys
from ...planning.robust import END_TOLERANCE as ROBUST_END_TOLERANCE
from .bound import bang_bang_bound, line_rest_to_rest_time
from .bracket import guided_bisect
from .programs import end_error, exchange, family_planner, least_usage_plan, motor_torque, usage

#: Grid of the scan of tf before bisection.
SCAN_POINTS = 40
#: Most free coefficients per flat output (``--degree``).  A plan is stored as monomials in ``v`` on [-1, 1],
#: whose rounding grows like (1 + sqrt 2)^degree, worst at the ends: measured at the minimum time, the plan
#: ends off its target by 4e-10 rad at 14 (paper-cell, paper, prototype), 1e-8 to 2e-8 at 16, 3e-7 at 20,
#: 7e-6 at 24, a whole radian beyond 40.  Up to this degree every preset verifies with margin.
MAX_EXTRA_TERMS = 14
#: How close to its target every plan must end (rad), angles and speeds: what is left there is the rounding of
#: its polynomials.  A tenth of :data:`flatarm.dynamics.simulation.END_STATE_ATOL`, so the plan's simulated
#: motion, whose own rounding adds to it, still ends at its target.  A robust plan keeps
#: :data:`flatarm.planning.robust.END_TOLERANCE`.
END_TOLERANCE_RAD = 1e-8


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
        Peak over limit per limit name ('torque_nm', 'motors' (the DC lines), 'speed_rad_s', 'passive_range_rad'), at
        ``tf``.
    limiting : str
        The limit with the largest usage (the active one).
    usage_below : float
        Largest usage at ``tf - tol`` (> 1: a shorter motion violates a limit).
    evaluations : int
        Motion times evaluated during the search: each plan made (once per tf for the scenario's own plan), or
        ruled out by its screening program (:func:`~flatarm.analysis.min_time.programs.exchange`).
    motor_torque : callable
        ``motor_torque(t) -> (N, n_motors)``: the torques the motors apply along the plan (N m), gravity's
        included on a vertical arm (:func:`motor_torque`).
    """

    tf: float
    stiffness: tuple[float, ...]
    plan: object
    usage: dict
    limiting: str
    usage_below: float
    evaluations: int
    motor_torque: object = None

    @property
    def peak_torque(self) -> np.ndarray:
        """Continuous peak abs(motor torque) per motor at ``tf`` (N m), gravity's included."""
        return max_abs(self.motor_torque or self.plan.torque, 0.0, self.plan.tf)

    def summary(self, bound_tf: float | None = None) -> dict:
        """JSON keys: ``tf_s``, the stiffness, ``peak_torque_nm``, ``limiting``, usages, the bound and the ratio."""

        k = list(self.stiffness)
        out = {"tf_s": self.tf, "stiffness_nm_per_rad": k[0] if len(k) == 1 else k,
               "peak_torque_nm": self.peak_torque.tolist(), "limiting": self.limiting, "usage": self.usage,
               "usage_below": self.usage_below, "evaluations": self.evaluations}
        if bound_tf is not None:
            out.update(bound_tf_s=bound_tf, ratio_to_bound=self.tf / bound_tf)
        return with_legacy_keys(out)


def _evaluate(scenario, tf: float, limits: Limits, extra_terms: int, warm: dict, decide: bool = True,
              screen: bool = False):
    """The plan of ``tf`` and its usage, or ``(None, None)`` when no plan of this family can be made at ``tf``.

    Why not is left in ``warm['why']``.  With ``decide`` the linear programs stop once they know whether the
    usage is within 1 (the scan's question); without, the plan is the least-usage one.  With ``screen`` too (the
    scan's and the bisection's question, where only "within 1?" matters), a time whose screening program
    (:func:`exchange`) already exceeds 1 makes no plan either: ``(None, None)``.  Not for a robust order, whose scan
    stops where no plan can be made.
    """
    try:
        if extra_terms == 0:
            plan = planning.plan(scenario.with_changes(tf=tf))  # robust if asked: refused where its order does not fit
        else:
            planner = family_planner(scenario, tf, extra_terms)
            plan, level = exchange(planner, scenario, limits, warm, 1.0 if decide else None,
                                   screen=decide and screen and not scenario.robust_order)
            if plan is None:
                warm["why"] = f"at tf = {tf:.6g} s: every plan of it uses at least {level:.3g} of the limits"
                return None, None
    except FlatarmError as exc:  # too short for the robustness asked, or for the via points' conditions
        warm["why"] = f"at tf = {tf:.6g} s: {exc}"
        return None, None
    tolerance = ROBUST_END_TOLERANCE if scenario.robust_order else END_TOLERANCE_RAD
    if end_error(plan) > tolerance:
        warm["why"] = f"at tf = {tf:.6g} s: it would end {end_error(plan):.2g} rad off its target"
        return None, None
    return plan, usage(plan, limits, motor_torque(plan, scenario))


def _check_search(scenario, extra_terms: int, limits: Limits) -> str:
    """Refuse what the search cannot verify; the words naming the plans searched (for messages)."""
    limits.check_arm(scenario.arm)
    if isinstance(extra_terms, bool) or not isinstance(extra_terms, (int, np.integer)) \
            or not 0 <= extra_terms <= MAX_EXTRA_TERMS:
        raise FlatarmError(f"degree (extra terms) = {extra_terms!r} must be an integer in [0, {MAX_EXTRA_TERMS}] "
                           "(free coefficients per flat output; a plan of more cannot be verified in double "
                           f"precision: it would end more than {END_TOLERANCE_RAD:g} rad off its target)")
    if extra_terms and scenario.robust_band:
        raise FlatarmError(f"degree (extra terms) = {extra_terms}: a band-robust plan (--robust-band) has its own "
                           "free terms; use degree 0")
    words = ["the plan" + (f" of degree {extra_terms}" if extra_terms else "")]
    if scenario.robust_order:
        words.append(f"robust to order {scenario.robust_order}")
    if scenario.robust_band:
        words.append(f"band-robust over {scenario.robust_band.low:+.1%} to {scenario.robust_band.high:+.1%}")
    return ", ".join(words)


def _scan(worst, grid: np.ndarray, robust: bool) -> list[bool]:
    """Which motion times of ``grid`` are feasible, scanned from the longest down.

    For a robust plan the scan stops at the first time the plan cannot be made: a robustness order fits the
    longer motions only (robust.py), and the times below are not searched.  Times the plan cannot be made at
    (via points' conditions that no longer hold) are infeasible.
    """
    feasible = [False] * len(grid)
    for i in range(len(grid) - 1, -1, -1):
        _, use, largest = worst(grid[i])
        if use is None and robust:
            break
        feasible[i] = largest <= 1.0
    return feasible


def _limit_words(limits: Limits) -> str:
    """The limits in words, for messages."""
    parts = [f"{name} = {list(value)}" for name, value in (("torque_nm", limits.torque_nm),
             ("speed_rad_s", limits.speed_rad_s), ("passive_range_rad", limits.passive_range_rad)) if value]
    if limits.motors:
        parts.append("motor lines T = " + ", ".join(f"{m.load_stall_torque_nm:.4g} N m at rest, 0 at "
                                                     f"{m.load_no_load_speed_rad_s:.4g} rad/s" for m in limits.motors))
    return ", ".join(parts)


def min_time(scenario, limits: Limits | None = None, *, extra_terms: int = 0, tol: float = 1e-4) -> MinTime:
    """The shortest tf whose plan stays within ``limits`` (default: the scenario's), to ``tol`` seconds.

    Parameters
    ----------
    scenario : Scenario
        The arm, the motion, its via points and robustness; its spring is kept.  On a vertical arm the torques
        include gravity's.
    limits : Limits, optional
        Torque, speed and passive-range limits (clearance is not used here).
    extra_terms : int
        Free coefficients per flat output, 0 to :data:`MAX_EXTRA_TERMS`: 0 for the scenario's own
        polynomial, more for the least-usage plan of that degree.
    tol : float
        Width of the final bracket (s).

    Returns
    -------
    MinTime

    Raises
    ------
    FlatarmError
        If no motion time in flatarm's range meets the limits, if the limits do not bound the motion time, or
        if what bounds it is where the plan can be made at all (a robustness order fits longer motions only).
    """
    limits = scenario.limits if limits is None else limits
    family = _check_search(scenario, extra_terms, limits)
    period = scenario.arm.natural_period
    lo_bound, hi_bound = TIME_SCALE_RANGE[0] * period, TIME_SCALE_RANGE[1] * period
    count, warm, seen = [0], {}, {}

    def worst(tf, decide=True, screen=False):  # the largest usage, inf where no plan can be made
        if tf in seen:  # degree 0: the scenario's own plan of a tf is the same every time, so it is made once (the
            return seen[tf]  # scan's top is the doubling's last time, the bisection's end one of its own times)
        count[0] += 1
        plan, use = _evaluate(scenario, tf, limits, extra_terms, warm, decide, screen)
        out = plan, use, (math.inf if use is None else max(use.values()))
        if extra_terms == 0:  # (with free terms the plan depends on the warm start and on ``decide``)
            seen[tf] = out
        return out

    hi = min(max(scenario.tf, lo_bound * 10), hi_bound)
    while (top := worst(hi))[2] > 1.0:
        if hi >= hi_bound:
            made = f"it cannot be made {warm['why']}" if top[1] is None else f"its usage is {top[2]:.3g} there"
            raise FlatarmError(f"{family}: no motion time up to {hi_bound:.6g} s ({TIME_SCALE_RANGE[1]:g} natural "
                               f"periods) meets the limits {_limit_words(limits)} ({made})")
        hi = min(hi * 2.0, hi_bound)
    grid = np.geomspace(max(hi / 50.0, lo_bound), hi, SCAN_POINTS)
    feasible = _scan(lambda tf: worst(tf, screen=True), grid, bool(scenario.robust_order or scenario.robust_band))
    if True not in feasible:  # the scan's top was checked feasible above; a warm start may judge it again otherwise
        raise FlatarmError(f"{family}: no scanned motion time in [{grid[0]:.6g}, {grid[-1]:.6g}] s meets the limits "
                           f"{_limit_words(limits)}")
    first = feasible.index(True)
    if first == 0:
        raise FlatarmError(f"the limits hold down to tf = {grid[0]:.6g} s, the shortest motion searched "
                           f"({grid[0] / period:.3g} natural periods): they do not bound the motion time")
    # degree 0: the plan of a tf, and so its usage, is a function of tf alone: regula falsi guides the bisection
    _, b = guided_bisect(lambda tf: worst(tf, screen=True)[2], float(grid[first - 1]), float(grid[first]), tol,
                         guide=extra_terms == 0)
    plan, use, _ = worst(b)
    below = worst(max(b - tol, lo_bound), decide=False)
    if below[1] is None:
        raise FlatarmError(f"{family}: the limits {_limit_words(limits)} hold at every motion time it can be made "
                           f"at (down to about {b:.4g} s, usage {max(use.values()):.3g} there): what it asks, not "
                           "the limits, bounds the motion time; ask less of the plan or tighten the limits")
    return MinTime(b, scenario.arm.stiffness, plan, use, max(use, key=use.get), below[2], count[0],
                   motor_torque(plan, scenario))


def min_time_over_stiffness(scenario, stiffness_range: tuple[float, float], limits: Limits | None = None, *,
                            extra_terms: int = 0, tol: float = 1e-4, points: int = 9) -> MinTime:
    """The shortest feasible tf with the stiffness free in ``stiffness_range`` (N m/rad): a scan, then refinement."""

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
                   best["evaluations"], result.motor_torque)


__all__ = ["END_TOLERANCE_RAD", "MAX_EXTRA_TERMS", "MinTime", "bang_bang_bound", "end_error", "least_usage_plan",
           "line_rest_to_rest_time", "min_time", "min_time_over_stiffness", "motor_torque", "usage"]
