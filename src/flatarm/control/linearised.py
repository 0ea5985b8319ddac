"""The arm as the controller sees it: its drive, linearised about the plan, held over each sample and delayed.

The controller works in the deviation ``e = x - x_plan`` of the state
``x = (q, dq)`` (every joint, in the arm's joint order; rad, rad/s) from the
planned state, with an input ``u`` held over each sample:

- the torque drive: ``u`` is the motors' torque correction (N m), added to
  the plan's torque ``tau_ff``;
- the servo drive (a PD position loop on each motor, :class:`flatarm.dynamics.servo.PDServoMotion`):
  ``u`` corrects the motors' position set-points (rad), so the motors get
  ``tau_ff + kp (q_ref + u - q_a) + kd (dq_ref - dq_a)``.

Under the mass conditions in a horizontal plane the arm is linear with
constant coefficients, ``M q'' + C q' + K q = B tau``, so ``e' = A e + B u``
is exact and the same at every sample (:func:`linear_drive`).  In a vertical
plane (gravity) or off the mass conditions the mass matrix, the velocity
products and gravity depend on the pose: the model is the Jacobian of the
general chain (:mod:`flatarm.dynamics.gravity`) along the plan, one per
sample (:func:`plan_jacobians`, central differences).

The ODE plant (:mod:`flatarm.control.plant`) asks the drive for the motors'
torque some twenty times a sample, one time at a time:
:meth:`Drive.motor_torque_at` computes it for that one time with the
arithmetic :meth:`Drive.motor_torque` does on a batch of one (the plan's
polynomials through :class:`PlanAtTime`), bit for bit, without the array
handling that made most of such a closed loop's time.

Zero-order hold over the period ``h`` (:func:`hold`)::

    expm([[A, B], [0, 0]] h) = [[A_d, B_d], [0, I]]

and a computation delay of ``d`` samples adds ``d`` input vectors to the
state (:func:`with_delay`): ``z_k = (e_k, u_{k-d}, ..., u_{k-1})``, the
inputs computed but not yet applied, ``z_{k+1} = A_z z_k + B_z u_k``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ..base.errors import FlatarmError
from ..base.polynomials import polyval_rows_at
from ..dynamics.gravity import drive_torque, joint_space_model, velocity_torque
from ..model.arm import unbalanced_links

#: Drives the controller closes a loop around.
DRIVES = ("torque", "servo")
#: Relative step of the central differences of :func:`plan_jacobians` (rounding and truncation balance near
#: eps^(1/3) = 6e-6 of the variable's scale).
JACOBIAN_STEP = 6e-6


class PlanAtTime:
    """A plan's motor torques and joint angles at one time, as :meth:`Plan.torque` and :meth:`Plan.q` compute them.

    The same operations on the one point, in the same order: the normalised
    time ``2 t / tf - 1`` clipped to [-1, 1], its powers each the previous one
    times it (as ``np.vander`` forms them), one matrix product of that row with
    the same coefficient array, the rest values outside the motion.  Equal to
    the plan's own evaluation at ``[t]`` bit for bit (``tests/control/test_closed_loop.py``
    checks it at thousands of times and at the ends), at a tenth of the cost:
    a call on one time spends most of its time in array handling.

    Parameters
    ----------
    plan : Plan
    """

    def __init__(self, plan):
        self.tf = float(plan.tf)
        zero = np.zeros(plan.arm.n_motors)
        self._rows = {  # (coefficients transposed as polyval_rows multiplies them, rest before, rest after)
            ("torque", 0): (plan.torque_poly(0).T, zero, zero),
            ("q", 0): (plan.q_poly(0).T, np.array(plan.q_start, dtype=float), np.array(plan.q_end, dtype=float)),
            ("q", 1): (plan.q_poly(1).T, None, None),
        }
        for _, *rest in self._rows.values():
            for r in rest:
                if r is not None:
                    r.flags.writeable = False
        self._at_tf: dict = {}  # the servo's set-point after tf is the plan at tf, asked at every evaluation

    def _eval(self, key, t: float) -> np.ndarray:
        if t == self.tf:
            if key not in self._at_tf:
                self._at_tf[key] = self._polynomial(key, t)
                self._at_tf[key].flags.writeable = False
            return self._at_tf[key]
        return self._polynomial(key, t)

    def _polynomial(self, key, t: float) -> np.ndarray:
        coef, before, after = self._rows[key]
        v = 2.0 * t / self.tf - 1.0  # Plan.normalised_time
        if v < -1.0 or v > 1.0:  # outside the motion: the rest pose, zero rates
            rest = before if v < -1.0 else after
            return np.zeros(coef.shape[1]) if rest is None else rest
        return polyval_rows_at(coef, v)[0]

    def torque(self, t: float) -> np.ndarray:
        """``plan.torque([t])[0]`` (n_motors,) (N m)."""
        return self._eval(("torque", 0), t)

    def q(self, t: float, order: int = 0) -> np.ndarray:
        """``plan.q([t], order)[0]`` (n,) (rad, rad/s) for ``order`` 0 or 1."""
        return self._eval(("q", order), t)


@dataclass(frozen=True, eq=False)  # holds arrays and callables
class Drive:
    """How the motors turn the controller's input into torques, on the arm the controller believes in.

    Attributes
    ----------
    kind : {'torque', 'servo'}
    plan : Plan
    feedforward : callable
        ``feedforward(t) -> (N, n_motors)``: the torques the plan needs (N m),
        gravity's compensation included in a vertical plane.
    kp, kd : ndarray, shape (n_motors,), or None
        The servo drive's PD gains (N m/rad, N m s/rad).
    links : tuple of LinkMass
        The links of the general chain, when the model is not linear.
    g : float
        Gravity along -y (m/s^2).
    """

    kind: str
    plan: object
    feedforward: Callable
    kp: np.ndarray | None = None
    kd: np.ndarray | None = None
    links: tuple = ()
    g: float = 0.0

    @property
    def linear(self) -> bool:
        """Whether the arm is linear with constant coefficients (horizontal plane, mass conditions)."""
        return not self.g and not (self.links and unbalanced_links(self.links))

    def motor_torque(self, t, q, dq, u) -> np.ndarray:
        """Motor torques (N, n_motors) at times ``t`` (N,), states ``q, dq`` (N, n) and inputs ``u`` (N, n_motors)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = self.feedforward(t)
        if self.kind == "torque":
            return tau + u
        n_a, plan = len(self.kp), self.plan
        reference = plan.q(np.clip(t, 0.0, plan.tf))[:, :n_a]
        speed = np.where((t < plan.tf)[:, None], plan.q(np.clip(t, 0.0, plan.tf), 1)[:, :n_a], 0.0)
        return tau + self.kp * (reference + u - q[:, :n_a]) + self.kd * (speed - dq[:, :n_a])

    @functools.cached_property
    def _at(self) -> PlanAtTime:
        return PlanAtTime(self.plan)

    @functools.cached_property
    def _plain(self) -> bool:
        """Whether the feed-forward is the plan's torque itself (no gravity to compensate)."""
        return self.feedforward == self.plan.torque

    @functools.cached_property
    def _rest(self) -> np.ndarray:
        """The feed-forward after tf (n_motors,): the plan at rest, one value for every later time."""
        value = self.feedforward(np.array([self.plan.tf + 1.0]))[0]
        value.flags.writeable = False
        return value

    def at_rest(self, t: float) -> bool:
        """Whether the feed-forward is the plan's rest value at ``t`` (s) and at every later time (the same array)."""
        return 2.0 * t / self.plan.tf - 1.0 > 1.0 if self._plain else t > self.plan.tf

    def feedforward_at(self, t: float) -> np.ndarray:
        """``feedforward([t])[0]`` (n_motors,) (N m), bit for bit, for one time ``t`` (s)."""
        if self._plain:  # a horizontal plane: the plan's own torque
            return self._at.torque(t)
        if t > self.plan.tf:  # gravity's holding torque of the end pose, the same at every time after tf
            return self._rest
        return self.feedforward(np.array([t]))[0]

    def motor_torque_at(self, t: float, q, dq, u, feedforward=None) -> np.ndarray:
        """``motor_torque([t], q[None], dq[None], u[None])[0]`` (n_motors,) (N m), bit for bit: one time ``t`` (s),
        one state ``q, dq`` (n,), one input ``u`` (n_motors,); the same law, element by element.

        Rows of states ``q, dq`` (N, n) and inputs (N, n_motors) at the same
        time give each row's (N, n_motors).  ``feedforward``: the
        :meth:`feedforward_at` ``t`` when known.
        """
        tau = self.feedforward_at(t) if feedforward is None else feedforward
        if self.kind == "torque":
            return tau + u
        n_a, tf = len(self.kp), self.plan.tf
        clipped = min(max(t, 0.0), tf)
        reference = self._at.q(clipped)[:n_a]
        speed = self._at.q(clipped, 1)[:n_a] if t < tf else 0.0
        return tau + self.kp * (reference + u - q[..., :n_a]) + self.kd * (speed - dq[..., :n_a])


