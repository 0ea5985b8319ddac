"""The real arm between the controller's samples: exact where it is linear, integrated where it is not.

The arm that moves may differ from the controller's model: other springs,
dampers or inertias (``arm``), other links' masses (``links``: off the mass
conditions), nonlinear joint torques (stiffening, stops, Coulomb friction),
gravity.  Its motors apply what the drive makes of the held input ``u_k``:
the torque drive ``tau_ff(t) + u_k`` (or ``tau_ff(t_k) + u_k`` held), the
servo drive its PD law on the corrected set-points; the torque saturates at
the limit.

- **Exact** (:class:`ExactSegments`): a linear arm (horizontal plane, mass
  conditions, no nonlinear torque) whose motors never reach their limit.
  By superposition ``x(t) = x_c(t) + z(t)``: ``x_c`` the open-loop motion of
  the real arm under the continuous part of the drive (the closed form
  :class:`flatarm.dynamics.simulation.ClosedFormMotion`, or the PD servo's
  :class:`flatarm.dynamics.servo.PDServoMotion`), and ``z`` the response to
  the held inputs, ``z(t_k + s) = exp(M s) (z_k, u_k)`` with ``M`` the
  augmented matrix: exact between samples too.
- **Integrated** (:class:`OdeSegments`): ``solve_ivp`` from sample to sample,
  every segment's dense output kept.  Coulomb friction without a smoothing
  is the exact stick-slip integration of :mod:`flatarm.dynamics.stick_slip`
  in each segment (it needs a constant mass matrix: a vertical plane's
  friction must be given a ``smoothing_rad_s``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, linalg

from ..base.errors import FlatarmError
from ..dynamics.closed_form import ClosedFormMotion
from ..dynamics.gravity import accelerations
from ..dynamics.joint_torques import exact_friction, joint_torque
from ..dynamics.servo import PDServoMotion
from ..dynamics.stick_slip import StickSlipSolution
from ..model.arm import unbalanced_links
from .linearised import linear_drive

#: Largest ``|M s|`` (1-norm) the Taylor series of :func:`propagate` sums before it squares (terms below 1e-17).
TAYLOR_NORM = 0.5
#: Times per batch of :func:`propagate` (memory: D^2 floats each).
BATCH = 16384


def propagate(M, s, w) -> np.ndarray:
    """``exp(M s_i) w_i`` for each row: ``M`` (D, D), ``s`` (N,) (s), ``w`` (N, D).

    The matrix exponentials by scaling and squaring, batched over the times:
    a Taylor series of ``M s / 2^j`` (``|M s| / 2^j <= TAYLOR_NORM``, summed
    until its terms fall below 1e-17 of the first), squared ``j`` times.
    """
    s, w = np.asarray(s, dtype=float), np.asarray(w, dtype=float)
    out = np.empty_like(w)
    norm = float(np.abs(M).sum(axis=0).max())
    for lo in range(0, s.size, BATCH):
        si, wi = s[lo:lo + BATCH], w[lo:lo + BATCH]
        reach = norm * (float(si.max()) if si.size else 0.0)
        squarings = max(0, math.ceil(math.log2(reach / TAYLOR_NORM))) if reach > TAYLOR_NORM else 0
        X = M[None] * (si / 2 ** squarings)[:, None, None]
        terms, size, small = 1, 1.0, reach / 2 ** squarings
        while size > 1e-17 and terms < 60:
            terms += 1
            size *= small / terms
        E, eye = np.broadcast_to(np.eye(len(M)), X.shape).copy(), np.eye(len(M))
        for j in range(terms, 0, -1):  # Horner: I + X/1 (I + X/2 (I + ...)), in place: the same operations
            E = X @ E
            E /= j
            E += eye
        for _ in range(squarings):
            E = E @ E
        out[lo:lo + BATCH] = np.einsum("nij,nj->ni", E, wi)
    return out


class ExactSegments:
    """The linear arm sampled exactly: ``x(t) = x_c(t) + exp(M (t - t_k)) (z_k, u_k)``.

    Parameters
    ----------
    plan : Plan
    drive : Drive
        The drive (:func:`flatarm.control.linearised.make_drive`).
    arm : Arm
        The arm that moves.
    held : bool
        The feed-forward is held with the input (then ``x_c`` is the rest at the start).
    period : float
        Sampling period (s).
    t_end : float
        End of the span (s).
    samples : int
        Samples of the run.
    """

    def __init__(self, plan, drive, arm, *, held: bool, period: float, t_end: float, samples: int):
        n, n_a = arm.n_links, arm.n_motors
        A, B, _ = linear_drive(arm, drive)
        self.M = np.zeros((2 * n + n_a, 2 * n + n_a))
        self.M[: 2 * n, : 2 * n], self.M[: 2 * n, 2 * n:] = A, B
        self.period, self.held, self.n = period, held, n
        x0 = np.concatenate([np.asarray(plan.q_start, dtype=float), np.zeros(n)])
        if held:
            self.continuous = None
            self.z = [x0]
        else:
            self.continuous = ClosedFormMotion(plan, arm=arm) if drive.kind == "torque" else \
                PDServoMotion(plan, kp=drive.kp, kd=drive.kd, arm=arm,
                              t_after=max(t_end, samples * period) - plan.tf)  # to the last sample's end
            self.z = [np.zeros(2 * n)]
        self.u: list[np.ndarray] = []
        self._step = linalg.expm(self.M * period)  # one sample of the held input
        self._step_x = self._step[: 2 * n]  # its rows of the state
        self._at_samples = self._continuous(np.arange(samples + 1) * period)  # one vectorised evaluation

    def _continuous(self, t) -> np.ndarray:
        if self.continuous is None:
            return np.zeros((np.size(t), 2 * self.n))
        return np.hstack(self.continuous.state(t))

    def at_sample(self, k: int) -> np.ndarray:
        """The state (2n,) at ``t_k`` (the segments up to k made)."""
        return self._at_samples[k] + self.z[k]

    def advance(self, k: int, u) -> None:
        """Hold ``u`` (the drive's whole held input) over ``[t_k, t_k+1)``."""
        self.u.append(np.asarray(u, dtype=float))
        self.z.append(self._step_x @ np.concatenate([self.z[k], self.u[k]]))

    def __call__(self, t, k) -> np.ndarray:
        """States (N, 2n) at times ``t`` (N,) in the segments ``k`` (N,) (``t_k <= t <= t_k+1``)."""
        if len(self.u) != getattr(self, "_stacked", (None,))[0]:  # stacked once the run is over
            self._stacked = (len(self.u), np.array(self.z), np.array(self.u))
        z, u = self._stacked[1][k], self._stacked[2][k]
        held = propagate(self.M, t - k * self.period, np.hstack([z, u]))[:, : 2 * self.n]
        return self._continuous(t) + held


class OdeSegments:
    """The arm integrated from sample to sample (``solve_ivp``, dense), any model flatarm has.

    Parameters
    ----------
    plan : Plan
    drive : Drive
    arm : Arm
        The arm that moves (its springs, dampers and, with constant mass matrix, inertias).
    links : sequence of LinkMass, optional
        Its links, when the general chain is needed (gravity, off the mass conditions).
    g : float
        Gravity (m/s^2).
    joint_torques : dict, optional
        Named nonlinear joint torques (:data:`flatarm.dynamics.joint_torques.JOINT_TORQUES`).
    limits : ndarray, shape (n_motors,), optional
        Torque limits (N m): the drive's torque is clipped there.
    held : bool
        The feed-forward is held at each sample.
    period : float
    rtol, atol : float
    """

    def __init__(self, plan, drive, arm, *, links=None, g: float = 0.0, joint_torques=None, limits=None,
                 held: bool = False, period: float, rtol: float = 1e-10, atol: float = 1e-12):
        self.plan, self.drive, self.arm, self.period, self.held = plan, drive, arm, period, held
        self.links, self.g, self.limits = tuple(links or ()), float(g), limits
        self.general = bool(self.g) or bool(self.links and unbalanced_links(self.links))
        smooth, self.friction_nm = exact_friction(dict(joint_torques or {}))
        self.extra = joint_torque(arm, smooth)
        if self.friction_nm and self.general:
            raise FlatarmError("coulomb friction is simulated exactly (stick-slip) for a constant mass matrix only: "
                               "in a vertical plane or off the mass conditions give it a smoothing_rad_s")
        self.M_inv = np.linalg.inv(arm.mass_matrix)
        self._minus_K, self._C = -arm.stiffness_matrix, arm.damping_matrix  # made once, not at every evaluation
        self._minus_limits = None if limits is None else -limits
        self.options = {"rtol": rtol, "atol": atol}
        self.x = [np.concatenate([np.asarray(plan.q_start, dtype=float), np.zeros(arm.n_links)])]
        self.segments: list = []
        self.u: list[np.ndarray] = []

    def motor_torque(self, t, q, dq, u) -> np.ndarray:
        """The motors' torques (N, n_motors) at times ``t`` (N,), states (N, n) and held inputs (N, n_motors)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.held:  # tau_ff(t_k) + u_k
            k = np.minimum(np.floor(t / self.period + 1e-9), len(self.u) - 1).astype(int)
            tau = self.drive.feedforward(k * self.period) + u
        else:
            tau = self.drive.motor_torque(t, q, dq, u)
        return tau if self.limits is None else np.clip(tau, -self.limits, self.limits)

    def _motor_torque_at(self, t: float, q, dq, u) -> np.ndarray:
        """:meth:`motor_torque` at one time, state (n,) and input (n_motors,), bit for bit (the drive's
        :meth:`~flatarm.control.linearised.Drive.motor_torque_at`): what the integrator asks at every stage."""
        if self.held:
            return self.motor_torque([t], q[None, :], dq[None, :], u[None, :])[0]
        tau = self.drive.motor_torque_at(t, q, dq, u)
        return tau if self.limits is None else np.minimum(np.maximum(tau, self._minus_limits), self.limits)  # clip

    def _force(self, u, t0: float):
        """``f(t, q, dq) -> (n,)``: every generalised force but friction, the input ``u`` held from ``t0`` (s)."""
        n_a, minus_K, C = self.arm.n_motors, self._minus_K, self._C
        motor = None
        if not self.held and self.drive.kind == "torque" and self.drive.at_rest(t0):
            motor = self._motor_torque_at(t0, None, None, u)  # the plan rests: the same torque at every later time

        def force(t, q, dq):
            out = minus_K @ q - C @ dq
            out[:n_a] += self._motor_torque_at(t, q, dq, u) if motor is None else motor
            return out if self.extra is None else out + np.asarray(self.extra(t, q, dq), dtype=float)

        return force

    def at_sample(self, k: int) -> np.ndarray:
        """The state (2n,) at ``t_k``."""
        return self.x[k]

    def advance(self, k: int, u) -> None:
        """Integrate ``[t_k, t_k+1]`` under the held input ``u``."""
        self.u.append(np.asarray(u, dtype=float))
        t0, n = k * self.period, self.arm.n_links
        force = self._force(self.u[-1], t0)
        if self.friction_nm:
            friction = np.where(np.arange(n) >= self.arm.n_motors, self.friction_nm, 0.0)
            shifted = lambda s, q, dq: force(t0 + s, q, dq)
            piece = StickSlipSolution(self.arm, (shifted, shifted), self.x[k], self.period, self.period,
                                      friction=friction, **self.options)
            self.segments.append(lambda t, piece=piece, t0=t0: piece(np.clip(t - t0, 0.0, self.period)).T)
            self.x.append(piece.x_split)
            return

        def rhs(t, x):
            q, dq = x[:n], x[n:]
            f = force(t, q, dq)
            acc = accelerations(self.links, q, dq, f, self.g) if self.general else self.M_inv @ f
            return np.concatenate([dq, acc])

        sol = integrate.solve_ivp(rhs, (t0, t0 + self.period), self.x[k], method="DOP853", dense_output=True,
                                  **self.options)
        if not sol.success:
            raise FlatarmError(f"the closed-loop motion failed between {t0:g} and {t0 + self.period:g} s: "
                               f"{sol.message}")
        self.segments.append(sol.sol)
        self.x.append(sol.y[:, -1])

    def __call__(self, t, k) -> np.ndarray:
        """States (N, 2n) at times ``t`` (N,) in the segments ``k`` (N,)."""
        out = np.empty((t.size, 2 * self.arm.n_links))
        for i in np.unique(k):  # one call per segment, not per time
            mask = k == i
            out[mask] = self.segments[i](t[mask]).T
        return out


__all__ = ["ExactSegments", "OdeSegments", "propagate"]
