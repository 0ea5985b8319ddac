"""The closed loop beside the open loop on real arms whose spring is off: what ``flatarm control`` computes.

One controller (:class:`flatarm.control.Controller`) is designed for the
scenario's nominal arm, its ``[control]`` settings and ``[limits]
torque_nm``.  For each relative error of the real arm's stiffness (its
damping kept), and each relative error of its damping (its stiffness kept),
the study runs

- the closed loop, :class:`flatarm.control.ClosedLoopMotion` on that arm
  (the scenario's gravity and nonlinear joint torques included), over
  ``[0, tf + t_after]``;
- the open loop beside it, the plan alone on the same arm under the same
  drive (:func:`flatarm.dynamics.models.make_motion`: the closed form for
  the torque drive, the servo or its PD loop for the servo drive), followed
  for :data:`OPEN_LOOP_SPAN_S` past tf, long enough to see it settle;

and measures each on the continuous motion (never on output samples):

- ``settle_time_s``: the time after tf from which every joint stays within
  the settle tolerance of its target (:func:`flatarm.control.settle_time`;
  ``None`` in JSON when it has not settled by the end of its span);
- ``peak_torque_nm``: the largest torque each motor applies over
  ``[0, tf + t_after]`` (the closed loop's probed :data:`PEAK_PROBES` times
  a controller sample, the feedback's steps at the samples included);
- ``tracking_error_rad``: max ``|q - q_plan|`` over the joints and ``[0, tf]``;
- ``swept_area_m2``: the area its links sweep during the motion, ``[0, tf]``
  (as ``flatarm simulate`` reports it), and ``swept_area_settling_m2`` over
  ``[0, tf + t_after]``, the swing after tf included.

Examples
--------
>>> from flatarm import load_preset
>>> from dataclasses import replace
>>> from flatarm.model.limits import Limits
>>> s = replace(load_preset("paper"), limits=Limits(torque_nm=(0.7, 0.3)))
>>> study = closed_loop_study(s, stiffness_errors=[-0.3], area=False)
>>> summary = study.summary()
>>> round(summary["settle_time_s"][0], 2), round(summary["open_loop_settle_time_s"][0], 1)
(0.28, 26.3)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError
from ..base.extrema import max_abs
from ..control import ClosedLoopMotion, Controller, settle_time, tracking_error
from ..control.closed_loop import DEFAULT_T_AFTER
from ..control.controller import SATURATION_PROBES
from ..control.linearised import DRIVES
from ..dynamics.base import Motion
from ..dynamics.models import DRIVE_MOTIONS, make_motion
from ..geometry.convergence import AREA_RTOL, converged_swept_area
from ..model.kinematics import link_outlines
from ..model.scenario import Scenario
from ..planning import plan as plan_of
from ..planning.plans import Plan
from .sensitivity import perturbed_arm

#: How long past tf the open loop is followed for its settle time (s): the paper arm's plain plan needs about 26 s
#: to settle to 1 mrad at a 30 % stiffness error (its damping ratio is 0.03).
OPEN_LOOP_SPAN_S = 60.0
#: Most arm errors of one study (the command line's ranges are parsed against it before any is made).
MAX_ERRORS = 201
#: About how long one case takes per controller sample (s), measured on the paper arm at 1 kHz over tf + 1 s
#: (1600 samples; on two shared cores): with the exact linear arm 0.37 s a case (the loop 0.15 s, its settle time
#: 0.05 s, four swept areas 0.05 s, the open loop 0.02 s, the rest the figures), with the arm integrated between
#: samples (gravity, joint torques, or the servo drive reaching its limit) 5.5 s.
SECONDS_PER_SAMPLE = {"exact": 2.3e-4, "integrated": 3.4e-3}
#: The longest a study may run (s): beyond it, it is refused with what fits, rather than run for minutes.
STUDY_BUDGET_S = 120.0
#: Probes of the closed loop's peak torque per controller sample, the sample's end included (a hair before the next
#: sample, whose correction is another): the torque within a sample is smooth, so between probes it rises above
#: them by ``tau'' (h / 16)^2 / 2`` at most (2e-7 N m on the paper arm at 1 kHz).
PEAK_PROBES = np.r_[np.linspace(0.0, 1.0, 9)[:-1], 1.0 - 1e-7]
#: Samples of each settling curve (:meth:`ClosedLoopStudy.settling_curves`) over ``[tf, tf + t_after]``.
CURVE_SAMPLES = 1001


@dataclass(frozen=True, eq=False)  # holds motions: records compare by identity
class LoopCase:
    """One real arm: the closed loop and the open loop on it, and their figures.

    Attributes
    ----------
    varied : {'stiffness', 'damping'}
        Which error the case is one of.
    stiffness_error, damping_error : float
        Relative errors of the real arm's stiffness and damping against the controller's model.
    closed : ClosedLoopMotion
    open : Motion
        The plan alone on the same arm and drive, over ``[0, tf + OPEN_LOOP_SPAN_S]``.
    figures, open_figures : dict
        ``settle_time_s``, ``peak_torque_nm`` (n_motors,), ``tracking_error_rad``, ``swept_area_m2`` and
        ``swept_area_settling_m2`` (NaN without areas) of each.
    """

    varied: str
    stiffness_error: float
    damping_error: float
    closed: ClosedLoopMotion
    open: Motion
    figures: dict
    open_figures: dict


@dataclass(frozen=True, eq=False)  # holds motions and a controller
class ClosedLoopStudy:
    """The closed loop and the open loop on each real arm (:func:`closed_loop_study`).

    Attributes
    ----------
    scenario : Scenario
    plan : Plan
    controller : Controller
        The one controller, designed for the nominal arm.
    drive : {'torque', 'servo'}
    servo_gains : (kp, kd) or None
    t_after : float
        How long past tf the closed loop runs (s).
    cases : tuple of LoopCase
        The stiffness errors first, then the damping errors.
    """

    scenario: Scenario
    plan: Plan
    controller: Controller
    drive: str
    servo_gains: tuple | None
    t_after: float
    cases: tuple

    def summary(self) -> dict:
        """The JSON of ``flatarm control`` (and its ``summary.json``): the controller, then per error (lists in
        the order of :attr:`cases`) the closed loop's figures and the open loop's beside them (``open_loop_*``)."""
        c, settings = self.controller, self.controller.settings
        limit = None if c.limits is None else c.limits.tolist()
        out = {"scenario": self.scenario.name, "plan": self.scenario.plan_label, "drive": self.drive,
               "servo_gains": None if self.servo_gains is None else list(self.servo_gains), "tf_s": self.plan.tf,
               "t_after_s": self.t_after, "open_loop_span_s": OPEN_LOOP_SPAN_S,
               "settle_tolerance_rad": settings.settle_tolerance_rad, "torque_limit_nm": limit,
               "controller": controller_summary(c),
               "varied": [case.varied for case in self.cases],
               "stiffness_error": [case.stiffness_error for case in self.cases],
               "damping_error": [case.damping_error for case in self.cases]}
        for prefix, which in (("", "figures"), ("open_loop_", "open_figures")):
            for key in ("settle_time_s", "peak_torque_nm", "tracking_error_rad", "swept_area_m2",
                        "swept_area_settling_m2"):
                out[prefix + key] = [_plain(getattr(case, which)[key]) for case in self.cases]
            out[prefix + "worst_settle_time_s"] = max(getattr(case, which)["settle_time_s"] for case in self.cases)
        peaks = np.array(out["peak_torque_nm"])
        out["within_torque_limit"] = None if limit is None else bool(np.all(peaks <= np.array(limit) * (1 + 1e-9)))
        return out

    def settling_curves(self, samples: int = CURVE_SAMPLES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``t`` (N,) over ``[tf, tf + t_after]`` (s) and, per case, the largest ``|q_j - q_end,j|`` over the
        joints of the closed loop and of the open loop, each (cases, N) (rad): what the settling figure draws."""
        t = np.linspace(self.plan.tf, self.plan.tf + self.t_after, samples)
        off = lambda motion: np.max(np.abs(motion.q(t) - self.plan.q_end), axis=1)
        return t, np.array([off(case.closed) for case in self.cases]), np.array([off(case.open) for case in self.cases])


