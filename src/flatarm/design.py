"""Design search in a work cell: a spring and a motion time that pass every obstacle within the limits.

What is known makes the search one-dimensional.  With a constant damping
ratio the planned motion in normalised time ``u = t / tf`` depends on tf and
the natural period T only through ``r = tf / T`` (``q_n = -(J_n / k) z''``
scales as ``(T / tf)^2``, ``c / k = zeta T / pi``), so the swept path, the
clearance to every obstacle and the passive deflection are functions of
``r`` alone, while every torque scales exactly as ``1 / tf^2`` and every
joint speed as ``1 / tf`` at fixed ``r``.  So the search scans ``r`` with the study engine (processes or Dask)
at one reference motion time, refines the best feasible ``r`` with
``scipy.optimize.minimize_scalar``, and only then chooses tf: the shortest
one the torque and speed limits allow (objective ``tf``), or the cell's cycle time
``tf_max`` (every other objective falls as tf grows).  The winner is verified
by a fresh evaluation with converged areas and by a dense clearance check.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import FlatarmError

#: Objectives a design minimises.
OBJECTIVES = ("torque_cost", "peak_torque", "tf", "swept_area", "energy")
#: Range of r = tf / T scanned, and the scan's points.
RATIO_RANGE = (0.25, 3.0)
SCAN_POINTS = 48


class InfeasibleDesign(FlatarmError):
    """No design in the searched range meets every constraint; the message names the closest miss."""


@dataclass(frozen=True)
class Candidate:
    """One ratio ``r = tf / T`` of the scan, at the reference motion time.

    ``clearance`` (m), ``passive`` (rad), ``peak_torque`` (N m, per motor)
    and ``peak_speed`` (rad/s, per joint) are those of the reference motion
    time; the torques scale as ``(tf_ref / tf)^2`` to any other motion time,
    the speeds as ``tf_ref / tf``.
    """

    ratio: float
    clearance: float
    passive: float
    peak_torque: tuple[float, ...]
    torque_cost: float
    energy: float
    swept_area: float
    peak_speed: tuple[float, ...] = ()
    via: tuple = ()  # ((u = t / tf, (q_motor, ...)), ...): via points in normalised time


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


def _shortest_tf(candidate: Candidate, tf_ref: float, limits) -> float:
    """Shortest tf the torque and speed limits allow at this ratio (torques scale as tf^-2, speeds as tf^-1)."""
    tf = 0.0
    if limits.torque_nm is not None:
        tf = tf_ref * math.sqrt(np.max(np.asarray(candidate.peak_torque) / np.asarray(limits.torque_nm)))
    if limits.speed_rad_s is not None:
        tf = max(tf, tf_ref * float(np.max(np.asarray(candidate.peak_speed) / np.asarray(limits.speed_rad_s))))
    return tf * (1 + 1e-9)  # a hair above the exact limit: rounding never puts the verified design over it


def _tf_for(candidate: Candidate, tf_ref: float, limits, tf_range) -> float | None:
    """Shortest tf in ``tf_range`` the torque and speed limits allow at this ratio, or None."""
    tf = max(tf_range[0], _shortest_tf(candidate, tf_ref, limits))
    return tf if tf <= tf_range[1] * (1 + 1e-12) else None


def _violations(c: Candidate, tf: float | None, tf_ref: float, limits, tf_range) -> dict:
    """Each constraint's shortfall (0 when met), relative to its limit (the clearance to 1 mm at least)."""
    need = limits.clearance_m or 0.0
    short = max(0.0, need - c.clearance) if math.isfinite(c.clearance) else 0.0
    out = {"clearance_m": short / max(need, 1e-3)}
    if limits.passive_range_rad is not None:
        out["passive_range_rad"] = max(0.0, c.passive / min(limits.passive_range_rad) - 1.0)
    if tf is None and limits.torque_nm is not None:  # the limits need more than the longest motion time allowed
        usage = np.max(np.asarray(c.peak_torque) / np.asarray(limits.torque_nm)) * (tf_ref / tf_range[1]) ** 2
        out["torque_nm"] = max(0.0, float(usage - 1.0))
    if tf is None and limits.speed_rad_s is not None:
        usage = np.max(np.asarray(c.peak_speed) / np.asarray(limits.speed_rad_s)) * tf_ref / tf_range[1]
        out["speed_rad_s"] = max(0.0, float(usage - 1.0))
    return out


