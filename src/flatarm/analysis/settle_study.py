"""Settle time against the spring's error: open-loop plans, input shapers and the closed loop side by side.

The settle time (:func:`flatarm.control.settle_time`) is the time after tf
from which every joint stays within the tolerance of its target, on the
continuous motion, up to the end of the span the motion is followed
(``inf`` when it has not settled by then).  :func:`settle_comparison` gives
it, over the real arm's stiffness errors (the damping coefficient kept, as
:func:`flatarm.analysis.sensitivity.perturbed_arm`), for each
:class:`SettleMethod`, a command on a drive:

- ``plain``: the plain flat plan, played open loop: its torques (torque
  drive, the closed form) or its motor angles tracked exactly (servo drive,
  the ideal servo of :class:`flatarm.dynamics.servo.ServoMotion`);
- ``band-robust``: the band-robust flat plan for that drive over the
  scenario's robustness band (``[motion] robustness``; default -30 % to
  +30 %, :func:`flatarm.planning.robust.band_robust_plan`), open loop;
- ``zv``, ``zvd``, ``ei``: the rigid straight-line command shaped for the
  locked-motor mode (:func:`flatarm.analysis.sensitivity.shaped_motor`), on
  the ideal servo (a shaper is a position command); a shaper longer than tf
  does not fit (its curve is NaN, its note says why);
- ``closed-loop``: the plain plan tracked by the sampled-data controller
  (:class:`flatarm.control.ClosedLoopMotion`): on the torque drive, or as an
  outer loop on the set-points of a PD servo (``servo_gains``).

Beside each settle time, what the method costs over ``[0, tf + closed
span]``: the peak motor torques, the tracking error (largest
``|q - q_ref|`` over [0, tf], ``q_ref`` the plan, or the shaped command
with the passive joints at rest) and the swept area.
:func:`friction_result` is the Coulomb-friction case: the settle time, or
the offset the friction leaves.

Examples
--------
>>> from flatarm import load_preset
>>> s = load_preset("paper")
>>> methods = (SettleMethod("plain", "torque"), SettleMethod("zvd", "servo"))
>>> c = settle_comparison(s, [-0.3, 0.0], methods=methods, costs=False)
>>> [round(float(x), 1) for x in c.curves[0].settle_s]
[26.3, 0.0]
>>> c.curves[1].fits, c.curves[1].note[:38]
(False, 'the ZVD shaper lasts 0.7293 s (tuned t')
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError
from ..base.extrema import max_abs
from ..control import ClosedLoopMotion, Controller, ControlSettings, settle_time
from ..control.controller import torque_limits
from ..dynamics.closed_form import ClosedFormMotion
from ..dynamics.models import make_motion
from ..dynamics.servo import ServoMotion
from ..geometry.convergence import converged_swept_area
from ..model.kinematics import link_outlines
from ..model.scenario import DRIVES, RobustBand
from ..planning import plan as plan_scenario
from ..planning.shapers import SHAPERS, impulses
from .sensitivity import perturbed_arm, shaped_motor

#: The commands a method plays (see the module notes).
COMMANDS = ("plain", "band-robust", *SHAPERS, "closed-loop")
#: How long an open loop is followed after tf (s): the paper arm's plain plan needs about 28 s at +-30 %.
OPEN_SPAN_S = 60.0
#: How long a closed loop is followed after tf (s): the issue's goal is 0.3 s.
CLOSED_SPAN_S = 1.0
#: The settle tolerance unless given (rad): the issue's 1 mrad.
TOLERANCE_RAD = 1e-3
#: Relative tolerance of the swept areas of the costs.
AREA_RTOL = 1e-4
#: Samples of the peak torques per controller period (a closed loop's torque is held over each): every held value
#: seen, with the continuous feed-forward between; an open loop's smooth torques at the same grid.
TORQUE_PROBES_PER_PERIOD = 8
#: Bandwidth (Hz) and damping ratio of the PD servo loops of the servo drive unless given (on each motor's own
#: inertia): ``benchmarks/bench_control.py``'s servo.
SERVO_BANDWIDTH_HZ, SERVO_DAMPING_RATIO = 5.0, 0.7


@dataclass(frozen=True)
class SettleMethod:
    """A command on a drive, as :func:`settle_comparison` plays it.

    Attributes
    ----------
    command : str
        One of :data:`COMMANDS`.
    drive : {'torque', 'servo'}
        Shapers need the servo drive (they are position commands).
    """

    command: str
    drive: str

    def __post_init__(self) -> None:
        if self.command not in COMMANDS:
            raise FlatarmError(f"method command = {self.command!r} must be one of {COMMANDS}")
        if self.drive not in DRIVES:
            raise FlatarmError(f"method drive = {self.drive!r} must be one of {DRIVES}")
        if self.command in SHAPERS and self.drive != "servo":
            raise FlatarmError(f"the {self.command.upper()} shaper is a position command: drive = 'servo', not "
                               f"{self.drive!r}")

    @property
    def closed_loop(self) -> bool:
        """Whether the controller is in the loop."""
        return self.command == "closed-loop"

    @property
    def label(self) -> str:
        """The method in words (legends, table headers)."""
        what = {"plain": "plain flat plan", "band-robust": "band-robust flat plan",
                "closed-loop": "closed loop"}.get(self.command, f"{self.command.upper()} shaper")
        if self.closed_loop:
            return f"{what}, {self.drive} drive" + (" (PD servo + outer loop)" if self.drive == "servo" else "")
        return f"{what}, open loop, {self.drive} drive" + (" (ideal servo)" if self.drive == "servo" else "")


#: The comparison of ``benchmarks/bench_control_compare.py``: the open-loop plans on the torque drive (the paper's),
#: the shapers beside the plain plan on the servo drive, and the closed loop on both.
DEFAULT_METHODS = (SettleMethod("plain", "torque"), SettleMethod("band-robust", "torque"),
                   SettleMethod("plain", "servo"), SettleMethod("zvd", "servo"), SettleMethod("ei", "servo"),
                   SettleMethod("closed-loop", "torque"), SettleMethod("closed-loop", "servo"))


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class SettleCurve:
    """One method's settle times over the stiffness errors (``E`` of them) and what it costs.

    Attributes
    ----------
    method : SettleMethod
    settle_s : ndarray (E,)
        Settle time after tf (s); ``inf``: not settled within ``span_s``; NaN: the method does not fit.
    span_s : float
        How long after tf the motion was followed (s).
    note : str
        Why the method does not fit ("" when it does).
    peak_torque_nm : ndarray (E, n_motors) or None
        Largest ``|torque|`` each motor applies over ``[0, tf + cost_span_s]`` (N m); None without costs.
    feedback_torque_nm : ndarray (E, n_motors) or None
        Largest ``|torque - plan's torque|`` of each motor over ``[0, tf + cost_span_s]`` (N m): what the loop (or
        a servo's inverse dynamics on the real arm) adds to the plan; NaN for a shaped command (no plan).
    tracking_error_rad : ndarray (E,) or None
        Largest ``|q - q_ref|`` over the joints and [0, tf] (rad).
    swept_area_m2 : ndarray (E,) or None
        Area the links sweep over ``[0, tf + cost_span_s]`` (m²).
    seconds : float
        Wall-clock time the curve took (s).
    """

    method: SettleMethod
    settle_s: np.ndarray
    span_s: float
    note: str = ""
    peak_torque_nm: np.ndarray | None = None
    feedback_torque_nm: np.ndarray | None = None
    tracking_error_rad: np.ndarray | None = None
    swept_area_m2: np.ndarray | None = None
    seconds: float = 0.0

    @property
    def fits(self) -> bool:
        """Whether the method could be played (a shaper longer than tf cannot)."""
        return not self.note

    @property
    def worst_s(self) -> float:
        """The longest settle time over the errors (s; NaN when the method does not fit)."""
        return float(np.max(self.settle_s)) if self.fits else math.nan


@dataclass(frozen=True, eq=False)
class SettleComparison:
    """Settle times of several methods over the same stiffness errors (see :func:`settle_comparison`).

    Attributes
    ----------
    stiffness_errors : ndarray (E,)
        Relative stiffness errors of the real arm.
    tf : float
        Motion time (s).
    tolerance_rad : float
        The settle tolerance (rad).
    cost_span_s : float
        The costs are taken over ``[0, tf + cost_span_s]`` (s).
    curves : tuple of SettleCurve
        One per method, in the order given.
    """

    stiffness_errors: np.ndarray
    tf: float
    tolerance_rad: float
    cost_span_s: float
    curves: tuple

    def curve(self, method: SettleMethod) -> SettleCurve:
        """The curve of ``method``."""
        for c in self.curves:
            if c.method == method:
                return c
        raise FlatarmError(f"method {method!r} is not one of this comparison's {[c.method for c in self.curves]}")


def pd_servo_gains(arm, bandwidth_hz: float = SERVO_BANDWIDTH_HZ,
                   damping_ratio: float = SERVO_DAMPING_RATIO) -> tuple[tuple, tuple]:
    """PD gains ``(kp, kd)`` of a servo loop of ``bandwidth_hz`` (Hz) and ``damping_ratio`` on each motor's own
    inertia (the mass matrix's diagonal): ``kp = J w^2``, ``kd = 2 zeta J w`` (N m/rad, N m s/rad)."""
    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0 and math.isfinite(damping_ratio) and damping_ratio > 0):
        raise FlatarmError(f"servo bandwidth = {bandwidth_hz!r} Hz and damping ratio = {damping_ratio!r} must be > 0")
    inertia = np.diag(arm.mass_matrix)[: arm.n_motors]
    omega = 2 * math.pi * bandwidth_hz
    return tuple((inertia * omega ** 2).tolist()), tuple((2 * damping_ratio * inertia * omega).tolist())


