"""Where a passive joint with Coulomb friction comes to rest after the motion: the exact stick-slip decay.

After ``tf`` the motors' torques are zero and the passive joint of a
torque-driven arm obeys, exactly (the mass matrix is constant and no other
joint has a spring),

    q'' = -(k q + c q' + tau_c sign(q')) / J_eff,   J_eff = 1 / (M^-1)_pp,

a damped oscillator whose equilibrium sits at ``-sign(q') tau_c / k`` in each
half-cycle: every half-cycle ends where the velocity vanishes, at a turning
point found in closed form, half a damped period ``pi / omega_d`` after the
previous one; the joint sticks at the first turning point inside the dead band
``|q| <= tau_c / k`` (where the spring cannot overcome the friction).
:class:`StickSlipDecay` is that whole motion, evaluable at any time (the
stick-slip motion after tf of :mod:`flatarm.dynamics.stick_slip`), and
:func:`coulomb_rest_angle` its rest angle: the friction-aware prediction of the
final passive offset, which a smoothed-friction ODE cannot give, since its
``tanh`` friction lets the joint creep back to zero ever more slowly.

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

from ..base.errors import FlatarmError

#: Most half-cycles counted exactly: beyond 2**53 the index of a turning point is below a float's resolution (the
#: dead band is then below 2**-53 of the swing, so any angle in it is zero to the swing's rounding).
MAX_HALF_CYCLES = 2 ** 53


def _first_turning_point(y0: float, v0: float, omega: float, sigma: float) -> tuple[float, float]:
    """Time and position of the first zero of the velocity (t > 0) of ``y'' + 2 sigma y' + omega^2 y = 0``."""
    wd = math.sqrt(omega * omega - sigma * sigma)
    # v(t) = exp(-sigma t) (v0 cos wd t - (omega^2 y0 + sigma v0) / wd sin wd t) = 0
    phase = math.atan2(v0 * wd, omega * omega * y0 + sigma * v0) % math.pi
    t = (phase if phase > 0 else math.pi) / wd
    return t, math.exp(-sigma * t) * (y0 * math.cos(wd * t) + (v0 + sigma * y0) / wd * math.sin(wd * t))


def _half_cycles(u0: float, band: float, r: float) -> float:
    """How many half-cycles a slip from a turning point of size ``u0 > band`` lasts before it sticks.

    From a turning point p_j outside the band the next is p_{j+1} = sign(p_j) (band (1 + r) - r |p_j|), r the
    decay per half-cycle: on the other side while outside, so |p_j| = u* + r^j (|p_0| - u*) with
    u* = -band (1 + r) / (1 - r) (r = 1: |p_0| - 2 j band); the count is the first j with |p_j| <= band.
    ``inf`` beyond :data:`MAX_HALF_CYCLES`.
    """
    size = _sizes(u0, band, r)
    if r < 1.0:
        u_star = -band * (1.0 + r) / (1.0 - r)
        count = math.log((band - u_star) / (u0 - u_star)) / math.log(r)
    else:
        count = (u0 - band) / (2.0 * band)
    if not count < MAX_HALF_CYCLES:
        return math.inf
    count = max(math.ceil(count), 1)
    for _ in range(4):  # the logarithm's rounding, either way (a step or two)
        if size(count) > band:
            count += 1
        elif count > 1 and size(count - 1) <= band:
            count -= 1
        else:
            break
    return count


def _sizes(u0: float, band: float, r: float):
    """``j -> |p_j|``, the size of the j-th turning point while outside the band (j a number or an array)."""
    if r < 1.0:
        u_star = -band * (1.0 + r) / (1.0 - r)
        return lambda j: u_star + r ** j * (u0 - u_star)
    return lambda j: u0 - 2.0 * j * band


