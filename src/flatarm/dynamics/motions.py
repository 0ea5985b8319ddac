"""Motions: one interface for every model of how the arm moves, and the ODE motion with nonlinear joint torques.

A :class:`Motion` gives joint angles and velocities at any times over
``[0, tf + t_after]`` and knows the plan it came from and the arm it ran
on.  Figures of merit, swept areas, collision checks, studies and the
command line take any Motion, so a nonlinear model feeds everything the
closed form does.  Implementations: :class:`flatarm.dynamics.simulation.ClosedFormMotion`
(exact, the linear model) and :class:`OdeMotion` (``solve_ivp``'s dense
output, with additive joint torques registered by name in
:data:`JOINT_TORQUES`, parameters from a dict).

Coulomb friction is simulated exactly, not smoothed: a ``tanh`` friction of
smoothing ``eps`` makes the ODE stiff once a joint sticks (its steps shrink
to about ``eps / |q''|``) and lets the joint creep where the real one rests,
so :class:`OdeMotion` integrates the stick and slip phases as a hybrid system
(:mod:`flatarm.dynamics.stick_slip`).  ``smoothing_rad_s`` stays accepted: above 0 it
asks for the smoothed model (within its stiffness limit, for comparison);
absent or 0, the exact friction that :mod:`flatarm.dynamics.settling` assumes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from .simulation import ClosedFormMotion, FullStateMethods, free_vibration_amplitude
from ..base.errors import FlatarmError, check_nonnegative
from .integration import PiecewiseSolution
from ..planning.plans import Plan
from ..base.polynomials import polyval_rows
from .stick_slip import MAX_RHS_CALLS, StickSlipSolution, negligible_friction

#: Motion models by name, as ``evaluate(..., motion=...)`` and studies take them.
MOTION_MODELS = ("closed-form", "ode", "servo")
# MAX_RHS_CALLS (from stick_slip, shared by the smooth and the stick-slip integrations): the most right-hand-side
# evaluations an ODE motion may take (a few seconds); beyond, the joint torques make it too stiff for an explicit
# integrator (or the span too long), and it stops with an error instead of running for hours.


class _TooStiff(Exception):
    """Raised inside the integrator when :data:`MAX_RHS_CALLS` is reached, with the time reached (s)."""


@runtime_checkable
class Motion(Protocol):
    """What every motion provides (shapes: N times, n joints)."""

    plan: Plan
    arm: object
    method: str
    q_end: np.ndarray  # (n,) joint angles at tf (rad)
    dq_end: np.ndarray  # (n,) joint velocities at tf (rad/s)

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times t, each (N, n) (rad, rad/s)."""

    def q(self, t) -> np.ndarray:
        """Joint angles at times t, (N, n) (rad)."""

    def theta(self, t) -> np.ndarray:
        """Absolute link angles at times t, (N, n) (rad)."""

    @property
    def residual_amplitude(self) -> float:
        """Largest envelope amplitude of the passive joints' free vibration after tf (rad)."""


# ---------------------------------------------------------------------------
# nonlinear joint torques


def _in_passive_joints(arm, passive_torque: Callable) -> Callable:
    """``torque(t, q, dq) -> (n,)``: ``passive_torque(q_p, dq_p)`` in the passive joints, zero in the motors'."""
    n_a = arm.n_motors

    def torque(t, q, dq):
        out = np.zeros_like(q)
        out[n_a:] = passive_torque(q[n_a:], dq[n_a:])
        return out

    return torque


#: Smoothing of the Coulomb friction as a smooth joint torque (rad/s), when it is not given: what a motion that
#: only takes smooth torques (the vertical plane's) integrates.  :class:`OdeMotion` simulates it exactly instead.
DEFAULT_SMOOTHING_RAD_S = 1e-4


def coulomb_parameters(*, torque_nm: float, smoothing_rad_s: float | None = None) -> tuple[float, float | None]:
    """The Coulomb friction torque (N m) and its smoothing (rad/s; None: exact), checked."""
    tau = check_nonnegative("coulomb_friction.torque_nm", torque_nm, unit="N m")
    if smoothing_rad_s is None:
        return tau, None
    return tau, check_nonnegative("coulomb_friction.smoothing_rad_s", smoothing_rad_s, unit="rad/s")


