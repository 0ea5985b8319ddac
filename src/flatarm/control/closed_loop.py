"""The sampled-data closed loop as a Motion: the controller at its rate, the real arm continuous between samples.

At each sample ``t_k`` the controller (:class:`flatarm.control.controller.Controller`)
reads the encoders of the arm's state and returns the input held over
``[t_k, t_k+1)``; the arm then moves under it (:mod:`flatarm.control.plant`:
exact for a linear arm, integrated otherwise).  The motion is evaluable at
any time of ``[0, tf + t_after]``, like every Motion; its ``motor_torque`` is
what the motors apply (the feed-forward plus the held correction, clipped at
the limit), so figures of merit, swept areas and collisions are those of the
closed loop.

Built by name: ``ClosedLoopMotion.from_options(plan, **options)`` takes the
motion options of :mod:`flatarm.dynamics` (``arm``, ``joint_torques``,
``gravity_m_s2``, ``servo_gains``, ``t_after``) and those of
:data:`CLOSED_LOOP_OPTIONS`.  ``servo_gains`` given means the servo drive,
the controller then an outer loop on its set-points.
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import FlatarmError, check_nonnegative
from ..base.extrema import max_abs
from ..dynamics.base import MotionMethods
from ..model.arm import unbalanced_links
from .controller import Controller
from .plant import ExactSegments, OdeSegments
from .settle import settle_time

#: The options a closed-loop motion takes beyond those of dynamics' motions, with what each asks for.
CLOSED_LOOP_OPTIONS = {
    "controller": "the controller of a closed-loop motion (flatarm.control.Controller; default: built from the "
                  "plan, control, limits, servo_gains and gravity_m_s2)",
    "control": "the closed-loop controller's settings (flatarm.control.ControlSettings)",
    "limits": "the motors' torque limits the closed loop saturates at (flatarm.model.limits.Limits or N m)",
}
#: How long past tf the loop runs unless told (s): long enough to see it settle.
DEFAULT_T_AFTER = 1.0
#: Most controller samples of one motion (about 0.1-1 ms each: a few minutes at the bound).
MAX_SAMPLES = 200_000
#: Probes per sample of the check that a linear arm's motors stayed within their limits between samples: the
#: controller's own saturation probes (every other one), so a command it clipped passes.
LIMIT_PROBES = 4
#: Relative excess over the limit the check forgives (the rounding of the clipped sum).
LIMIT_RTOL = 1e-9


class ClosedLoopMotion(MotionMethods):
    """The plan tracked by a sampled-data controller on the real arm.

    Parameters
    ----------
    plan : Plan
    controller : Controller, optional
        Default ``Controller(plan, control, drive=..., servo_gains=..., gravity_m_s2=..., limits=...)``.
    arm : Arm, optional
        The arm that moves (other springs, dampers or inertias than the
        controller's model, the plan's arm).
    links : sequence of LinkMass, optional
        Its links' masses, for the general chain (vertical plane, off the mass conditions).
    joint_torques : dict, optional
        Nonlinear joint torques of the real arm ``{name: {parameter: value}}``.
    gravity_m_s2 : float
        Above 0 the arm is in a vertical plane.
    servo_gains : (kp, kd), optional
        The servo drive (a PD loop per motor): the controller corrects its set-points.
    t_after : float
        How long past tf the loop runs (s).
    control : ControlSettings, optional
        The controller's settings, when it is built here.
    limits : Limits or float or sequence, optional
        Torque limits (N m), when the controller is built here.
    rtol, atol : float
        Tolerances of the integration between samples (when the arm is not linear).
    """

    method = "closed-loop"
    options = frozenset({"arm", "joint_torques", "gravity_m_s2", "servo_gains", "t_after", *CLOSED_LOOP_OPTIONS})
    required_options = frozenset()
    applies_plan_torque = False

    def __init__(self, plan, controller: Controller | None = None, *, arm=None, links=None, joint_torques=None,
                 gravity_m_s2: float = 0.0, servo_gains=None, t_after: float = DEFAULT_T_AFTER, control=None,
                 limits=None, rtol: float = 1e-10, atol: float = 1e-12):
        drive = "servo" if servo_gains is not None else "torque"
        if controller is None:
            controller = Controller(plan, control, drive=drive, servo_gains=servo_gains, gravity_m_s2=gravity_m_s2,
                                    limits=limits)
        elif control is not None or limits is not None or servo_gains is not None:
            raise FlatarmError("control, limits and servo_gains build a controller: give them or a controller, "
                               "not both")
        if controller.plan is not plan and controller.plan != plan:
            raise FlatarmError("the controller tracks another plan than the motion's")
        if float(gravity_m_s2) != controller.drive.g:
            raise FlatarmError(f"gravity_m_s2 = {gravity_m_s2!r} differs from the controller's model "
                               f"({controller.drive.g:g} m/s^2)")
        self.plan, self.controller = plan, controller
        self.arm = plan.arm if arm is None else arm
        if (self.arm.n_links, self.arm.n_passive) != (plan.arm.n_links, plan.arm.n_passive):
            raise FlatarmError("the arm that moves must have the plan's links and passive joints")
        self.period = h = controller.period
        self.t_end = plan.tf + check_nonnegative("t_after", t_after, unit="s")
        self.samples = max(1, math.ceil(self.t_end / h - 1e-9))
        if self.samples > MAX_SAMPLES:
            raise FlatarmError(f"t_after = {t_after!r} s at {controller.settings.rate_hz:g} Hz is {self.samples} "
                               f"controller samples: at most {MAX_SAMPLES} (a shorter t_after or a lower rate)")
        links = tuple(links if links is not None else (self.arm.links or plan.arm.links))
        general = bool(gravity_m_s2) or bool(links and unbalanced_links(links))
        held = controller.settings.feedforward == "held"
        ode = lambda: OdeSegments(plan, controller.drive, self.arm, links=links if general else None,
                                  g=gravity_m_s2, joint_torques=joint_torques, limits=controller.limits, held=held,
                                  period=h, rtol=rtol, atol=atol)
        self.joint_torques = dict(joint_torques or {})
        if general or self.joint_torques:
            self._run(ode())
        else:
            self._run(ExactSegments(plan, controller.drive, self.arm, held=held, period=h, t_end=self.t_end,
                                   samples=self.samples))
            if controller.limits is not None and not self._within_limits():
                self._run(ode())  # the motors reached their limit between samples: the clipped arm is not linear
        self.q_end, self.dq_end = (x[0] for x in self.state([plan.tf]))

    @classmethod
    def from_options(cls, plan, **options) -> ClosedLoopMotion:
        """The closed loop of ``plan`` under the motion options (names of :attr:`options`)."""
        unknown = sorted(set(options) - cls.options)
        if unknown:
            raise FlatarmError(f"closed-loop motion: option {unknown[0]!r} is not one of {sorted(cls.options)}")
        return cls(plan, **options)

    def _run(self, segments) -> None:
        """Step the controller and the arm through every sample."""
        self._segments, n = segments, self.arm.n_links
        self.loop = loop = self.controller.start(self.samples)
        exact_held = isinstance(segments, ExactSegments) and segments.held
        for k in range(self.samples):  # sampled data: each sample needs the arm's state the last one left
            u = loop.step(k, segments.at_sample(k)[:n])
            segments.advance(k, u + loop.ff[k] if exact_held else u)

    def _within_limits(self) -> bool:
        """Whether the motors' torques stayed within their limits at :data:`LIMIT_PROBES` probes per sample."""
        t = np.linspace(0.0, self.samples * self.period, self.samples * LIMIT_PROBES + 1)
        return bool(np.all(np.abs(self.motor_torque(t)) <= self.controller.limits * (1 + LIMIT_RTOL)))

    def _segment(self, t) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        end = self.samples * self.period
        if t.size and (t.min() < 0 or t.max() > end * (1 + 1e-12)):
            raise FlatarmError(f"t must be within [0, {self.t_end:g}] s, the span of this closed-loop motion")
        return t, np.clip(np.floor(t / self.period + 1e-9), 0, self.samples - 1).astype(int)

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times ``t`` (N,) in [0, tf + t_after]; each (N, n) (rad, rad/s)."""
        t, k = self._segment(t)
        x = self._segments(t, k)
        n = self.arm.n_links
        return x[:, :n], x[:, n:]

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the motors apply at times ``t`` (N m): feed-forward plus held correction."""
        t, k = self._segment(t)
        u = self.loop.inputs[k]
        if isinstance(self._segments, OdeSegments):
            q, dq = self.state(t)
            return self._segments.motor_torque(t, q, dq, u)
        drive = self.controller.drive
        if self._segments.held:
            return drive.feedforward(k * self.period) + u
        q, dq = self.state(t) if drive.kind == "servo" else (None, None)
        return drive.motor_torque(t, q, dq, u)

    def settle_time(self, tolerance: float | None = None) -> float:
        """Time after tf (s) from which every joint stays within ``tolerance`` (default the settings') of its
        target, on the continuous motion; ``inf`` if not by ``tf + t_after``."""
        tolerance = self.controller.settings.settle_tolerance_rad if tolerance is None else tolerance
        return settle_time(self, tolerance, t_end=self.t_end)

    @property
    def residual_amplitude(self) -> float:
        """Largest deviation of the passive joints from their targets after tf (rad), on the continuous motion.

        Under feedback the vibration after tf is not free: this is the largest
        swing the loop leaves, not an envelope's amplitude.
        """
        n_a = self.arm.n_motors
        if self.t_end <= self.plan.tf:
            return float(np.max(np.abs(self.q_end[n_a:] - self.plan.q_end[n_a:])))
        off = lambda t: self.q(t)[:, n_a:] - self.plan.q_end[n_a:]
        return float(np.max(max_abs(off, self.plan.tf, self.t_end)))

    def final_passive_offset(self) -> np.ndarray:
        """The passive joints' angles (m,) at the end of the span, less their targets (rad): friction's dead band."""
        n_a = self.arm.n_motors
        return self.q([self.t_end])[0, n_a:] - self.plan.q_end[n_a:]


__all__ = ["CLOSED_LOOP_OPTIONS", "DEFAULT_T_AFTER", "ClosedLoopMotion"]
