"""The scenario record: an arm, a rest-to-rest motion and how it is to be planned, and the values it holds.

A :class:`Scenario` is a plain frozen record: it plans nothing and reads no
file.  Plan it with :func:`flatarm.plan` (:func:`flatarm.planning.plan`); read
and write it with :mod:`flatarm.files.scenario_file`.  The values it holds
live here too: via points (:class:`Via`), the band of stiffness errors of a
band-robust plan (:class:`RobustBand`), and the one spelling of each choice a
scenario makes (:data:`DRIVES`, :data:`REFERENCES`,
:data:`~flatarm.model.parameters.DAMPING_MODELS`).

Examples
--------
>>> from flatarm import load_preset, plan
>>> s = load_preset("paper").with_robustness(order=1)
>>> s.plan_label, s.robust_drive
('robust flat plan, order 1', 'servo')
>>> Via(0.3, q=(1.2, 0.4)).q
(1.2, 0.4)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ..base.errors import FlatarmError, check_positive
from .arm import Arm
from .control_settings import ControlSettings
from .limits import Limits
from .parameters import DAMPING_MODELS

#: Drive models a plan is made for and a motion is driven by: the motors follow the plan (``servo``), or the
#: planned torques are applied open loop (``torque``).
DRIVES = ("servo", "torque")
#: What the percentage residual vibration V is relative to: the rigid plan of the same tf, or the step (the
#: input-shaping textbooks': the parent link moved by the whole angle at once, where the EI and ZVD bands are quoted).
REFERENCES = ("rigid", "step")


@dataclass(frozen=True)
class Via:
    """A point the motion passes through at time ``t``, without stopping.

    Attributes
    ----------
    t : float
        Time of passage (s), inside (0, tf).
    q : tuple of float, optional
        Joint angles (rad): n values (every joint), or one per motor (the
        passive joints left free).
    dq : tuple of float, optional
        Joint velocities (rad/s), with the same count as ``q`` (or as the
        joints fixed by ``tip``).
    tip : (x, y), optional
        Tip position (m) instead of ``q``: the joints by the inverse
        kinematics with the passive joints straight.
    elbow : {'ccw', 'cw'}
        Elbow of the inverse kinematics.
    orientation : float, optional
        Absolute angle of the last link for the inverse kinematics (rad),
        needed for three motors.
    label : str
        Name in messages (default ``via <k>``).
    """

    t: float
    q: tuple[float, ...] | None = None
    dq: tuple[float, ...] | None = None
    tip: tuple[float, float] | None = None
    elbow: str = "ccw"
    orientation: float | None = None
    label: str = ""

    def __post_init__(self) -> None:
        if (self.q is None) == (self.tip is None):
            raise FlatarmError(f"{self.label or 'via point'}: give exactly one of q and tip")
        for name in ("q", "dq", "tip"):
            value = getattr(self, name)
            if value is not None:
                value = tuple(float(v) for v in np.atleast_1d(value))
                if not all(math.isfinite(v) for v in value):
                    raise FlatarmError(f"{self.label or 'via point'}: {name} = {list(value)} must be finite")
                object.__setattr__(self, name, value)
        if not (isinstance(self.t, (int, float)) and not isinstance(self.t, bool) and math.isfinite(self.t)):
            raise FlatarmError(f"{self.label or 'via point'}: t = {self.t!r} must be a finite time (s)")


@dataclass(frozen=True)
class RobustBand:
    """``[motion] robustness = {band = [low, high], ...}``: what the band-robust plan minimises and caps.

    See :func:`flatarm.planning.robust.band_robust_plan`.

    Attributes
    ----------
    low, high : float
        Relative stiffness errors the worst V is taken over, ``-0.9 < low < 0 < high < 10``.
    swing_factor, torque_factor : float
        Caps on the passive swing and the motor torques, as factors of the plain flat plan's (> 0).
    accel_cap : float or None
        Cap on the motors' accelerations (rad/s², > 0), say an EI-shaped command's peak.
    reference : {'rigid', 'step'}
        What V is relative to (:data:`REFERENCES`): the rigid plan of the same tf, or the step.
    """

    low: float = -0.3
    high: float = 0.3
    swing_factor: float = 1.0
    torque_factor: float = 1.5
    accel_cap: float | None = None
    reference: str = "rigid"

    def __post_init__(self):
        lo, hi = self.low, self.high
        if not (math.isfinite(lo) and math.isfinite(hi) and -0.9 < lo < 0.0 < hi < 10.0):
            raise FlatarmError(f"robustness band = [{lo!r}, {hi!r}] must be stiffness errors [low, high] "
                               "with -0.9 < low < 0 < high < 10")
        for name in ("swing_factor", "torque_factor", "accel_cap"):
            f = getattr(self, name)
            if f is not None and not (math.isfinite(f) and f > 0):
                raise FlatarmError(f"robustness {name} = {f!r} must be a positive number")
        if self.reference not in REFERENCES:
            raise FlatarmError(f"robustness reference = {self.reference!r} must be one of {REFERENCES}")


#: The function :meth:`Scenario.plan` calls: :func:`flatarm.planning.plan`, registered by :mod:`flatarm.planning`
#: when it is imported (which ``import flatarm`` always does), so that this layer imports nothing above it.
_planner: list[Callable | None] = [None]


def register_planner(planner: Callable) -> None:
    """Make ``planner(scenario) -> Plan`` what the deprecated :meth:`Scenario.plan` calls."""
    _planner[0] = planner


@dataclass(frozen=True)
class Scenario:
    """An arm, a rest-to-rest motion and how to plan it.

    Attributes
    ----------
    name, description : str
    arm : Arm
    q_start, q_end : tuple of float
        Joint angles at rest (rad).
    tf : float
        Motion time (s).
    damping_ratio : float or None
        When set, the damper follows the spring by eq. (23) whenever the
        stiffness changes (the paper's studies keep zeta = 0.03).
    damping_model : {'exact', 'paper'}
        :data:`~flatarm.model.parameters.DAMPING_MODELS`.
    smoothness : (int, int)
    linear_range : float or None
        Spring's linear range (rad).
    obstacles : tuple of Obstacle
        Polygonal obstacles in the work cell (:class:`flatarm.geometry.obstacles.Obstacle`).
    via : tuple of Via
        Points passed through without stopping (``[[motion.via]]``).
    limits : Limits
        Torque, DC motor line, speed, passive range and clearance limits (``[limits]``).
    robust_order : int
        Order of robustness to the passive spring's error (0: the plain flat plan; ``[motion] robustness``).
    robust_band : RobustBand or None
        The band-robust plan's stiffness errors and caps instead (``[motion] robustness = {band = ...}``).
    robust_drive : {'servo', 'torque'}
        The drive model the robust plan is made for (:data:`DRIVES`; ``[motion] robustness = {..., drive = ...}``).
    joint_torques : tuple
        Nonlinear passive joint torques (``[spring] coulomb_friction_nm``, ``stiffening_per_rad2``, ``stops_rad``),
        as ``((name, ((parameter, value), ...)), ...)``: hashable, in a fixed order.
    gravity_m_s2 : float
        Gravity along -y in a vertical plane (``[environment] plane = "vertical"``); 0 in a horizontal one.
        Needs an arm built from its links' masses (``[[arm.links]]``).
    control : ControlSettings
        How a feedback controller around the plan runs and what it measures (``[control]``: rate, delay,
        encoders, noise, settle tolerance, weights): the closed loop's (``motion = 'closed-loop'``,
        ``flatarm control``; :class:`~flatarm.model.control_settings.ControlSettings`).
    model : ImportedModel or None
        What ``[arm] model_file`` says beyond the arm (:class:`flatarm.files.chain.ImportedModel`): the robot's
        joint names and how its angles relate to flatarm's, for files that go back to that robot.
    read_from : tuple
        ``(file, fingerprint)`` of the scenario file it was read from (``()`` when built in code): see
        :attr:`source_file`.
    """

    name: str
    description: str
    arm: Arm
    q_start: tuple[float, ...]
    q_end: tuple[float, ...]
    tf: float
    damping_ratio: float | None = 0.03
    damping_model: str = "exact"
    smoothness: tuple[int, int] = (5, 2)
    linear_range: float | None = None
    obstacles: tuple = field(default=(), compare=False)
    via: tuple[Via, ...] = ()
    limits: Limits = field(default_factory=Limits)
    robust_order: int = 0
    robust_band: RobustBand | None = None
    robust_drive: str = "servo"
    joint_torques: tuple = ()
    gravity_m_s2: float = 0.0
    control: ControlSettings = field(default_factory=ControlSettings)
    model: object = field(default=None, compare=False)
    read_from: tuple = field(default=(), compare=False, repr=False)

    def plan(self):
        """Deprecated: use :func:`flatarm.plan` (``plan(scenario)``); this method goes in the next release."""
        warnings.warn("Scenario.plan() is deprecated: use flatarm.plan(scenario); the method goes in the next "
                      "release", DeprecationWarning, stacklevel=2)
        if _planner[0] is None:  # only when flatarm.model is imported without flatarm, which Python does not allow
            raise FlatarmError("no planner registered: call flatarm.planning.plan(scenario)")
        return _planner[0](self)

    def as_read_from(self, file: str) -> Scenario:
        """This scenario, marked as read from ``file`` (what :attr:`source_file` names while it is unchanged)."""
        return replace(self, read_from=(str(file), hash(self)))

    @property
    def source_file(self) -> str:
        """The scenario file this scenario is exactly as read from, else '' (built in code, or changed since).

        Errors found when such a scenario is planned name the file and its ``[motion]`` table, as a file's other
        errors do; once a value is changed (an option, :meth:`with_changes`), they name the value only.
        """
        return self.read_from[0] if self.read_from and hash(self) == self.read_from[1] else ""

    @property
    def torque_spec(self) -> dict:
        """The nonlinear joint torques as ``{name: {parameter: value}}`` (see :mod:`flatarm.dynamics.joint_torques`)."""
        return {name: dict(params) for name, params in self.joint_torques}

    @property
    def plan_label(self) -> str:
        """What :func:`flatarm.plan` plans for this scenario, in words (for legends and summaries)."""
        drive = "" if self.robust_drive == "servo" else f" ({self.robust_drive} drive)"
        if self.robust_order:
            return f"robust flat plan, order {self.robust_order}{drive}"
        if self.robust_band:
            return f"band-robust flat plan, {self.robust_band.low:+.0%} to {self.robust_band.high:+.0%}{drive}"
        return "flat plan"

    def with_robustness(self, order: int = 0, band: RobustBand | None = None, drive: str | None = None) -> Scenario:
        """A copy planned plainly (the defaults), robust to ``order`` (1-3) or band-robust over ``band``, for
        ``drive`` (default: the scenario's; one of :data:`DRIVES`)."""
        if isinstance(order, bool) or not isinstance(order, int) or not 0 <= order <= 3 or (order and band):
            raise FlatarmError(f"robustness order = {order!r} must be 0-3, and 0 with a band (got band {band!r})")
        drive = self.robust_drive if drive is None else drive
        if drive not in DRIVES:
            raise FlatarmError(f"robustness drive = {drive!r} must be one of {DRIVES}")
        return replace(self, robust_order=order, robust_band=band, robust_drive=drive)

    def with_changes(
        self,
        *,
        stiffness: float | None = None,
        tf: float | None = None,
        damping_ratio: float | None = None,
        damping: float | None = None,
        damping_model: str | None = None,
        natural_period: float | None = None,
        period: float | None = None,
    ) -> Scenario:
        """Return a copy with a new spring, motion time or damping model.

        ``natural_period`` (s; ``period`` is its earlier name) sets the
        stiffness from the natural period (eq. 24).  With a damping ratio
        (given or kept), the damper is recomputed by eq. (23).

        Examples
        --------
        >>> from flatarm import load_preset
        >>> s = load_preset("paper").with_changes(natural_period=0.8, tf=0.5)
        >>> round(s.arm.natural_period, 12), s.tf
        (0.8, 0.5)
        """
        if period is not None and natural_period is not None:
            raise FlatarmError("give natural_period or period (its earlier name), not both")
        natural_period = period if natural_period is None else natural_period
        if damping is not None and damping_ratio is not None:
            raise FlatarmError("give damping_ratio (--damping-ratio) or damping (--damping-coefficient), "
                               "not both")
        if natural_period is not None:
            if stiffness is not None:
                raise FlatarmError("give stiffness or natural_period, not both")
            stiffness = self.arm.stiffness_for_period(natural_period)
        zeta = self.damping_ratio if damping_ratio is None else damping_ratio
        arm = self.arm.with_spring(stiffness)
        if damping is not None:
            arm, zeta = arm.with_spring(damping=damping), None
        elif zeta is not None:
            arm = arm.with_spring(damping_ratio=zeta)
        out = replace(self, arm=arm, damping_ratio=zeta)
        if tf is not None:
            out = replace(out, tf=check_positive("tf", tf, unit="s"))
        if damping_model is not None:
            if damping_model not in DAMPING_MODELS:
                raise FlatarmError(f"damping_model = {damping_model!r} must be one of {DAMPING_MODELS}")
            out = replace(out, damping_model=damping_model)
        return out


__all__ = ["DRIVES", "REFERENCES", "RobustBand", "Scenario", "Via", "register_planner"]