def coulomb_friction(arm, *, torque_nm: float, smoothing_rad_s: float | None = None) -> Callable:
    """Coulomb friction ``-tau_c tanh(dq / eps)`` in every passive joint (N m), smoothed over ``eps`` rad/s.

    As a smooth torque (for a motion that takes only those, or
    ``OdeMotion(extra_torque=...)``) it needs a smoothing:
    :data:`DEFAULT_SMOOTHING_RAD_S` unless given (0 is taken as 1e-12 rad/s).
    ``OdeMotion(joint_torques={'coulomb_friction': ...})`` does not call it:
    it simulates the exact friction (:mod:`flatarm.dynamics.stick_slip`) unless a
    smoothing above 0 is given.
    """
    tau, eps = coulomb_parameters(torque_nm=torque_nm, smoothing_rad_s=smoothing_rad_s)
    eps = DEFAULT_SMOOTHING_RAD_S if eps is None else eps or 1e-12
    return _in_passive_joints(arm, lambda q, dq: -tau * np.tanh(dq / eps))


def stiffening_spring(arm, *, beta_per_rad2: float) -> Callable:
    """A spring ``k (1 + beta q^2) q`` instead of ``k q``: the extra ``-k beta q^3`` in every passive joint."""
    beta = float(beta_per_rad2)
    if not (np.isfinite(beta) and 0 <= beta <= 1e6):
        raise FlatarmError(f"stiffening_spring.beta_per_rad2 = {beta_per_rad2!r} must be in [0, 1e6] (1/rad^2)")
    k = np.asarray(arm.stiffness)
    return _in_passive_joints(arm, lambda q, dq: -k * beta * q ** 3)


#: Stiffness of a hard stop, in multiples of the joint's spring (a stiff contact the integrator still resolves).
STOP_STIFFNESS_FACTOR = 1e4


def hard_stops(arm, *, stops_rad: float, stiffness_factor: float = STOP_STIFFNESS_FACTOR) -> Callable:
    """Hard stops at ``|q| = stops_rad`` in every passive joint: beyond them a contact spring
    ``-stiffness_factor k (q - sign(q) stops_rad)`` pushes the joint back (elastic, no energy lost)."""
    stop = float(stops_rad)
    if not (np.isfinite(stop) and stop > 0):
        raise FlatarmError(f"hard_stops.stops_rad = {stops_rad!r} must be a positive angle (rad)")
    factor = float(stiffness_factor)
    if not (np.isfinite(factor) and 1 <= factor <= 1e6):
        raise FlatarmError(f"hard_stops.stiffness_factor = {stiffness_factor!r} must be in [1, 1e6]")
    k = np.asarray(arm.stiffness)
    return _in_passive_joints(arm, lambda q, dq: -factor * k * np.sign(q) * np.maximum(np.abs(q) - stop, 0.0))


#: Nonlinear joint torques by name: ``name -> factory(arm, **parameters) -> torque(t, q, dq) -> (n,)``.
JOINT_TORQUES: dict[str, Callable] = {"coulomb_friction": coulomb_friction, "stiffening_spring": stiffening_spring,
                                      "hard_stops": hard_stops}


def joint_torque(arm, spec: dict | None) -> Callable | None:
    """The sum of the named joint torques of ``spec`` (``{name: {parameter: value}}``), or None."""
    if not spec:
        return None
    parts = []
    for name, params in spec.items():
        if name not in JOINT_TORQUES:
            raise FlatarmError(f"joint torque {name!r} is not one of {sorted(JOINT_TORQUES)}")
        try:
            parts.append(JOINT_TORQUES[name](arm, **dict(params)))
        except TypeError as exc:
            raise FlatarmError(f"joint torque {name!r}: {exc}") from None
    return lambda t, q, dq: sum(p(t, q, dq) for p in parts)


# ---------------------------------------------------------------------------
# the ODE motion


def exact_friction(spec: dict) -> tuple[dict, float]:
    """The smooth part of a joint-torque spec and the Coulomb friction simulated exactly (N m, 0 if none).

    The friction is exact unless a smoothing above 0 rad/s is asked for
    (then it stays in the smooth part, as ``tanh``).
    """
    if "coulomb_friction" not in spec:
        return spec, 0.0
    tau, eps = coulomb_parameters(**dict(spec["coulomb_friction"]))
    if eps:
        return spec, 0.0
    return {name: params for name, params in spec.items() if name != "coulomb_friction"}, tau


def _smooth_forces(plan: Plan, extra_torque: Callable | None) -> tuple[Callable, Callable]:
    """The smooth generalised forces ``f(t, q, dq) -> (n,)`` (N m) up to tf and after it."""
    arm, n_a = plan.arm, plan.arm.n_motors
    K, C, tau_poly = arm.stiffness_matrix, arm.damping_matrix, plan.torque_poly()

    def after(time, q, dq):
        force = -C @ dq - K @ q
        return force if extra_torque is None else force + np.asarray(extra_torque(time, q, dq), dtype=float)

    def during(time, q, dq):
        force = after(time, q, dq)
        force[:n_a] += polyval_rows(tau_poly, plan.normalised_time([time]))[0]
        return force

    return during, after


