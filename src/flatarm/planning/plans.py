"""Rest-to-rest planning through flat outputs, and the torques it implies.

Flat outputs (paper, section 2): ``y_1 = theta_n`` (absolute angle of the
last link) and the first motor joints ``y_2 = q_1, ..., q_{n-m-1}``.

Two damping models, both expressed the same way: each absolute angle of
links ``n-m..n`` is a polynomial in the time-derivative operator ``s``
applied to one planned polynomial ``z(t)``::

    theta_l = Theta_l(s) z

* ``exact`` (default): the damped chain is exactly flat.  For one passive
  joint ``theta_n = (1 + (c/k) s) z`` and ``q_n = -(J_n/k) s^2 z``; for several
  passive joints the recursion of :func:`flatarm.planning.planner.exact_operators` keeps every
  operator polynomial, so the plan ends exactly at rest at the target.
* ``paper``: eq. (14)-(17), the first-order Taylor expansion of
  ``1/(k + c s)``; ``z = y_1 = theta_n`` and ``q_n = -(J_n/k)(1 - (c/k) s) s^2 y_1``.
  Its torques are eq. (17) and (19); the simulated motion does not end
  exactly at the target.

All polynomials are stored in the centred normalised time
``v = 2 t / tf - 1`` on [-1, 1], in which the rest-to-rest step and its
derivatives have small coefficients: evaluating a degree-11 (or, with more
passive joints, degree-15 and higher) polynomial stays accurate to
round-off, which monomials in ``t`` or even ``t / tf`` do not.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.polynomial import polynomial as P

from ..base.errors import FlatarmError, check_finite, check_integer, check_positive
from ..base.polynomials import pad_rows, polyder_rows, polyval_rows
from ..model.arm import Arm
from ..model.kinematics import inverse_kinematics  # noqa: F401 - re-exported where it lived before
from ..model.parameters import DAMPING_MODELS, TIME_SCALE_RANGE
from .planner import FlatPlanner, apply_operators, operators_of
from .via import add_via_conditions, free_terms

DampingModel = Literal[DAMPING_MODELS]  # DAMPING_MODELS is defined once, in flatarm.model.parameters

#: Paper defaults: y_1 has derivatives 1..5 zero at both ends (degree 11),
#: the other flat outputs derivatives 1..2 (degree 5), eq. (21)-(22).
PAPER_SMOOTHNESS = (5, 2)
#: Highest smoothness order: beyond, the rest-to-rest polynomials (degree 2 r + 1 and more) lose the end state in
#: rounding, silently (measured end error: paper arm 1e-10 rad at (12, 2), 2.6e-5 rad at (26, 2); an arm with two
#: passive joints 6e-9 rad at (12, 2), 4e-7 rad at (16, 2)).
MAX_SMOOTHNESS = 12


def rest_to_rest_polynomial(order: int) -> np.ndarray:
    """Coefficients (ascending, in ``u`` on [0, 1]) of the rest-to-rest step.

    The unique polynomial of degree ``2 * order + 1`` with ``p(0) = 0``,
    ``p(1) = 1`` and derivatives ``1..order`` zero at both ends::

        p(u) = u^(r+1) * sum_{j=0}^{r} C(r+j, j) (1-u)^j

    :func:`rest_to_rest_step` is the same step in the centred time ``v``.

    Parameters
    ----------
    order : int
        ``r``, number of vanishing derivatives at each end (>= 1).

    Returns
    -------
    ndarray, shape (2 * order + 2,)
    """
    r = _checked_order(order)
    poly = np.zeros(1)
    one_minus_u = np.array([1.0, -1.0])
    for j in range(r + 1):
        poly = P.polyadd(poly, math.comb(r + j, j) * P.polypow(one_minus_u, j))
    return P.polymulx(np.concatenate([np.zeros(r), poly]))  # times u^(r+1)


def _checked_order(order) -> int:
    """``order`` as an int, raising :class:`FlatarmError` unless it is an integer >= 1."""
    if not isinstance(order, (int, np.integer)) or order < 1:
        raise FlatarmError(f"smoothness order = {order!r} must be an integer >= 1")
    return int(order)


def rest_to_rest_step(order: int) -> np.ndarray:
    """Coefficients (ascending, in ``v`` on [-1, 1]) of the rest-to-rest step.

    ``p(v) = int_{-1}^{v} (1 - w^2)^r dw / int_{-1}^{1} (1 - w^2)^r dw``: the
    same polynomial as :func:`rest_to_rest_polynomial` with ``u = (v + 1)/2``,
    built directly so its coefficients carry no cancellation.
    """
    return _rest_to_rest_step(_checked_order(order)).copy()


@functools.lru_cache(maxsize=64)
def _rest_to_rest_step(r: int) -> np.ndarray:
    """:func:`rest_to_rest_step` of a valid order, made once per order (read-only): every plan needs one or two."""
    bump = np.zeros(2 * r + 1)
    bump[::2] = [math.comb(r, j) * (-1) ** j for j in range(r + 1)]  # (1 - w^2)^r
    step = P.polyint(bump, lbnd=-1)
    step = step / P.polyval(1.0, step)
    step.flags.writeable = False
    return step


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned rest-to-rest motion: a lazy trajectory in normalised time.

    Create with :func:`plan_motion`.  Every evaluating method accepts an
    array of times ``t`` (s), shape (N,), and returns shape (N, k); outside
    ``[0, tf]`` the arm is at rest at the start or end.

    Attributes
    ----------
    arm : Arm
    tf : float
        Motion time (s).
    q_start, q_end : ndarray, shape (n,)
        Joint angles at rest at the start and end (rad).
    damping_model : {'exact', 'paper'}
    smoothness : tuple of int
        Vanishing derivatives of ``z`` and of the other flat outputs at each end.
    theta_coef : ndarray, shape (n, d)
        Absolute link angles as polynomials in ``v = 2 t / tf - 1`` (rad).
    z_coef : ndarray, shape (d_z,)
        The planned flat polynomial ``z(v)`` (rad).
    """

    arm: Arm
    tf: float
    q_start: np.ndarray
    q_end: np.ndarray
    damping_model: str
    smoothness: tuple[int, int]
    theta_coef: np.ndarray
    z_coef: np.ndarray
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __eq__(self, other) -> bool:
        """Plans are equal when every field is, arrays element by element."""
        if not isinstance(other, Plan):
            return NotImplemented
        return (self.arm == other.arm and self.tf == other.tf and self.damping_model == other.damping_model
                and self.smoothness == other.smoothness
                and all(np.array_equal(getattr(self, k), getattr(other, k))
                        for k in ("q_start", "q_end", "theta_coef", "z_coef")))

    __hash__ = None

    # -------------------------------------------------------------- polynomials
    @property
    def half(self) -> float:
        """``tf / 2``: seconds per unit of the normalised time v (s)."""
        return 0.5 * self.tf

    def normalised_time(self, t) -> np.ndarray:
        """``v = 2 t / tf - 1`` for times ``t`` (s)."""
        return 2.0 * np.asarray(t, dtype=float) / self.tf - 1.0

    def theta_poly(self, order: int = 0) -> np.ndarray:
        """Coefficients in v of the ``order``-th time derivative of theta, shape (n, d)."""
        key = ("theta", order)
        if key not in self._cache:
            self._cache[key] = polyder_rows(self.theta_coef, order) / self.half ** order
        return self._cache[key]

    def q_poly(self, order: int = 0) -> np.ndarray:
        """Coefficients in v of the joint angles' ``order``-th time derivative, shape (n, d)."""
        key = ("q", order)
        if key not in self._cache:
            th = self.theta_poly(order)
            self._cache[key] = np.diff(th, axis=0, prepend=np.zeros((1, th.shape[1])))
        return self._cache[key]

    def torque_poly(self, order: int = 0) -> np.ndarray:
        """Motor torques (and their ``order``-th derivative) in v, shape (n - m, d) (N m).

        ``tau_i = sum_{l >= i} J_l theta_l''``: eq. (17) and (19) for the paper
        model, the exact inverse dynamics for the exact model.
        """
        key = ("torque", order)
        if key not in self._cache:
            acc = self.theta_poly(2 + order) * self.arm.link_inertias[:, None]
            self._cache[key] = np.cumsum(acc[::-1], axis=0)[::-1][: self.arm.n_motors]
        return self._cache[key]

    # -------------------------------------------------------------- evaluation
    def _eval(self, coef: np.ndarray, t: np.ndarray, order: int, at_rest: np.ndarray) -> np.ndarray:
        v = self.normalised_time(np.atleast_1d(t))
        out = polyval_rows(coef, np.clip(v, -1.0, 1.0))
        outside = (v < -1) | (v > 1)
        if np.any(outside):
            if order == 0:
                out[v < -1] = at_rest[0]
                out[v > 1] = at_rest[1]
            else:
                out[outside] = 0.0
        return out

    def theta(self, t, order: int = 0) -> np.ndarray:
        """Absolute link angles (or a time derivative), shape (N, n) (rad, rad/s^order)."""
        rest = (np.cumsum(self.q_start), np.cumsum(self.q_end))
        return self._eval(self.theta_poly(order), t, order, rest)

    def q(self, t, order: int = 0) -> np.ndarray:
        """Planned joint angles including the passive joints, shape (N, n) (rad)."""
        return self._eval(self.q_poly(order), t, order, (self.q_start, self.q_end))

    def torque(self, t, order: int = 0) -> np.ndarray:
        """Motor torques (or a time derivative), shape (N, n - m) (N m)."""
        zero = np.zeros(self.arm.n_motors)
        return self._eval(self.torque_poly(order), t, order, (zero, zero))

    def flat_outputs(self, t, order: int = 0) -> np.ndarray:
        """``y_1 = theta_n`` then ``y_2.. = q_1..q_{n-m-1}``, shape (N, n - m) (rad)."""
        n_a = self.arm.n_motors
        return np.column_stack([self.theta(t, order)[:, -1], self.q(t, order)[:, : n_a - 1]])

    def z(self, t, order: int = 0) -> np.ndarray:
        """The planned flat polynomial z (or a derivative), shape (N,) (rad)."""
        coef = P.polyder(self.z_coef, order) / self.half ** order if order else self.z_coef
        rest = (P.polyval(-1.0, self.z_coef) * np.ones(1), P.polyval(1.0, self.z_coef) * np.ones(1))
        return self._eval(coef[None, :], t, order, rest)[:, 0]

    # -------------------------------------------------------------- checks
    def inverse_dynamics_residual(self, t) -> np.ndarray:
        """``M q'' + C q' + K q - B tau`` along the planned motion, shape (N, n) (N m).

        Zero (to round-off) for the exact model; for the paper model the
        passive rows show the mismatch the Taylor approximation leaves.
        """
        arm = self.arm
        q, dq, ddq = self.q(t), self.q(t, 1), self.q(t, 2)
        tau = np.zeros_like(q)
        tau[:, : arm.n_motors] = self.torque(t)
        return ddq @ arm.mass_matrix.T + dq @ arm.damping_matrix.T + q @ arm.stiffness_matrix.T - tau

    def torque_integrals(self) -> np.ndarray:
        """``int_0^tf tau_i^2 dt`` per motor, shape (n - m,) (N^2 m^2 s), exact by polynomial integration."""
        return np.array([P.polyval(1.0, P.polyint(P.polymul(r, r), lbnd=-1)) for r in self.torque_poly()]) * self.half

    @property
    def torque_cost(self) -> float:
        """``sum_i int_0^tf tau_i^2 dt`` (N^2 m^2 s): the figure of merit of section 5."""
        return float(self.torque_integrals().sum())


