"""The controller's settings: its rate, delay, encoders, noise, settle tolerance and weights, each checked.

:class:`ControlSettings` is the record the scenario table ``[control]``
fills (:attr:`flatarm.model.scenario.Scenario.control`; read and written by
:mod:`flatarm.files.scenario_file`), and :mod:`flatarm.control` serves it.
Every value is checked where the record is built, in one line naming the
value and its valid range (:class:`ControlSettingsError`); what needs the arm
(the rate against its highest natural frequency, the sizes of the weights) is
checked by :meth:`ControlSettings.check`: against the arm when a scenario
file is read, against the arm and its drive when a controller is built.
Two records are equal when their values are (the weights' matrices compared
entry by entry), so a scenario that holds one compares and hashes by value.

Examples
--------
>>> ControlSettings(rate_hz=500).period_s
0.002
>>> ControlSettings(delay_samples=-1)
Traceback (most recent call last):
...
flatarm.model.control_settings.ControlSettingsError: control.delay_samples = -1 must be an integer in [0, 100] ...
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError

#: Controller rates (Hz) accepted at all: above, a second of motion is more samples than a study should hold.
RATE_RANGE_HZ = (1e-3, 1e5)
#: Most samples of computation delay (the delay states grow the controller by one input vector each).
MAX_DELAY_SAMPLES = 100
#: Encoder resolutions (counts per revolution) accepted: 2**31 is finer than any angle a float carries here.
COUNTS_RANGE = (1, 2 ** 31)
#: Settle tolerances (rad) accepted: above 1 rad the word has no meaning; below 1e-12 the rounding of the motion.
TOLERANCE_RANGE_RAD = (1e-12, 1.0)
#: Feed-forwards: the drive plays the plan's torque continuously (interpolated at its current loop's rate), or the
#: controller holds its value at each sample.
FEEDFORWARDS = ("continuous", "held")
#: Smallest eigenvalue, relative to the largest, a torque weight needs (positive definite beyond rounding).
DEFINITE_RTOL = 1e-12
#: Prescribed decay rate of the regulator by drive (1/s, see :mod:`flatarm.control.gains`), when not given: every
#: closed-loop mode of the nominal model decays at least this fast (and at most a tenth of the rate).  Measured on
#: the paper arm (``benchmarks/bench_control.py``): the torque drive settles every stiffness and damping error of
#: the goal within 0.28 s at 15/s, but at 20/s its quantisation limit cycle reaches 1 mrad at -20 % and +30 %
#: (0.84 s); the servo's outer loop within 0.23 s at 20/s, but at 15/s not at -50 % damping (0.54 s).
DEFAULT_DECAY_RATES = {"torque": 15.0, "servo": 20.0}
#: Largest default decay rate relative to the controller's rate (a mode decaying by e^-0.1 per sample).
DEFAULT_DECAY_PER_SAMPLE = 0.1


class ControlSettingsError(FlatarmError):
    """A controller setting is out of its range (the message names the value and the range)."""


def _number(name: str, value, low: float, high: float, unit: str, *, low_open: bool = False) -> float:
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (low < value if low_open else low <= value) and value <= high
    if not ok:
        bracket = "(" if low_open else "["
        raise ControlSettingsError(f"control.{name} = {value!r} must be a number in {bracket}{low:g}, {high:g}] {unit}")
    return float(value)


def _integer(name: str, value, low: int, high: int, why: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= value <= high:
        raise ControlSettingsError(f"control.{name} = {value!r} must be an integer in [{low}, {high}]{why}")
    return int(value)


def _counts(value) -> int | tuple[int, ...]:
    low, high = COUNTS_RANGE
    why = " (counts per revolution; one for every joint, or one per joint)"
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) == 0:
            raise ControlSettingsError(f"control.encoder_counts = {list(value)!r} needs one count or one per joint")
        return tuple(_integer("encoder_counts", v, low, high, why) for v in value)
    return _integer("encoder_counts", value, low, high, why)


def _matrix(name: str, value) -> np.ndarray:
    """A weight as a symmetric matrix: a vector is its diagonal."""
    try:
        w = np.array(value, dtype=float)
    except (TypeError, ValueError):
        w = None
    if w is None or w.ndim not in (1, 2) or w.size == 0 or not np.all(np.isfinite(w)):
        raise ControlSettingsError(f"control.weights.{name} = {value!r} must be a finite vector (its diagonal) or "
                                   "square matrix")
    w = np.diag(w) if w.ndim == 1 else w
    if w.shape[0] != w.shape[1] or not np.allclose(w, w.T, rtol=1e-12, atol=0.0):
        raise ControlSettingsError(f"control.weights.{name} has shape {w.shape}: it must be a symmetric square matrix")
    return w


def _weights(value) -> tuple[np.ndarray, np.ndarray] | None:
    """``(state, torque)`` weights, or None (Bryson's rule): the torque weight positive definite, the state's
    positive semi-definite."""
    if value is None:
        return None
    if isinstance(value, dict):
        unknown = sorted(set(value) - {"state", "torque"})
        if unknown or len(value) != 2:
            raise ControlSettingsError(f"control.weights has keys {sorted(value)}: it needs exactly 'state' and "
                                       "'torque'")
        value = (value["state"], value["torque"])
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ControlSettingsError(f"control.weights = {value!r} must be (state, torque) weights, or None for "
                                   "Bryson's rule")
    state, torque = _matrix("state", value[0]), _matrix("torque", value[1])
    for name, w, strict in (("state", state, False), ("torque", torque, True)):
        eig = np.linalg.eigvalsh(w)
        floor = DEFINITE_RTOL * max(float(np.abs(eig).max()), 1e-300)
        if (eig.min() <= floor) if strict else (eig.min() < -floor):
            kind = "positive definite" if strict else "positive semi-definite"
            raise ControlSettingsError(f"control.weights.{name} has smallest eigenvalue {eig.min():.6g}: it must be "
                                       f"{kind} (every eigenvalue {'>' if strict else '>='} 0)")
    state.flags.writeable = torque.flags.writeable = False
    return state, torque


@dataclass(frozen=True, eq=False, repr=False)  # holds arrays (the weights): equality, hash and repr by value, below
class ControlSettings:
    """How the controller runs and what it measures.

    Attributes
    ----------
    rate_hz : float
        Controller rate (Hz): it samples the encoders and updates the torque
        once per period.  At least twice the arm's highest natural frequency.
    delay_samples : int
        Computation delay in samples: the torque applied during
        ``[t_k, t_k+1)`` is the one computed from the measurement at ``t_{k-d}``.
    encoder_counts : int or tuple of int
        Counts per revolution of the encoder on every joint (one value) or on
        each joint; a reading is rounded to the nearest count.
    noise_rad : float
        Standard deviation of a Gaussian noise added to each reading before
        it is rounded (rad); 0: none.
    seed : int
        Seed of that noise.
    settle_tolerance_rad : float
        The settle tolerance (rad): on every joint for the settle time, on each
        link's absolute angle for the default weights (Bryson's rule).
    weights : (state, torque), optional
        LQR weights: ``state`` (2n,) or (2n, 2n) on ``x = (q, dq)``, positive
        semi-definite; ``torque`` (n_motors,) or square, positive definite
        (for the servo drive's outer loop: on the set-point corrections, rad).
        A vector is a diagonal.  Default: Bryson's rule
        (:func:`flatarm.control.gains.bryson_weights`).
    decay_rate_per_s : float, optional
        Prescribed decay rate (1/s) of every closed-loop mode of the nominal
        model (:func:`flatarm.control.gains.lqr_gain`); 0: plain LQR.  Default:
        :data:`DEFAULT_DECAY_RATES` of the drive (:meth:`decay_rate`).
    feedforward : {'continuous', 'held'}
        ``continuous``: the drive plays the plan's torque (interpolated at its
        own current-loop rate) and the controller adds a correction held over
        each sample; ``held``: the controller holds ``tau_ff(t_k)`` too.
    estimate_spring : bool
        Whether the estimator also estimates the passive joints' stiffness and
        damping errors (:mod:`flatarm.control.estimator`).
    """

    rate_hz: float = 1000.0
    delay_samples: int = 1
    encoder_counts: int | tuple[int, ...] = 16384
    noise_rad: float = 0.0
    seed: int = 0
    settle_tolerance_rad: float = 1e-3
    weights: tuple | None = None
    decay_rate_per_s: float | None = None
    feedforward: str = "continuous"
    estimate_spring: bool = True

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)
        set_("rate_hz", _number("rate_hz", self.rate_hz, *RATE_RANGE_HZ, "Hz"))
        set_("delay_samples", _integer("delay_samples", self.delay_samples, 0, MAX_DELAY_SAMPLES, " (samples)"))
        set_("encoder_counts", _counts(self.encoder_counts))
        set_("noise_rad", _number("noise_rad", self.noise_rad, 0.0, 1.0, "rad"))
        set_("seed", _integer("seed", self.seed, 0, 2 ** 63 - 1))
        set_("settle_tolerance_rad", _number("settle_tolerance_rad", self.settle_tolerance_rad,
                                             *TOLERANCE_RANGE_RAD, "rad"))
        set_("weights", _weights(self.weights))
        if self.decay_rate_per_s is not None:
            set_("decay_rate_per_s", _number("decay_rate_per_s", self.decay_rate_per_s, 0.0, 0.5 * self.rate_hz,
                                             "1/s (at most half the rate: one sample's decay is then e^-0.5)"))
        if self.feedforward not in FEEDFORWARDS:
            raise ControlSettingsError(f"control.feedforward = {self.feedforward!r} must be one of {FEEDFORWARDS}")
        if not isinstance(self.estimate_spring, bool):
            raise ControlSettingsError(f"control.estimate_spring = {self.estimate_spring!r} must be true or false")

    def _key(self) -> tuple:
        """The values, the weights as nested tuples: what equality and the hash compare."""
        weights = None if self.weights is None else tuple(tuple(map(tuple, w.tolist())) for w in self.weights)
        return (self.rate_hz, self.delay_samples, self.encoder_counts, self.noise_rad, self.seed,
                self.settle_tolerance_rad, weights, self.decay_rate_per_s, self.feedforward, self.estimate_spring)

    def __eq__(self, other) -> bool:
        return isinstance(other, ControlSettings) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:  # exact: every float by its repr, the weights as nested tuples (a study's fingerprint)
        names = ("rate_hz", "delay_samples", "encoder_counts", "noise_rad", "seed", "settle_tolerance_rad", "weights",
                 "decay_rate_per_s", "feedforward", "estimate_spring")
        return f"ControlSettings({', '.join(f'{n}={v!r}' for n, v in zip(names, self._key(), strict=True))})"

    def decay_rate(self, drive: str) -> float:
        """The prescribed decay rate (1/s): the one given, else the drive's default (at most a tenth of the rate)."""
        if self.decay_rate_per_s is not None:
            return self.decay_rate_per_s
        return min(DEFAULT_DECAY_RATES[drive], DEFAULT_DECAY_PER_SAMPLE * self.rate_hz)

    @property
    def period_s(self) -> float:
        """The controller's sampling period (s)."""
        return 1.0 / self.rate_hz

    def counts(self, n_joints: int) -> np.ndarray:
        """Encoder counts per revolution of each joint, shape (n_joints,)."""
        counts = np.atleast_1d(np.asarray(self.encoder_counts))
        if counts.size not in (1, n_joints):
            raise ControlSettingsError(f"control.encoder_counts = {counts.tolist()} must be one count or one per joint "
                                       f"({n_joints})")
        return np.broadcast_to(counts, (n_joints,)).astype(float)

    def check(self, n_joints: int, n_inputs: int, highest_frequency_hz: float) -> None:
        """Refuse settings that do not fit the arm: the rate below twice ``highest_frequency_hz`` (the drive
        model's highest natural frequency, Hz), encoder counts or weights of the wrong size."""
        if self.rate_hz < 2.0 * highest_frequency_hz:
            low = 2 * highest_frequency_hz
            raise ControlSettingsError(f"control.rate_hz = {self.rate_hz:g} must be in [{low:.6g}, "
                                       f"{RATE_RANGE_HZ[1]:g}] Hz: at least twice the highest natural frequency of "
                                       f"the arm and its drive ({highest_frequency_hz:.6g} Hz)")
        self.counts(n_joints)
        if self.weights is not None:
            for name, w, size in (("state", self.weights[0], 2 * n_joints), ("torque", self.weights[1], n_inputs)):
                if w.shape != (size, size):
                    raise ControlSettingsError(f"control.weights.{name} has shape {w.shape}: it must be ({size}, "
                                               f"{size}) (or a vector of {size})")


__all__ = ["COUNTS_RANGE", "DEFAULT_DECAY_RATES", "FEEDFORWARDS", "MAX_DELAY_SAMPLES", "RATE_RANGE_HZ",
           "ControlSettings", "ControlSettingsError"]
