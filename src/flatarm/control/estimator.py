"""What the controller knows: quantised encoder readings, and a Kalman filter that estimates the state from them.

The controller does not see the arm's state.  It reads each joint's encoder
(:class:`Encoders`: ``counts`` per revolution, rounded to the nearest count,
with an optional Gaussian noise before the rounding), and estimates the
deviation from the plan with a time-varying Kalman filter on the discretised
model.  Its state is ``s = (e, f, p)``:

- ``e`` (2n): the deviation of ``(q, dq)`` from the planned state;
- ``f`` (n): an unmodelled generalised torque on each joint (N m), a random
  walk (inertia errors, friction, what the model lacks);
- ``p`` (2m, if ``estimate_spring``): the errors of each passive joint's
  stiffness (N m/rad) and damping (N m s/rad), random walks from a prior of
  :data:`STIFFNESS_PRIOR` and :data:`DAMPING_PRIOR` of the nominal values.
  A stiffness error ``dk`` makes the torque ``-dk q_j - dc dq_j`` on the
  passive joint, known along the plan to first order: the filter learns the
  real spring during the motion, which is what lets the regulator's gains,
  designed for the nominal spring, settle a spring 30 % off.

The estimated spring errors are kept within :func:`spring_bounds` (three
prior deviations, a stiffness above a tenth of the nominal, no negative
damping) after each update.

The contract (what ``observer.csv`` will carry), at sample ``k`` with the
reading ``y_k`` (n,) and the input ``u_k`` applied during ``[t_k, t_k+1)``::

    s_k|k   = s_k|k-1 + L_k (y_k - q_plan(t_k) - H s_k|k-1)        (update; H = [I_n 0 ...])
    s_k+1|k = F_k s_k|k + Gamma_k u_k - P_k (e_q,p * dk + e_dq,p * dc)    (prediction)

with ``F_k`` the held model of :mod:`flatarm.control.linearised` extended by
the disturbance (``G_d``) and the spring errors along the plan
(``-P_k diag(q_plan,p(t_k))``, ``-P_k diag(dq_plan,p(t_k))``), ``P_k`` the
held passive-torque columns of ``G_d``, and the last term the spring errors
acting on the estimated deviation itself (``*``: element by element).  The
gains ``L_k`` come from the forward Riccati recursion of ``F_k`` from the
known start at rest, until they stop changing; the readings' noise is
``q^2/12 + noise_rad^2`` per joint (``q = 2 pi / counts``: the rounding's
variance).  ``s_0|-1 = 0``: the arm starts at rest on the plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Process noise: a white generalised torque on each joint (N m sqrt(s)); per sample its std is this / sqrt(h).
PROCESS_NOISE = 3.2e-8
#: How fast the unmodelled torque on a motor's joint may wander (N m / sqrt(s)); per sample its step is this *
#: sqrt(h): 1e-6 N m at 1 kHz (the motors' friction, inertia errors and torque ripple change quickly).
MOTOR_DISTURBANCE_DRIFT = 3.2e-5
#: The same on a passive joint (N m / sqrt(s)): 1e-8 N m a sample at 1 kHz; the spring's own errors are ``p``.
PASSIVE_DISTURBANCE_DRIFT = 3.2e-7
#: Prior standard deviation of each passive joint's stiffness error, relative to the nominal stiffness.
STIFFNESS_PRIOR = 0.3
#: Prior standard deviation of each passive joint's damping error, relative to the nominal damping.
DAMPING_PRIOR = 1.0
#: How fast the spring's errors may wander, relative to their priors (1 / sqrt(s)).
PARAMETER_DRIFT = 4e-4
#: How many prior deviations the spring errors may reach (:func:`spring_bounds`).
SPRING_BOUND = 3.0
#: The time-varying gains stop once the Riccati solution changes by less than this relative amount in a sample.
CONVERGED_RTOL = 1e-8


class Encoders:
    """Quantised encoders on every joint: ``read(q)`` rounds ``q + noise`` to the nearest count.

    Parameters
    ----------
    counts : array_like, shape (n,)
        Counts per revolution of each joint.
    noise_rad : float
        Standard deviation of the Gaussian noise added before rounding (rad).
    seed : int
        Seed of the noise.
    """

    def __init__(self, counts, noise_rad: float = 0.0, seed: int = 0):
        self.step = 2 * np.pi / np.asarray(counts, dtype=float)  # (n,) rad per count
        self.noise_rad = float(noise_rad)
        self._rng = np.random.default_rng(seed)

    @property
    def variance(self) -> np.ndarray:
        """Variance of each reading's error, (n,) (rad^2): the rounding's ``q^2/12`` plus the noise's."""
        return self.step ** 2 / 12.0 + self.noise_rad ** 2

    def read(self, q) -> np.ndarray:
        """The readings (n,) of joint angles ``q`` (n,) (rad)."""
        q = np.asarray(q, dtype=float)
        if self.noise_rad:
            q = q + self.noise_rad * self._rng.standard_normal(q.shape)
        return np.rint(q / self.step) * self.step  # np.round's arithmetic at 0 decimals, a third of its cost