class OdeMotion(FullStateMethods):
    """Eq. (1) plus nonlinear joint torques, integrated once by ``solve_ivp`` (DOP853), evaluable at any time.

    Exact Coulomb friction makes it a hybrid system, integrated phase by
    phase between stick and slip events; with one passive joint and friction
    alone its motion after tf is the closed form
    :class:`flatarm.dynamics.settling.StickSlipDecay`, so it comes to rest exactly at
    :func:`flatarm.dynamics.settling.coulomb_rest_angle`.

    Parameters
    ----------
    plan : Plan
        Its torques drive the arm from rest; zero after ``tf``.
    extra_torque : callable, optional
        ``extra_torque(t, q, dq) -> (n,)`` generalised joint torques (N m),
        e.g. from :func:`joint_torque`, or gravity's on a balanced vertical arm.
    joint_torques : dict, optional
        Beside ``extra_torque``: named torques ``{name: {parameter: value}}``
        of :data:`JOINT_TORQUES`, kept as :attr:`joint_torques`.  Coulomb
        friction is exact (the hybrid stick-slip integration of
        :class:`flatarm.dynamics.stick_slip.StickSlipSolution`, any duration, any
        friction: a large one locks the joint) unless ``smoothing_rad_s > 0``
        asks for the smoothed ``tanh`` model; the others are smooth torques
        added in every stick or slip phase.
    t_after : float
        How long past ``tf`` the motion is integrated (s).
    rtol, atol : float
        Integrator tolerances.
    integrator : str
        A ``solve_ivp`` method.
    """

    method = "ode"

    def __init__(self, plan: Plan, *, extra_torque: Callable | None = None, joint_torques: dict | None = None,
                 t_after: float = 0.0, rtol: float = 1e-10, atol: float = 1e-12, integrator: str = "DOP853"):
        self.joint_torques = dict(joint_torques or {})  # by name: what the rest offset reads
        joint_torque(plan.arm, self.joint_torques)  # every name and parameter checked
        smooth, friction_nm = exact_friction(self.joint_torques)
        named = joint_torque(plan.arm, smooth)
        if extra_torque is not None and named is not None:  # both: their sum, the friction exact beside them
            given = extra_torque
            extra_torque = lambda t, q, dq: given(t, q, dq) + named(t, q, dq)  # noqa: E731
        extra_torque = extra_torque if extra_torque is not None else named
        self.plan, self.arm = plan, plan.arm
        arm, n, n_a = plan.arm, plan.arm.n_links, plan.arm.n_motors
        self.t_end = plan.tf + check_nonnegative("t_after", t_after, unit="s")
        during, after = _smooth_forces(plan, extra_torque)
        x0 = np.concatenate([plan.q_start, np.zeros(n)])
        closed_form_after = arm.n_passive == 1 and extra_torque is None  # the stick-slip decay after tf
        if extra_torque is None and not closed_form_after and negligible_friction(arm, friction_nm, self.t_end, atol):
            friction_nm = 0.0  # it moves no joint by atol over the whole span: the linear motion, without events
        if friction_nm:  # exact Coulomb friction: the hybrid stick-slip integration
            friction = np.where(np.arange(n) >= n_a, friction_nm, 0.0)
            self._solution = StickSlipSolution(arm, (during, after), x0, plan.tf, self.t_end, friction=friction,
                                               closed_form_after=closed_form_after, rtol=rtol, atol=atol,
                                               method=integrator)
        else:
            self._solution = self._smooth(during, after, x0, rtol, atol, integrator)
        x_tf = self._solution.x_split
        self.q_end, self.dq_end = x_tf[:n], x_tf[n:]
        self._y_end = np.concatenate([x_tf[n_a:n], x_tf[n + n_a:] * plan.half])

    def _smooth(self, during: Callable, after: Callable, x0, rtol: float, atol: float, integrator: str):
        """The motion under smooth torques alone: one ``solve_ivp`` each side of tf."""
        n, tf, calls = self.arm.n_links, self.plan.tf, [0]
        M_inv = np.linalg.inv(self.arm.mass_matrix)

        def rhs(time, x):
            calls[0] += 1
            if calls[0] > MAX_RHS_CALLS:
                raise _TooStiff(time)
            return np.concatenate([x[n:], M_inv @ (during if time <= tf else after)(time, x[:n], x[n:])])

        try:  # the torque switch-off at tf is a step boundary: two pieces
            return PiecewiseSolution(rhs, x0, tf, self.t_end, rtol=rtol, atol=atol, method=integrator,
                                     what="ODE motion")
        except _TooStiff as stop:
            raise FlatarmError(f"the ODE motion needs more than {MAX_RHS_CALLS} evaluations by t = "
                               f"{stop.args[0]:.6g} s (of {self.t_end:g} s): a shorter t_after, or the joint torques "
                               "make it too stiff (smaller stiffening or stops; exact friction: no smoothing_rad_s)"
                               ) from None

    @property
    def residual_amplitude(self) -> float:
        """Envelope amplitude of the passive joints' linear free vibration from the state at tf (rad)."""
        return free_vibration_amplitude(self.arm, self.plan.half, self._y_end)


