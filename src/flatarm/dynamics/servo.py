"""A servo-driven arm: the motors' joints follow a trajectory exactly (position control), the passive joints respond.

The passive joints obey their rows of eq. (1) with the motor accelerations
as a prescribed input, ``M_pp q_p'' + C_p q_p' + K_p q_p = -M_pa q_a''``;
after the motion the motors hold their end angles, so the residual swing is
the free vibration of the passive joints with the motors locked (unlike the
torque-driven arm, whose motors are free after tf).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np

from ..base.errors import FlatarmError, check_nonnegative
from ..base.polynomials import polyder_rows, polyval_rows, polyval_rows_at
from .base import FullStateMethods, MotionMethods
from .closed_form import CLOSED_FORM_ATOL, CLOSED_FORM_RTOL
from .integration import PiecewiseSolution
from .linear_response import polynomial_response

#: Most evaluations of its equations the PD servo's integration may take (0.3 to 0.6 ms each here: 5 to 9 s): a
#: closed loop too fast and lightly damped to follow within them is refused, not run for minutes.  Plans and
#: polynomial motor commands are solved in closed form instead, at any gains.
PD_MAX_EVALUATIONS = 15_000
#: The damping ratio the refusal asks of the loop's fast modes: at 0.7 the stiffest loops measured (kp = 1e6 N m/rad)
#: integrate in under half of :data:`PD_MAX_EVALUATIONS`.
REFUSAL_DAMPING_RATIO = 0.7


def locked_amplitude(arm, q_p: np.ndarray, dq_p: np.ndarray) -> float:
    """Envelope amplitude of the passive joints' free vibration with the motors locked, from ``(q_p, dq_p)`` (rad).

    The sum over the modes of each mode's amplitude in every passive joint,
    the largest over the joints (exact for one passive joint).
    """
    n_a = arm.n_motors
    M = arm.mass_matrix[n_a:, n_a:]
    A = np.block([[np.zeros_like(M), np.eye(len(M))],
                  [-np.linalg.solve(M, np.diag(arm.stiffness)), -np.linalg.solve(M, np.diag(arm.damping))]])
    _lam, V = np.linalg.eig(A)
    modal = np.linalg.solve(V, np.concatenate([q_p, dq_p]).astype(complex))
    return float(np.max(np.sum(np.abs(V[: len(M)] * modal), axis=1)))


def _follow(motion, plan, arm, motor, tf, q_start, t_after) -> None:
    """Set what a servo motion follows: the plan's motor joints, or ``motor`` with its ``tf``, ``arm``, ``q_start``."""
    if plan is None and (motor is None or tf is None or arm is None or q_start is None):
        raise FlatarmError("a servo motion needs a plan, or a motor trajectory with its tf, arm and q_start")
    motion.plan = plan
    motion.arm = arm if arm is not None else plan.arm
    n_a = motion.arm.n_motors
    motion.motor = motor or (lambda t, order=0: plan.q(t, order)[:, :n_a])
    motion.tf = float(plan.tf if tf is None else tf)
    motion.t_end = motion.tf + check_nonnegative("t_after", t_after, unit="s")
    motion.q_start = np.asarray(plan.q_start if q_start is None else q_start, float)


