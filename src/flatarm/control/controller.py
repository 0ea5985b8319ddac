"""The controller: the plan's feed-forward plus LQR feedback on the estimated state, saturated, delayed.

The law, at each sample ``t_k = k h`` (``h = 1 / rate_hz``)::

    tau(t) = tau_ff(t) + u_{k-d}        for t in [t_k, t_k+1)        (torque drive)
    u_k    = sat(-K_k z_k)
    z_k    = (s_e(t_k), u_{k-d}, ..., u_{k-1})

``s_e`` is the estimate of the deviation from the plan ``x - x_plan`` from
the readings up to ``t_k`` (:mod:`flatarm.control.estimator`), ``K_k`` the
LQR gain (:mod:`flatarm.control.gains`), ``d`` the computation delay in
samples: the correction applied at ``t_k`` was computed from the readings at
``t_{k-d}``, ``tau(t_k) = tau_ff(t_k) - K (x_hat(t_{k-d}) - x_plan(t_{k-d}))``
with ``K`` acting also on the corrections still in flight then.  ``sat``
clips ``tau_ff(t_{k+d}) + u_k`` at ``[limits] torque_nm``, so what is in
flight is what the motors will apply.  ``tau_ff`` is the plan's torque
(:meth:`flatarm.planning.plans.Plan.torque`; gravity's compensation added
in a vertical plane), played continuously by the drive or, with
``feedforward = 'held'``, held at ``tau_ff(t_k)`` too.

On the servo drive the same controller is an outer loop: ``u`` corrects the
motors' position set-points (rad) of their PD loops, from every joint's
encoder (the passive joint's included); the drive's torque saturates at the
limit inside the servo.
"""

from __future__ import annotations

import copy
import hashlib
import math
from collections import OrderedDict

import numpy as np

from ..base.errors import FlatarmError
from ..model.limits import Limits
from .estimator import (
    Encoders,
    Estimator,
    EstimatorModel,
    filter_matrices,
    kalman_gains,
    noise_covariances,
    spring_bounds,
)
from .gains import bryson_weights, lqr_gain, lqr_gains, torque_headroom
from .linearised import highest_frequency_hz, hold, linear_drive, make_drive, plan_jacobians, with_delay
from .settings import ControlSettings, ControlSettingsError

#: The Kalman gains run at most this long past tf (s) before the last is held (they converge well before).
MAX_GAIN_SETTLE_S = 10.0
#: Where in a sample (fractions of the period) the continuous feed-forward is probed for the saturation: the
#: correction is clipped so that the torque stays within the limit at every probe (between probes a smooth
#: feed-forward's extremum rises above them by ff'' (h/16)^2 / 2, 2e-7 N m on the paper arm at 1 kHz).
SATURATION_PROBES = np.linspace(0.0, 1.0, 9)


#: Kalman gains kept by their inputs (the filter's model, noises and the plan's length; not the limits nor the
#: regulator's weights): controllers of one plan under other limits or weights, which studies build one after the
#: other, share them instead of running the recursion again (50-200 ms each).  At most this many, the least
#: recently used dropped first, and at most this many bytes in all (the paper arm's are 0.4-1.3 MB each).
KALMAN_CACHE_SIZE, KALMAN_CACHE_BYTES = 16, 64 * 2**20
_KALMAN_CACHE: OrderedDict = OrderedDict()


def _kalman_gains_kept(F, W, R, P0, *, min_samples: int, max_samples: int) -> np.ndarray:
    """:func:`flatarm.control.estimator.kalman_gains` (read-only), computed once for the same inputs, bit for bit.

    The key is a digest of every input's shape and bytes: equal inputs are
    the same recursion, so the array kept is the one it would compute.
    """
    digest = hashlib.blake2b(repr((min_samples, max_samples)).encode(), digest_size=32)
    for x in (F, W, R, P0):
        x = np.ascontiguousarray(x, dtype=float)
        digest.update(repr(x.shape).encode())
        digest.update(x.tobytes())
    key = digest.digest()
    if key in _KALMAN_CACHE:
        _KALMAN_CACHE.move_to_end(key)
        return _KALMAN_CACHE[key]
    gains = kalman_gains(F, W, R, P0, min_samples=min_samples, max_samples=max_samples)
    gains.flags.writeable = False
    _KALMAN_CACHE[key] = gains
    while len(_KALMAN_CACHE) > KALMAN_CACHE_SIZE or sum(g.nbytes for g in _KALMAN_CACHE.values()) > KALMAN_CACHE_BYTES:
        _KALMAN_CACHE.popitem(last=False)  # (a single array over the budget is not kept either)
    return gains