def controller_summary(controller: Controller) -> dict:
    """The controller's settings as the files' contract states them (:mod:`flatarm.files.control_files`): rate,
    period, delay, encoders (per joint), noise, decay rate, feed-forward, drive, limits, where in a sample the
    saturation probes the feed-forward (fractions of the period), and the estimator's spring bounds."""
    c, settings, model = controller, controller.settings, controller.estimator_model
    return {"rate_hz": settings.rate_hz, "period_s": c.period, "delay_samples": settings.delay_samples,
            "encoder_counts": settings.counts(c.arm.n_links).astype(int).tolist(), "noise_rad": settings.noise_rad,
            "seed": settings.seed, "decay_rate_per_s": settings.decay_rate(c.drive.kind),
            "feedforward": settings.feedforward, "estimate_spring": settings.estimate_spring, "drive": c.drive.kind,
            "servo_kp": None if c.drive.kp is None else c.drive.kp.tolist(),
            "servo_kd": None if c.drive.kd is None else c.drive.kd.tolist(),
            "torque_limit_nm": None if c.limits is None else c.limits.tolist(),
            "saturation_probes": SATURATION_PROBES.tolist(),
            "time_varying": c.time_varying, "motion_samples": c.motion_samples, "state_size": c.state_size,
            "estimator_size": model.size,
            "spring_bounds": None if model.bounds is None else model.bounds.tolist()}