class _ShapedReference:
    """What a shaped command's motion settles at and tracks: the command on the motors, the passive joints at rest
    (the ``plan`` that :func:`flatarm.control.settle_time` and the tracking error read)."""

    def __init__(self, scenario, motor):
        self.tf, self.arm, self._motor = float(scenario.tf), scenario.arm, motor
        self.q_start = np.asarray(scenario.q_start, dtype=float)
        self.q_end = np.asarray(scenario.q_end, dtype=float)

    def q(self, t, order: int = 0) -> np.ndarray:
        """The reference's joint angles (N, n) at ``t`` (rad): the command, the passive joints at 0."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        passive = np.zeros((t.size, self.arm.n_passive))
        return np.column_stack([self._motor(np.clip(t, 0.0, self.tf), order), passive])


class _ShapedMotion:
    """The ideal servo following a shaped command, with its :class:`_ShapedReference` as its ``plan``."""

    def __init__(self, servo: ServoMotion, reference: _ShapedReference):
        self._servo, self.plan, self.arm = servo, reference, servo.arm

    def q(self, t) -> np.ndarray:
        """Joint angles (N, n) (rad)."""
        return self._servo.q(t)

    def theta(self, t) -> np.ndarray:
        """Absolute link angles (N, n) (rad)."""
        return self._servo.theta(t)

    def motor_torque(self, t) -> np.ndarray:
        """Torques (N, n_motors) the servo delivers (N m)."""
        return self._servo.motor_torque(t)


def _shaper_note(scenario, shaper: str) -> str:
    """Why ``shaper`` does not fit in the scenario's tf ("" when it fits), naming the period it is tuned to."""
    arm = scenario.arm
    length = impulses(shaper, 2 * math.pi / arm.locked_period, arm.locked_damping_ratio)[1][-1]
    if length < scenario.tf:
        return ""
    return (f"the {shaper.upper()} shaper lasts {length:.4g} s (tuned to the locked-motor period "
            f"{arm.locked_period:.4g} s, motors held): longer than tf = {scenario.tf:.4g} s")