def _objective(c: Candidate, tf: float, tf_ref: float, objective: str, limits) -> float:
    scale = (tf_ref / tf) ** 2  # torques at tf from those at tf_ref
    if objective == "tf":
        return tf
    if objective == "peak_torque":
        peak = np.asarray(c.peak_torque) * scale
        return float(np.max(peak / np.asarray(limits.torque_nm)) if limits.torque_nm is not None else np.max(peak))
    if objective == "torque_cost":  # sum int tau^2 dt: tau^2 scales as tf^-4, dt as tf
        return c.torque_cost * scale ** 2 * (tf / tf_ref)
    if objective == "energy":  # int |tau omega| dt: tau ~ tf^-2, omega ~ tf^-1, dt ~ tf
        return c.energy * scale / (tf / tf_ref)
    return c.swept_area


def _scan(base, ratios, tf_ref: float, obstacles, objective: str, workers, scheduler, out: Path | None):
    """Candidates of every ratio, evaluated by the study engine at ``tf_ref``."""
    from .batch import Study, run_study

    outputs = ("collision", "min_clearance_m", "peak_torque_nm", "torque_cost", "energy_j", "max_abs_passive_rad",
               "peak_speed_rad_s")
    outputs += ("swept_area_m2",) if objective == "swept_area" else ()
    study = Study(scenario=base.with_changes(tf=tf_ref), parameters={"natural_period": tuple(tf_ref / ratios)},
                  outputs=outputs, obstacles=tuple(obstacles), chunk_size=4, name="design-scan")
    with tempfile.TemporaryDirectory() as tmp:
        ds = run_study(study, (out or Path(tmp)) / "design_scan.nc", workers=workers, scheduler=scheduler,
                       resume=out is not None and (out / "design_scan.nc").exists())
    rows = []
    for i, r in enumerate(ratios):
        if ds["status"].values[i] != 1:
            continue
        get = lambda name: ds[name].values[i]  # noqa: E731
        area = float(get("swept_area_m2")) if objective == "swept_area" else math.nan
        rows.append(Candidate(float(r), float(get("min_clearance_m")), float(get("max_abs_passive_rad")),
                              tuple(float(x) for x in get("peak_torque_nm")), float(get("torque_cost")),
                              float(np.sum(get("energy_j"))), area, tuple(float(x) for x in get("peak_speed_rad_s"))))
    return rows


def with_vias(scenario, tf: float, via: tuple):
    """The scenario at ``tf`` through via points given in normalised time ``((u, q_motors), ...)``."""
    from dataclasses import replace

    from .via import Via

    return replace(scenario, via=tuple(Via(u * tf, q=tuple(q), label=f"via {k + 1}") for k, (u, q) in enumerate(via)))


def _candidate(base, ratio: float, tf_ref: float, obstacles, objective: str, via: tuple = ()) -> Candidate:
    """One ratio (and via points) evaluated directly (the refinement's evaluations)."""
    from .evaluate import evaluate

    s = with_vias(base.with_changes(tf=tf_ref, natural_period=tf_ref / ratio), tf_ref, via)
    sm = evaluate(s, area=objective == "swept_area", equivalent=False, obstacles=obstacles, samples=200).summary()
    return Candidate(ratio, sm["min_clearance_m"] if obstacles else math.inf, sm["max_abs_passive_rad"],
                     tuple(sm["peak_torque_nm"]), sm["torque_cost"], float(np.sum(sm["energy_j"])),
                     sm.get("swept_area_m2", math.nan), tuple(sm["peak_speed_rad_s"]), via)


def _score(c: Candidate, objective: str, tf_ref: float, limits, tf_range):
    """(feasible, objective value or total shortfall, tf, violations) of a candidate."""
    tf = _tf_for(c, tf_ref, limits, tf_range)
    violations = _violations(c, tf, tf_ref, limits, tf_range)
    if tf is None or any(v > 0 for v in violations.values()):
        return False, sum(violations.values()), tf, violations
    chosen = tf if objective == "tf" else tf_range[1]
    return True, _objective(c, chosen, tf_ref, objective, limits), chosen, violations


