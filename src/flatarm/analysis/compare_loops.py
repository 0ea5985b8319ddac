"""The open and the closed loop of one scenario on the same real arm, followed until both have settled.

:func:`compare_loops` is what ``flatarm animate --compare closed-loop``
draws side by side (through :func:`flatarm.analysis.frames.motion_frames`):
the scenario's plan played open loop (its drive's motion model) and tracked
by the sampled-data controller (the motion ``closed-loop``), both on the
real arm, whose spring may be off the plan's by a stiffness error.  The
span shown after tf is the later settle time plus :data:`SETTLED_SHOWN_S`,
at most :data:`MAX_AFTER_S` (an open loop of the paper arm with a 30 %
spring error needs 26 s); the settle times say which was cut.

Examples
--------
>>> from flatarm import load_preset
>>> loops = compare_loops(load_preset("paper"), stiffness_error=-0.3)
>>> [round(float(s), 2) for s in loops.settle_s], loops.t_after, loops.capped
([26.29, 0.27], 5.0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..base.errors import FlatarmError
from ..control import ControlSettings, settle_time
from ..dynamics.models import DRIVE_MOTIONS, make_motion
from ..model.scenario import DRIVES
from ..planning import plan as plan_scenario
from .sensitivity import perturbed_arm
from .settle_study import OPEN_SPAN_S, pd_servo_gains

#: Longest span after tf shown (s): beyond it the video would be mostly an open loop's slow decay.
MAX_AFTER_S = 5.0
#: Shown after the later of the two has settled (s): the arm at rest for a moment.
SETTLED_SHOWN_S = 0.5
#: Stiffness errors accepted (relative): the real spring stays a spring, at most ten times the plan's.
STIFFNESS_ERROR_RANGE = (-0.9, 9.0)


@dataclass(frozen=True, eq=False)
class LoopComparison:
    """The open and the closed loop of one plan on one real arm (see :func:`compare_loops`).

    Attributes
    ----------
    motions : tuple of Motion
        ``(open loop, closed loop)``, each evaluable on ``[0, tf + t_after]``.
    labels : tuple of str
        A title for each.
    settle_s : tuple of float
        Their settle times after tf (s), the open loop's over :data:`flatarm.analysis.settle_study.OPEN_SPAN_S`,
        the closed loop's over :data:`MAX_AFTER_S` (``inf``: not settled by then).
    t_after : float
        The span after tf shown (s).
    capped : bool
        Whether ``t_after`` was cut at :data:`MAX_AFTER_S` before both had settled.
    """

    motions: tuple
    labels: tuple
    settle_s: tuple
    t_after: float
    capped: bool


def _check_error(stiffness_error) -> float:
    low, high = STIFFNESS_ERROR_RANGE
    ok = isinstance(stiffness_error, (int, float)) and math.isfinite(stiffness_error)
    if not ok or not low <= stiffness_error <= high:
        raise FlatarmError(f"stiffness error = {stiffness_error!r} must be a relative error in [{low:g}, {high:g}] "
                           "(the real spring is (1 + error) times the plan's)")
    return float(stiffness_error)


def _settle_text(settle: float, span: float) -> str:
    return f"settles in {settle:.3g} s" if math.isfinite(settle) else f"not settled within {span:g} s"


def compare_loops(scenario, *, stiffness_error: float = 0.0, drive: str = "torque", control=None,
                  servo_gains=None, t_after: float | None = None) -> LoopComparison:
    """The scenario's plan open loop and in the closed loop, on the real arm, and the span to show them over.

    Parameters
    ----------
    scenario : Scenario
        The plan's arm and motion; its ``[limits]`` torques are where the controller saturates.
    stiffness_error : float
        The real spring is ``(1 + stiffness_error)`` times the plan's (the damping coefficient kept).
    drive : {'torque', 'servo'}
        The servo drive is a PD servo (``servo_gains``, default
        :func:`flatarm.analysis.settle_study.pd_servo_gains`) in both loops, the controller its outer loop.
    control : ControlSettings, optional
        The controller's settings (default the defaults); its settle tolerance is the one used.
    t_after : float, optional
        The span after tf to show (s); default the later settle time plus :data:`SETTLED_SHOWN_S`, at most
        :data:`MAX_AFTER_S`.

    Returns
    -------
    LoopComparison
    """
    error = _check_error(stiffness_error)
    if drive not in DRIVES:
        raise FlatarmError(f"drive = {drive!r} must be one of {DRIVES}")
    if t_after is not None and not (math.isfinite(t_after) and t_after >= 0):
        raise FlatarmError(f"t_after = {t_after!r} s must be >= 0 (the time shown after tf)")
    control = ControlSettings() if control is None else control
    plan = plan_scenario(scenario)
    arm = perturbed_arm(scenario.arm, stiffness_error=error)
    gains = (servo_gains or pd_servo_gains(scenario.arm)) if drive == "servo" else None
    world = dict(arm=arm, gravity_m_s2=scenario.gravity_m_s2, servo_gains=gains)
    tolerance, tf = control.settle_tolerance_rad, plan.tf
    closed_span = MAX_AFTER_S if t_after is None else max(t_after, MAX_AFTER_S)
    closed = make_motion(plan, "closed-loop", t_after=closed_span, control=control, limits=scenario.limits, **world)
    open_span = OPEN_SPAN_S if t_after is None else max(t_after, OPEN_SPAN_S)
    open_ = make_motion(plan, DRIVE_MOTIONS[drive], t_after=open_span, **world)
    settle = (settle_time(open_, tolerance, t_end=tf + open_span), settle_time(closed, tolerance,
                                                                                t_end=tf + closed_span))
    wanted = max(settle) + SETTLED_SHOWN_S
    shown = min(wanted, MAX_AFTER_S) if t_after is None else float(t_after)
    real = f"real spring {error:+.0%}" if error else "nominal spring"
    rate = f"{control.rate_hz:g} Hz, {control.delay_samples} sample(s) delay"
    labels = (f"open loop ({drive} drive, {real}): {_settle_text(settle[0], open_span)}",
              f"closed loop ({rate}, {real}): {_settle_text(settle[1], closed_span)}")
    return LoopComparison((open_, closed), labels, settle, shown, t_after is None and wanted > MAX_AFTER_S)


__all__ = ["MAX_AFTER_S", "SETTLED_SHOWN_S", "LoopComparison", "compare_loops"]
