"""Limits of a work cell: motor torques, DC motor lines, joint speeds, the passive joints' range, the clearance.

A :class:`Limits` holds what the hardware and the cell allow; :func:`margins`
compares a motion's peaks with them.  A DC motor's torque falls linearly with
its speed (:class:`MotorLine`, given at the motor shaft with its gear): at the
joint, ``|tau| <= T (1 - |omega| / W)`` with ``T = gear stall`` and
``W = no_load / gear``, four linear inequalities ``+-tau +- s omega <= T``
(``s = T / W``) whose use along a motion is :func:`line_peaks`.  A margin is the limit minus what the
motion uses (in the limit's unit), so a negative margin is a violation;
``limits_ok`` is true when every margin is >= 0.

Examples
--------
>>> lim = Limits(torque_nm=(0.5, 0.2))
>>> m = margins(lim, peak_torque_nm=[0.3, 0.25])
>>> m["limits_ok"], [round(x, 12) for x in m["torque_margin_nm"]], m["limiting"]
(False, [0.2, -0.05], 'torque_nm')
>>> line = MotorLine(stall_torque_nm=0.02, no_load_speed_rad_s=600.0, gear_ratio=25.0)
>>> line.load_stall_torque_nm, line.load_no_load_speed_rad_s, line.peak_torque_nm(12.0)
(0.5, 24.0, 0.25)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from ..base.errors import FlatarmError
from ..base.extrema import max_abs

#: Margins, by limit, in the order they are reported: limit field -> (margin key, unit).
MARGIN_KEYS = {"torque_nm": "torque_margin_nm", "motors": "motor_line_margin_nm", "speed_rad_s": "speed_margin_rad_s",
               "passive_range_rad": "passive_range_margin_rad", "clearance_m": "clearance_margin_m"}
#: Units of the fields of :class:`MotorLine`, for messages.
MOTOR_LINE_UNITS = {"stall_torque_nm": "N m at the motor shaft", "no_load_speed_rad_s": "rad/s at the motor shaft",
                    "gear_ratio": "motor turns per joint turn"}


def _positive_tuple(name: str, value, count: int | None) -> tuple[float, ...] | None:
    if value is None:
        return None
    values = tuple(float(v) for v in np.atleast_1d(value))
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise FlatarmError(f"limits: {name} = {list(values)} must be finite numbers > 0")
    if count is not None and len(values) not in (1, count):
        raise FlatarmError(f"limits: {name} = {list(values)} needs 1 or {count} values")
    return values


@dataclass(frozen=True)
class MotorLine:
    """A DC motor's torque-speed line at its shaft, ``|tau_m| <= stall (1 - |omega_m| / no_load)``, and its gear.

    Through the gear (``tau = gear tau_m``, ``omega = omega_m / gear``) the
    joint sees ``|tau| <= T (1 - |omega| / W)``, ``T = gear stall`` (N m),
    ``W = no_load / gear`` (rad/s): the four inequalities
    ``+-tau +- s omega <= T`` with ``s = T / W = gear^2 stall / no_load``.
    The line holds in all four quadrants (braking included): the
    conservative reading of a motor's catalogue line, and what its drive's
    current limit and back EMF give together without regeneration.

    Attributes
    ----------
    stall_torque_nm : float
        Stall torque at the motor shaft (N m), > 0.
    no_load_speed_rad_s : float
        No-load speed at the motor shaft (rad/s), > 0.
    gear_ratio : float
        Motor turns per joint turn, > 0 (1: direct drive).
    """

    stall_torque_nm: float
    no_load_speed_rad_s: float
    gear_ratio: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
            if not (ok and math.isfinite(value) and value > 0):
                raise FlatarmError(f"motor line: {f.name} = {value!r} must be a finite number > 0 "
                                   f"({MOTOR_LINE_UNITS[f.name]})")
            object.__setattr__(self, f.name, float(value))

    @classmethod
    def of(cls, value, index: int = 0) -> MotorLine:
        """``value`` as a MotorLine: one already, or a mapping of exactly its three fields (motor ``index``, 0-based,
        named in the message)."""
        if isinstance(value, cls):
            return value
        names = [f.name for f in fields(cls)]
        if not isinstance(value, Mapping) or set(value) != set(names):
            got = sorted(value) if isinstance(value, Mapping) else repr(value)
            raise FlatarmError(f"limits: motors #{index + 1} = {got} must be a MotorLine or a table of exactly "
                               f"{', '.join(names)}")
        try:
            return cls(**value)
        except FlatarmError as exc:
            raise FlatarmError(f"limits: motors #{index + 1}: {str(exc).removeprefix('motor line: ')}") from None

    @property
    def load_stall_torque_nm(self) -> float:
        """``T = gear stall``: the largest joint torque, at rest (N m)."""
        return self.gear_ratio * self.stall_torque_nm

    @property
    def load_no_load_speed_rad_s(self) -> float:
        """``W = no_load / gear``: the joint speed where the torque falls to zero (rad/s)."""
        return self.no_load_speed_rad_s / self.gear_ratio

    @property
    def slope_nm_s_per_rad(self) -> float:
        """``s = T / W = gear^2 stall / no_load``: joint torque lost per joint speed (N m s/rad)."""
        return self.load_stall_torque_nm / self.load_no_load_speed_rad_s

    def peak_torque_nm(self, speed_rad_s):
        """Largest ``|tau|`` at joint speed(s) ``speed_rad_s`` (rad/s, any shape): ``T max(0, 1 - |omega| / W)``
        (N m)."""
        used = np.abs(np.asarray(speed_rad_s, dtype=float)) / self.load_no_load_speed_rad_s
        out = self.load_stall_torque_nm * np.maximum(0.0, 1.0 - used)
        return float(out) if out.ndim == 0 else out

    def inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        """The line at the joint as ``A @ (tau, omega) <= b``: A (4, 2) = ``[[1, s], [1, -s], [-1, s], [-1, -s]]``,
        b (4,) = T (N m)."""
        s = self.slope_nm_s_per_rad
        return np.array([[1.0, s], [1.0, -s], [-1.0, s], [-1.0, -s]]), np.full(4, self.load_stall_torque_nm)


def line_peaks(lines, torque, speed, t0: float, t1: float) -> np.ndarray:
    """``max_t (|tau_i(t)| + s_i |omega_i(t)|)`` of each motor over the continuous interval [t0, t1] (N m), (n_motors,).

    ``|a| + |b| = max(|a + b|, |a - b|)``, so it is the larger of the refined
    ``max |tau + s omega|`` and ``max |tau - s omega|`` (:func:`flatarm.base.extrema.max_abs`:
    every interior extremum refined on the functions, not on samples).

    Parameters
    ----------
    lines : sequence of MotorLine, length n_motors
    torque : callable
        ``torque(t) -> (N, n_motors)``: the joint torques of the motors (N m).
    speed : callable
        ``speed(t) -> (N, n_motors)``: the motor joints' speeds (rad/s).
    """

    s = np.array([line.slope_nm_s_per_rad for line in lines])
    both = lambda t: np.hstack([torque(t) + s * speed(t), torque(t) - s * speed(t)])
    peak = max_abs(both, t0, t1)
    return np.maximum(peak[:s.size], peak[s.size:])


@dataclass(frozen=True)
class Limits:
    """What the motion may use.

    Attributes
    ----------
    torque_nm : tuple of float, optional
        Largest abs(torque) of each motor (one value: every motor) (N m).
    speed_rad_s : tuple of float, optional
        Largest abs(joint speed) of each joint (one value: every joint) (rad/s).
    passive_range_rad : tuple of float, optional
        Largest abs(deflection) of each passive joint: the spring's linear range (rad).
    clearance_m : float, optional
        Smallest distance the links may come to an obstacle (m); 0: no contact.
    motors : tuple of MotorLine, optional
        Each motor's DC line and gear, one per motor (mappings of the three fields are read as MotorLines).
    """

    torque_nm: tuple[float, ...] | None = None
    speed_rad_s: tuple[float, ...] | None = None
    passive_range_rad: tuple[float, ...] | None = None
    clearance_m: float | None = None
    motors: tuple[MotorLine, ...] | None = None  # last: earlier positional calls keep their meaning

    def __post_init__(self) -> None:
        for name in ("torque_nm", "speed_rad_s", "passive_range_rad"):
            object.__setattr__(self, name, _positive_tuple(name, getattr(self, name), None))
        if self.clearance_m is not None and not (math.isfinite(self.clearance_m) and self.clearance_m >= 0):
            raise FlatarmError(f"limits: clearance_m = {self.clearance_m!r} must be a finite number >= 0 (m)")
        if self.motors is not None:
            given = self.motors if isinstance(self.motors, (list, tuple)) else [self.motors]
            if not given:
                raise FlatarmError("limits: motors = [] needs one motor line per motor")
            object.__setattr__(self, "motors", tuple(MotorLine.of(v, i) for i, v in enumerate(given)))

    def __bool__(self) -> bool:
        return any(getattr(self, name) is not None for name in MARGIN_KEYS)

    def check_arm(self, arm) -> None:
        """Raise :class:`FlatarmError` unless every per-joint limit has 1 or the arm's count of values."""
        for name, count in (("torque_nm", arm.n_motors), ("speed_rad_s", arm.n_links),
                            ("passive_range_rad", arm.n_passive)):
            _positive_tuple(name, getattr(self, name), count)
        if self.motors is not None and len(self.motors) != arm.n_motors:
            raise FlatarmError(f"limits: motors has {len(self.motors)} motor line(s), needs {arm.n_motors} (one per "
                               "motor, in joint order)")

    @property
    def line_torque_nm(self) -> np.ndarray | None:
        """``T`` of each motor's line at its joint (n_motors,) (N m), or None without motor lines."""
        return None if self.motors is None else np.array([m.load_stall_torque_nm for m in self.motors])

    @property
    def line_slope_nm_s_per_rad(self) -> np.ndarray | None:
        """``s = T / W`` of each motor's line at its joint (n_motors,) (N m s/rad), or None without motor lines."""
        return None if self.motors is None else np.array([m.slope_nm_s_per_rad for m in self.motors])


