"""The Motion contract: what every model of how the arm moves provides, and the mixins that derive the rest.

A motion gives joint angles and velocities at any time of its span and knows
the plan it follows and the arm it runs on.  Figures of merit, swept areas,
collision checks, studies, animations and the command line take any Motion,
so a new model feeds everything the closed form does.  Motions are chosen in
one place, :func:`flatarm.dynamics.models.make_motion`, by name (or class)
through the registry :data:`flatarm.dynamics.models.MOTIONS`.

The contract a motion class follows (as scipy's ``OdeSolver`` states its own):

1. **Construction.**  ``cls.from_options(plan, **options)`` builds it, with
   ``plan`` the :class:`~flatarm.planning.plans.Plan` it follows and, as
   keywords, only options it lists in its class attribute :attr:`options`
   (names of :data:`MOTION_OPTIONS`).  :meth:`MotionMethods.from_options`
   passes them to the constructor; a class whose constructor spells them
   otherwise (``VerticalMotion(g=...)`` for ``gravity_m_s2``) overrides it.
   Options a motion needs to exist at all are in :attr:`required_options`.
2. **Attributes.**  ``plan`` (the Plan, or None for a reference motion that
   follows no plan, such as the equivalent fully actuated arm, which then has
   no torques of its own), ``arm`` (the arm that moves), ``method`` (its name
   in the registry), ``q_end`` and ``dq_end`` (n,) (the joint angles and
   velocities at tf; rad, rad/s).
3. **State.**  ``state(t) -> (q, dq)``, each (N, n) (rad, rad/s), at times
   ``t`` (N,) within ``[0, tf + t_after]`` (the closed form: any ``t >= 0``).
   :class:`MotionMethods` derives ``q(t)``, ``dq(t)`` and the absolute link
   angles ``theta(t)`` from it.
4. **Torques.**  ``motor_torque(t) -> (N, n_motors)`` (N m), the torques the
   motors really apply, which figures of merit, limits, time series and
   drive files use; ``applies_plan_torque`` is True when they are exactly the
   plan's polynomials (zero after tf), which makes figures of merit exact.
   :class:`MotionMethods` gives the plan's; a drive that applies others (a
   servo, gravity's compensation, a feedback loop) overrides both.  A motion
   with no plan has ``motor_torque = None``.
5. **Residual.**  ``residual_amplitude`` (property): the largest envelope
   amplitude of the passive joints' free vibration after tf (rad).
6. **Rest.**  ``final_passive_offset() -> (m,)``: where each passive joint
   comes to rest after the motion (rad): 0 for a linear or stiffening spring
   without friction; the motion's own answer otherwise (Coulomb friction's
   dead band, gravity's sag).
7. **Registration.**  A class becomes a name of ``make_motion`` (and of
   ``evaluate(motion=...)``, studies and the command line) through
   :func:`flatarm.dynamics.models.register_motion`; a higher layer (the
   closed-loop motion of :mod:`flatarm.control`) registers itself there, so
   dynamics never imports upward.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from ..planning.plans import Plan

#: The options :func:`flatarm.dynamics.models.make_motion` may pass a motion, in the order they are resolved (the
#: world first: the arm, its nonlinear torques, gravity; then the drive; then the span), with what each asks for.
#: An option at its neutral value (None, 0, empty) asks for nothing.
MOTION_OPTIONS = {
    "arm": "the arm that really moves, when it is not the plan's (an Arm: other springs, dampers or inertias)",
    "joint_torques": "named nonlinear joint torques {name: {parameter: value}} (flatarm.dynamics.joint_torques)",
    "gravity_m_s2": "gravity along -y: the arm in a vertical plane (m/s^2; 0: a horizontal plane)",
    "servo_gains": "finite PD gains (kp, kd) of a position-controlled drive (N m/rad, N m s/rad)",
    "t_after": "how long past tf the motion is defined (s)",
}


@runtime_checkable
class Motion(Protocol):
    """What every motion provides (shapes: N times, n joints, m passive joints); the numbered contract above."""

    options: ClassVar[frozenset]
    plan: Plan | None
    arm: object
    method: str
    q_end: np.ndarray  # (n,) joint angles at tf (rad)
    dq_end: np.ndarray  # (n,) joint velocities at tf (rad/s)
    applies_plan_torque: bool
    #: ``motor_torque(t) -> (N, n_motors)``: the torques the motors apply (N m); None for a motion without a plan.
    motor_torque: Callable[[np.ndarray], np.ndarray] | None

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times t, each (N, n) (rad, rad/s)."""

    def q(self, t) -> np.ndarray:
        """Joint angles at times t, (N, n) (rad)."""

    def theta(self, t) -> np.ndarray:
        """Absolute link angles at times t, (N, n) (rad)."""

    @property
    def residual_amplitude(self) -> float:
        """Largest envelope amplitude of the passive joints' free vibration after tf (rad)."""

    def final_passive_offset(self) -> np.ndarray:
        """Where each passive joint comes to rest after the motion, (m,) (rad)."""


class MotionMethods:
    """What every motion derives from its ``state(t)``, and the defaults of the contract.

    The default :meth:`motor_torque` is the torque-driven arm's: the plan's
    torques applied open loop (:attr:`applies_plan_torque`); a drive that
    takes other torques (a servo, gravity) overrides both.  The default
    :meth:`final_passive_offset` is a linear spring's rest, 0.
    """

    #: The options of :data:`MOTION_OPTIONS` this motion takes; the others it cannot honour.
    options: ClassVar[frozenset] = frozenset()
    #: The options it needs to exist at all (given and not neutral).
    required_options: ClassVar[frozenset] = frozenset()
    #: The motors apply exactly the plan's polynomial torques (zero after tf): figures of merit are then exact.
    applies_plan_torque = True

    @classmethod
    def from_options(cls, plan: Plan, **options):
        """The motion of ``plan`` under ``options`` (names of :attr:`options`), passed to the constructor."""
        return cls(plan, **options)

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the motion applies at times ``t`` (N m): the plan's, zero after tf."""
        return self.plan.torque(np.atleast_1d(np.asarray(t, dtype=float)))

    def q(self, t) -> np.ndarray:
        """Joint angles at times ``t``, shape (N, n) (rad)."""
        return self.state(t)[0]

    def theta(self, t) -> np.ndarray:
        """Absolute link angles at times ``t``, shape (N, n) (rad)."""
        return np.cumsum(self.state(t)[0], axis=1)

    def dq(self, t) -> np.ndarray:
        """Joint velocities at times ``t``, shape (N, n) (rad/s)."""
        return self.state(t)[1]

    def final_passive_offset(self) -> np.ndarray:
        """Where each passive joint comes to rest after the motion (rad), (m,): a linear spring's, 0."""
        return np.zeros(self.arm.n_passive)


class FullStateMethods(MotionMethods):
    """``state(t)`` of a motion integrated in the whole arm's state ``(q, dq)``, kept as ``self._solution``."""

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times ``t`` (N,) in [0, tf + t_after]; each (N, n) (rad, rad/s)."""
        x = self._solution(t)
        n = self.arm.n_links
        return x[:, :n], x[:, n:]


__all__ = ["MOTION_OPTIONS", "FullStateMethods", "Motion", "MotionMethods"]