@dataclass(frozen=True, eq=False)  # holds arrays
class EstimatorModel:
    """The filter's matrices along the plan: entry ``min(k, len - 1)`` at sample ``k`` (the last holds after).

    Attributes
    ----------
    F : ndarray, shape (K, S, S)
        Prediction matrices.
    Gamma : ndarray, shape (K, S, m)
        Input matrices (m inputs).
    passive : ndarray, shape (K, 2n, n_p)
        Held passive-joint torque columns ``P_k`` (the bilinear term).
    L : ndarray, shape (K_L, S, n)
        Kalman gains.
    n, n_p : int
        Joints and passive joints; ``spring``: whether ``p`` is in the state.
    bounds : ndarray, shape (2, 2 n_p), optional
        Lowest and highest spring errors ``p`` may take (:func:`spring_bounds`).
    """

    F: np.ndarray
    Gamma: np.ndarray
    passive: np.ndarray
    L: np.ndarray
    n: int
    n_p: int
    spring: bool
    bounds: np.ndarray | None = None

    @property
    def size(self) -> int:
        """Length S of the filter's state."""
        return self.F.shape[-1]


def filter_matrices(A_d, B_d, G_d, plan_state, n_p: int, spring: bool) -> tuple[np.ndarray, ...]:
    """``F`` (K, S, S), ``Gamma`` (K, S, m) and ``P`` (K, 2n, n_p) from the held model (each (K, ...)) along the plan.

    ``plan_state`` (K, 2n) is the planned ``(q, dq)`` at each model's sample.
    """
    K, N = A_d.shape[0], A_d.shape[-1]
    n = N // 2
    S = N + n + (2 * n_p if spring else 0)
    F = np.zeros((K, S, S))
    F[:, :N, :N], F[:, :N, N:N + n] = A_d, G_d
    F[:, N:, N:] = np.eye(S - N)
    passive = G_d[:, :, n - n_p:]
    if spring:  # -P diag(q_plan,p) dk - P diag(dq_plan,p) dc
        F[:, :N, N + n:N + n + n_p] = -passive * plan_state[:, None, n - n_p:n]
        F[:, :N, N + n + n_p:] = -passive * plan_state[:, None, N - n_p:]
    Gamma = np.zeros((K, S, B_d.shape[-1]))
    Gamma[:, :N] = B_d
    return F, Gamma, passive


def noise_covariances(G_d, arm, encoders: Encoders, period: float, spring: bool):
    """Process ``W`` (S, S), reading ``R`` (n, n) and start ``P_0`` (S, S) covariances (from the rest model's G_d)."""
    n, n_p = arm.n_links, arm.n_passive
    N = 2 * n
    S = N + n + (2 * n_p if spring else 0)
    W = np.zeros((S, S))
    W[:N, :N] = G_d @ G_d.T * (PROCESS_NOISE ** 2 / period)
    drift = np.where(np.arange(n) < n - n_p, MOTOR_DISTURBANCE_DRIFT, PASSIVE_DISTURBANCE_DRIFT)
    W[N:N + n, N:N + n] = np.diag(drift ** 2 * period)
    P0 = np.zeros((S, S))
    P0[:n, :n] = np.diag(encoders.variance)  # the start pose, known to the readings' resolution
    P0[N:N + n, N:N + n] = W[N:N + n, N:N + n]
    if spring:
        prior = np.r_[STIFFNESS_PRIOR * np.asarray(arm.stiffness), DAMPING_PRIOR * np.asarray(arm.damping)]
        prior = np.maximum(prior, 1e-300)
        P0[N + n:, N + n:] = np.diag(prior ** 2)
        W[N + n:, N + n:] = np.diag((PARAMETER_DRIFT * prior) ** 2 * period)
    return W, np.diag(encoders.variance), P0


