"""The feedback gains: a discrete-time LQR on the held, delayed model, weighted by physical tolerances.

The law is ``u_k = -K_k z_k`` on the controller's state
``z = (e, u_{k-d}, ..., u_{k-1})`` (:mod:`flatarm.control.linearised`): the
state's deviation from the plan and the inputs in flight.  ``K_k`` minimises
``sum_k rho^(-2k) (z_k' Q z_k + u_k' R u_k)`` for the nominal model:

- linear time-invariant (the torque or servo drive in a horizontal plane,
  the mass conditions holding): one gain, from the discrete algebraic
  Riccati equation (``scipy.linalg.solve_discrete_are``, :func:`lqr_gain`);
- time-varying along the plan (gravity, or off the mass conditions): the
  backward Riccati recursion (:func:`lqr_gains`) from the steady gain at
  the end pose, where the plan rests.

The factor ``rho = exp(-sigma h)`` (``sigma`` = ``decay_rate_per_s``) is
Anderson and Moore's prescribed degree of stability: the LQR of the scaled
model ``(A / rho, B / rho)`` places every closed-loop eigenvalue of the
nominal model inside the circle of radius ``rho``, so every mode decays at
least as ``exp(-sigma t)``.  Bryson's rule alone (``sigma = 0``) leaves the
slowest mode of the paper arm, the passive link's, which only the spring
moves, decaying at 18/s (at 4/s with equal weights on the links): after a
30 % soft spring the loop then takes 0.56 s to settle to 1 mrad.  At the
torque drive's default 15/s the slowest nominal mode decays at 36/s and the
same arm settles in 0.28 s (``benchmarks/bench_control.py``): the rate is the
tuning that says in physical units what the settle time needs (the defaults
by drive: :data:`flatarm.control.settings.DEFAULT_DECAY_RATES`).

Default weights (Bryson's rule, :func:`bryson_weights`): each weight is the
inverse square of the largest acceptable value of its variable.

- The absolute angle of each link, ``theta_i = q_1 + ... + q_i``, may be off
  by the settle tolerance (1e-3 rad by default): a motor link's error is its
  tip's, and the passive links' absolute angles are what the settle time and
  the swept area see.  The passive links get a tenth of it
  (:data:`PASSIVE_WEIGHT` = 100 in the weight): their error is the one the
  spring alone corrects, and at equal weight the regulator lets it linger
  while it keeps the motors still.
- Each link's absolute speed may be off by the tolerance times
  :data:`VELOCITY_RATE` (30/s: an error of one tolerance corrected in 1/30 s).
- Each motor's feedback torque may reach the headroom its torque limit
  (``[limits] torque_nm``) leaves above the plan's peak (the plan's peak
  itself without a limit); for the servo drive the set-point correction that
  makes that torque through ``kp``.

Saturation is outside the LQR: the command is clipped at the limit
(:mod:`flatarm.control.controller`).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from ..base.errors import FlatarmError

#: Weight of the passive links' absolute angles relative to the motor links' (a tenth of the tolerance).
PASSIVE_WEIGHT = 100.0
#: Speed tolerance per unit of angle tolerance (1/s): an error of one tolerance corrected in 1/30 s.
VELOCITY_RATE = 30.0
#: Smallest feedback torque scale (N m, relative to the plan's peak) when the limit leaves no headroom.
MIN_HEADROOM_FRACTION = 0.05


def torque_headroom(plan, limits_nm, times) -> np.ndarray:
    """The torque (N m) each motor may add to the plan's: its limit less the plan's peak, (n_motors,).

    Without limits the plan's peak itself; never below
    :data:`MIN_HEADROOM_FRACTION` of the plan's peak.
    """
    peak = np.abs(plan.torque(np.asarray(times, dtype=float))).max(axis=0)
    if limits_nm is None:
        return np.maximum(peak, 1e-12)
    return np.maximum(np.asarray(limits_nm, dtype=float) - peak, np.maximum(MIN_HEADROOM_FRACTION * peak, 1e-12))


def bryson_weights(arm, tolerance: float, input_scale) -> tuple[np.ndarray, np.ndarray]:
    """Bryson's weights ``Q`` (2n, 2n) on ``x = (q, dq)`` and ``R`` (n_motors, n_motors) on the input.

    Parameters
    ----------
    arm : Arm
    tolerance : float
        Acceptable error of each motor link's absolute angle (rad); the
        passive links' is ``tolerance / sqrt(PASSIVE_WEIGHT)``.
    input_scale : array_like, shape (n_motors,)
        Acceptable feedback input of each motor (N m, or rad for set-points).
    """
    n, n_a = arm.n_links, arm.n_motors
    T = np.tril(np.ones((n, n)))  # theta = T q
    angle = np.where(np.arange(n) < n_a, 1.0, PASSIVE_WEIGHT) / tolerance ** 2
    Q_theta = T.T @ np.diag(angle) @ T
    Q = linalg.block_diag(Q_theta, Q_theta / VELOCITY_RATE ** 2)
    R = np.diag(1.0 / np.asarray(input_scale, dtype=float) ** 2)
    return Q, R


def padded(Q, size: int) -> np.ndarray:
    """``Q`` on the first states of a state of ``size``, zero on the rest (the inputs in flight)."""
    out = np.zeros((size, size))
    out[: len(Q), : len(Q)] = Q
    return out


def _gain(A, B, P, R) -> np.ndarray:
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def lqr_gain(A, B, Q, R, *, decay_rate: float = 0.0, period: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The steady LQR gain ``K`` (m, N) and Riccati solution ``P`` (N, N) of ``z+ = A z + B u``.

    Every eigenvalue of ``A - B K`` lies within ``exp(-decay_rate * period)``
    (Anderson and Moore's prescribed degree of stability).
    """
    rho = np.exp(-decay_rate * period)
    A_s, B_s = np.asarray(A) / rho, np.asarray(B) / rho
    try:
        P = linalg.solve_discrete_are(A_s, B_s, padded(Q, len(A_s)), R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise FlatarmError(f"no LQR gain for these weights and decay rate {decay_rate:g}/s: {exc}") from None
    return _gain(A_s, B_s, P, R), P


def lqr_gains(A, B, Q, R, *, decay_rate: float = 0.0, period: float = 1.0, terminal=None) -> np.ndarray:
    """Gains ``K_k`` (K, m, N) of the time-varying model ``A_k`` (K, N, N), ``B_k`` (K, N, m).

    The backward Riccati recursion from ``terminal`` (N, N), the Riccati
    solution that holds after the last sample (default the steady one of the
    last model), with the same prescribed decay rate as :func:`lqr_gain`.
    """
    rho = np.exp(-decay_rate * period)
    A_s, B_s = np.asarray(A) / rho, np.asarray(B) / rho
    Q_z = padded(Q, A_s.shape[-1])
    P = lqr_gain(A[-1], B[-1], Q, R, decay_rate=decay_rate, period=period)[1] if terminal is None else terminal
    gains = np.empty(B_s.shape[:1] + B_s.shape[2:] + A_s.shape[-1:])
    for k in range(len(A_s) - 1, -1, -1):  # a recursion: each step needs the next one's P
        K = _gain(A_s[k], B_s[k], P, R)
        closed = A_s[k] - B_s[k] @ K
        P = Q_z + K.T @ R @ K + closed.T @ P @ closed  # Joseph form: symmetric and positive to rounding
        P = 0.5 * (P + P.T)
        gains[k] = K
    return gains


def closed_loop_radius(A, B, K) -> float:
    """Spectral radius of ``A - B K`` (any batch: the largest): below 1 the sampled loop is stable."""
    return float(np.abs(np.linalg.eigvals(np.asarray(A) - np.asarray(B) @ np.asarray(K))).max())


__all__ = ["PASSIVE_WEIGHT", "VELOCITY_RATE", "bryson_weights", "closed_loop_radius", "lqr_gain", "lqr_gains",
           "padded", "torque_headroom"]