def plan_motion(
    arm: Arm,
    q_start: Sequence[float],
    q_end: Sequence[float],
    tf: float,
    *,
    damping_model: DampingModel = "exact",
    smoothness: Sequence[int] = PAPER_SMOOTHNESS,
    via: Sequence = (),
    extra_terms: int = 0,
) -> Plan:
    """Plan a rest-to-rest motion of ``arm`` from ``q_start`` to ``q_end`` in ``tf`` seconds.

    Parameters
    ----------
    arm : Arm
    q_start, q_end : sequence of float, length n
        Joint angles at rest (rad).  Passive joints must be at their spring's
        rest angle, 0.
    tf : float
        Motion time (s), > 0.
    damping_model : {'exact', 'paper'}
        ``exact`` ends exactly at rest at the target; ``paper`` is eq. (14)-(17).
    smoothness : (int, int)
        Number of vanishing derivatives at each end of ``z`` (paper: 5, so y_1
        is of degree 11) and of the other flat outputs (paper: 2, degree 5).
    via : sequence of :class:`flatarm.planning.via.Via`
        Points passed through without stopping (exact, see :mod:`flatarm.planning.via`).
    extra_terms : int
        Free coefficients per flat output beyond what the via points need,
        spent on smoothness (0 with no via points: the rest-to-rest plan).

    Returns
    -------
    Plan

    Examples
    --------
    >>> from flatarm import load_preset
    >>> s = load_preset("paper")
    >>> plan = plan_motion(s.arm, s.q_start, s.q_end, s.tf)
    >>> bool(np.allclose(plan.q([0.0, s.tf]), [s.q_start, s.q_end], atol=1e-12))
    True
    """

    free = free_terms(arm, via, extra_terms) if via or extra_terms else (0, 0)
    planner = flat_planner(arm, q_start, q_end, tf, damping_model=damping_model, smoothness=smoothness, free=free)
    add_via_conditions(planner, arm, via)
    return plan_from(planner, planner.solve())