def make_drive(plan, kind: str = "torque", *, servo_gains=None, gravity_m_s2: float = 0.0, links=None) -> Drive:
    """The :class:`Drive` of ``plan``'s arm: ``kind`` with its servo gains ``(kp, kd)`` (one or one per motor)."""
    if kind not in DRIVES:
        raise FlatarmError(f"drive = {kind!r} must be one of {DRIVES}")
    n_a = plan.arm.n_motors
    links = tuple(plan.arm.links if links is None else links)
    if gravity_m_s2 and len(links) != plan.arm.n_links:
        raise FlatarmError(f"gravity_m_s2 = {gravity_m_s2!r}: a vertical plane needs the arm's links' masses "
                           "(an arm built from its links)")
    kp = kd = None
    if kind == "servo":
        if servo_gains is None:
            raise FlatarmError("drive = 'servo': the outer loop needs the servo's finite PD gains, servo_gains = "
                               "(kp, kd) (N m/rad, N m s/rad): an ideal servo takes no set-point correction")
        kp, kd = (np.broadcast_to(np.asarray(g, dtype=float), (n_a,)).copy() for g in servo_gains)
        if not (np.all(np.isfinite(kp)) and np.all(kp > 0) and np.all(np.isfinite(kd)) and np.all(kd >= 0)):
            raise FlatarmError(f"servo_gains = {tuple(servo_gains)!r} must be kp > 0 and kd >= 0, one or one per "
                               f"motor ({n_a})")
    elif servo_gains is not None:
        raise FlatarmError(f"servo_gains = {tuple(servo_gains)!r} go with drive = 'servo', not {kind!r}")
    feedforward = drive_torque(plan, g=gravity_m_s2, links=links if gravity_m_s2 else None)
    return Drive(kind, plan, feedforward, kp, kd, links, float(gravity_m_s2))


