"""Exceptions of flatarm.

Every error raised for bad input is a :class:`FlatarmError` (a ``ValueError``),
whose message names the argument, the value given and the valid range, so
that the command line can print it as one line and exit with status 2.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


class FlatarmError(ValueError):
    """Base class of every error flatarm raises for invalid input."""


class ConfigError(FlatarmError):
    """A configuration (TOML) file or value is malformed."""


class MassConditionError(FlatarmError):
    """Link mass properties violate the flatness mass conditions."""


class ReachError(FlatarmError):
    """A Cartesian target lies outside the arm's workspace."""


class GeometryError(FlatarmError):
    """A link outline, obstacle or CAD file cannot be used."""


class MeasurementError(FlatarmError):
    """A measurement file is malformed."""


class ResultFileError(FlatarmError):
    """A result file (NetCDF) is missing, damaged, or cannot be read; it is never overwritten."""


def check_finite(name: str, value: Any) -> None:
    """Raise :class:`FlatarmError` if any element of ``value`` is NaN or infinite."""

    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise FlatarmError(f"{name} = {value!r} must be finite (no NaN or inf)")


def check_positive(name: str, value: Any, *, unit: str = "") -> float:
    """Return ``value`` as a float, raising unless it is finite and > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise FlatarmError(f"{name} = {value!r} must be a number > 0{unit and ' ' + unit}") from None
    if not math.isfinite(x) or x <= 0:
        raise FlatarmError(f"{name} = {value!r} must be finite and > 0{unit and ' ' + unit}")
    return x


def check_nonnegative(name: str, value: Any, *, unit: str = "") -> float:
    """Return ``value`` as a float, raising unless it is finite and >= 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise FlatarmError(f"{name} = {value!r} must be a number >= 0{unit and ' ' + unit}") from None
    if not math.isfinite(x) or x < 0:
        raise FlatarmError(f"{name} = {value!r} must be finite and >= 0{unit and ' ' + unit}")
    return x


def check_integer(name: str, value: Any, low: int, high: int, *, why: str = "") -> int:
    """Return ``value`` as an int, raising unless it is an integer (not a bool, not 5.5 or 5.0) in [low, high].

    ``why`` (say ``" (...)"``) is appended to the message: where the range comes from.
    """

    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= value <= high:
        raise FlatarmError(f"{name} = {value!r} must be an integer in [{low}, {high}]{why}")
    return int(value)