def _margin(limit: tuple[float, ...], used) -> list[float]:
    used = np.atleast_1d(np.asarray(used, dtype=float))
    return (np.broadcast_to(np.asarray(limit), used.shape) - used).tolist()


def margins(limits: Limits, *, peak_torque_nm=None, peak_speed_rad_s=None, max_passive_rad=None,
            min_clearance_m=None, line_peak_nm=None) -> dict:
    """Each limit's margin (limit minus peak, per motor or joint), ``limits_ok`` and the ``limiting`` limit.

    Parameters
    ----------
    peak_torque_nm : array (n_motors,), optional
    peak_speed_rad_s : array (n,), optional
    max_passive_rad : array (n_passive,), optional
    min_clearance_m : float, optional
        The motion's peaks; a limit whose peak is not given is not checked.
    line_peak_nm : array (n_motors,), optional
        ``max_t (|tau| + s |omega|)`` of each motor (:func:`line_peaks`), against its line's ``T`` (N m).

    Returns
    -------
    dict
        ``torque_margin_nm``, ``motor_line_margin_nm`` (``T - max (|tau| + s |omega|)``: the torque a motor has
        left at the speed where it is closest to its line), ``speed_margin_rad_s``, ``passive_range_margin_rad``,
        ``clearance_margin_m`` (those given), ``limits_ok`` and ``limiting``:
        the limit with the smallest margin relative to itself (None without limits).
    """
    used = {"torque_nm": peak_torque_nm, "speed_rad_s": peak_speed_rad_s, "passive_range_rad": max_passive_rad,
            "clearance_m": None, "motors": line_peak_nm}
    out, relative = {}, {}
    for name, key in MARGIN_KEYS.items():
        limit = limits.line_torque_nm if name == "motors" else getattr(limits, name)
        if limit is None:
            continue
        if name == "clearance_m":
            if min_clearance_m is None:
                continue
            margin = [float(min_clearance_m) - limit]
            scale = max(limit, 1e-3)
        else:
            if used[name] is None:
                continue
            margin = _margin(limit, used[name])
            scale = np.broadcast_to(np.asarray(limit), (len(margin),))
        out[key] = margin if name != "clearance_m" else margin[0]
        relative[name] = float(np.min(np.asarray(margin) / scale))
    out["limits_ok"] = all(r >= 0 for r in relative.values())
    out["limiting"] = min(relative, key=relative.get) if relative else None
    return out