def _plain(value):
    return value.tolist() if isinstance(value, np.ndarray) else value


def _errors(name: str, values) -> tuple[float, ...]:
    """Relative errors of the real arm's ``name``: a stiffness's above -1 (a spring left), a damping's from -1."""
    values = tuple(float(v) for v in np.atleast_1d(np.asarray(values, dtype=float)))
    for v in values:
        ok = math.isfinite(v) and (v > -1.0 if name == "stiffness" else v >= -1.0)
        if not ok:
            bound = "> -1" if name == "stiffness" else ">= -1"
            raise FlatarmError(f"{name} error = {v!r} must be finite and {bound} (a relative error of the real arm's "
                               f"{name}: -0.3 is 30 % below the controller's model)")
    return values


def real_arm(arm, stiffness_error: float = 0.0, damping_error: float = 0.0):
    """The real arm: every passive joint's stiffness and damping off by the given fractions
    (:func:`flatarm.analysis.sensitivity.perturbed_arm`); the arm itself when both are 0."""
    if not stiffness_error and not damping_error:
        return arm
    return perturbed_arm(arm, stiffness_error=stiffness_error, damping_error=damping_error)


def peak_torque(motion, t_end: float) -> np.ndarray:
    """Each motor's largest ``|torque|`` over ``[0, t_end]`` (n_motors,) (N m): probed :data:`PEAK_PROBES` times a
    sample of a sampled-data motion (one with a ``period``), else refined on the continuous torque."""
    period = getattr(motion, "period", None)
    if period is None:
        return max_abs(motion.motor_torque, 0.0, t_end)
    samples = max(1, math.ceil(t_end / period - 1e-9))
    t = np.minimum((np.arange(samples)[:, None] + PEAK_PROBES) * period, t_end).reshape(-1)
    return np.abs(motion.motor_torque(t)).max(axis=0)


def case_seconds(scenario: Scenario, controller: Controller, t_after: float) -> float:
    """About how long one case of a study takes (s): :data:`SECONDS_PER_SAMPLE` times the loop's samples, integrated
    when the arm is not linear (gravity, joint torques, off the mass conditions) or its servo may reach a limit."""
    integrated = bool(scenario.gravity_m_s2 or scenario.joint_torques or controller.time_varying
                      or (controller.drive.kind == "servo" and controller.limits is not None))
    samples = (controller.plan.tf + max(float(t_after), 0.0)) / controller.period
    return SECONDS_PER_SAMPLE["integrated" if integrated else "exact"] * samples


