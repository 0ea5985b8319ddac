"""Where a passive joint with Coulomb friction comes to rest after the motion: the exact stick-slip decay.

After ``tf`` the motors' torques are zero and the passive joint of a
torque-driven arm obeys, exactly (the mass matrix is constant and no other
joint has a spring),

    q'' = -(k q + c q' + tau_c sign(q')) / J_eff,   J_eff = 1 / (M^-1)_pp,

a damped oscillator whose equilibrium sits at ``-sign(q') tau_c / k`` in each
half-cycle: every half-cycle ends where the velocity vanishes, at a turning
point found in closed form; the joint sticks at the first turning point
inside the dead band ``|q| <= tau_c / k`` (where the spring cannot overcome
the friction).  This is the friction-aware prediction of the final passive
offset; a smoothed-friction ODE cannot give it, since its ``tanh`` friction
lets the joint creep back to zero ever more slowly.

Examples
--------
A joint released at 0.1 rad with a 0.03 rad dead band and no damping loses
twice the band's half-width per half-cycle (0.1 -> -0.04 -> -0.02) and
stays where it lands inside the band:

>>> round(coulomb_rest_angle(0.1, 0.0, inertia=1.0, stiffness=1.0, damping=0.0, friction=0.03), 12)
-0.02
"""

from __future__ import annotations

import math

import numpy as np

from .errors import FlatarmError

def _first_turning_point(y0: float, v0: float, omega: float, sigma: float) -> float:
    """Position at the first zero of the velocity (t > 0) of ``y'' + 2 sigma y' + omega^2 y = 0`` from (y0, v0)."""
    wd = math.sqrt(omega * omega - sigma * sigma)
    # v(t) = exp(-sigma t) (v0 cos wd t - (omega^2 y0 + sigma v0) / wd sin wd t) = 0
    phase = math.atan2(v0 * wd, omega * omega * y0 + sigma * v0) % math.pi
    t = (phase if phase > 0 else math.pi) / wd
    return math.exp(-sigma * t) * (y0 * math.cos(wd * t) + (v0 + sigma * y0) / wd * math.sin(wd * t))


def coulomb_rest_angle(q: float, dq: float, *, inertia: float, stiffness: float, damping: float,
                       friction: float) -> float:
    """Angle (rad) where ``J q'' + c q' + k q + tau_c sign(q') = 0`` comes to rest from the state (q, dq).

    Parameters
    ----------
    q, dq : float
        Angle (rad) and velocity (rad/s) at the start of the free decay.
    inertia, stiffness, damping, friction : float
        ``J`` (kg m^2), ``k`` (N m/rad), ``c`` (N m s/rad), ``tau_c`` (N m);
        the joint must be underdamped.
    """
    values = {"inertia": inertia, "stiffness": stiffness, "damping": damping, "friction": friction}
    if not all(math.isfinite(v) for v in (q, dq, *values.values())) or inertia <= 0 or stiffness <= 0 \
            or damping < 0 or friction < 0:
        raise FlatarmError(f"coulomb_rest_angle needs finite q, dq, positive inertia and stiffness and non-negative "
                           f"damping and friction; got q = {q!r}, dq = {dq!r}, {values}")
    omega, sigma = math.sqrt(stiffness / inertia), damping / (2.0 * inertia)
    if sigma >= omega:
        raise FlatarmError(f"coulomb_rest_angle: damping ratio {sigma / omega:.3g} must be < 1 (underdamped)")
    band = friction / stiffness
    if band == 0.0:  # no friction: the spring brings it back to its rest angle
        return 0.0
    if dq != 0.0:
        centre = -math.copysign(band, dq)  # friction opposes the velocity: the equilibrium moves against it
        p = centre + _first_turning_point(q - centre, dq, omega, sigma)
    else:
        p = q
    if abs(p) <= band:
        return p
    # from a turning point p_j outside the band the next is p_{j+1} = sign(p_j) (band (1 + r) - r |p_j|), r the
    # decay per half-cycle: on the other side while outside, so |p_j| = u* + r^j (|p_0| - u*) with
    # u* = -band (1 + r) / (1 - r) (r = 1: |p_0| - 2 j band), until the last one outside, j = last
    r = math.exp(-sigma * math.pi / math.sqrt(omega * omega - sigma * sigma))
    u0 = abs(p)
    if r < 1.0:
        u_star = -band * (1.0 + r) / (1.0 - r)
        size = lambda j: u_star + r ** j * (u0 - u_star)  # noqa: E731
        last = math.ceil(math.log((band - u_star) / (u0 - u_star)) / math.log(r)) - 1
    else:
        size = lambda j: u0 - 2.0 * j * band  # noqa: E731
        last = math.ceil((u0 - band) / (2.0 * band)) - 1
    last = max(last, 0)
    while size(last + 1) > band:  # the logarithm's rounding, either way
        last += 1
    while last > 0 and size(last) <= band:
        last -= 1
    side = math.copysign(1.0, p) * (-1.0) ** last
    return side * (band * (1.0 + r) - r * size(last))


def rest_offsets(motion, friction_nm: float) -> list[float]:
    """Where each passive joint of a torque-driven ``motion`` comes to rest after tf, with Coulomb friction.

    One passive joint: the exact stick-slip decay from the motion's state at
    tf (:func:`coulomb_rest_angle`, with ``J_eff = 1 / (M^-1)_pp``).
    Several passive joints are coupled through the mass matrix and have no
    such closed form: their angles at the motion's last time are returned.
    """
    arm = motion.arm
    n_a = arm.n_motors
    if arm.n_passive != 1:
        q_last, _ = motion.state(np.array([getattr(motion, "t_end", motion.plan.tf)]))
        return q_last[0, n_a:].tolist()
    q, dq = motion.state(np.array([motion.plan.tf]))
    inertia = 1.0 / np.linalg.inv(arm.mass_matrix)[-1, -1]
    return [coulomb_rest_angle(float(q[0, -1]), float(dq[0, -1]), inertia=float(inertia),
                               stiffness=float(arm.stiffness[0]), damping=float(arm.damping[0]),
                               friction=float(friction_nm))]


__all__ = ["coulomb_rest_angle", "rest_offsets"]