def check_end_poses(scenario, obstacles, clearance: float) -> None:
    """Refuse obstacles that cover (or come within ``clearance`` of) the start or end pose: nothing can avoid them."""
    from .geometry.clearance import outline_distances
    from .kinematics import link_outlines

    for name, q in (("start", scenario.q_start), ("end", scenario.q_end)):
        outlines = link_outlines(scenario.arm, np.asarray(q, float)[None, :])
        for ob in obstacles:
            d = float(np.min(outline_distances(outlines, ob.geometry)))
            if d <= clearance:
                raise InfeasibleDesign(f"obstacle {ob.name!r} is {d * 1e3:.3g} mm from the {name} pose (clearance "
                                       f"{clearance * 1e3:g} mm needed): no motion between these poses can avoid it")


def _refine(base, scored, tf_ref, obstacles, objective, limits, tf_range) -> tuple[Candidate, int]:
    """The best feasible ratio, refined between its scan neighbours; returns it and the evaluations spent."""
    from scipy.optimize import minimize_scalar

    ratios = [c.ratio for c, _ in scored]
    best = min((i for i, (_, s) in enumerate(scored) if s[0]), key=lambda i: scored[i][1][1])
    found = {scored[best][0].ratio: scored[best]}

    def f(log_r):
        c = _candidate(base, float(np.exp(log_r)), tf_ref, obstacles, objective)
        s = _score(c, objective, tf_ref, limits, tf_range)
        found[c.ratio] = (c, s)
        return s[1] if s[0] else 1e300
    lo, hi = ratios[max(best - 1, 0)], ratios[min(best + 1, len(ratios) - 1)]
    res = minimize_scalar(f, bounds=(math.log(lo), math.log(hi)), method="bounded", options={"xatol": 1e-4})
    feasible = [(c, s) for c, s in found.values() if s[0]]
    c, _ = min(feasible, key=lambda cs: cs[1][1])
    return c, int(res.nfev)


def _rescue(base, scored, tf_ref, obstacles, objective, limits, tf_range) -> tuple[list, int]:
    """No scanned ratio is feasible: search for one between the closest miss's neighbours (least shortfall).

    Returns the scan with every feasible ratio found merged in (in ratio order) and the evaluations spent.
    """
    from scipy.optimize import minimize_scalar

    ratios = [c.ratio for c, _ in scored]
    miss = min(range(len(scored)), key=lambda i: scored[i][1][1])
    found = []

    def f(log_r):
        c = _candidate(base, float(np.exp(log_r)), tf_ref, obstacles, objective)
        score = _score(c, objective, tf_ref, limits, tf_range)
        if score[0]:
            found.append((c, score))
        return -1.0 if score[0] else score[1]  # every feasible ratio below every shortfall

    lo, hi = ratios[max(miss - 1, 0)], ratios[min(miss + 1, len(ratios) - 1)]
    res = minimize_scalar(f, bounds=(math.log(lo), math.log(hi)), method="bounded", options={"xatol": 1e-4})
    return sorted(scored + found, key=lambda cs: cs[0].ratio), int(res.nfev)


def dense_clearance(scenario, obstacles, samples: int = 4001) -> float:
    """Smallest distance of the links to the obstacles over ``samples`` times of the simulated motion (m).

    An independent check of the continuous clearance: the closed-form motion
    sampled densely and the distances taken by GEOS, no bisection.
    """
    import shapely

    from .dynamics import ClosedFormMotion
    from .kinematics import link_outlines

    motion = ClosedFormMotion(scenario.plan())
    outlines = link_outlines(scenario.arm, motion.q(np.linspace(0.0, scenario.tf, samples)))
    geoms = [shapely.linestrings(o) if o.shape[1] == 2 else shapely.polygons(o) for o in outlines]
    return float(min(np.min(shapely.distance(g, ob.geometry)) for g in geoms for ob in obstacles))


