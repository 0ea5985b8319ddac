"""Nonlinear joint torques by name: Coulomb friction, a stiffening spring, hard stops.

Each is a factory ``(arm, **parameters) -> torque(t, q, dq) -> (n,)`` (N m)
registered in :data:`JOINT_TORQUES`; a scenario, a study or the command line
names them as ``{name: {parameter: value}}``, and every motion that takes the
``joint_torques`` option (:data:`flatarm.dynamics.base.MOTION_OPTIONS`) adds
them to its equations.

Coulomb friction is simulated exactly, not smoothed: a ``tanh`` friction of
smoothing ``eps`` makes the ODE stiff once a joint sticks (its steps shrink
to about ``eps / |q''|``) and lets the joint creep where the real one rests,
so :class:`flatarm.dynamics.ode.OdeMotion` integrates the stick and slip
phases as a hybrid system (:mod:`flatarm.dynamics.stick_slip`);
:func:`exact_friction` splits a spec into that friction and the smooth rest.
``smoothing_rad_s`` stays accepted: above 0 it asks for the smoothed model
(within its stiffness limit, for comparison); absent or 0, the exact friction
that :mod:`flatarm.dynamics.settling` assumes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..base.errors import FlatarmError, check_nonnegative


def _in_passive_joints(arm, passive_torque: Callable) -> Callable:
    """``torque(t, q, dq) -> (n,)``: ``passive_torque(q_p, dq_p)`` in the passive joints, zero in the motors'."""
    n_a = arm.n_motors

    def torque(t, q, dq):
        out = np.zeros_like(q)
        out[n_a:] = passive_torque(q[n_a:], dq[n_a:])
        return out

    return torque


#: Smoothing of the Coulomb friction as a smooth joint torque (rad/s), when it is not given: what a motion that
#: only takes smooth torques (the vertical plane's) integrates.  :class:`flatarm.dynamics.ode.OdeMotion` simulates
#: it exactly instead.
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


__all__ = ["DEFAULT_SMOOTHING_RAD_S", "JOINT_TORQUES", "STOP_STIFFNESS_FACTOR", "coulomb_friction",
           "coulomb_parameters", "exact_friction", "hard_stops", "joint_torque", "stiffening_spring"]