def linear_drive(arm, drive: Drive) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A`` (2n, 2n), ``B`` (2n, n_motors) and ``G`` (2n, n) of ``e' = A e + B u + G f`` on ``arm`` (linear).

    ``f`` (n,) is a generalised torque on every joint (N m): what an
    estimator's disturbance and spring-error states act through.
    """
    n, n_a = arm.n_links, arm.n_motors
    M_inv = np.linalg.inv(arm.mass_matrix)
    stiffness, damping = arm.stiffness_matrix.copy(), arm.damping_matrix.copy()
    B = np.zeros((2 * n, n_a))
    B[n:] = M_inv[:, :n_a]
    if drive.kind == "servo":
        stiffness[:n_a, :n_a] += np.diag(drive.kp)
        damping[:n_a, :n_a] += np.diag(drive.kd)
        B[n:] = M_inv[:, :n_a] * drive.kp
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-M_inv @ stiffness, -M_inv @ damping]])
    G = np.vstack([np.zeros((n, n)), M_inv])
    return A, B, G


def _accelerations(links, q, dq, tau, g: float) -> np.ndarray:
    """:func:`flatarm.dynamics.gravity.accelerations` of many states at once: (N, n) from ``q, dq, tau`` (N, n).

    The same model and the same solve per state: the mass matrices, velocity
    products and gravity of the batch are those of each state alone, and a
    batched solve is one LAPACK solve per matrix (equal to the single calls
    bit for bit; ``tests/control/test_closed_loop.py`` checks the Jacobians this makes).
    """
    M, S, G = joint_space_model(links, q, g)
    return np.linalg.solve(M, (tau - velocity_torque(S, dq) - G)[..., None])[..., 0]


#: Plan times per batch of :func:`plan_jacobians` (memory: 2 (2n + m + n) states of n x n matrices each).
JACOBIAN_BATCH = 2048


def plan_jacobians(arm, drive: Drive, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A`` (K, 2n, 2n), ``B`` (K, 2n, n_motors), ``G`` (K, 2n, n) of the general chain about the plan at ``times``.

    Central differences of the equations of motion at the planned state, zero
    input and zero force, step :data:`JACOBIAN_STEP` of each variable's scale:
    the perturbed states of a batch of times evaluated at once (each state's
    numbers those of its own evaluation), the drive's torque once per time.
    """
    times = np.atleast_1d(np.asarray(times, dtype=float))
    plan = drive.plan
    x_plan = np.hstack([plan.q(times), plan.q(times, 1)])
    torque_scale = 1.0 if drive.kind == "servo" else float(np.abs(drive.feedforward(times)).max()) or 1.0
    size = 3 * arm.n_links + arm.n_motors
    jac = np.empty((times.size, 2 * arm.n_links, size))
    for lo in range(0, times.size, JACOBIAN_BATCH):
        batch = slice(lo, lo + JACOBIAN_BATCH)
        jac[batch] = _jacobians(arm, drive, times[batch], x_plan[batch], torque_scale)
    sizes = np.cumsum([0, 2 * arm.n_links, arm.n_motors])
    return jac[:, :, :sizes[1]], jac[:, :, sizes[1]:sizes[2]], jac[:, :, sizes[2]:]