def _via_search(base, start: Candidate, via_count: int, tf_ref, obstacles, objective, limits, tf_range,
                max_evaluations: int = 150) -> tuple[Candidate | None, int]:
    """Nelder-Mead over tf/T and ``via_count`` via points (time and motor angles), from ``start``.

    The via points start where the plan without them passes at evenly spread
    times; infeasible points are penalised above every feasible one.  Returns
    the best feasible candidate seen (None if none) and the evaluations.
    """
    from scipy.optimize import minimize

    n_a = base.arm.n_motors
    plan = base.with_changes(tf=tf_ref, natural_period=tf_ref / start.ratio).plan()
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
            c = _candidate(base, float(np.exp(x[0])), tf_ref, obstacles, objective, via)
        except FlatarmError:
            return 1e6
        score = _score(c, objective, tf_ref, limits, tf_range)
        seen.append((c, score))
        return score[1] if score[0] else 1e3 * (1.0 + score[1])

    steps = np.r_[0.1, np.tile(np.r_[0.08, np.full(n_a, 0.15)], via_count)]
    simplex = np.vstack([x0, x0 + np.diag(steps)])
    res = minimize(f, x0, method="Nelder-Mead", options={"initial_simplex": simplex, "maxfev": max_evaluations,
                                                        "xatol": 1e-4, "fatol": 1e-10})
    feasible = [(c, sc) for c, sc in seen if sc[0]]
    return (min(feasible, key=lambda cs: cs[1][1])[0] if feasible else None), int(res.nfev)