def _checked(arm: Arm, q_start, q_end, tf, damping_model, smoothness):
    """Validated inputs of a rest-to-rest plan: q0, q1 (n,), tf, smoothness, operators."""
    tf = check_positive("tf", tf, unit="s")
    check_time_scales(arm, tf)
    n, n_a = arm.n_links, arm.n_motors
    q0 = np.asarray(q_start, dtype=float).reshape(-1)
    q1 = np.asarray(q_end, dtype=float).reshape(-1)
    for name, q in (("q_start", q0), ("q_end", q1)):
        if q.shape != (n,):
            raise FlatarmError(f"{name} needs {n} joint angles, got {q.size}")
        if not np.isfinite(q).all():
            check_finite(name, q)  # its message
        if q[n_a:].any():  # finite: any nonzero
            raise FlatarmError(f"{name} = {q.tolist()}: passive joints {list(range(n_a + 1, n + 1))} must be at "
                               "their spring's rest angle 0 for a rest-to-rest motion")
    if damping_model not in DAMPING_MODELS:
        raise FlatarmError(f"damping_model = {damping_model!r} must be one of {DAMPING_MODELS}")
    if (isinstance(smoothness, (str, bytes)) or not isinstance(smoothness, Sequence | np.ndarray)
            or len(smoothness) != 2):
        raise FlatarmError(f"smoothness = {smoothness!r} must be two integers (first flat output, others)")
    operators = operators_of(arm, damping_model)
    needed = max(len(op) for op in operators)  # derivatives of z that enter the link velocities
    top = max(needed, MAX_SMOOTHNESS)  # many passive joints need more than the cap: their least order is allowed
    if _is_order(smoothness[0], needed, top) and _is_order(smoothness[1], 1, MAX_SMOOTHNESS):
        return q0, q1, tf, (int(smoothness[0]), int(smoothness[1])), operators  # the messages below cost more
    cap = f"at most {top}: higher orders lose the end state in rounding"
    smooth = (check_integer("smoothness[0]", smoothness[0], needed, top,
                            why=f" (at least {needed} for damping_model = {damping_model!r} with {arm.n_passive} "
                                f"passive joint(s), so that the motion starts at rest; {cap})"),
              check_integer("smoothness[1]", smoothness[1], 1, MAX_SMOOTHNESS, why=f" ({cap})"))
    return q0, q1, tf, smooth, operators  # pragma: no cover - check_integer raised


