"""Limits of a work cell: motor torques, joint speeds, the passive joints' range, the clearance to obstacles.

A :class:`Limits` holds what the hardware and the cell allow; :func:`margins`
compares a motion's peaks with them.  A margin is the limit minus what the
motion uses (in the limit's unit), so a negative margin is a violation;
``limits_ok`` is true when every margin is >= 0.

Examples
--------
>>> lim = Limits(torque_nm=(0.5, 0.2))
>>> m = margins(lim, peak_torque_nm=[0.3, 0.25])
>>> m["limits_ok"], [round(x, 12) for x in m["torque_margin_nm"]], m["limiting"]
(False, [0.2, -0.05], 'torque_nm')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import FlatarmError

#: Margins, by limit, in the order they are reported: limit field -> (margin key, unit).
MARGIN_KEYS = {"torque_nm": "torque_margin_nm", "speed_rad_s": "speed_margin_rad_s",
               "passive_range_rad": "passive_range_margin_rad", "clearance_m": "clearance_margin_m"}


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
    """

    torque_nm: tuple[float, ...] | None = None
    speed_rad_s: tuple[float, ...] | None = None
    passive_range_rad: tuple[float, ...] | None = None
    clearance_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("torque_nm", "speed_rad_s", "passive_range_rad"):
            object.__setattr__(self, name, _positive_tuple(name, getattr(self, name), None))
        if self.clearance_m is not None and not (math.isfinite(self.clearance_m) and self.clearance_m >= 0):
            raise FlatarmError(f"limits: clearance_m = {self.clearance_m!r} must be a finite number >= 0 (m)")

    def __bool__(self) -> bool:
        return any(getattr(self, name) is not None for name in MARGIN_KEYS)

    def check_arm(self, arm) -> None:
        """Raise :class:`FlatarmError` unless every per-joint limit has 1 or the arm's count of values."""
        for name, count in (("torque_nm", arm.n_motors), ("speed_rad_s", arm.n_links),
                            ("passive_range_rad", arm.n_passive)):
            _positive_tuple(name, getattr(self, name), count)


def _margin(limit: tuple[float, ...], used) -> list[float]:
    used = np.atleast_1d(np.asarray(used, dtype=float))
    return (np.broadcast_to(np.asarray(limit), used.shape) - used).tolist()


def margins(limits: Limits, *, peak_torque_nm=None, peak_speed_rad_s=None, max_passive_rad=None,
            min_clearance_m=None) -> dict:
    """Each limit's margin (limit minus peak, per motor or joint), ``limits_ok`` and the ``limiting`` limit.

    Parameters
    ----------
    peak_torque_nm : array (n_motors,), optional
    peak_speed_rad_s : array (n,), optional
    max_passive_rad : array (n_passive,), optional
    min_clearance_m : float, optional
        The motion's peaks; a limit whose peak is not given is not checked.

    Returns
    -------
    dict
        ``torque_margin_nm``, ``speed_margin_rad_s``, ``passive_range_margin_rad``,
        ``clearance_margin_m`` (those given), ``limits_ok`` and ``limiting``:
        the limit with the smallest margin relative to itself (None without limits).
    """
    used = {"torque_nm": peak_torque_nm, "speed_rad_s": peak_speed_rad_s, "passive_range_rad": max_passive_rad,
            "clearance_m": None}
    out, relative = {}, {}
    for name, key in MARGIN_KEYS.items():
        limit = getattr(limits, name)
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