def torque_limits(limits, n_motors: int) -> np.ndarray | None:
    """Each motor's torque limit (n_motors,) (N m) from a :class:`Limits`, a number or a sequence; or None."""
    if limits is None:
        return None
    value = limits.torque_nm if isinstance(limits, Limits) else limits
    if value is None:
        return None
    try:
        out = np.broadcast_to(np.asarray(value, dtype=float), (n_motors,)).copy()
    except ValueError:
        out = None
    if out is None or not np.all(np.isfinite(out)) or not np.all(out > 0):
        raise FlatarmError(f"limits.torque_nm = {value!r} must be one positive torque or one per motor ({n_motors})")
    return out


class Controller:
    """The sampled-data tracking controller of a plan: gains, estimator and feed-forward.

    Parameters
    ----------
    plan : Plan
        The plan it tracks, on the nominal arm (the controller's model).
    settings : ControlSettings, optional
        Rate, delay, encoders, noise, tolerance and weights (default: the defaults).
    drive : {'torque', 'servo'}
        The motors take torques, or position set-points of PD loops with ``servo_gains``.
    servo_gains : (kp, kd), optional
        The servo drive's PD gains (N m/rad, N m s/rad; one or one per motor).
    gravity_m_s2 : float
        Above 0 the arm is in a vertical plane (its links' masses needed).
    limits : Limits or float or sequence, optional
        Torque limits of the motors (``torque_nm``, N m): the commands saturate there.

    Attributes
    ----------
    period : float
        The sampling period h (s).
    motion_samples : int
        Samples before tf; models, gains at index ``min(k, motion_samples)``.
    gains : ndarray, shape (K, m, 2n + d m)
        ``K_k`` on ``z_k``; one (K = 1) when the model is time-invariant.
    estimator_model : EstimatorModel
    time_varying : bool
    """

    def __init__(self, plan, settings: ControlSettings | None = None, *, drive: str = "torque", servo_gains=None,
                 gravity_m_s2: float = 0.0, limits=None, links=None):
        self.plan, self.arm = plan, plan.arm
        self.settings = settings = ControlSettings() if settings is None else settings
        if not isinstance(settings, ControlSettings):
            raise FlatarmError(f"settings = {settings!r} must be a ControlSettings")
        self.drive = make_drive(plan, drive, servo_gains=servo_gains, gravity_m_s2=gravity_m_s2, links=links)
        self.time_varying = not self.drive.linear
        if settings.feedforward == "held" and (drive != "torque" or self.time_varying):
            raise ControlSettingsError("control.feedforward = 'held' is modelled for the torque drive of a linear arm "
                                       "(horizontal plane, mass conditions); use 'continuous'")
        self.limits = torque_limits(limits, self.arm.n_motors)
        self.period = h = settings.period_s
        self.motion_samples = max(1, math.ceil(plan.tf / h - 1e-9))
        model_times = np.r_[np.arange(self.motion_samples) * h, plan.tf]  # the last: the plan at rest
        self._model(model_times)
        self.encoders = Encoders(settings.counts(self.arm.n_links), settings.noise_rad, settings.seed)
        self._gains(model_times)
        self._estimator(model_times)

    def _model(self, times) -> None:
        """The held model ``A_d, B_d, G_d`` (K, ...) along the plan (K = 1 when time-invariant)."""
        if self.time_varying:
            A, B, G = plan_jacobians(self.arm, self.drive, times)
        else:
            A, B, G = (x[None] for x in linear_drive(self.arm, self.drive))
        self.settings.check(self.arm.n_links, self.arm.n_motors, highest_frequency_hz(A[-1]))
        self.A_d, self.B_d = hold(A, B, self.period)
        self.G_d = hold(A, G, self.period)[1]

    def _gains(self, times) -> None:
        settings = self.settings
        if settings.weights is not None:
            Q, R = settings.weights
        else:
            scale = torque_headroom(self.plan, self.limits, np.linspace(0.0, self.plan.tf, 2001))
            if self.drive.kind == "servo":
                scale = scale / self.drive.kp  # the set-point correction that makes that torque
            Q, R = bryson_weights(self.arm, settings.settle_tolerance_rad, scale)
        self.weights = (Q, R)
        A_z, B_z = with_delay(self.A_d, self.B_d, settings.delay_samples)
        options = dict(decay_rate=settings.decay_rate(self.drive.kind), period=self.period)
        K, P = lqr_gain(A_z[-1], B_z[-1], Q, R, **options)
        self.gains = lqr_gains(A_z, B_z, Q, R, terminal=P, **options) if self.time_varying else K[None]
        self.gains.flags.writeable = False

    def _estimator(self, times) -> None:
        spring = self.settings.estimate_spring
        plan_state = np.hstack([self.plan.q(times), self.plan.q(times, 1)])
        K = len(times) if (spring or self.time_varying) else 1
        A_d, B_d, G_d = (np.broadcast_to(x, (K, *x.shape[1:])) for x in (self.A_d, self.B_d, self.G_d))
        F, Gamma, passive = filter_matrices(A_d, B_d, G_d, plan_state[-K:] if K == 1 else plan_state,
                                            self.arm.n_passive, spring)
        W, R, P0 = noise_covariances(self.G_d[-1], self.arm, self.encoders, self.period, spring)
        most = self.motion_samples + int(MAX_GAIN_SETTLE_S / self.period)
        L = _kalman_gains_kept(F, W, R, P0, min_samples=self.motion_samples + 1, max_samples=most)
        self.estimator_model = EstimatorModel(F, Gamma, passive, L, self.arm.n_links, self.arm.n_passive, spring,
                                              spring_bounds(self.arm) if spring else None)

    @property
    def state_size(self) -> int:
        """Length of the regulator's state ``z``: 2n + d m."""
        return self.gains.shape[-1]

    def gain(self, k: int) -> np.ndarray:
        """``K_k`` (m, 2n + d m) at sample k."""
        return self.gains[min(k, len(self.gains) - 1)]

    def with_gains(self, gains) -> Controller:
        """A copy with other gains ``(m, 2n + d m)`` or ``(K, m, 2n + d m)`` (zero gains: the open loop)."""
        gains = np.array(gains, dtype=float)
        gains = gains[None] if gains.ndim == 2 else gains
        if gains.ndim != 3 or gains.shape[1:] != self.gains.shape[1:] or not np.all(np.isfinite(gains)):
            raise FlatarmError(f"gains of shape {gains.shape} must be finite, ({self.gains.shape[1]}, "
                               f"{self.gains.shape[2]}) or (K, {self.gains.shape[1]}, {self.gains.shape[2]})")
        other = copy.copy(self)
        other.gains = gains
        other.gains.flags.writeable = False
        return other

    def feedforward(self, t) -> np.ndarray:
        """The feed-forward torque (N, m) at times ``t`` (N,): the plan's (gravity's compensation included)."""
        return self.drive.feedforward(np.atleast_1d(np.asarray(t, dtype=float)))

    def start(self, samples: int) -> ControlLoop:
        """A fresh run of the controller over ``samples`` samples (its estimator and encoders from the start)."""
        return ControlLoop(self, samples)