class _Commands:
    """The plans, shaped commands and controllers of one comparison, each made once."""

    def __init__(self, scenario, control, limits, servo_gains, plan=None):
        self.scenario = scenario
        self.plain = plan_scenario(scenario.with_robustness(0)) if plan is None else plan
        self.control, self.servo_gains = control, servo_gains
        self.limits = limits if limits is not None else scenario.limits
        self._made: dict = {}

    def _once(self, key, make):
        if key not in self._made:
            self._made[key] = make()
        return self._made[key]

    def band_plan(self, drive: str):
        band = self.scenario.robust_band or RobustBand()
        return self._once(("band", drive), lambda: plan_scenario(self.scenario.with_robustness(band=band,
                                                                                                drive=drive)))

    def controller(self, drive: str) -> Controller:
        gains = (self.servo_gains or pd_servo_gains(self.scenario.arm)) if drive == "servo" else None
        return self._once(("controller", drive), lambda: Controller(self.plain, self.control, drive=drive,
                                                                    servo_gains=gains, limits=self.limits))

    def motion(self, method: SettleMethod, arm, span: float):
        """The motion of ``method`` on the real ``arm``, followed ``span`` s past tf."""
        if method.closed_loop:
            return ClosedLoopMotion(self.plain, self.controller(method.drive), arm=arm, t_after=span)
        if method.command in SHAPERS:
            s = self.scenario
            motor = self._once(("shaper", method.command), lambda: shaped_motor(s, method.command))
            servo = ServoMotion(arm=arm, motor=motor, tf=s.tf, q_start=s.q_start, t_after=span)
            return _ShapedMotion(servo, _ShapedReference(s, motor))
        plan = self.plain if method.command == "plain" else self.band_plan(method.drive)
        return ClosedFormMotion(plan, arm=arm) if method.drive == "torque" else ServoMotion(plan, arm=arm,
                                                                                           t_after=span)