class ServoMotion(MotionMethods):
    """The passive joints' response to motor joints that follow ``motor(t, order)`` exactly.

    Parameters
    ----------
    plan : Plan, optional
        The plan whose motor joints are followed (default ``motor``), and the arm.
    arm : Arm, optional
        The arm that really moves (default the plan's): a perturbed spring, damper or inertia.
    motor : callable, optional
        ``motor(t, order) -> (N, n_motors)``: motor joint angles (order 0) and
        their time derivatives (rad, rad/s, rad/s^2), at rest outside [0, tf];
        instead of a plan's (e.g. an input-shaped command).
    tf : float, optional
        Motion time of ``motor`` (s); default the plan's.
    t_after : float
        How long past tf the motion is integrated (s).
    """

    method = "servo"
    options = frozenset({"arm", "t_after"})

    def __init__(self, plan=None, *, arm=None, motor: Callable | None = None, tf: float | None = None,
                 q_start=None, t_after: float = 0.0, rtol: float = 1e-11, atol: float = 1e-13):
        _follow(self, plan, arm, motor, tf, q_start, t_after)
        n_a, m = self.arm.n_motors, self.arm.n_passive
        M = self.arm.mass_matrix  # the passive rows' terms made once: the integration evaluates them thousands of times
        self._M_pa_T, self._M_pp = M[n_a:, :n_a].T, M[n_a:, n_a:]
        self._damping, self._stiffness = np.asarray(self.arm.damping), np.asarray(self.arm.stiffness)
        accel_at, at_rest = _motor_accelerations(self, motor), np.zeros((1, n_a))

        def rhs(time, x):
            acc = accel_at(time) if time < self.tf else at_rest
            return np.concatenate([x[m:], self._passive_acceleration(acc, x[None, :m], x[None, m:])[0]])

        x0 = np.concatenate([self.q_start[n_a:], np.zeros(m)])
        self._solution = PiecewiseSolution(rhs, x0, self.tf, self.t_end, rtol=rtol, atol=atol, what="servo motion")
        self._x_tf = self._solution.x_split

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times ``t`` (N,) in [0, tf + t_after]; each (N, n) (rad, rad/s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x = self._solution(t)
        m = self.arm.n_passive
        tm = np.clip(t, 0.0, self.tf)
        q = np.column_stack([self.motor(tm, 0), x[:, :m]])
        dq = np.column_stack([np.where((t < self.tf)[:, None], self.motor(tm, 1), 0.0), x[:, m:]])
        return q, dq

    def _passive_acceleration(self, accel, q_p, dq_p) -> np.ndarray:
        """``q_p''`` (N, n_p) from the passive rows ``M_pp q_p'' + C_p q_p' + K_p q_p = -M_pa q_a''``."""
        force = accel @ self._M_pa_T + dq_p * self._damping + q_p * self._stiffness
        if force.shape == (1, 1):  # one time, one passive joint: the division LAPACK's solve does (the same value)
            return -(force / self._M_pp[0, 0])
        return -np.linalg.solve(self._M_pp, force.T).T

    applies_plan_torque = False

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the drive delivers at times ``t`` (N m): the real arm's inverse dynamics.

        ``M_aa q_a'' + M_ap q_p''`` with the passive acceleration from its own
        rows; on the nominal arm, the plan's torques.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n_a, M = self.arm.n_motors, self.arm.mass_matrix
        q, dq = self.state(t)
        accel = np.where((t < self.tf)[:, None], self.motor(np.clip(t, 0.0, self.tf), 2), 0.0)
        passive = self._passive_acceleration(accel, q[:, n_a:], dq[:, n_a:])
        return accel @ M[:n_a, :n_a].T + passive @ M[:n_a, n_a:].T

    @property
    def q_end(self) -> np.ndarray:
        """Joint angles at tf (rad)."""
        return self.state([self.tf])[0][0]

    @property
    def dq_end(self) -> np.ndarray:
        """Joint velocities at tf (rad/s); the motors at rest."""
        dq = self.state([self.tf])[1][0]
        dq[: self.arm.n_motors] = 0.0
        return dq

    @property
    def residual_amplitude(self) -> float:
        """Envelope amplitude of the passive joints' free vibration after tf, the motors holding (rad)."""
        m = self.arm.n_passive
        return locked_amplitude(self.arm, self._x_tf[:m], self._x_tf[m:])


def _gain_vector(name: str, value, n_a: int) -> np.ndarray:
    try:
        g = np.broadcast_to(np.asarray(value, dtype=float), (n_a,)).copy()
    except ValueError:  # not a number, or neither one nor one per motor
        g = None
    if g is None or not (np.all(np.isfinite(g)) and np.all(g >= 0)):
        raise FlatarmError(f"{name} = {value!r} must be one non-negative gain or one per motor ({n_a})")
    return g


class PolynomialMotor:
    """Motor joint angles as polynomials in ``v = 2 t / tf - 1`` on [0, tf], at rest outside: a ``motor(t, order)``.

    A motor trajectory :class:`PDServoMotion` solves in closed form (as it does a plan's).

    Parameters
    ----------
    coef : array_like (n_motors, d)
        Coefficients in v of the motor joint angles (rad).
    tf : float
        Motion time (s).
    """

    def __init__(self, coef, tf: float):
        self.coef, self.tf = np.atleast_2d(np.asarray(coef, dtype=float)), float(tf)
        self._poly: dict[int, np.ndarray] = {}

    def poly(self, order: int = 0) -> np.ndarray:
        """Coefficients in v of the ``order``-th time derivative, shape (n_motors, d) (rad/s^order), read-only."""
        if order not in self._poly:  # made once per order: an integration evaluates the motor thousands of times
            coef = polyder_rows(self.coef, order) / (0.5 * self.tf) ** order
            coef.flags.writeable = False
            self._poly[order] = coef
        return self._poly[order]

    def __call__(self, t, order: int = 0) -> np.ndarray:
        """Motor joint angles (order 0) or a time derivative at times ``t`` (N,), shape (N, n_motors)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = polyval_rows(self.poly(order), np.clip(2.0 * t / self.tf - 1.0, -1.0, 1.0))
        if order:
            out[(t < 0) | (t > self.tf)] = 0.0
        return out


def _at_one_time(coef: np.ndarray, tf: float, columns: slice, fallback: Callable) -> Callable:
    """``f(time) -> (1, k)``: the rows of ``coef`` (k', d) in ``v = 2 t / tf - 1`` at one time of [0, tf), ``columns``.

    What :func:`flatarm.base.polynomials.polyval_rows` gives at that one point, without the array machinery around
    it: the powers of v formed as :func:`flatarm.base.polynomials.powers` forms them (each the previous one times
    v), times the same coefficients in the same matrix product: the same values.  Other times go to ``fallback``.
    """
    coef_T = coef.T

    def at(time):
        if not 0.0 <= time < tf:
            return fallback(time)
        return polyval_rows_at(coef_T, min(max(2.0 * time / tf - 1.0, -1.0), 1.0))[:, columns]

    return at


def _motor_accelerations(motion, given: Callable | None) -> Callable:
    """``accel(time) -> (1, n_motors)``: ``motion.motor(np.array([time]), 2)``, the same values, for one time (s).

    A plan's (``given`` None) or a :class:`PolynomialMotor`'s through :func:`_at_one_time` (an integration
    evaluates them thousands of times), any other motor through its call.
    """
    call = lambda time: motion.motor(np.array([time]), 2)
    if given is None:
        return _at_one_time(motion.plan.q_poly(2), motion.plan.tf, slice(0, motion.arm.n_motors), call)
    if isinstance(given, PolynomialMotor):
        return _at_one_time(given.poly(2), given.tf, slice(None), call)
    return call


def _closed_loop(arm, kp: np.ndarray, kd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The PD loop in error coordinates: ``y = (x, x')``, ``x = (e, q_p)``, ``e = q_ref - q_a`` the tracking error.

    The arm's rows ``M (q_ref'' - e'', q_p'') = (tau_ff + kp e + kd e', -K q_p - C q_p')`` give
    ``x'' = S M^-1 (G0 x + G1 x' + b)``, ``S = diag(-1 (motors), 1)``, ``b = (tau_ff, 0) - M[:, :n_a] q_ref''``.
    The stiff loop then acts on the small error, not on the angles: no rounding of ``kp q_a`` to follow.
    Returns ``A`` (2n, 2n) of ``y' = A y + (0, gain b)`` and ``gain`` (n, n).
    """
    n, n_a = arm.n_links, arm.n_motors
    gain = np.diag(np.r_[-np.ones(n_a), np.ones(n - n_a)]) @ np.linalg.inv(arm.mass_matrix)
    G0, G1 = np.diag(np.r_[kp, -np.asarray(arm.stiffness)]), np.diag(np.r_[kd, -np.asarray(arm.damping)])
    return np.block([[np.zeros((n, n)), np.eye(n)], [gain @ G0, gain @ G1]]), gain


class _ClosedFormErrors:
    """``y(t)`` (N, 2n) of the PD loop under polynomial references and feed-forward: the exact response, any gains.

    ``ref`` (n_a, d) and ``feed`` (n_a, d') are coefficients in v; ``ok`` is False when the rounding bound of
    :func:`flatarm.dynamics.linear_response.polynomial_response` exceeds the closed-form motion's tolerance.
    """

    def __init__(self, arm, A, gain, ref, feed, q_start, tf: float, t_end: float):
        n, n_a, half = arm.n_links, arm.n_motors, 0.5 * tf
        accel = polyder_rows(ref, 2) / half ** 2
        width = max(accel.shape[1], feed.shape[1])
        b = -arm.mass_matrix[:, :n_a] @ np.pad(accel, ((0, 0), (0, width - accel.shape[1])))
        b[:n_a] += np.pad(feed, ((0, 0), (0, width - feed.shape[1])))
        A_v = np.block([[A[:n, :n], A[:n, n:]], [half ** 2 * A[n:, :n], half * A[n:, n:]]])  # d/dv = half d/dt
        y0 = np.r_[np.zeros(n_a), np.asarray(q_start, float)[n_a:], np.zeros(n)]
        self.response = polynomial_response(A_v, np.vstack([np.zeros((n, width)), half ** 2 * gain @ b]), y0)
        self.n, self.half, self.tf, self.t_end = n, half, tf, t_end
        self.y_tf = self._forced(np.array([1.0]))[0]
        swing = float(np.max(np.sum(np.abs(self.response.Y[:n]), axis=1)))
        self.ok = bool(np.all(np.isfinite(self.y_tf)) and np.all(np.isfinite(self.response.Y))
                       and self.response.error_bound <= CLOSED_FORM_ATOL + CLOSED_FORM_RTOL * swing)

    def _forced(self, v) -> np.ndarray:
        """``y`` with velocities per unit of v, on [-1, 1]."""
        return polyval_rows(self.response.Y, v) + self.response.free(v + 1.0)

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.size and (t.min() < 0 or t.max() > self.t_end * (1 + 1e-12)):
            raise FlatarmError(f"t must be within [0, {self.t_end:g}] s, the span of this PD servo motion")
        y = np.empty((t.size, 2 * self.n))
        inside = t <= self.tf
        y[inside] = self._forced(t[inside] / self.half - 1.0)
        y[~inside] = self.response.free((t[~inside] - self.tf) / self.half, start=self.y_tf)
        y[:, self.n:] /= self.half
        return y


class _JointStates:
    """States ``(q, dq)`` (N, 2n) from the error coordinates' ``y(t)``: ``q_a = q_ref - e`` (the references rest
    after tf); ``x_split`` the state at tf, as :class:`flatarm.dynamics.integration.PiecewiseSolution` has it."""

    def __init__(self, errors, motor, n_a: int, tf: float):
        self.errors, self.motor, self.n_a, self.tf = errors, motor, n_a, tf
        self.x_split = self(np.array([tf]))[0]

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y, n_a, tm = self.errors(t), self.n_a, np.clip(t, 0.0, self.tf)
        n = y.shape[1] // 2
        y[:, :n_a] = self.motor(tm, 0) - y[:, :n_a]
        y[:, n:n + n_a] = np.where((t < self.tf)[:, None], self.motor(tm, 1), 0.0) - y[:, n:n + n_a]
        return y


class _TooManySteps(Exception):
    """The PD servo's integration ran past :data:`PD_MAX_EVALUATIONS`."""


class PDServoMotion(FullStateMethods):
    """A position-controlled drive with finite gains: torque feed-forward plus PD on the motor joints.

    The motors get ``tau_ff(t) + kp (q_ref - q_a) + kd (dq_ref - dq_a)`` and
    the whole arm responds (eq. (1) of the real arm).  ``tau_ff`` is the
    plan's torque (the nominal model's inverse dynamics), or for a motor
    trajectory ``M_aa q_ref''``; after tf the references hold their end
    values and the feed-forward stops.  Zero gains give the torque-driven
    arm; infinite gains the ideal servo (:class:`ServoMotion`).

    Solved in the tracking error's coordinates (:func:`_closed_loop`): in closed form, exact at any gains, for a
    plan or a :class:`PolynomialMotor` with every ``kp > 0``; otherwise (an input-shaped command, a zero kp)
    integrated, at most :data:`PD_MAX_EVALUATIONS` evaluations: a loop too fast and lightly damped to follow in
    that is refused (:class:`FlatarmError`), not run for minutes.  ``solver`` says which.

    Parameters
    ----------
    plan : Plan, optional
        The plan followed (or ``motor`` with ``tf``, ``arm`` and ``q_start``, as :class:`ServoMotion`).
    kp : float or sequence of float
        Proportional gain per motor (N m/rad, >= 0).
    kd : float or sequence of float
        Derivative gain per motor (N m s/rad, >= 0).
    arm : Arm, optional
        The arm that really moves (default the plan's).
    rtol, atol : float
        Tolerances of the integration, when it is not solved in closed form.
    """

    method = "servo-pd"
    options = frozenset({"arm", "servo_gains", "t_after"})
    required_options = frozenset({"servo_gains"})

    @classmethod
    def from_options(cls, plan, *, servo_gains, arm=None, t_after: float = 0.0) -> PDServoMotion:
        """The PD servo's motion of ``plan`` with ``servo_gains = (kp, kd)`` (each one gain or one per motor)."""
        try:
            kp, kd = servo_gains
        except (TypeError, ValueError):
            raise FlatarmError(f"servo gains = {servo_gains!r} must be a pair (kp, kd) (N m/rad, N m s/rad)") from None
        return cls(plan, kp=kp, kd=kd, arm=arm, t_after=t_after)

    def __init__(self, plan=None, *, kp, kd, arm=None, motor: Callable | None = None, tf: float | None = None,
                 q_start=None, t_after: float = 0.0, rtol: float = 1e-10, atol: float = 1e-12):
        _follow(self, plan, arm, motor, tf, q_start, t_after)
        n_a, n = self.arm.n_motors, self.arm.n_links
        self.kp, self.kd = _gain_vector("kp", kp, n_a), _gain_vector("kd", kd, n_a)
        self._nominal_Maa = nominal_Maa = (plan.arm if plan is not None else self.arm).mass_matrix[:n_a, :n_a]
        self._feed_from_plan = motor is None
        A, gain = _closed_loop(self.arm, self.kp, self.kd)
        errors = None
        polynomial = motor is None or (isinstance(motor, PolynomialMotor) and motor.tf == self.tf)
        if polynomial and np.all(self.kp > 0):  # kp = 0 leaves a free motor: A singular, the ODE is cheap then
            ref = plan.q_poly()[:n_a] if motor is None else motor.coef
            feed = plan.torque_poly() if motor is None else nominal_Maa @ motor.poly(2)
            errors = _ClosedFormErrors(self.arm, A, gain, ref, feed, self.q_start, self.tf, self.t_end)
            errors = errors if errors.ok else None
        self.solver = "closed-form" if errors is not None else "ode"
        if errors is None:
            errors = self._integrate(A, gain, motor, rtol, atol)
        self._solution = _JointStates(errors, self.motor, n_a, self.tf)
        x_tf = self._solution.x_split
        self.q_end, self.dq_end = x_tf[:n], x_tf[n:]

    applies_plan_torque = False

    def _drive_torque(self, t, q_a, dq_a) -> np.ndarray:
        """``tau_ff + kp (q_ref - q_a) + kd (dq_ref - dq_a)`` (N, n_a) at times ``t`` (N,) and motor states (N, n_a).

        The feed-forward is the plan's torque (or ``M_aa q_ref''`` for a motor
        trajectory) and stops at tf, where the references hold their end values.
        """
        tm = np.minimum(t, self.tf)
        moving = (t < self.tf)[:, None]
        feed = self.plan.torque(tm) if self._feed_from_plan else self.motor(tm, 2) @ self._nominal_Maa.T
        return (self.kp * (self.motor(tm, 0) - q_a) + self.kd * (np.where(moving, self.motor(tm, 1), 0.0) - dq_a)
                + np.where(moving, feed, 0.0))

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the PD drive applies at times ``t`` (N m): feed-forward plus feedback."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, dq = self.state(t)
        n_a = self.arm.n_motors
        return self._drive_torque(t, q[:, :n_a], dq[:, :n_a])

    def _integrate(self, A, gain, motor: Callable | None, rtol: float, atol: float) -> PiecewiseSolution:
        """``y(t)`` of the error coordinates by LSODA (stiff gains), refused past :data:`PD_MAX_EVALUATIONS`.

        The feed-forward is the plan's torque (``motor`` None) or ``M_aa q_ref''`` of the acceleration the
        equations evaluate anyway (the motor once per evaluation, not twice: the same values).
        """
        n, n_a = self.arm.n_links, self.arm.n_motors
        lower, motor_columns, calls = A[n:], self.arm.mass_matrix[:, :n_a], itertools.count()
        accel_at, at_rest, plan = _motor_accelerations(self, motor), np.zeros(n_a), self.plan
        if motor is None:
            torque_at = _at_one_time(plan.torque_poly(), plan.tf, slice(None),
                                     lambda time: plan.torque(np.array([time])))
            feed = lambda time, accel: torque_at(time)[0]
        else:
            feed = lambda time, accel: self._nominal_Maa @ accel

        def rhs(time, y):
            if next(calls) >= PD_MAX_EVALUATIONS:
                raise _TooManySteps
            moving = time < self.tf
            accel = accel_at(time)[0] if moving else at_rest
            b = -motor_columns @ accel
            if moving:
                b[:n_a] += feed(time, accel)
            return np.concatenate([y[n:], lower @ y + gain @ b])

        y0 = np.r_[np.zeros(n_a), self.q_start[n_a:], np.zeros(n)]
        try:
            return PiecewiseSolution(rhs, y0, self.tf, self.t_end, rtol=rtol, atol=atol, method="LSODA",
                                     what="PD servo motion")
        except _TooManySteps:
            raise FlatarmError(self._refusal(A)) from None

    def _least_damping(self, kd) -> tuple[float, complex]:
        """The least damping ratio among the loop's modes faster than ten times the arm's own swing, and that mode."""
        lam = np.linalg.eigvals(_closed_loop(self.arm, self.kp, kd)[0])
        fast = lam[np.abs(lam) > 10 * 2 * np.pi / self.arm.locked_period]
        if not fast.size:
            return 1.0, complex(max(lam, key=abs))
        worst = min(fast, key=lambda x: -x.real / abs(x))
        return float(-worst.real / abs(worst)), complex(worst)

    def _refusal(self, A) -> str:
        """Why the loop was not integrated: its least damped fast mode, and the kd (one for every motor) that damps
        every fast mode to :data:`REFUSAL_DAMPING_RATIO` at these kp (a bisection over the loop's eigenvalues)."""
        ratio, worst = self._least_damping(self.kd)
        what = (f"servo gains kp = {self.kp.tolist()} N m/rad, kd = {self.kd.tolist()} N m s/rad: the PD loop has a "
                f"mode at {abs(worst):.3g} rad/s with damping ratio {ratio:.3g}, too fast and lightly damped to "
                f"integrate over {self.t_end:g} s within {PD_MAX_EVALUATIONS} evaluations; give ")
        if ratio >= REFUSAL_DAMPING_RATIO:  # damped enough, and still too long: only a softer loop helps
            return what + "a smaller kp, or the ideal servo (no gains)"
        low = high = max(float(self.kd.max()), 1e-12)
        while self._least_damping(np.full_like(self.kd, high))[0] < REFUSAL_DAMPING_RATIO and high < 1e300:
            low, high = high, 4 * high
        for _ in range(60):  # the bracket, a factor 4 wide, halved in log kd to rounding
            mid = math.sqrt(low * high)
            low, high = (mid, high) if self._least_damping(np.full_like(self.kd, mid))[0] < REFUSAL_DAMPING_RATIO \
                else (low, mid)
        digit = 10.0 ** (math.floor(math.log10(high)) - 2)
        high = math.ceil(high / digit) * digit  # rounded up to the three digits shown: it damps enough
        return what + (f"kd >= {high:.3g} N m s/rad (damping ratio >= {REFUSAL_DAMPING_RATIO:g} at this kp), a "
                       "smaller kp, or the ideal servo (no gains)")

    @property
    def residual_amplitude(self) -> float:
        """Envelope amplitude of the passive joints' free vibration after tf, the motors on their PD loops (rad).

        The sum over the closed loop's modes of each mode's amplitude in the
        passive joints (the largest over them), from the state at tf relative
        to the rest pose.
        """
        arm, n_a, n = self.arm, self.arm.n_motors, self.arm.n_links
        M_inv = np.linalg.inv(arm.mass_matrix)
        K = arm.stiffness_matrix + np.diag(np.r_[self.kp, np.zeros(n - n_a)])
        C = arm.damping_matrix + np.diag(np.r_[self.kd, np.zeros(n - n_a)])
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-M_inv @ K, -M_inv @ C]])
        lam, V = np.linalg.eig(A)
        rest = np.r_[self.motor(np.array([self.tf]), 0)[0], np.zeros(n - n_a)]
        modal = np.linalg.solve(V, np.r_[self.q_end - rest, self.dq_end].astype(complex))
        amplitude = np.abs(V[:n] * modal)
        if np.any(np.abs(lam) < 1e-12):  # zero gains: the motors' rigid modes carry no passive swing
            amplitude[:, np.abs(lam) < 1e-12] = 0.0
        return float(np.max(np.sum(amplitude[n_a:], axis=1)))