def _is_order(value, low: int, high: int) -> bool:
    """What :func:`flatarm.base.errors.check_integer` accepts: an integer, not a bool, in [low, high]."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool) and low <= value <= high


def flat_planner(arm: Arm, q_start, q_end, tf: float, *, damping_model: DampingModel = "exact",
                 smoothness: Sequence[int] = PAPER_SMOOTHNESS, free: Sequence[int] = (0, 0)) -> FlatPlanner:
    """The constraint-based planner of a rest-to-rest motion, with ``free`` extra terms per flat output.

    ``free = (k_z, k_y)`` gives ``z`` and each other flat output that many
    free coefficients on top of the rest-to-rest step (degree ``2 r + 1 + k``);
    add conditions with :meth:`FlatPlanner.add` and the ``*_row`` methods,
    then make the plan with :func:`plan_from`.  With no free terms and no
    conditions the plan is :func:`plan_motion`'s, exactly.

    Examples
    --------
    Pass q2 = 0.3 rad at t = 0.2 s (two free terms on z):

    >>> from flatarm import load_preset
    >>> s = load_preset("paper")
    >>> planner = flat_planner(s.arm, s.q_start, s.q_end, s.tf, free=(2, 0))
    >>> planner.add(planner.joint_row(1, 0.2), 0.3, "via q2")
    >>> plan = plan_from(planner, planner.solve())
    >>> bool(abs(plan.q([0.2])[0, 1] - 0.3) < 1e-9)
    True
    """
    q0, q1, tf, smooth, operators = _checked(arm, q_start, q_end, tf, damping_model, smoothness)
    if len(free) != 2 or any(isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0 for k in free):
        raise FlatarmError(f"free = {free!r} must be two integers >= 0 (free terms of z and of the other outputs)")
    n_a = arm.n_motors
    theta0, theta1 = np.cumsum(q0), np.cumsum(q1)
    z = (theta1[-1] - theta0[-1]) * _rest_to_rest_step(smooth[0])
    z[0] += theta0[-1]
    rests, orders, counts = [z], [smooth[0]], [int(free[0])]
    for i in range(n_a - 1):  # first motor joints: q_i itself is a flat output
        row = (q1[i] - q0[i]) * _rest_to_rest_step(smooth[1])
        row[0] += q0[i]
        rests.append(row)
        orders.append(smooth[1])
        counts.append(int(free[1]))
    planner = FlatPlanner(tf, operators, rests, orders, counts)
    planner.spec = dict(arm=arm, tf=tf, q_start=q0, q_end=q1, damping_model=damping_model, smoothness=smooth)
    return planner


def plan_from(planner: FlatPlanner, w: np.ndarray) -> Plan:
    """The :class:`Plan` of a planner's solution ``w`` (from :meth:`FlatPlanner.solve`)."""
    spec = planner.spec
    z, *ys = planner.polynomials(w)
    q_rows = np.cumsum(pad_rows(ys), axis=0) if ys else np.zeros((0, 1))
    theta_rows = [row for row in q_rows]
    theta_rows += apply_operators(planner.operators, z, spec["tf"] / 2)
    return Plan(theta_coef=pad_rows(theta_rows), z_coef=z, **spec)


