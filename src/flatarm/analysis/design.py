"""Design search in a work cell: a spring and a motion time that pass every obstacle within the limits.

What is known makes the search one-dimensional.  With a constant damping
ratio the planned motion in normalised time ``u = t / tf`` depends on tf and
the natural period T only through ``r = tf / T`` (``q_n = -(J_n / k) z''``
scales as ``(T / tf)^2``, ``c / k = zeta T / pi``), so the swept path, the
clearance to every obstacle and the passive deflection are functions of
``r`` alone, while every inertial torque scales exactly as ``1 / tf^2`` and every
joint speed as ``1 / tf`` at fixed ``r``.  With several passive joints the search
frees one common scale of every spring (their ratios, and so the ratios of the
modes' periods, are the scenario's) and T is the lowest mode's period; the
stiffness-proportional damping keeps every modal damping ratio, so the same holds.
So the search scans ``r`` with the study engine (processes or Dask)
at one reference motion time, refines the best feasible ``r`` with
``scipy.optimize.minimize_scalar``, and only then chooses tf: the shortest
one the torque and speed limits allow (objective ``tf``), or the cell's cycle time
``tf_max`` (every other objective falls as tf grows).  The winner is verified
by a fresh evaluation with converged areas and by a dense clearance check.

In a vertical plane gravity's torque does not scale with tf: the torque limit
then gives an interval of motion times at each ratio, found on the continuous
gravity-included peak (:mod:`flatarm.analysis.design_scaling`); the search evaluates
the horizontal twin, whose motion is the vertical arm's when the flatness mass
conditions hold (the search needs them), and verifies the real vertical arm.

A ratio is not evaluated (the scan's work is bounded) when its plan at
``tf_max`` already breaks a limit no shorter motion can meet: torque or a DC
motor line (without gravity), or speed above the limit, or the passive swing above the passive
range; without ``[limits] passive_range_rad`` the design admits a swing of
at most :data:`MAX_PASSIVE_SWING_RAD`.  Contact with an obstacle is never
feasible, with or without a clearance limit.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import shapely
from scipy.optimize import minimize, minimize_scalar

from .. import planning
from ..base.errors import FlatarmError
from ..dynamics.simulation import ClosedFormMotion
from ..geometry.clearance import outline_distances
from ..model.arm import unbalanced_links
from ..model.kinematics import link_outlines
from ..model.limits import margins
from ..model.parameters import QUANTITIES, with_legacy_keys
from ..planning.via import Via
from .design_scaling import (
    MAX_PASSIVE_SWING_RAD,
    Candidate,
    MotorLines,
    MotorTorques,
    at_ratio,
    peak_torque_at,
    score,
    shortest_tf,
    time_window,
)
from .evaluate import evaluate
from .study import STATUS_OK, Study, evaluate_chunk, run_study

#: Objectives a design minimises.
OBJECTIVES = ("torque_cost", "peak_torque", "tf", "swept_area", "energy")
#: Range of r = tf / T scanned, and the scan's points.
RATIO_RANGE = (0.25, 3.0)
SCAN_POINTS = 48
#: Samples of the plan that decide whether a ratio is worth evaluating (its sampled peaks are lower bounds).
SCREEN_SAMPLES = 513


class InfeasibleDesign(FlatarmError):
    """No design in the searched range meets every constraint; the message names the closest miss."""


@dataclass(frozen=True, eq=False)
class Design:
    """The result of :func:`design_search`: the design, its verified evaluation and figures, the scan behind it.

    Attributes
    ----------
    scenario : Scenario
        The design: the base scenario with the spring and motion time found.
    summary : dict
        JSON keys (see :func:`design_search`).
    evaluation : Evaluation
        The verification's evaluation (converged area, continuous clearance).
    candidates : tuple of Candidate
        The scan, at the reference motion time ``tf_ref``.
    front : list of dict
        Per scanned ratio: clearance, the shortest tf the torques allow, the torque usage at the longest tf.
    """

    scenario: object
    summary: dict
    evaluation: object
    candidates: tuple[Candidate, ...]
    tf_ref: float
    front: list


def _search_scenario(base):
    """The scenario the search evaluates: ``base``, or in a vertical plane its horizontal twin (the same motion when
    the mass conditions hold, which the search needs; gravity's torques come from :class:`MotorTorques`)."""

    if not base.gravity_m_s2:
        return base
    bad = unbalanced_links(base.arm.links)
    if bad:
        raise FlatarmError(f"the design search needs a vertical arm that meets the flatness mass conditions; links "
                           f"{[i + 1 for i in bad]} do not (off them gravity swings the passive joints and the motion "
                           "depends on tf and T apart, not on tf / T): balance them "
                           "(flatarm.model.arm.required_counterbalance_masses)")
    return replace(base, gravity_m_s2=0.0)


def _drives(plan, limits, base) -> dict:
    """What a Candidate keeps of its plan at ``tf_ref`` for other motion times: gravity's torques (vertical plane,
    ``motors``) and the use of the DC motor lines (``lines``), each None when not needed."""
    g, links = base.gravity_m_s2, base.arm.links
    return {"motors": MotorTorques(plan, links, g) if g else None,
            "lines": MotorLines(plan, limits.motors, links, g) if limits.motors is not None else None}


def _screen(search, ratio: float, tf_ref: float, limits, base, via: tuple = ()):
    """The plan of one ratio at ``tf_ref`` and, when it already breaks a limit no shorter motion meets, a Candidate
    with its sampled peaks (``evaluated=False``); else None.  Returns (scenario, plan, screened Candidate or None,
    drives: :func:`_drives`)."""
    scenario = with_vias(at_ratio(search, ratio, tf_ref), tf_ref, via)
    plan = planning.plan(scenario)
    drives = _drives(plan, limits, base)
    motors = drives["motors"]
    t = np.linspace(0.0, tf_ref, SCREEN_SAMPLES)
    n_a = plan.arm.n_motors
    swing = float(np.abs(plan.q(t)[:, n_a:]).max())
    torque, speed = np.abs(plan.torque(t)).max(axis=0), np.abs(plan.q(t, 1)).max(axis=0)
    over = swing > min(limits.passive_range_rad or (MAX_PASSIVE_SWING_RAD,))
    if limits.torque_nm is not None and motors is None:  # inertial torques only grow as tf shrinks
        over |= bool(np.any(torque > np.asarray(limits.torque_nm) * (1 + 1e-9)))
    if limits.speed_rad_s is not None:
        over |= bool(np.any(speed > np.asarray(limits.speed_rad_s) * (1 + 1e-9)))
    if drives["lines"] is not None and motors is None:  # without gravity a line's use only grows as tf shrinks
        over |= drives["lines"].usage(1.0) > 1 + 1e-9
    screened = Candidate(ratio, math.nan, swing, tuple(torque), math.nan, math.nan, math.nan, tuple(speed), via,
                         evaluated=False, **drives) if over else None
    return scenario, plan, screened, drives


def _scan(search, ratios, tf_ref: float, obstacles, objective: str, workers, scheduler, out: Path | None):
    """Candidates of every ratio, evaluated by the study engine at ``tf_ref`` (several passive joints: at
    ``tf = r T`` with the base's springs, the values then scaled to ``tf_ref`` at the same ratio).

    One worker and no ``out``: the study's points evaluated here as one chunk (its :func:`evaluate_chunk`), with
    no temporary result file (writing it cost as much as a third of the scan)."""

    outputs = ("collision", "min_clearance_m", "peak_torque_nm", "torque_cost", "energy_j", "max_abs_passive_rad",
               "peak_speed_rad_s")
    outputs += ("swept_area_m2",) if objective == "swept_area" else ()
    if search.arm.n_passive == 1:
        x = np.ones_like(ratios)  # tf of each point / tf_ref
        scan, parameters = search.with_changes(tf=tf_ref), {"natural_period": tuple(tf_ref / ratios)}
    else:  # no one period sets several springs: vary tf at the base's springs, the same ratios
        x = ratios * search.arm.natural_period / tf_ref  # tf of each point / tf_ref
        scan, parameters = search, {"tf": tuple(x * tf_ref)}
    study = Study(scenario=scan, parameters=parameters, outputs=outputs, obstacles=tuple(obstacles), chunk_size=4,
                  name="design-scan")
    if workers == 1 and scheduler is None and out is None:  # one chunk in this process: no result file to keep
        ds = evaluate_chunk(study, range(study.size))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            result = run_study(study, (out or Path(tmp)) / "design_scan.nc", workers=workers, scheduler=scheduler,
                               resume=out is not None and (out / "design_scan.nc").exists())
        ds = {name: result[name].values for name in (*outputs, "status", "message")}
    rows, failures = [], []
    for i, r in enumerate(ratios):
        if ds["status"][i] != STATUS_OK:
            failures.append(f"r = {r:.4g}: {ds['message'][i]}")
            continue
        get = lambda name, i=i: ds[name][i]  # point i's values, read in this iteration only
        area = float(get("swept_area_m2")) if objective == "swept_area" else math.nan
        rows.append(Candidate(float(r), float(get("min_clearance_m")), float(get("max_abs_passive_rad")),
                              tuple(float(v) * x[i] ** 2 for v in get("peak_torque_nm")),  # torques ~ tf^-2
                              float(get("torque_cost")) * x[i] ** 3, float(np.sum(get("energy_j"))) * x[i] ** 2, area,
                              tuple(float(v) * x[i] for v in get("peak_speed_rad_s")),
                              collision=bool(get("collision"))))
    return rows, failures


def with_vias(scenario, tf: float, via: tuple):
    """The scenario at ``tf`` through via points given in normalised time ``((u, q_motors), ...)``."""

    return replace(scenario, via=tuple(Via(u * tf, q=tuple(q), label=f"via {k + 1}") for k, (u, q) in enumerate(via)))


def _candidate(search, ratio: float, tf_ref: float, obstacles, objective: str, limits, base, via: tuple = ()):
    """One ratio (and via points) evaluated directly (the refinement's evaluations), unless its plan screens it out."""

    s, plan, screened, drives = _screen(search, ratio, tf_ref, limits, base, via)
    if screened is not None:
        return screened
    sm = evaluate(s, area=objective == "swept_area", equivalent=False, obstacles=obstacles, samples=200,
                  plan=plan).summary()
    return Candidate(ratio, sm["min_clearance_m"] if obstacles else math.inf, sm["max_abs_passive_rad"],
                     tuple(sm["peak_torque_nm"]), sm["torque_cost"], float(np.sum(sm["energy_j"])),
                     sm.get("swept_area_m2", math.nan), tuple(sm["peak_speed_rad_s"]), via,
                     collision=bool(sm.get("collision", False)), **drives)


def check_end_poses(scenario, obstacles, clearance: float) -> None:
    """Refuse obstacles that cover (or come within ``clearance`` of) the start or end pose: nothing can avoid them."""

    for name, q in (("start", scenario.q_start), ("end", scenario.q_end)):
        outlines = link_outlines(scenario.arm, np.asarray(q, float)[None, :])
        for ob in obstacles:
            d = float(np.min(outline_distances(outlines, ob.geometry)))
            if d <= clearance:
                raise InfeasibleDesign(f"obstacle {ob.name!r} is {d * 1e3:.3g} mm from the {name} pose (clearance "
                                       f"{clearance * 1e3:g} mm needed): no motion between these poses can avoid it")


def _bracketed(evaluate_ratio, scored, centre: int, rescue: bool) -> tuple[list, int]:
    """Bounded ``minimize_scalar`` over log r between the scan neighbours of ``scored[centre]``.

    Minimises the objective of feasible ratios (``rescue``: the shortfall, every feasible ratio below every
    shortfall); returns every (Candidate, score) met and the evaluations spent.
    """

    found = []

    def f(log_r):
        try:
            c, s = evaluate_ratio(float(np.exp(log_r)))
        except FlatarmError:  # a ratio the planner refuses (a spring out of range, an order tf cannot support)
            return 1e300
        found.append((c, s))
        return (-1.0 if s[0] else s[1]) if rescue else (s[1] if s[0] else 1e300)

    lo, hi = scored[max(centre - 1, 0)][0].ratio, scored[min(centre + 1, len(scored) - 1)][0].ratio
    res = minimize_scalar(f, bounds=(math.log(lo), math.log(hi)), method="bounded", options={"xatol": 1e-4})
    return found, int(res.nfev)


def dense_clearance(scenario, obstacles, samples: int = 4001) -> float:
    """Smallest distance of the links to the obstacles over ``samples`` times of the simulated motion (m).

    An independent check of the continuous clearance: the closed-form motion
    sampled densely and the distances taken by GEOS, no bisection.
    """


    motion = ClosedFormMotion(planning.plan(scenario))
    outlines = link_outlines(scenario.arm, motion.q(np.linspace(0.0, scenario.tf, samples)))
    geoms = [shapely.linestrings(o) if o.shape[1] == 2 else shapely.polygons(o) for o in outlines]
    return float(min(np.min(shapely.distance(g, ob.geometry)) for g in geoms for ob in obstacles))


def _via_search(search, start: Candidate, via_count: int, tf_ref, score_of, candidate_of,
                max_evaluations: int = 150) -> tuple[Candidate | None, int]:
    """Nelder-Mead over tf/T and ``via_count`` via points (time and motor angles), from ``start``.

    The via points start where the plan without them passes at evenly spread
    times; infeasible points are penalised above every feasible one.  Returns
    the best feasible candidate seen (None if none) and the evaluations.
    """

    n_a = search.arm.n_motors
    plan = planning.plan(at_ratio(search, start.ratio, tf_ref))
    x0 = [math.log(start.ratio)]
    for k in range(via_count):
        u = (k + 1) / (via_count + 1)
        x0 += [u] + plan.q(np.array([u * tf_ref]))[0, :n_a].tolist()
    x0 = np.array(x0)
    width = 1 + n_a
    seen: list[tuple[Candidate, tuple]] = []

    def f(x):
        via = tuple((float(np.clip(x[1 + k * width], 0.05, 0.95)), tuple(x[2 + k * width:1 + (k + 1) * width]))
                    for k in range(via_count))
        try:
            c = candidate_of(float(np.exp(x[0])), via)
        except FlatarmError:
            return 1e6
        score = score_of(c)
        seen.append((c, score))
        return score[1] if score[0] else 1e3 * (1.0 + score[1])

    steps = np.r_[0.1, np.tile(np.r_[0.08, np.full(n_a, 0.15)], via_count)]
    simplex = np.vstack([x0, x0 + np.diag(steps)])
    res = minimize(f, x0, method="Nelder-Mead", options={"initial_simplex": simplex, "maxfev": max_evaluations,
                                                        "xatol": 1e-4, "fatol": 1e-10})
    feasible = [(c, sc) for c, sc in seen if sc[0]]
    return (min(feasible, key=lambda cs: cs[1][1])[0] if feasible else None), int(res.nfev)


def _screen_all(search, ratios, tf_ref: float, limits, base):
    """The ratios worth evaluating, the screened-out Candidates, the refused ratios' messages, their drives (gravity's
    torques, the motor lines: :func:`_drives`).

    A screened ratio next to one worth evaluating is evaluated too: the first
    ratio past a limit tells the rescue where the feasible window ends.
    """
    planned, failures, drives = [], [], {}
    for r in map(float, ratios):
        try:
            _, _, dropped, drives[r] = _screen(search, r, tf_ref, limits, base)
        except FlatarmError as exc:  # a ratio the planner refuses: its spring out of range, an order tf cannot hold
            failures.append(f"r = {r:.4g}: {exc}")
            continue
        planned.append((r, dropped))
    keep = [d is None for _, d in planned]
    keep = [k or any(keep[j] for j in (i - 1, i + 1) if 0 <= j < len(keep)) for i, k in enumerate(keep)]
    kept = np.array([r for (r, _), k in zip(planned, keep) if k])
    return kept, [d for (_, d), k in zip(planned, keep) if not k], failures, drives


def _scanned(search, base, points: int, tf_ref: float, obstacles, objective: str, score_of, executor):
    """The scan's evaluated Candidates and every ratio's (Candidate, score), in ratio order (screened ones too:
    not evaluated, their plan breaking a limit, so a refinement between them and the evaluated ones stays bounded)."""
    limits = base.limits
    kept, screened, failures, drives = _screen_all(search, np.geomspace(*RATIO_RANGE, points), tf_ref, limits, base)
    cands, failed = _scan(search, kept, tf_ref, obstacles, objective, *executor) if kept.size else ([], [])
    cands = [replace(c, **drives[c.ratio]) for c in cands]
    refused = failures + failed
    if not cands and not screened:
        raise InfeasibleDesign(f"no ratio r = tf / T in [{RATIO_RANGE[0]:g}, {RATIO_RANGE[1]:g}] can be planned and "
                               f"evaluated ({len(refused)} of {points} refused), e.g. {refused[0]}")
    return cands, sorted([(c, score_of(c)) for c in cands + screened], key=lambda cs: cs[0].ratio)


def _winner(scored, evaluate_ratio) -> tuple[Candidate | None, list, int]:
    """The best feasible ratio refined between its scan neighbours (after a rescue when none is feasible), the scan
    with the rescue's feasible ratios merged in, and the evaluations spent."""
    spent = 0
    miss = _closest(scored)
    if not any(s[0] for _, s in scored) and not scored[miss][0].collision:  # a feasible window narrower than the
        # scan's step, perhaps: followed down the shortfall (a miss in contact has none to follow: contact is 100 %)
        found, spent = _bracketed(evaluate_ratio, scored, miss, rescue=True)
        scored = sorted(scored + [cs for cs in found if cs[1][0]], key=lambda cs: cs[0].ratio)
    if not any(s[0] for _, s in scored):
        return None, scored, spent
    best = min((i for i, (_, s) in enumerate(scored) if s[0]), key=lambda i: scored[i][1][1])
    found, more = _bracketed(evaluate_ratio, scored, best, rescue=False)
    winner = min([cs for cs in [scored[best], *found] if cs[1][0]], key=lambda cs: cs[1][1])[0]
    return winner, scored, spent + more


def design_search(base, *, objective: str = "torque_cost", obstacles=None, tf_range=None, workers=None,
                  scheduler=None, out: Path | None = None, points: int = SCAN_POINTS, via_count: int = 0) -> Design:
    """A spring and motion time that pass the obstacles within the scenario's limits, best for ``objective``.

    Parameters
    ----------
    base : Scenario
        The arm, motion, limits (``[limits]``) and obstacles of the cell; its
        damping ratio is kept.  Several passive joints: their stiffness
        ratios are kept and one common scale searched.  A vertical plane: the
        arm must meet the flatness mass conditions; its torques include gravity.
    objective : {'torque_cost', 'peak_torque', 'tf', 'swept_area', 'energy'}
    obstacles : sequence of Obstacle, optional
        Default: the scenario's.  Contact is never feasible.
    tf_range : (float, float), optional
        Motion times allowed (s); default from half the scenario's tf to it
        (the cell's cycle time).
    workers, scheduler
        The scan's executor (see :func:`flatarm.analysis.study.run_study`).
    out : Path, optional
        Folder for the scan's result file (resumable); default: a temporary one.
    points : int
        Ratios scanned over :data:`RATIO_RANGE`; those whose plan at the
        longest tf already breaks a limit are not evaluated.
    via_count : int
        Via points to search too (their times and motor angles, by
        Nelder-Mead from the best scanned ratio); 0: the spring and tf only.

    Returns
    -------
    Design

    Raises
    ------
    InfeasibleDesign
        When no design in the range is feasible, naming the closest miss and the constraint that blocks it.
    """
    if objective not in OBJECTIVES:
        raise FlatarmError(f"objective = {objective!r} must be one of {OBJECTIVES}")
    if base.damping_ratio is None:
        raise FlatarmError("the design search keeps the damping ratio: give [spring] damping_ratio (or "
                           f"{QUANTITIES['damping_ratio'].cli_flags[0]})")
    if isinstance(via_count, bool) or not isinstance(via_count, int) or not 0 <= via_count <= 4:
        raise FlatarmError(f"via_count = {via_count!r} must be an integer in [0, 4]")
    obstacles = tuple(base.obstacles if obstacles is None else obstacles)
    limits = base.limits
    tf_range = tuple(float(x) for x in (tf_range or (base.tf / 2, base.tf)))
    if not (0 < tf_range[0] <= tf_range[1] and math.isfinite(tf_range[1])):
        raise FlatarmError(f"tf range = {list(tf_range)} s must be 0 < low <= high")
    if objective == "tf" and all(x is None for x in (limits.torque_nm, limits.motors, limits.speed_rad_s)):
        raise FlatarmError("objective 'tf' needs torque or speed limits, or motor lines ([limits] torque_nm, "
                           "speed_rad_s, motors): without them any tf is possible")
    search = _search_scenario(base)
    check_end_poses(base, obstacles, limits.clearance_m or 0.0)
    tf_ref = tf_range[1]
    score_of = lambda c: score(c, objective, tf_ref, limits, tf_range)
    candidate_of = lambda r, via=(): _candidate(search, r, tf_ref, obstacles, objective, limits, base,
                                                via)
    cands, scored = _scanned(search, base, points, tf_ref, obstacles, objective, score_of, (workers, scheduler, out))
    winner, scored, evaluations = _winner(scored, lambda r: (lambda c: (c, score_of(c)))(candidate_of(r)))
    evaluations += len(cands)
    if via_count:
        start = winner or scored[_closest(scored)][0]
        through, spent = _via_search(search, start, via_count, tf_ref, score_of, candidate_of)
        evaluations += spent
        if through is not None and (winner is None or score_of(through)[1] < score_of(winner)[1]):
            winner = through
    if winner is None:
        raise InfeasibleDesign(_closest_miss(scored, obstacles, limits))
    _, value, tf, _ = score_of(winner)
    design = with_vias(at_ratio(base, winner.ratio, tf), tf, winner.via)
    evaluation, summary = _verified(design, obstacles, objective, value, evaluations)
    summary["ratio_tf_over_period"] = winner.ratio
    summary["via"] = [{"t_s": v.t, "q_rad": list(v.q)} for v in design.via]
    front = _front([cs for cs in scored if cs[0].evaluated], tf_ref, limits, tf_range)
    return Design(design, summary, evaluation, tuple(cands), tf_ref, front)


def _front(scored, tf_ref: float, limits, tf_range) -> list[dict]:
    """The trade-off per scanned ratio: clearance, shortest tf the torque and speed limits allow (with gravity:
    within the tf range, NaN if none), torque usage at tf_max."""

    rows = []
    limited = any(x is not None for x in (limits.torque_nm, limits.motors, limits.speed_rad_s))
    for c, (feasible, _, _, _) in scored:
        at_max = peak_torque_at(c, tf_range[1], tf_ref)
        if c.motors is None:
            shortest = shortest_tf(c, tf_ref, limits) if limited else math.nan
        else:
            shortest = (time_window(c, tf_ref, limits, tf_range)[0] or (math.nan,))[0]
        usage = float(np.max(at_max / np.asarray(limits.torque_nm))) if limits.torque_nm is not None else math.nan
        rows.append({"ratio_tf_over_period": c.ratio, "min_clearance_m": c.clearance, "shortest_tf_s": shortest,
                     "torque_usage_at_tf_max": usage, "peak_torque_at_tf_max_nm": float(np.max(at_max)),
                     "passive_rad": c.passive, "feasible": bool(feasible)})
    return rows


def clearance_segment(evaluation, obstacles) -> np.ndarray | None:
    """The shortest segment (2, 2) between the links and the obstacles at the time of least clearance (m)."""


    if not obstacles or evaluation.collision is None:
        return None
    q = evaluation.motion.q(np.array([evaluation.collision.min_clearance_time]))
    links = [shapely.LineString(o[0]) if o.shape[1] == 2 else shapely.Polygon(o[0])
             for o in link_outlines(evaluation.scenario.arm, q)]
    pairs = [(link, ob.geometry) for link in links for ob in obstacles]
    a, b = min(pairs, key=lambda pair: pair[0].distance(pair[1]))
    return np.asarray(shapely.shortest_line(a, b).coords)


def _closest(scored) -> int:
    """Index of the least total shortfall among the evaluated ratios (among the screened ones if none is: their
    clearance is unknown, so their shortfalls do not compare with the evaluated ones')."""
    pool = [i for i, (c, _) in enumerate(scored) if c.evaluated] or range(len(scored))
    return min(pool, key=lambda i: scored[i][1][1])


def _closest_miss(scored, obstacles, limits) -> str:
    c, (_, _shortfall, _, violations) = scored[_closest(scored)]
    blocking = max(violations, key=violations.get)
    if blocking == "passive_range_rad" and limits.passive_range_rad is None:
        blocking += f" (without [limits] passive_range_rad a swing of at most {MAX_PASSIVE_SWING_RAD:.4g} rad)"
    where = (f"clearance {c.clearance * 1e3:.3g} mm to {len(obstacles)} obstacle(s)" if c.evaluated else
             "not evaluated: its plan at the longest tf already breaks a limit")
    return (f"no feasible design for r = tf / T in [{RATIO_RANGE[0]:g}, {RATIO_RANGE[1]:g}]: the closest miss is "
            f"r = {c.ratio:.4g} ({where}), blocked by {blocking} (short by "
            f"{100 * max(violations.values()):.3g} % of it); relax it, move the obstacle, or allow longer motions")


def _verified(design, obstacles, objective: str, value: float, evaluations: int):
    """The design's evaluation and summary, from a fresh evaluation with converged areas and a dense clearance;
    the limits checked against the motors' own torques (gravity included in a vertical plane)."""

    ev = evaluate(design, equivalent=False, obstacles=obstacles)
    sm = ev.summary()
    dense = dense_clearance(design, obstacles) if obstacles else math.inf
    clearance = min(sm["min_clearance_m"], dense) if obstacles else None
    # the evaluation's merit is of the torques its motion's motors apply: gravity's included in a vertical plane
    with_gravity = {"gravity_m_s2": design.gravity_m_s2} if design.gravity_m_s2 else {}
    work = margins(design.limits, peak_torque_nm=ev.merit.peak_torque, peak_speed_rad_s=ev.peak_speed,
                   max_passive_rad=ev.merit.max_abs_passive, min_clearance_m=clearance, line_peak_nm=ev.line_peak)
    if sm.get("collision") or (obstacles and not clearance > 0) or not work["limits_ok"]:
        raise FlatarmError(f"the design found (tf = {design.tf:.6g} s) fails its verification: clearance "
                           f"{sm.get('min_clearance_m', math.nan):.6g} m (dense {dense:.6g} m), limits_ok = "
                           f"{work['limits_ok']} (limiting {work['limiting']}); this is a defect, please report it")
    keys = ("tf_s", "stiffness_nm_per_rad", "natural_period_s", "damping_nm_s_per_rad", "min_clearance_m",
            "peak_torque_nm", "peak_speed_rad_s", "torque_cost", "energy_j", "swept_area_m2", "swept_area_rel_error")
    out = {"feasible": True, **{k: sm[k] for k in keys if k in sm}, **with_gravity, "limits_ok": work["limits_ok"],
           **{k: work[k] for k in ("motor_line_margin_nm",) if k in work},
           "dense_clearance_m": dense, "via": [], "objective": {"name": objective, "value": value},
           "evaluations": evaluations}
    return ev, with_legacy_keys(out)