def make_motion(plan: Plan, model: str = "closed-form", *, joint_torques: dict | None = None,
                t_after: float = 0.0, gravity_m_s2: float = 0.0, servo_gains=None) -> Motion:
    """The plan's motion under ``model`` (one of :data:`MOTION_MODELS`), with named nonlinear joint torques.

    Parameters
    ----------
    plan : Plan
    model : {'closed-form', 'ode', 'servo'}
        The torque-driven arm in closed form or by the ODE, or the servo-driven arm
        (:class:`flatarm.dynamics.servo.ServoMotion`).
    joint_torques : dict, optional
        ``{name: {parameter: value}}`` of :data:`JOINT_TORQUES` (``model='ode'`` only).
    t_after : float
        Time past tf the ODE motion covers (s).
    gravity_m_s2 : float
        Above 0, the arm is in a vertical plane: the general chain of its links
        (:class:`flatarm.dynamics.gravity.VerticalMotion`), torque-driven for
        'closed-form' and 'ode', servo-driven for 'servo'.
    servo_gains : (kp, kd), optional
        Finite PD gains of the servo drive (N m/rad, N m s/rad; one or one per
        motor): :class:`flatarm.dynamics.servo.PDServoMotion`.  Default: ideal tracking.

    Returns
    -------
    Motion

    Examples
    --------
    Coulomb friction of 1e-4 N m in the passive joint leaves it off its rest angle at tf:

    >>> from flatarm import load_preset, plan
    >>> s = load_preset("paper")
    >>> motion = make_motion(plan(s), "ode", joint_torques={"coulomb_friction": {"torque_nm": 1e-4}})
    >>> q = motion.q([s.tf])[0]
    >>> bool(abs(q[2]) > 1e-3), round(float(q[0]), 3)
    (True, 3.142)
    """
    if model not in MOTION_MODELS:
        raise FlatarmError(f"motion = {model!r} must be one of {MOTION_MODELS}")
    if servo_gains is not None and gravity_m_s2:
        raise FlatarmError(f"servo gains = {tuple(servo_gains)!r} with gravity_m_s2 = {gravity_m_s2!r}: finite servo "
                           "gains are modelled in a horizontal plane only (the vertical arm's servo tracks ideally)")
    if servo_gains is not None and model != "servo":
        raise FlatarmError(f"servo gains = {tuple(servo_gains)!r} go with the servo drive (motion = 'servo', not "
                           f"{model!r})")
    if gravity_m_s2:
        from .gravity import VerticalMotion

        return VerticalMotion(plan, g=gravity_m_s2, drive="servo" if model == "servo" else "torque",
                              joint_torques=joint_torques, t_after=t_after)
    if model == "servo":
        from .servo import PDServoMotion, ServoMotion

        if joint_torques:
            raise FlatarmError("nonlinear joint torques need motion = 'ode' (the servo motion is linear)")
        if servo_gains is not None:
            return PDServoMotion(plan, kp=servo_gains[0], kd=servo_gains[1], t_after=t_after)
        return ServoMotion(plan, t_after=t_after)
    if model == "closed-form":
        if joint_torques:
            raise FlatarmError("nonlinear joint torques need motion = 'ode' (the closed form is the linear model)")
        return ClosedFormMotion(plan)
    return OdeMotion(plan, joint_torques=joint_torques, t_after=t_after)


__all__ = ["JOINT_TORQUES", "MOTION_MODELS", "Motion", "OdeMotion", "coulomb_friction", "exact_friction", "hard_stops",
           "joint_torque", "make_motion", "stiffening_spring"]