class StickSlipDecay:
    """The free motion of ``J y'' + c y' + k y + tau_c sign(y') = 0`` from (q, dq) at time 0, in closed form.

    Parameters
    ----------
    q, dq : float
        Angle (rad) and velocity (rad/s) at the start of the free decay.
    inertia, stiffness, damping, friction : float
        ``J`` (kg m^2), ``k`` (N m/rad), ``c`` (N m s/rad), ``tau_c`` (N m);
        the joint must be underdamped.

    Attributes
    ----------
    rest_angle : float
        Where it sticks (rad); 0 without friction (reached only in the limit).
    t_first : float
        Time of the first turning point (s); 0 if it starts at rest.
    half_cycles : float
        Slip half-cycles from that turning point until it sticks (0: it sticks
        there; ``inf`` without friction or past :data:`MAX_HALF_CYCLES`).
    t_rest : float
        When it sticks for good (s), ``inf`` if never.
    """

    def __init__(self, q: float, dq: float, *, inertia: float, stiffness: float, damping: float, friction: float):
        values = {"inertia": inertia, "stiffness": stiffness, "damping": damping, "friction": friction}
        if not all(math.isfinite(v) for v in (q, dq, *values.values())) or inertia <= 0 or stiffness <= 0 \
                or damping < 0 or friction < 0:
            raise FlatarmError(f"coulomb_rest_angle needs finite q, dq, positive inertia and stiffness and "
                               f"non-negative damping and friction; got q = {q!r}, dq = {dq!r}, {values}")
        self.omega, self.sigma = math.sqrt(stiffness / inertia), damping / (2.0 * inertia)
        if self.sigma >= self.omega:
            raise FlatarmError(f"coulomb_rest_angle: damping ratio {self.sigma / self.omega:.3g} must be < 1 "
                               "(underdamped)")
        self.omega_d = math.sqrt(self.omega ** 2 - self.sigma ** 2)
        self.half_period = math.pi / self.omega_d
        self.r = math.exp(-self.sigma * self.half_period)  # decay of the distance to the centre per half-cycle
        self.q0, self.dq0, self.band = float(q), float(dq), friction / stiffness
        self.centre0 = -math.copysign(self.band, dq)  # friction opposes the velocity: the equilibrium moves against it
        if self.band == 0.0:  # no friction: the linear free vibration about zero, for ever
            self.t_first, self.p0, self.half_cycles, self.rest_angle = math.inf, 0.0, math.inf, 0.0
        else:
            self.t_first, p = (0.0, self.q0) if dq == 0.0 else \
                _first_turning_point(self.q0 - self.centre0, dq, self.omega, self.sigma)
            self.p0 = p if dq == 0.0 else self.centre0 + p
            u0 = abs(self.p0)
            self.half_cycles = 0 if u0 <= self.band else _half_cycles(u0, self.band, self.r)
            self.rest_angle = self._rest()
        self.t_rest = self.t_first + self.half_cycles * self.half_period

    def _rest(self) -> float:
        """The turning point inside the band (rad)."""
        if self.half_cycles == 0:
            return self.p0
        if self.half_cycles == math.inf:  # the band is below the swing's rounding: zero to that rounding
            return 0.0
        last = self.half_cycles - 1  # the last turning point outside the band
        side = math.copysign(1.0, self.p0) * (-1.0) ** last
        return side * (self.band * (1.0 + self.r) - self.r * _sizes(abs(self.p0), self.band, self.r)(last))

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Angle and velocity at times ``t`` (N,) >= 0 since the start, each (N,) (rad, rad/s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y, v = np.empty_like(t), np.empty_like(t)
        first = t < self.t_first
        y[first], v[first] = self._oscillation(t[first], self.q0 - self.centre0, self.dq0, self.centre0)
        later = np.flatnonzero(~first)
        j = np.floor((t[later] - self.t_first) / self.half_period)
        y[later], v[later] = self.rest_angle, 0.0  # stuck for good, unless still slipping:
        slipping = j < self.half_cycles
        later, j = later[slipping], j[slipping]
        p = np.copysign(_sizes(abs(self.p0), self.band, self.r)(j), self.p0) * (1.0 - 2.0 * (j % 2))
        centre = np.copysign(self.band, p)  # from a turning point the spring pulls the joint back across zero
        y[later], v[later] = self._oscillation(t[later] - self.t_first - j * self.half_period, p - centre, 0.0, centre)
        return y, v

    def _oscillation(self, tau, y0, v0, centre):
        """The damped oscillation about ``centre`` from (centre + y0, v0) at tau = 0, at times ``tau`` (s)."""
        e, c, s = np.exp(-self.sigma * tau), np.cos(self.omega_d * tau), np.sin(self.omega_d * tau)
        y = centre + e * (y0 * c + (v0 + self.sigma * y0) / self.omega_d * s)
        v = e * (v0 * c - (self.omega ** 2 * y0 + self.sigma * v0) / self.omega_d * s)
        return y, v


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
    return StickSlipDecay(q, dq, inertia=inertia, stiffness=stiffness, damping=damping, friction=friction).rest_angle
def rest_offsets(motion, friction_nm: float) -> list[float]:
    """Where each passive joint of a torque-driven ``motion`` comes to rest after tf, with Coulomb friction.

    One passive joint: the exact stick-slip decay from the motion's state at
    tf (:func:`coulomb_rest_angle`, with ``J_eff = 1 / (M^-1)_pp``).
    Several passive joints are coupled through the mass matrix and have no
    such closed form: their angles at the motion's last time are returned
    (the exact stick-slip motion of :class:`flatarm.dynamics.ode.OdeMotion` has
    them at rest there once every velocity is exactly zero).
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


__all__ = ["StickSlipDecay", "coulomb_rest_angle", "rest_offsets"]
