"""How one ratio ``r = tf / T`` of the design search reaches every motion time: its limits, objectives and score.

At fixed ``r`` (and damping ratio) the motion in ``u = t / tf`` does not
depend on tf, so a :class:`Candidate` evaluated once at ``tf_ref`` gives
everything at any tf: inertial torques scale as ``(tf_ref / tf)^2``, speeds
as ``tf_ref / tf``, the torque cost as ``tf^-3``, the energy as ``tf^-2``.
In a vertical plane gravity's torque does not scale: the motors' torques are
``s tau(u) + G(q(u))`` with ``s = (tf_ref / tf)^2`` (:class:`MotorTorques`),
whose peak is convex in ``s``; the motion times within the torque limit are
then one interval, its ends found on the continuous peak (a safeguarded secant), and
the objectives are computed from those torques and minimised over it.
A DC motor line ties torque and speed, ``|tau| + k |omega| <= T``: its use
at tf is ``max_u (|s tau + G| + k sqrt(s) |omega|) / T`` (:class:`MotorLines`),
refined on the plan, and its window of motion times is intersected with the
others'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import simpson
from scipy.optimize import minimize_scalar

from ..base.extrema import local_extrema
from ..dynamics.gravity import gravity_torque
from .min_time.bracket import narrow

#: Largest passive swing a design may have without ``[limits] passive_range_rad`` (rad): a spring wound beyond a
#: full turn is past any linear range, and evaluating such motions costs minutes (their swept regions wind).
MAX_PASSIVE_SWING_RAD = 2 * math.pi
#: Torque usage a design aims at, a hair inside the limit: rounding never puts the verified design over it.
TORQUE_TARGET = 1 - 1e-9
#: Probe points of the continuous torque peaks with gravity (refined at every turning point, as extrema.max_abs).
TORQUE_PROBE = 2049
#: Motion times over the tf range on which a ratio's motor-line window is first looked for (then its ends refined): with
#: gravity the usage need not be monotone in tf (inertia and gravity can cancel), so the feasible run is read off it.
LINE_GRID = 17


class MotorTorques:
    """The motors' torques of one ratio ``r = tf / T`` at every motion time, gravity included (vertical plane).

    At fixed ``r`` the motion in ``u = t / tf`` does not depend on tf, so the
    torque at tf is ``s tau_ref + G(q)`` with ``s = (tf_ref / tf)^2``: the
    plan's torques at ``tf_ref`` scaled, plus gravity's along the same path,
    which does not scale.  ``plan`` is the plan at ``tf_ref``; ``links`` and
    ``g`` (m/s^2) those of :func:`flatarm.dynamics.gravity.compensated_torque`.  The
    integrals are Simpson's on ``probe`` points: the torque cost's error is
    ~1e-12 relative at the default, the energy's ~1e-5 (``abs(tau omega)`` has
    kinks where the power changes sign, O(h^2) there).
    """

    def __init__(self, plan, links, g: float, probe: int = TORQUE_PROBE):
        self.plan, self.links, self.g = plan, tuple(links), float(g)
        self.t = np.linspace(0.0, plan.tf, probe)
        self.inertial, self.gravity = plan.torque(self.t), self._gravity(self.t)  # (P, n_motors) each, N m
        self.speed = plan.q(self.t, 1)[:, :plan.arm.n_motors]  # motor speeds at tf_ref (P, n_motors), rad/s

    def _gravity(self, t):

        return gravity_torque(self.links, self.plan.q(t), self.g)[:, :self.plan.arm.n_motors]

    def peak(self, scale: float) -> np.ndarray:
        """Largest abs(torque) of each motor (n_motors,) (N m) at ``s = scale``, of the continuous motion."""

        y = scale * self.inertial + self.gravity
        peak = np.max(np.abs(y), axis=0)
        times, cols, values = local_extrema(lambda t: scale * self.plan.torque(t) + self._gravity(t), self.t, y)
        if times.size:
            np.maximum.at(peak, cols, np.abs(values))
        return peak

    def cost(self, scale: float) -> float:
        """Torque cost ``sum int tau^2 dt`` at ``s = scale`` (N^2 m^2 s): ``dt`` scales as ``s^-1/2``."""

        return float(np.sum(simpson((scale * self.inertial + self.gravity) ** 2, x=self.t, axis=0))) / math.sqrt(scale)

    def energy(self, scale: float) -> np.ndarray:
        """``int abs(tau omega) dt`` of each motor (n_motors,) at ``s = scale`` (J): omega scales as ``s^1/2``,
        dt as ``s^-1/2``."""

        return simpson(np.abs((scale * self.inertial + self.gravity) * self.speed), x=self.t, axis=0)

    def window(self, limit, tf_ref: float, tf_range) -> tuple[tuple[float, float] | None, float]:
        """(shortest, longest) motion time in ``tf_range`` within ``limit`` (or None) and the least usage there.

        The peak is a maximum over time of ``abs(s a + b)``, convex in ``s``:
        the times within the limit are one interval, its ends found by :func:`_edge`.
        """

        usage = lambda s: float(np.max(self.peak(s) / np.asarray(limit)))
        s_lo, s_hi = (tf_ref / tf_range[1]) ** 2, (tf_ref / tf_range[0]) ** 2
        at_lo, at_hi = usage(s_lo), usage(s_hi)
        least, inside = min(at_lo, at_hi), s_lo if at_lo <= TORQUE_TARGET else s_hi if at_hi <= TORQUE_TARGET else None
        at_inside = at_lo if inside == s_lo else at_hi
        if inside is None and s_hi > s_lo:
            res = minimize_scalar(usage, bounds=(s_lo, s_hi), method="bounded", options={"xatol": 1e-9 * s_hi})
            least, inside = min(least, float(res.fun)), float(res.x) if res.fun <= TORQUE_TARGET else None
            at_inside = float(res.fun)
        if inside is None:
            return None, least
        s_a = s_lo if at_lo <= TORQUE_TARGET else _edge(usage, inside, s_lo, at_inside, at_lo)
        s_b = s_hi if at_hi <= TORQUE_TARGET else _edge(usage, inside, s_hi, at_inside, at_hi)
        return (tf_ref / math.sqrt(s_b), tf_ref / math.sqrt(s_a)), least


class MotorLines:
    """How much of its DC motor lines one ratio ``r = tf / T`` uses at every motion time.

    At fixed ``r`` the motion in ``u = t / tf`` does not depend on tf: with
    ``s = (tf_ref / tf)^2`` the motors' torques are ``s tau_ref(u) + G(q(u))``
    (G: gravity's, in a vertical plane; else 0) and their speeds
    ``sqrt(s) omega_ref(u)``, so the line's usage at tf is
    ``max_u (|s tau_ref + G| + k sqrt(s) |omega_ref|) / T`` (k: the line's slope
    ``T / W``), refined at every turning point on the plan itself.  Without
    gravity it grows with s (both terms do), so the motion times within the
    lines are those from one shortest tf up; with gravity its window is found
    on a grid of motion times and its ends refined.

    Parameters
    ----------
    plan : Plan
        The ratio's plan at ``tf_ref``.
    lines : sequence of MotorLine
        One per motor (:class:`flatarm.model.limits.MotorLine`).
    links, g
        Those of :func:`flatarm.dynamics.gravity.compensated_torque` (``g = 0``: a horizontal plane).
    """

    def __init__(self, plan, lines, links=(), g: float = 0.0, probe: int = TORQUE_PROBE):
        self.plan, self.links, self.g, self.n_a = plan, tuple(links), float(g), plan.arm.n_motors
        self.T = np.array([m.load_stall_torque_nm for m in lines])
        self.slope = np.array([m.slope_nm_s_per_rad for m in lines])
        self.t = np.linspace(0.0, plan.tf, probe)
        self._parts = self._split(self.t)
        self._windows: dict = {}

    def _split(self, t):
        """Inertial torque, gravity's torque and k omega of each motor at the plan's times ``t``, (N, n_motors) each."""

        gravity = (gravity_torque(self.links, self.plan.q(t), self.g)[:, :self.n_a] if self.g else
                   np.zeros((t.size, self.n_a)))
        return self.plan.torque(t), gravity, self.slope * self.plan.q(t, 1)[:, :self.n_a]

    def usage(self, scale: float) -> float:
        """``max (|tau| + k |omega|) / T`` over the motors and the continuous motion at ``s = scale``."""

        def both(parts):  # |a| + |b| = max(|a + b|, |a - b|), each refined as a smooth function
            tau, speed = scale * parts[0] + parts[1], math.sqrt(scale) * parts[2]
            return np.hstack([(tau + speed) / self.T, (tau - speed) / self.T])

        y = both(self._parts)
        _, _, values = local_extrema(lambda t: both(self._split(t)), self.t, y)
        return float(max(np.abs(y).max(), np.abs(values).max(initial=0.0)))

    def window(self, tf_ref: float, tf_range) -> tuple[tuple[float, float] | None, float]:
        """(shortest, longest) motion time in ``tf_range`` within the lines (or None), and the least usage there.

        The scales of a grid over ``tf_range`` (:data:`LINE_GRID`), the run of
        those within the lines that holds the longest such tf, its ends found by :func:`_edge`.
        """
        key = (float(tf_ref), tuple(map(float, tf_range)))
        if key not in self._windows:
            s_lo, s_hi = (tf_ref / tf_range[1]) ** 2, (tf_ref / tf_range[0]) ** 2
            grid = np.geomspace(s_lo, s_hi, LINE_GRID if s_hi > s_lo else 1)
            use = [self.usage(s) for s in grid]
            ok = [u <= TORQUE_TARGET for u in use]
            if True not in ok:
                self._windows[key] = None, min(use)
            else:
                a = ok.index(True)
                b = a + (ok[a:] + [False]).index(False) - 1
                s_a = grid[a] if a == 0 else _edge(self.usage, grid[a], grid[a - 1], use[a], use[a - 1])
                s_b = grid[b] if b == grid.size - 1 else _edge(self.usage, grid[b], grid[b + 1], use[b], use[b + 1])
                self._windows[key] = (tf_ref / math.sqrt(s_b), tf_ref / math.sqrt(s_a)), min(use)
        return self._windows[key]

    def shortest(self, tf_ref: float) -> float:
        """Without gravity: the shortest tf (s) within the lines (the usage grows with ``s``, so it is one edge);
        0 for a motion that uses nothing of them up to ``s = 4^40`` (it does not move its motors)."""
        outside = 1.0
        for _ in range(40):
            if (at_outside := self.usage(outside)) > TORQUE_TARGET:
                break
            outside *= 4.0
        else:
            return 0.0
        inside = outside / 4.0
        while (at_inside := self.usage(inside)) > TORQUE_TARGET:  # ends: without gravity the usage falls to 0 with s
            inside, outside, at_outside = inside / 4.0, inside, at_inside
        return tf_ref / math.sqrt(_edge(self.usage, inside, outside, at_inside, at_outside))


def _edge(usage, inside: float, outside: float, at_inside: float, at_outside: float, rtol: float = 1e-10) -> float:
    """The end of the interval ``usage <= TORQUE_TARGET`` between ``inside`` (in it, its usage ``at_inside``) and
    ``outside`` (usage ``at_outside``): its inner side, to ``rtol`` of the larger end.

    Regula falsi (:func:`flatarm.analysis.min_time.bracket.narrow`), not bisection: near an edge the usage, a peak
    over the motion, moves almost linearly with the scale (its time moves slowly), so the secant lands on the edge
    in two or three steps where bisection takes 33 to reach 1e-10.
    """
    return narrow(lambda s: usage(s) - TORQUE_TARGET, inside, outside, at_inside - TORQUE_TARGET,
                  at_outside - TORQUE_TARGET, rtol * max(inside, outside))[0]


@dataclass(frozen=True)
class Candidate:
    """One ratio ``r = tf / T`` of the scan, at the reference motion time.

    ``clearance`` (m), ``passive`` (rad), ``peak_torque`` (N m, per motor)
    and ``peak_speed`` (rad/s, per joint) are those of the reference motion
    time; the torques scale as ``(tf_ref / tf)^2`` to any other motion time,
    the speeds as ``tf_ref / tf``.  ``collision``: a link touches an obstacle.
    ``motors``: the torques with gravity (vertical plane), which do not scale.
    ``lines``: the use of the DC motor lines at any motion time (``[limits] motors``).
    ``evaluated`` is False for a ratio screened out on its plan alone (its
    peaks then are the plan's sampled ones, its clearance NaN).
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
    collision: bool = False
    evaluated: bool = True
    motors: MotorTorques | None = field(default=None, compare=False, repr=False)
    lines: MotorLines | None = field(default=None, compare=False, repr=False)


def at_ratio(scenario, ratio: float, tf: float):
    """``scenario`` at motion time ``tf`` (s) with its lowest natural period ``tf / ratio``.

    One passive joint: the stiffness of eq. (24).  Several: every spring
    scaled by one factor, so their ratios (and the modes' period ratios) stay.
    """
    period = tf / ratio
    if scenario.arm.n_passive == 1:
        return scenario.with_changes(tf=tf, natural_period=period)
    scale = (scenario.arm.natural_period / period) ** 2  # every omega^2 scales with the springs
    return scenario.with_changes(tf=tf, stiffness=tuple(k * scale for k in scenario.arm.stiffness))


def peak_torque_at(c: Candidate, tf: float, tf_ref: float) -> np.ndarray:
    """Peak torque of each motor (N m) at motion time ``tf``."""
    scale = (tf_ref / tf) ** 2
    return c.motors.peak(scale) if c.motors is not None else np.asarray(c.peak_torque) * scale


def shortest_tf(candidate: Candidate, tf_ref: float, limits) -> float:
    """Shortest tf the torque, speed and motor-line limits allow at this ratio (torques scale as tf^-2, speeds as
    tf^-1), without gravity."""
    tf = 0.0
    if limits.torque_nm is not None:
        tf = tf_ref * math.sqrt(np.max(np.asarray(candidate.peak_torque) / np.asarray(limits.torque_nm)))
    if limits.speed_rad_s is not None:
        tf = max(tf, tf_ref * float(np.max(np.asarray(candidate.peak_speed) / np.asarray(limits.speed_rad_s))))
    if limits.motors is not None and candidate.lines is not None:
        tf = max(tf, candidate.lines.shortest(tf_ref))
    return tf * (1 + 1e-9)  # a hair above the exact limit: rounding never puts the verified design over it


def time_window(c: Candidate, tf_ref: float, limits, tf_range) -> tuple[tuple[float, float] | None, dict]:
    """(shortest, longest) tf in ``tf_range`` the torque, speed and motor-line limits allow at this ratio (or None),
    and the shortfall of each limit (relative, 0 when met; the torque's at the times the speed allows, if any)."""
    lo, hi = tf_range
    out, blocked = {}, False
    if limits.speed_rad_s is not None:  # speeds scale as 1 / tf, gravity or not
        tf_speed = tf_ref * float(np.max(np.asarray(c.peak_speed) / np.asarray(limits.speed_rad_s)))
        out["speed_rad_s"] = max(0.0, tf_speed / hi - 1.0)
        blocked = tf_speed * (1 + 1e-9) > hi
        lo = lo if blocked else max(lo, tf_speed * (1 + 1e-9))
    if limits.torque_nm is not None and c.motors is not None:
        window, least = c.motors.window(limits.torque_nm, tf_ref, (lo, hi))
        out["torque_nm"] = max(0.0, least - 1.0)
        lo, hi = window or (math.inf, hi)
    elif limits.torque_nm is not None:
        usage = float(np.max(np.asarray(c.peak_torque) / np.asarray(limits.torque_nm)))  # at tf_ref
        out["torque_nm"] = max(0.0, usage * (tf_ref / hi) ** 2 - 1.0)
        lo = max(lo, tf_ref * math.sqrt(usage) * (1 + 1e-9))  # a hair above the exact limit, as shortest_tf
    if limits.motors is not None and c.lines is not None:  # torques and speeds together: the lines' own window
        window, least = c.lines.window(tf_ref, tf_range)
        out["motors"] = max(0.0, least - 1.0)
        lo, hi = (max(lo, window[0]), min(hi, window[1])) if window else (math.inf, hi)
    fits = not blocked and lo <= hi * (1 + 1e-12)
    return ((lo, max(lo, hi)) if fits else None), out


def violations(c: Candidate, limits, shortfalls: dict) -> dict:
    """Each constraint's shortfall (0 when met), relative to its limit (the clearance to 1 mm at least)."""
    need = limits.clearance_m or 0.0
    short = max(0.0, need - c.clearance) / max(need, 1e-3) if math.isfinite(c.clearance) else 0.0
    out = {"clearance_m": max(short, 1.0) if c.collision else short}  # contact: no limit allows it
    passive_limit = min(limits.passive_range_rad or (MAX_PASSIVE_SWING_RAD,))
    out["passive_range_rad"] = max(0.0, c.passive / passive_limit - 1.0)
    return {**out, **shortfalls}


def objective_value(c: Candidate, tf: float, tf_ref: float, objective: str, limits) -> float:
    """The value of ``objective`` (see :data:`flatarm.analysis.design.OBJECTIVES`) at motion time ``tf`` (s)."""
    scale = (tf_ref / tf) ** 2  # torques at tf from those at tf_ref
    if objective == "tf":
        return tf
    if objective == "peak_torque":
        peak = peak_torque_at(c, tf, tf_ref)
        return float(np.max(peak / np.asarray(limits.torque_nm)) if limits.torque_nm is not None else np.max(peak))
    if objective == "torque_cost":  # sum int tau^2 dt: tau^2 scales as tf^-4, dt as tf
        return c.motors.cost(scale) if c.motors is not None else c.torque_cost * scale ** 2 * (tf / tf_ref)
    if objective == "energy":  # int |tau omega| dt: tau ~ tf^-2, omega ~ tf^-1, dt ~ tf
        return float(np.sum(c.motors.energy(scale))) if c.motors is not None else c.energy * scale
    return c.swept_area


def best_tf(c: Candidate, window, tf_ref: float, objective: str, limits) -> float:
    """The motion time in ``window`` the objective prefers: the shortest for 'tf', else the longest (every other
    objective falls as tf grows) unless gravity's torques make it a search (a bounded minimisation over the window)."""

    if objective == "tf":
        return window[0]
    if c.motors is None or objective == "swept_area" or window[1] <= window[0]:
        return window[1]
    f = lambda tf: objective_value(c, tf, tf_ref, objective, limits)
    res = minimize_scalar(f, bounds=window, method="bounded", options={"xatol": 1e-7 * window[1]})
    return min((window[1], window[0], float(res.x)), key=f)


def score(c: Candidate, objective: str, tf_ref: float, limits, tf_range):
    """(feasible, objective value or total shortfall, tf, violations) of a candidate."""
    window, shortfalls = time_window(c, tf_ref, limits, tf_range)
    short = violations(c, limits, shortfalls)
    if window is None or not c.evaluated or any(v > 0 for v in short.values()):
        return False, sum(short.values()), None, short
    chosen = best_tf(c, window, tf_ref, objective, limits)
    return True, objective_value(c, chosen, tf_ref, objective, limits), chosen, short