def _jacobians(arm, drive: Drive, times, x_plan, torque_scale: float) -> np.ndarray:
    """The difference quotients (K, 2n, 2n + n_motors + n) of :func:`plan_jacobians` at ``times`` (K,), about the
    planned states ``x_plan`` (K, 2n)."""
    n, n_a = arm.n_links, arm.n_motors
    size, K = 3 * n + n_a, len(times)
    point = np.concatenate([x_plan, np.zeros((K, n_a + n))], axis=1)  # (x, u, force): the plan, no input
    scale = np.concatenate([np.maximum(np.abs(x_plan), 1.0), np.full((K, n_a + n), torque_scale)], axis=1)
    each = np.arange(size)
    hi = np.repeat(point[:, None, :], size, axis=1)  # (K, variable, state): each variable moved in turn
    lo = hi.copy()
    hi[:, each, each] += JACOBIAN_STEP * scale
    lo[:, each, each] -= JACOBIAN_STEP * scale
    states = np.stack([hi, lo], axis=1).reshape(K, 2 * size, size)  # per time: every variable up, then down
    q, dq, u, force = np.split(states, np.cumsum([n, n, n_a]), axis=2)
    minus_K, C = -arm.stiffness_matrix, arm.damping_matrix
    tau = np.array([[minus_K @ a - C @ b for a, b in zip(qk, dqk, strict=True)]  # one state's products
                    for qk, dqk in zip(q, dq, strict=True)]) + force
    for k, t in enumerate(times):  # the law element by element, the feed-forward made once per time
        tau[k, :, :n_a] += drive.motor_torque_at(t, q[k], dq[k], u[k], drive.feedforward_at(t))
    shape = (K * 2 * size, n)
    acc = _accelerations(drive.links, q.reshape(shape), dq.reshape(shape), tau.reshape(shape), drive.g)
    rates = np.concatenate([dq.reshape(shape), acc], axis=1).reshape(K, 2, size, 2 * n)
    step = (hi - lo)[:, each, each]  # (K, variable)
    return np.swapaxes((rates[:, 0] - rates[:, 1]) / step[:, :, None], 1, 2)


def hold(A, B, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold of ``x' = A x + B u`` over ``period`` (s): ``A_d``, ``B_d`` (any leading batch shape)."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    N, m = A.shape[-1], B.shape[-1]
    aug = np.zeros((*A.shape[:-2], N + m, N + m))
    aug[..., :N, :N], aug[..., :N, N:] = A, B
    E = linalg.expm(aug * period)
    return E[..., :N, :N], E[..., :N, N:]


def with_delay(A_d, B_d, delay: int) -> tuple[np.ndarray, np.ndarray]:
    """``A_z``, ``B_z`` of the state ``(e, u_{k-d}, ..., u_{k-1})``: ``delay`` held inputs in flight (any batch)."""
    A_d, B_d = np.asarray(A_d, dtype=float), np.asarray(B_d, dtype=float)
    if delay == 0:
        return A_d, B_d
    N, m = B_d.shape[-2:]
    size = N + delay * m
    A_z = np.zeros((*A_d.shape[:-2], size, size))
    A_z[..., :N, :N], A_z[..., :N, N:N + m] = A_d, B_d
    for i in range(delay - 1):  # each input moves one place nearer to being applied
        A_z[..., N + i * m:N + (i + 1) * m, N + (i + 1) * m:N + (i + 2) * m] = np.eye(m)
    B_z = np.zeros((*B_d.shape[:-2], size, m))
    B_z[..., size - m:, :] = np.eye(m)
    return A_z, B_z


def highest_frequency_hz(A) -> float:
    """The highest natural frequency (Hz) of a continuous model ``A`` (any batch): the largest eigenvalue magnitude
    over 2 pi."""
    return float(np.abs(np.linalg.eigvals(np.asarray(A))).max() / (2 * np.pi))


__all__ = [
    "DRIVES",
    "Drive",
    "PlanAtTime",
    "highest_frequency_hz",
    "hold",
    "linear_drive",
    "make_drive",
    "plan_jacobians",
    "with_delay",
]