def linearised(planner: FlatPlanner, quantities) -> tuple[np.ndarray, np.ndarray]:
    """``quantities(plan) -> (M,)`` as ``base + G w`` over the planner's free coefficients: (M,) and (M, size).

    Exact for anything linear in the plan (angles, their derivatives, the
    torques): every plan is its flat outputs, linear in ``w``.
    """
    base = np.asarray(quantities(plan_from(planner, np.zeros(planner.size))), dtype=float)
    G = np.column_stack([np.asarray(quantities(plan_from(planner, e)), dtype=float) - base
                         for e in np.eye(planner.size)]) if planner.size else np.zeros((base.size, 0))
    return base, G


def check_time_scales(arm: Arm, tf: float) -> None:
    """Raise :class:`FlatarmError` unless ``tf`` spans :data:`TIME_SCALE_RANGE` natural periods of ``arm``.

    The message gives the valid motion times for this spring and the valid
    stiffness for this motion time (one passive joint).
    """
    freq = arm.natural_frequencies.tolist()
    lo, hi = TIME_SCALE_RANGE
    slow, fast = 1.0 / min(freq), 1.0 / max(freq)  # longest and shortest period (s); Python floats: inf past 1e308
    if np.isfinite(slow) and slow > 0 and lo <= tf / slow and tf / fast <= hi:
        return
    msg = (f"tf = {tf:g} s is {tf / slow:.3g} natural periods (T = {slow:.4g} s, k = {list(arm.stiffness)} N m/rad); "
           f"flatarm plans motions of {lo:g} to {hi:g} periods: tf in [{lo * slow:.4g}, {hi * fast:.4g}] s")
    ratio = np.float64(tf / slow if np.isfinite(slow) and slow > 0 else 0.0)
    if arm.n_passive == 1 and ratio > 0:
        with np.errstate(over="ignore", under="ignore"):
            k_lo, k_hi = arm.stiffness[0] * (lo / ratio) ** 2, arm.stiffness[0] * (hi / ratio) ** 2  # k ~ 1/T^2
        if k_lo > 0 and k_hi < np.inf:
            msg += f", or for this tf a stiffness in [{k_lo:.4g}, {k_hi:.4g}] N m/rad"
    raise FlatarmError(msg)