def spring_bounds(arm) -> np.ndarray:
    """Lowest and highest stiffness and damping errors ``p`` (2, 2 n_p) the filter keeps (N m/rad, N m s/rad).

    :data:`SPRING_BOUND` prior deviations either way, the stiffness kept
    above a tenth of the nominal and the damping at or above zero: a
    projection onto springs that exist (unmodelled stiction, which the
    filter would read as a spring change, then cannot drive it away).
    """
    k, c = np.asarray(arm.stiffness, dtype=float), np.asarray(arm.damping, dtype=float)
    reach = SPRING_BOUND * np.r_[STIFFNESS_PRIOR * k, DAMPING_PRIOR * c]
    low = np.maximum(-reach, np.r_[-0.9 * k, -c])
    return np.vstack([low, reach])


def kalman_gains(F, W, R, P0, *, min_samples: int, max_samples: int) -> np.ndarray:
    """Gains ``L_k`` (K_L, S, n) of the forward Riccati recursion of ``F_k`` (``F[min(k, len - 1)]``).

    Runs at least ``min_samples`` (the plan's) and stops once the gain has
    converged (:data:`CONVERGED_RTOL`) or at ``max_samples``.
    """
    n = R.shape[0]
    S = F.shape[-1]
    H = np.zeros((n, S))
    H[:, :n] = np.eye(n)
    P, gains = np.array(P0, dtype=float), []
    for k in range(max_samples):  # a recursion: each step needs the last one's covariance
        L = np.linalg.solve(H @ P @ H.T + R, H @ P).T
        if k >= min_samples and gains and np.abs(L - gains[-1]).max() <= CONVERGED_RTOL * np.abs(L).max():
            break
        gains.append(L)
        J = np.eye(S) - L @ H
        P = J @ P @ J.T + L @ R @ L.T  # Joseph form: symmetric positive to rounding
        Fk = F[min(k, len(F) - 1)]
        P = Fk @ P @ Fk.T + W
        P = 0.5 * (P + P.T)
    return np.array(gains)


class Estimator:
    """The filter run sample by sample: :meth:`update` with a reading, then :meth:`predict` with the input applied."""

    def __init__(self, model: EstimatorModel):
        self.model = model
        self.s = np.zeros(model.size)  # s_0|-1: at rest on the plan
        self._last_L, self._last_F = len(model.L) - 1, len(model.F) - 1

    def update(self, k: int, deviation) -> np.ndarray:
        """``s_k|k`` (S,) from the reading's deviation from the planned angles ``y_k - q_plan(t_k)`` (n,)."""
        m = self.model
        L = m.L[min(k, self._last_L)]
        self.s = self.s + L @ (np.asarray(deviation) - self.s[: m.n])
        if m.bounds is not None:  # projected onto springs that exist: what stiction makes of p stays bounded
            self.s[3 * m.n:] = np.minimum(np.maximum(self.s[3 * m.n:], m.bounds[0]), m.bounds[1])  # np.clip
        return self.s

    def predict(self, k: int, u, offset=None) -> np.ndarray:
        """``s_k+1|k`` (S,) from ``s_k|k`` and the input ``u`` (m,) applied during ``[t_k, t_k+1)``.

        ``offset`` (2n,): a known drift of the deviation over the sample (a held feed-forward's).
        """
        m = self.model
        i = min(k, self._last_F)
        s = m.F[i] @ self.s + m.Gamma[i] @ np.asarray(u)
        if offset is not None:
            s[: 2 * m.n] += offset
        if m.spring:  # the spring errors acting on the estimated deviation itself
            n, n_p, N = m.n, m.n_p, 2 * m.n
            dk, dc = self.s[N + n:N + n + n_p], self.s[N + n + n_p:]
            s[:N] -= m.passive[i] @ (self.s[n - n_p:n] * dk + self.s[N - n_p:N] * dc)
        self.s = s
        return s


__all__ = [
    "DAMPING_PRIOR",
    "STIFFNESS_PRIOR",
    "Encoders",
    "Estimator",
    "EstimatorModel",
    "filter_matrices",
    "kalman_gains",
    "noise_covariances",
    "spring_bounds",
]
