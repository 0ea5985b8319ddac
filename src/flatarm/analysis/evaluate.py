"""One trajectory, fully evaluated: plan, simulate, figures of merit, swept area, obstacles.

:func:`evaluate` is what ``flatarm simulate`` prints and what every study
computes per point; :meth:`Evaluation.summary` gives the JSON keys shared by
the command line and the study datasets.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ..base.deprecation import moved_names
from ..base.errors import FlatarmError
from ..base.extrema import max_abs
from ..dynamics.base import MOTION_OPTIONS, Motion
from ..dynamics.closed_form import ClosedFormMotion
from ..dynamics.merit import Merit, figures_of_merit
from ..dynamics.models import DEFAULT_MOTION, make_motion, motion_class
from ..dynamics.simulation import SimulationResult, simulate
from ..files.scenario_file import Scenario
from ..geometry.convergence import AREA_RTOL, ConvergedArea, converged_swept_area
from ..geometry.obstacles import CollisionReport, collision_report
from ..geometry.swept import swept_region
from ..model.kinematics import fused_angles, fused_chain, link_outlines
from ..model.limits import line_peaks, margins
from ..model.parameters import QUANTITIES, with_legacy_keys
from ..planning.plans import Plan
from ..planning.via import via_errors

#: ``EquivalentArmMotion`` moved to :mod:`flatarm.dynamics.equivalent`; served from here with a warning.
__getattr__ = moved_names(__name__, "flatarm.dynamics.equivalent")
from .. import planning

#: End configurations closer than this are one configuration (a closed trajectory), whose equivalent arm does not
#: move: the rounding of angles of order pi (7e-16 rad) over a few operations.  Any larger move is a move: its
#: equivalent area is resolved down to about 1e-9 rad, below which the swept area reports its rounding floor.
SAME_CONFIGURATION_RAD = 1e-14


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class Evaluation:
    """Everything computed for one scenario.

    Attributes
    ----------
    scenario : Scenario
    plan : Plan
    motion : Motion
        The simulated motion, evaluable at any time (the contract of
        :mod:`flatarm.dynamics.base`: closed form, ODE, servo, vertical plane...).
    result : SimulationResult
        The motion sampled for output.
    merit : Merit
    area : ConvergedArea or None
        Swept area of the simulated motion, converged.
    equivalent_area : ConvergedArea or None
        Swept area of the equivalent fully actuated arm (Tables 3, 4, 6).
    collision : CollisionReport or None
    """

    scenario: Scenario
    plan: Plan
    motion: Motion
    result: SimulationResult
    merit: Merit
    area: ConvergedArea | None
    equivalent_area: ConvergedArea | None
    collision: CollisionReport | None

    @property
    def area_reduction_pct(self) -> float | None:
        """Reduction of the swept area against the equivalent fully actuated arm (%); see :func:`area_reduction_pct`."""
        if self.area is None or self.equivalent_area is None:
            return None
        return area_reduction_pct(self.area.area, self.equivalent_area.area)

    def summary(self, keys=None) -> dict:
        """Plain-number summary; the keys of ``flatarm simulate --json`` and of study datasets.

        Keys are spelled by :mod:`flatarm.model.parameters`; the keys of earlier
        versions (``k3_nm_per_rad``, ``damping_c3``, ``max_abs_q3_rad``) are
        written too, with the same values.  ``keys`` (a study's outputs) may
        name the keys wanted: ``peak_speed_rad_s`` (a refined maximum over the
        motion) is then computed only if it is one of them.
        """
        arm, r, m = self.plan.arm, self.result, self.merit
        f = arm.natural_frequencies
        per_joint = lambda values: values[0] if len(values) == 1 else list(values)
        key = {name: q.json_key for name, q in QUANTITIES.items()}
        out = {
            "scenario": self.scenario.name,
            key["damping_model"]: self.plan.damping_model,
            key["tf"]: self.plan.tf,
            key["stiffness"]: per_joint(arm.stiffness),
            "natural_frequency_hz": per_joint(f.tolist()),
            key["natural_period"]: arm.natural_period,
            key["damping"]: per_joint(arm.damping),
            "final_joint_error_rad": r.final_joint_error.tolist(),
            "final_tip_error_m": r.final_tip_error,
            "residual_amplitude_rad": r.residual_amplitude,
            "torque_cost": m.torque_cost,
            "peak_torque_nm": m.peak_torque.tolist(),
            "rms_torque_nm": m.rms_torque.tolist(),
            "energy_j": m.energy.tolist(),
            "peak_speed_rad_s": self.peak_speed.tolist() if keys is None or "peak_speed_rad_s" in keys else None,
            key["max_abs_passive"]: float(m.max_abs_passive.max()),
            "final_passive_offset_rad": self.final_passive_offset(),
        }
        if out["peak_speed_rad_s"] is None:
            del out["peak_speed_rad_s"]
        if self.area is not None:
            out["swept_area_m2"] = self.area.area
            out["swept_area_rel_error"] = self.area.rel_error
        if self.equivalent_area is not None:
            out["equivalent_area_m2"] = self.equivalent_area.area
            out["area_reduction_pct"] = self.area_reduction_pct
        if self.collision is not None:
            c = self.collision
            out.update(collision=c.collision, intersection_area_m2=c.intersection_area,
                       min_clearance_m=c.min_clearance, first_contact_s=c.first_contact_time)
        out.update(self.work_cell())
        out.update(self.vertical_plane())
        return with_legacy_keys(out)

    def vertical_plane(self) -> dict:
        """In a vertical plane: gravity and the general model's end error.

        The motion evaluated is the general chain's own
        (:class:`flatarm.dynamics.gravity.VerticalMotion`): exactly the plan's when the
        mass conditions hold, off it by what a centre-of-mass offset does
        otherwise.  Its motor torques (compensated plan torques, or the
        servo's inverse dynamics) are the ones ``peak_torque_nm``,
        ``rms_torque_nm``, ``torque_cost`` and ``energy_j`` report;
        ``vertical_final_joint_error_rad``: its largest joint error at tf.
        """
        g = self.scenario.gravity_m_s2
        if not g:
            return {}
        return {"gravity_m_s2": g,
                "vertical_final_joint_error_rad": float(np.abs(self.motion.q_end - self.plan.q_end).max())}

    @functools.cached_property
    def peak_speed(self) -> np.ndarray:
        """Largest absolute speed of each joint over [0, tf] (rad/s), of the continuous motion, shape (n,)."""
        return max_abs(self.motion.dq, 0.0, self.plan.tf)

    def final_passive_offset(self) -> list[float]:
        """Where each passive joint comes to rest after the motion (rad): the motion's own answer.

        A linear (or stiffening) spring without friction brings it back to 0.
        With exact Coulomb friction in the passive joint of a torque-driven arm, the
        exact stick-slip decay from the state at tf
        (:func:`flatarm.dynamics.settling.rest_offsets`).  With friction and a
        stiffening spring together, or a servo drive with friction, no closed
        form: the angles at the motion's last time.  In a vertical plane
        without friction: where gravity and the linear spring balance, the
        motors at their end angles (:attr:`flatarm.dynamics.gravity.VerticalMotion.rest_offset`).
        See each motion's ``final_passive_offset``.
        """
        return np.asarray(self.motion.final_passive_offset(), dtype=float).tolist()

    def work_cell(self) -> dict:
        """Via-point errors and limit margins (empty without via points and limits).

        ``via_error_rad``: the largest joint error at the via times over the
        joints each fixes (simulated minus requested); ``via_tip_error_m``: the
        tip's distance from where it was asked to be.  With limits, the
        margins of :func:`flatarm.model.limits.margins` (peaks of the continuous
        motion over ``[0, tf]``), ``limits_ok`` and ``limiting``.
        """
        s, out = self.scenario, {}
        if s.via:
            out["via_error_rad"], out["via_tip_error_m"] = via_errors(s.arm, s.via, self.motion.q)
        if s.limits:
            speed = self.peak_speed
            clearance = self.collision.min_clearance if self.collision is not None else None
            out.update(margins(s.limits, peak_torque_nm=self.merit.peak_torque, peak_speed_rad_s=speed,
                               max_passive_rad=self.merit.max_abs_passive, min_clearance_m=clearance,
                               line_peak_nm=self.line_peak))
        return out

    @functools.cached_property
    def line_peak(self) -> np.ndarray | None:
        """``max_t (|tau| + s |omega|)`` of each motor over [0, tf] (N m), (n_motors,), of the torques its motors
        apply and the motor joints' speeds of the continuous motion (:func:`flatarm.model.limits.line_peaks`); None
        without ``[limits] motors``."""
        motors, n_a = self.scenario.limits.motors, self.plan.arm.n_motors
        if motors is None:
            return None
        return line_peaks(motors, self.motion.motor_torque, lambda t: self.motion.dq(t)[:, :n_a], 0.0, self.plan.tf)


def area_reduction_pct(area: float, equivalent_area: float) -> float | None:
    """``100 (1 - area / equivalent_area)`` (%); None when the equivalent arm sweeps nothing (it does not move:
    start and end configurations coincide), where a reduction is undefined."""
    if not equivalent_area > 0:
        return None
    return 100.0 * (1.0 - area / equivalent_area)


def motion_swept_area(arm, motion, *, rtol: float = AREA_RTOL, check: bool = True) -> ConvergedArea:
    """Converged swept area of a simulated motion over [0, tf]."""
    return converged_swept_area(lambda t: link_outlines(arm, motion.q(t)), motion.theta, 0.0, motion.plan.tf,
                                rtol=rtol, check=check)


def sampled_motion_swept_area(arm, t: np.ndarray, q: np.ndarray, *, rtol: float = AREA_RTOL) -> ConvergedArea:
    """Converged swept area of a sampled joint motion (e.g. measured), through a cubic spline of the samples.

    Parameters
    ----------
    t : ndarray (N,)
        Increasing times (s).
    q : ndarray (N, n)
        Joint angles (rad).
    """
    spline = CubicSpline(t, q, axis=0)
    return converged_swept_area(lambda tt: link_outlines(arm, spline(tt)), lambda tt: np.cumsum(spline(tt), axis=1),
                                float(t[0]), float(t[-1]), rtol=rtol)


def equivalent_swept_area(arm, q_start, q_end, *, rtol: float = AREA_RTOL) -> ConvergedArea:
    """Swept area of the equivalent fully actuated arm moving from ``q_start`` to ``q_end``.

    The last motor link and the passive links are fused into one rigid link
    (the paper's ``a'_2 = a_2 + a_3``), and every joint follows the same
    rest-to-rest profile, i.e. a straight line in joint space; the swept area
    of a path does not depend on its timing, so no time profile is needed.

    Examples
    --------
    >>> from flatarm import load_preset
    >>> s = load_preset("paper")
    >>> round(equivalent_swept_area(s.arm, s.q_start, s.q_end).area, 4)
    0.2098
    """
    return _equivalent_cached(fused_chain(arm), arm.n_motors, tuple(map(float, q_start)), tuple(map(float, q_end)),
                              float(rtol))


@functools.lru_cache(maxsize=64)
def _equivalent_cached(chain, n_a: int, q_start: tuple, q_end: tuple, rtol: float) -> ConvergedArea:
    """Cached worker of :func:`equivalent_swept_area`."""
    q0 = np.asarray(q_start, dtype=float)
    q1 = np.asarray(q_end, dtype=float)
    if np.max(np.abs(q1 - q0)) <= SAME_CONFIGURATION_RAD:  # a closed trajectory: the equivalent arm stays put
        q1 = q0
    a, b = fused_angles(n_a, q0), fused_angles(n_a, q1)
    q_at = lambda lam: a + np.asarray(lam)[:, None] * (b - a)
    return converged_swept_area(lambda lam: link_outlines(chain, q_at(lam)), lambda lam: np.cumsum(q_at(lam), axis=1),
                                0.0, 1.0, rtol=rtol)


def evaluate(
    scenario: Scenario,
    *,
    samples: int = 1000,
    t_after: float = 0.0,
    area: bool = True,
    equivalent: bool = True,
    rtol: float = AREA_RTOL,
    obstacles=None,
    plan: Plan | None = None,
    motion=DEFAULT_MOTION,
    joint_torques: dict | None = None,
    servo_gains=None,
    motion_options: dict | None = None,
) -> Evaluation:
    """Plan, simulate and measure one scenario.

    Parameters
    ----------
    scenario : Scenario
    samples : int
        Samples of the output time series on ``[0, tf + t_after]``.
    t_after : float
        Time simulated past ``tf`` with zero torque (s).
    area : bool
        Compute the converged swept area (the slow part).
    equivalent : bool
        Also the equivalent fully actuated arm's area (cached: it depends only
        on the geometry and the end configurations).
    rtol : float
        Relative tolerance of the swept areas.
    obstacles : sequence of Obstacle, optional
        Default: the scenario's obstacles.
    plan : Plan, optional
        A plan already made for this scenario.
    motion : str or type
        How the arm moves: a name of :data:`flatarm.dynamics.models.MOTIONS`
        (``'closed-form'``, the exact linear model; ``'ode'``; ``'servo'``; ...)
        or a Motion class, built by :func:`flatarm.dynamics.models.make_motion`
        with the scenario's gravity and joint torques and the options below
        (its rule: the ODE stands in for the closed form with nonlinear joint
        torques, the vertical plane's general chain with gravity).
    joint_torques : dict, optional
        Nonlinear joint torques by name, ``{name: {parameter: value}}``, beside
        the scenario's, e.g. ``{"coulomb_friction": {"torque_nm": 1e-4}}``.
    servo_gains : (kp, kd), optional
        Finite PD gains of the servo drive (``motion='servo'``; N m/rad, N m s/rad).
    motion_options : dict, optional
        Further options of the motion, those a motion registered by a higher
        layer takes (:func:`flatarm.dynamics.models.register_motion`).

    Returns
    -------
    Evaluation

    Examples
    --------
    >>> from flatarm import load_preset
    >>> summary = evaluate(load_preset("paper")).summary()
    >>> round(summary["swept_area_m2"], 4), summary["swept_area_rel_error"] <= 1e-4
    (0.1533, True)
    """
    plan = planning.plan(scenario) if plan is None else plan
    moving = _scenario_motion(scenario, plan, motion, dict(joint_torques=joint_torques, t_after=t_after,
                                                           servo_gains=servo_gains), motion_options or {})
    result = simulate(plan, samples=samples, t_after=t_after, linear_range=scenario.linear_range, motion=moving)
    merit = figures_of_merit(plan, result, moving)
    swept = equivalent_area = report = None
    obstacles = scenario.obstacles if obstacles is None else obstacles
    if area or obstacles:
        swept = motion_swept_area(plan.arm, moving, rtol=rtol)
    if area and equivalent:
        equivalent_area = equivalent_swept_area(plan.arm, plan.q_start, plan.q_end, rtol=rtol)
    if obstacles:
        t = np.linspace(0.0, plan.tf, swept.samples)
        report = collision_report(obstacles, swept.region.geometry, lambda tt: link_outlines(plan.arm, moving.q(tt)), t)
    return Evaluation(scenario, plan, moving, result, merit, swept, equivalent_area, report)


def _scenario_motion(scenario: Scenario, plan: Plan, model, options: dict, motion_options: dict) -> Motion:
    """``make_motion`` of ``plan`` under ``model``, with the scenario's arm (its gravity, its joint torques beside
    those of ``options``), ``options`` and ``motion_options``: the registry decides, evaluate does not.  A motion
    that takes a controller's settings (``closed-loop``) gets the scenario's ``[control]`` and ``[limits]`` unless
    ``motion_options`` gives a controller or settings of its own."""
    twice = sorted((set(options) | {"gravity_m_s2"}) & set(motion_options))
    if twice:
        raise FlatarmError(f"motion_options = {motion_options!r}: {twice[0]!r} is an argument of evaluate or the "
                           "scenario's; give it there")
    if scenario.joint_torques:  # friction or a stiffening spring of the scenario's arm, beside those given
        options["joint_torques"] = {**scenario.torque_spec, **(options["joint_torques"] or {})}
    world = {**options, "gravity_m_s2": scenario.gravity_m_s2, **motion_options}
    if "control" in motion_class(model, **{k: v for k, v in world.items() if k in MOTION_OPTIONS}).options and \
            not {"controller", "control", "limits"} & set(motion_options):  # the scenario's [control] and [limits]
        motion_options = {**motion_options, "control": scenario.control, "limits": scenario.limits}
    return make_motion(plan, model, gravity_m_s2=scenario.gravity_m_s2, **options, **motion_options)


def area_summary(scenario: Scenario, trajectory=None, *, refine: bool = False, rtol: float = AREA_RTOL) -> dict:
    """Swept areas of a scenario's planned motion, or of a sampled joint trajectory (``flatarm area``).

    Parameters
    ----------
    trajectory : (t (N,), q (N, n)), optional
        Sampled joint angles (s, rad), e.g. from :func:`flatarm.base.io.read_joint_trajectory`.
        Its area on the samples as given is ``swept_area_samples_m2``; with
        ``refine``, also the area converged on a cubic spline through them.
    rtol : float
        Relative tolerance of the converged areas.

    Returns
    -------
    dict
        ``swept_area_m2`` and ``swept_area_rel_error`` (converged), ``samples``,
        ``equivalent_area_m2`` and ``area_reduction_pct`` against the
        equivalent fully actuated arm between the same end configurations.
    """
    arm = scenario.arm
    if trajectory is not None:
        t, q = trajectory
        out = {"samples": int(np.size(t)), "swept_area_samples_m2": swept_region(links=link_outlines(arm, q)).area}
        if refine:
            conv = sampled_motion_swept_area(arm, t, q, rtol=rtol)
            out.update(swept_area_m2=conv.area, swept_area_rel_error=conv.rel_error)
        q_start, q_end = q[0], q[-1]
    else:
        plan = planning.plan(scenario)
        conv = motion_swept_area(arm, ClosedFormMotion(plan), rtol=rtol)
        out = {"swept_area_m2": conv.area, "swept_area_rel_error": conv.rel_error, "samples": conv.samples}
        q_start, q_end = plan.q_start, plan.q_end
    out["equivalent_area_m2"] = equivalent_swept_area(arm, q_start, q_end, rtol=rtol).area
    reference = out.get("swept_area_m2", out.get("swept_area_samples_m2"))
    out["area_reduction_pct"] = area_reduction_pct(reference, out["equivalent_area_m2"])
    return out