def check_budget(scenario: Scenario, controller: Controller, cases: int, t_after: float) -> None:
    """Refuse, before any is run, more cases than :data:`STUDY_BUDGET_S` allows, naming how many fit."""
    each = case_seconds(scenario, controller, t_after)
    if cases * each > STUDY_BUDGET_S:
        fit = int(STUDY_BUDGET_S // each)
        raise FlatarmError(f"{cases} stiffness and damping errors take about {cases * each:.0f} s here ({each:.2g} s "
                           f"each at {controller.settings.rate_hz:g} Hz over tf + {t_after:g} s): at most {fit} fit "
                           f"the {STUDY_BUDGET_S:g} s budget; give fewer errors, a shorter t_after or a lower rate")


def _area(arm, motion, t1: float, rtol: float) -> float:
    return converged_swept_area(lambda t: link_outlines(arm, motion.q(t)), motion.theta, 0.0, t1, rtol=rtol).area


def motion_figures(motion, plan: Plan, tolerance: float, span: float, t_end: float, *, area: bool,
                   rtol: float) -> dict:
    """Settle time over ``[tf, tf + span]``, peak torques over ``[0, t_end]``, tracking error over ``[0, tf]`` and
    the swept areas over ``[0, tf]`` and ``[0, t_end]`` (NaN without ``area``) of one motion."""
    figures = {"settle_time_s": settle_time(motion, tolerance, t_end=plan.tf + span),
               "peak_torque_nm": peak_torque(motion, t_end), "tracking_error_rad": tracking_error(motion)}
    figures["swept_area_m2"] = _area(plan.arm, motion, plan.tf, rtol) if area else math.nan
    figures["swept_area_settling_m2"] = _area(plan.arm, motion, t_end, rtol) if area else math.nan
    return figures


def closed_loop_study(scenario: Scenario, *, stiffness_errors: Sequence[float] = (0.0,),
                      damping_errors: Sequence[float] = (), drive: str = "torque", servo_gains=None,
                      t_after: float = DEFAULT_T_AFTER, area: bool = True, rtol: float = AREA_RTOL,
                      plan: Plan | None = None) -> ClosedLoopStudy:
    """The closed loop and the open loop of a scenario's plan on real arms whose spring is off.

    Parameters
    ----------
    scenario : Scenario
        Its plan, arm (the controller's model), ``control`` settings, ``limits`` (``torque_nm``: where the
        commands saturate, and the default weights' torque scale), gravity and nonlinear joint torques.
    stiffness_errors : sequence of float
        Relative errors of the real arm's stiffness (> -1; its damping coefficients kept).
    damping_errors : sequence of float
        Relative errors of the real arm's damping (>= -1; its stiffness kept).
    drive : {'torque', 'servo'}
        The motors take torques, or follow position set-points through PD loops of ``servo_gains`` (the
        controller then an outer loop on those set-points).
    servo_gains : (kp, kd), optional
        The servo drive's PD gains (N m/rad, N m s/rad): needed with ``drive = 'servo'``.
    t_after : float
        How long past tf the closed loop runs (s); its settle time is looked for up to there.
    area : bool
        Compute the swept areas (else NaN).
    rtol : float
        Relative tolerance of the swept areas.
    plan : Plan, optional
        The scenario's plan, if already made.

    Returns
    -------
    ClosedLoopStudy
    """
    if drive not in DRIVES:
        raise FlatarmError(f"drive = {drive!r} must be one of {DRIVES}")
    cases = [("stiffness", e, 0.0) for e in _errors("stiffness", stiffness_errors)]
    cases += [("damping", 0.0, e) for e in _errors("damping", damping_errors)]
    if not 1 <= len(cases) <= MAX_ERRORS:
        raise FlatarmError(f"{len(cases)} stiffness and damping errors given: give 1 to {MAX_ERRORS} (each takes "
                           "about 0.3 s on the paper arm)")
    plan = plan_of(scenario) if plan is None else plan
    controller = Controller(plan, scenario.control, drive=drive, servo_gains=servo_gains,
                            gravity_m_s2=scenario.gravity_m_s2, limits=scenario.limits)
    check_budget(scenario, controller, len(cases), t_after)
    tolerance, joint_torques = scenario.control.settle_tolerance_rad, scenario.torque_spec or None
    done = []
    for varied, stiffness_error, damping_error in cases:  # each arm its own loop (a few hundred ms)
        arm = real_arm(plan.arm, stiffness_error, damping_error)
        closed = ClosedLoopMotion(plan, controller, arm=arm, joint_torques=joint_torques,
                                  gravity_m_s2=scenario.gravity_m_s2, t_after=t_after)
        open_ = make_motion(plan, DRIVE_MOTIONS[drive], arm=None if arm is plan.arm else arm,
                            joint_torques=joint_torques, gravity_m_s2=scenario.gravity_m_s2, servo_gains=servo_gains,
                            t_after=OPEN_LOOP_SPAN_S)
        t_end = closed.t_end
        done.append(LoopCase(varied, stiffness_error, damping_error, closed, open_,
                             motion_figures(closed, plan, tolerance, t_after, t_end, area=area, rtol=rtol),
                             motion_figures(open_, plan, tolerance, OPEN_LOOP_SPAN_S, t_end, area=area, rtol=rtol)))
    return ClosedLoopStudy(scenario, plan, controller, drive, None if servo_gains is None else tuple(servo_gains),
                           float(t_after), tuple(done))


__all__ = ["MAX_ERRORS", "OPEN_LOOP_SPAN_S", "SECONDS_PER_SAMPLE", "STUDY_BUDGET_S", "ClosedLoopStudy", "LoopCase",
           "case_seconds", "check_budget", "closed_loop_study", "controller_summary", "motion_figures", "peak_torque",
           "real_arm"]