class ControlLoop:
    """One run of a :class:`Controller`: :meth:`step` reads the encoders at ``t_k`` and returns the input of
    ``[t_k, t_k+1)``.  Keeps what it computed (``inputs``, ``estimates``)."""

    def __init__(self, controller: Controller, samples: int):
        self.c = c = controller
        self.t = np.arange(samples) * c.period
        plan = c.plan
        self.q_plan = plan.q(self.t)
        self.x_plan = np.hstack([self.q_plan, plan.q(self.t, 1)])
        # the torque drive's command is saturated against the feed-forward over the sample it is applied in
        self.ff = c.feedforward(np.r_[self.t, samples * c.period])
        self.ff_low = self.ff_high = self.ff
        if c.drive.kind == "torque" and c.settings.feedforward == "continuous":
            probes = (np.r_[self.t, samples * c.period][:, None] + c.period * SATURATION_PROBES).reshape(-1)
            ff = c.feedforward(probes).reshape(samples + 1, len(SATURATION_PROBES), -1)
            self.ff_low, self.ff_high = ff.min(axis=1), ff.max(axis=1)
        self.offset = None
        if c.settings.feedforward == "held":  # the held plan leaves the plan by this in a sample (nominal model)
            x_next = np.hstack([plan.q(self.t + c.period), plan.q(self.t + c.period, 1)])
            self.offset = self.x_plan @ c.A_d[0].T + self.ff[:-1] @ c.B_d[0].T - x_next
        self.estimator = Estimator(c.estimator_model)
        self.encoders = Encoders(c.settings.counts(c.arm.n_links), c.settings.noise_rad, c.settings.seed)
        d, m = c.settings.delay_samples, c.arm.n_motors
        self._delay, self._in_flight = d, [np.zeros(m) for _ in range(d)]  # oldest first: the next one applied
        # made once for the run, each entry as the step made it: the negated gains and the torque drive's bounds
        self._minus_gains, self._last_gain = -c.gains, len(c.gains) - 1
        if c.limits is not None and c.drive.kind == "torque":
            self._low, self._high = -c.limits - self.ff_low, c.limits - self.ff_high
        self.inputs = np.zeros((samples, m))
        self.estimates = np.zeros((samples, c.estimator_model.size))
        self.readings = np.zeros((samples, c.arm.n_links))

    def _saturated(self, k: int, u: np.ndarray, s: np.ndarray) -> np.ndarray:
        """The input the motors will apply at sample k for the command ``u``: clipped at the torque limit.

        The servo drive's torque is its PD law's: the set-point correction is
        clipped so that the torque it predicts from the estimate ``s`` stays
        within the limit (the servo itself clips what the prediction misses).
        """
        c = self.c
        if c.limits is None:
            return u
        k = min(k, len(self.ff) - 1)
        if c.drive.kind == "torque":
            return np.minimum(np.maximum(u, self._low[k]), self._high[k])  # np.clip's arithmetic, half its cost
        n, m = c.arm.n_links, c.arm.n_motors
        base = self.ff[k] - c.drive.kp * s[:m] - c.drive.kd * s[n:n + m]
        return np.minimum(np.maximum(u, (-c.limits - base) / c.drive.kp), (c.limits - base) / c.drive.kp)

    @property
    def in_flight(self) -> np.ndarray:
        """The inputs computed but not yet applied (d, m), oldest first."""
        return np.array(self._in_flight).reshape(len(self._in_flight), self.c.arm.n_motors)

    def step(self, k: int, q) -> np.ndarray:
        """Read the joint angles ``q`` (n,) at ``t_k``; return the input (m,) applied during ``[t_k, t_k+1)``."""
        n = self.c.arm.n_links
        y = self.encoders.read(q)
        s = self.estimator.update(k, y - self.q_plan[k])
        z = np.concatenate([s[: 2 * n], *self._in_flight])
        command = self._minus_gains[min(k, self._last_gain)] @ z  # -K_k z_k
        if self._in_flight:
            applied = self._in_flight.pop(0)
            self._in_flight.append(self._saturated(k + self._delay, command, s))
        else:
            applied = self._saturated(k, command, s)
        self.readings[k], self.estimates[k], self.inputs[k] = y, s, applied
        self.estimator.predict(k, applied, None if self.offset is None else self.offset[k])
        return applied


__all__ = ["ControlLoop", "Controller", "torque_limits"]