def design_search(base, *, objective: str = "torque_cost", obstacles=None, tf_range=None, workers=None,
                  scheduler=None, out: Path | None = None, points: int = SCAN_POINTS, via_count: int = 0) -> Design:
    """A spring and motion time that pass the obstacles within the scenario's limits, best for ``objective``.

    Parameters
    ----------
    base : Scenario
        The arm, motion, limits (``[limits]``) and obstacles of the cell; its
        damping ratio is kept.
    objective : {'torque_cost', 'peak_torque', 'tf', 'swept_area', 'energy'}
    obstacles : sequence of Obstacle, optional
        Default: the scenario's.
    tf_range : (float, float), optional
        Motion times allowed (s); default from half the scenario's tf to it
        (the cell's cycle time).
    workers, scheduler
        The scan's executor (see :func:`flatarm.batch.run_study`).
    out : Path, optional
        Folder for the scan's result file (resumable); default: a temporary one.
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
        raise FlatarmError("the design search keeps the damping ratio: give [spring] damping_ratio (or --zeta)")
    obstacles = tuple(base.obstacles if obstacles is None else obstacles)
    limits = base.limits
    tf_range = tuple(float(x) for x in (tf_range or (base.tf / 2, base.tf)))
    if not (0 < tf_range[0] <= tf_range[1] and math.isfinite(tf_range[1])):
        raise FlatarmError(f"tf range = {list(tf_range)} s must be 0 < low <= high")
    if objective == "tf" and limits.torque_nm is None and limits.speed_rad_s is None:
        raise FlatarmError("objective 'tf' needs torque or speed limits ([limits] torque_nm, speed_rad_s): without "
                           "them any tf is possible")
    check_end_poses(base, obstacles, limits.clearance_m or 0.0)
    tf_ref = tf_range[1]
    ratios = np.geomspace(*RATIO_RANGE, points)
    cands = _scan(base, ratios, tf_ref, obstacles, objective, workers, scheduler, out)
    if isinstance(via_count, bool) or not isinstance(via_count, int) or not 0 <= via_count <= 4:
        raise FlatarmError(f"via_count = {via_count!r} must be an integer in [0, 4]")
    scored = [(c, _score(c, objective, tf_ref, limits, tf_range)) for c in cands]
    winner, refinements = None, 0
    if scored and not any(s[0] for _, s in scored):  # a feasible window narrower than the scan's step, perhaps
        scored, refinements = _rescue(base, scored, tf_ref, obstacles, objective, limits, tf_range)
    if any(s[0] for _, s in scored):
        winner, spent = _refine(base, scored, tf_ref, obstacles, objective, limits, tf_range)
        refinements += spent
    if via_count:
        start = winner or min(scored, key=lambda cs: cs[1][1])[0]
        through, spent = _via_search(base, start, via_count, tf_ref, obstacles, objective, limits, tf_range)
        refinements += spent
        score = lambda c: _score(c, objective, tf_ref, limits, tf_range)[1]  # noqa: E731
        if through is not None and (winner is None or score(through) < score(winner)):
            winner = through
    if winner is None:
        raise InfeasibleDesign(_closest_miss(scored, obstacles))
    _, value, tf, _ = _score(winner, objective, tf_ref, limits, tf_range)
    design = with_vias(base.with_changes(tf=tf, natural_period=tf / winner.ratio), tf, winner.via)
    evaluation, summary = _verified(design, obstacles, objective, value, len(cands) + refinements)
    summary["ratio_tf_over_period"] = winner.ratio
    summary["via"] = [{"t_s": v.t, "q_rad": list(v.q)} for v in design.via]
    return Design(design, summary, evaluation, tuple(cands), tf_ref, _front(scored, tf_ref, limits, tf_range))


def _front(scored, tf_ref: float, limits, tf_range) -> list[dict]:
    """The trade-off per scanned ratio: clearance, shortest tf the torque and speed limits allow, torque usage at
    tf_max."""
    rows = []
    limited = limits.torque_nm is not None or limits.speed_rad_s is not None
    for c, (feasible, _, _, _) in scored:
        usage = np.asarray(c.peak_torque) / np.asarray(limits.torque_nm) if limits.torque_nm is not None else None
        rows.append({"ratio_tf_over_period": c.ratio, "min_clearance_m": c.clearance,
                     "shortest_tf_s": _shortest_tf(c, tf_ref, limits) if limited else math.nan,
                     "torque_usage_at_tf_max": float(np.max(usage)) * (tf_ref / tf_range[1]) ** 2
                     if usage is not None else math.nan,
                     "peak_torque_at_tf_max_nm": float(np.max(c.peak_torque)) * (tf_ref / tf_range[1]) ** 2,
                     "passive_rad": c.passive, "feasible": bool(feasible)})
    return rows


def clearance_segment(evaluation, obstacles) -> np.ndarray | None:
    """The shortest segment (2, 2) between the links and the obstacles at the time of least clearance (m)."""
    import shapely

    from .kinematics import link_outlines

    if not obstacles or evaluation.collision is None:
        return None
    q = evaluation.motion.q(np.array([evaluation.collision.min_clearance_time]))
    links = [shapely.LineString(o[0]) if o.shape[1] == 2 else shapely.Polygon(o[0])
             for o in link_outlines(evaluation.scenario.arm, q)]
    pairs = [(link, ob.geometry) for link in links for ob in obstacles]
    a, b = min(pairs, key=lambda pair: pair[0].distance(pair[1]))
    return np.asarray(shapely.shortest_line(a, b).coords)


def _closest_miss(scored, obstacles) -> str:
    c, (_, shortfall, _, violations) = min(scored, key=lambda cs: cs[1][1])
    blocking = max(violations, key=violations.get)
    return (f"no feasible design for r = tf / T in [{RATIO_RANGE[0]:g}, {RATIO_RANGE[1]:g}]: the closest miss is "
            f"r = {c.ratio:.4g} (clearance {c.clearance * 1e3:.3g} mm to {len(obstacles)} obstacle(s)), blocked by "
            f"{blocking} (short by {100 * violations[blocking]:.3g} % of it); relax it, move the obstacle, or allow "
            "longer motions")


def _verified(design, obstacles, objective: str, value: float, evaluations: int):
    """The design's evaluation and summary, from a fresh evaluation with converged areas and a dense clearance."""
    from .evaluate import evaluate
    from .parameters import with_legacy_keys

    ev = evaluate(design, equivalent=False, obstacles=obstacles)
    sm = ev.summary()
    dense = dense_clearance(design, obstacles) if obstacles else math.inf
    need = design.limits.clearance_m or 0.0
    if sm.get("collision") or (obstacles and min(sm["min_clearance_m"], dense) < need - 1e-9) or not sm.get(
            "limits_ok", True):
        raise FlatarmError(f"the design found (tf = {design.tf:.6g} s) fails its verification: clearance "
                           f"{sm.get('min_clearance_m', math.nan):.6g} m (dense {dense:.6g} m), limits_ok = "
                           f"{sm.get('limits_ok')}; this is a defect, please report it")
    keys = ("tf_s", "stiffness_nm_per_rad", "natural_period_s", "damping_nm_s_per_rad", "min_clearance_m",
            "peak_torque_nm", "peak_speed_rad_s", "torque_cost", "energy_j", "swept_area_m2", "swept_area_rel_error",
            "limits_ok")
    out = {"feasible": True, **{k: sm[k] for k in keys if k in sm}, "dense_clearance_m": dense, "via": [],
           "objective": {"name": objective, "value": value}, "evaluations": evaluations}
    return ev, with_legacy_keys(out)