def _costs(motion, scenario, span: float, period: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Peak motor torques and peak torques beyond the plan's (n_motors,) (N m) over [0, tf + span], tracking error
    (rad) over [0, tf], swept area (m²) over [0, tf + span]."""
    tf, reference = scenario.tf, motion.plan
    t_end = tf + span
    t = np.linspace(0.0, t_end, max(4001, math.ceil(t_end / period * TORQUE_PROBES_PER_PERIOD) + 1))
    torque = motion.motor_torque(t)
    planned = getattr(reference, "torque", None)  # a shaped command has no planned torque
    beyond = np.abs(torque - planned(t)).max(axis=0) if planned else np.full(torque.shape[1], np.nan)
    tracking = float(np.max(max_abs(lambda tt: motion.q(tt) - reference.q(tt), 0.0, tf)))
    area = converged_swept_area(lambda tt: link_outlines(scenario.arm, motion.q(tt)), motion.theta, 0.0, t_end,
                                rtol=AREA_RTOL).area
    return np.abs(torque).max(axis=0), beyond, tracking, area


def _check_comparison(scenario, errors, tolerance: float, spans) -> np.ndarray:
    if scenario.gravity_m_s2 or scenario.joint_torques:
        raise FlatarmError("settle_comparison models the horizontal arm with linear joints (no gravity_m_s2, no "
                           "joint torques); friction: friction_result")
    errors = np.asarray(errors, dtype=float).reshape(-1)
    if errors.size == 0 or not np.all(np.isfinite(errors)) or not np.all(errors > -1):
        raise FlatarmError(f"stiffness_errors = {errors.tolist()!r} must be one or more finite relative errors > -1")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise FlatarmError(f"tolerance = {tolerance!r} rad must be > 0")
    for name, value in spans:
        if not (math.isfinite(value) and value > 0):
            raise FlatarmError(f"{name} = {value!r} s must be > 0 (how long after tf the motion is followed)")
    return errors


def settle_comparison(scenario, stiffness_errors, *, methods=DEFAULT_METHODS, tolerance: float = TOLERANCE_RAD,
                      control=None, limits=None, servo_gains=None, open_span_s: float = OPEN_SPAN_S,
                      closed_span_s: float = CLOSED_SPAN_S, costs: bool = True, plan=None) -> SettleComparison:
    """Settle time after tf of each method over the real arm's stiffness errors, and (``costs``) what it costs.

    Parameters
    ----------
    scenario : Scenario
        The nominal arm and motion (horizontal plane, linear joints); its plain plan is what the controller tracks.
    stiffness_errors : array_like (E,)
        Relative stiffness errors of the real arm (each > -1; the damping coefficient kept).
    methods : sequence of SettleMethod
        Default :data:`DEFAULT_METHODS`.
    tolerance : float
        Settle tolerance on every joint (rad).
    control : ControlSettings, optional
        The controller's settings (default the defaults: 1 kHz, one sample of delay, 16384-count encoders).
    limits : Limits or float or sequence, optional
        Torque limits the controller saturates at (N m); default the scenario's ``[limits]``.
    servo_gains : (kp, kd), optional
        The PD servo of the closed loop on the servo drive; default :func:`pd_servo_gains`.
    open_span_s, closed_span_s : float
        How long after tf an open and a closed loop are followed (s).
    costs : bool
        Also the peak torques, tracking errors and swept areas (over ``[0, tf + closed_span_s]``).
    plan : Plan, optional
        The plan ``plain`` plays and the closed loop tracks, if not the scenario's plain flat plan (a robust plan
        shown by the explorer, planned already).

    Returns
    -------
    SettleComparison
    """
    errors = _check_comparison(scenario, stiffness_errors, tolerance, (("open_span_s", open_span_s),
                                                                       ("closed_span_s", closed_span_s)))
    control = ControlSettings() if control is None else control
    if limits is not None:
        torque_limits(limits, scenario.arm.n_motors)  # refused here, before any curve is computed
    commands = _Commands(scenario, control, limits, servo_gains, plan)
    curves = []
    for method in methods:
        started = time.perf_counter()
        note = _shaper_note(scenario, method.command) if method.command in SHAPERS else ""
        span = closed_span_s if method.closed_loop else open_span_s
        if note:
            curves.append(SettleCurve(method, np.full(errors.size, np.nan), span, note))
            continue
        settle, figures = [], []
        for e in errors:
            motion = commands.motion(method, perturbed_arm(scenario.arm, stiffness_error=float(e)), span)
            settle.append(settle_time(motion, tolerance, t_end=scenario.tf + span))
            if costs:
                figures.append(_costs(motion, scenario, closed_span_s, control.period_s))
        columns = [np.array(column) for column in zip(*figures, strict=True)] if costs else [None] * 4
        curves.append(SettleCurve(method, np.array(settle), span, "", *columns,
                                  seconds=time.perf_counter() - started))
    return SettleComparison(errors, float(scenario.tf), float(tolerance), float(closed_span_s), tuple(curves))


#: Coulomb friction spans (s past tf): the closed loop's (it creeps in for seconds) and the last stretch of each span
#: whose largest error is reported (the offset the friction leaves).
FRICTION_CLOSED_SPAN_S, FRICTION_TAIL_S = 4.0, 0.5


@dataclass(frozen=True)
class FrictionResult:
    """The open and the closed loop with Coulomb friction in the passive joints (see :func:`friction_result`).

    Attributes
    ----------
    friction_nm : float
        The friction torque (N m).
    dead_band_rad : float
        ``friction_nm / k``: the spring holds a stuck passive joint anywhere this close to its rest (rad).
    settle_s : dict
        ``{"open loop": s, "closed loop": s}``: settle time after tf (s; ``inf``: not within the span, or outside
        the tolerance within its last :data:`FRICTION_TAIL_S`, still sticking and slipping).
    span_s : dict
        How long after tf each was followed (s).
    tail_error_rad : dict
        Per loop, the largest ``|q_j - q_end,j|`` of each joint over the last :data:`FRICTION_TAIL_S` of its span,
        a list (n,) (rad): the offset the friction leaves.
    seconds : dict
        Wall-clock time of each (s).
    """

    friction_nm: float
    dead_band_rad: float
    settle_s: dict
    span_s: dict
    tail_error_rad: dict
    seconds: dict


def friction_result(scenario, friction_nm: float, *, tolerance: float = TOLERANCE_RAD, control=None, limits=None,
                    open_span_s: float = OPEN_SPAN_S, closed_span_s: float = FRICTION_CLOSED_SPAN_S) -> FrictionResult:
    """The plain plan open loop and in the closed loop (torque drive) with Coulomb friction ``friction_nm`` (N m) in
    the passive joints (the exact stick-slip integration between samples): how it settles, or what it leaves.

    ``control``, ``limits`` as :func:`settle_comparison`; the arm is the nominal one otherwise.
    """
    _check_comparison(scenario, [0.0], tolerance, (("open_span_s", open_span_s), ("closed_span_s", closed_span_s)))
    if not (math.isfinite(friction_nm) and friction_nm > 0):
        raise FlatarmError(f"friction_nm = {friction_nm!r} N m must be > 0")
    commands = _Commands(scenario, control, limits, None)
    plain, spec = commands.plain, {"coulomb_friction": {"torque_nm": float(friction_nm)}}
    settle, spans, tails, seconds = {}, {}, {}, {}
    for name, span in (("open loop", open_span_s), ("closed loop", closed_span_s)):
        started = time.perf_counter()
        if name == "open loop":
            motion = make_motion(plain, "ode", joint_torques=spec, t_after=span)
        else:
            motion = ClosedLoopMotion(plain, commands.controller("torque"), joint_torques=spec, t_after=span)
        end = scenario.tf + span
        tail = np.abs(motion.q(np.linspace(end - min(FRICTION_TAIL_S, span), end, 2001)) - plain.q_end).max(axis=0)
        tails[name], spans[name] = tail.tolist(), span
        # outside the tolerance within the span's last stretch: still sticking and slipping, not settled
        settle[name] = settle_time(motion, tolerance, t_end=end) if tail.max() <= tolerance else math.inf
        seconds[name] = time.perf_counter() - started
    return FrictionResult(float(friction_nm), float(friction_nm) / float(min(scenario.arm.stiffness)), settle, spans,
                          tails, seconds)


__all__ = ["CLOSED_SPAN_S", "COMMANDS", "DEFAULT_METHODS", "OPEN_SPAN_S", "FrictionResult", "SettleComparison",
           "SettleCurve", "SettleMethod", "friction_result", "pd_servo_gains", "settle_comparison"]
