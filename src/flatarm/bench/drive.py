"""Drive profiles: a plan's motor torques (and currents) and joint set-points on a drive's fixed sample clock."""

from __future__ import annotations

import math

import numpy as np

from ..errors import FlatarmError


#: Fewest samples a drive profile may have over the motion, and most (memory and drive buffers).
DRIVE_SAMPLES = (10, 10_000_000)
#: Motor torque constants (N m/A) and gear ratios a drive profile accepts: far beyond any real motor.
TORQUE_CONSTANT_RANGE = (1e-6, 1e3)
GEAR_RATIO_RANGE = (1e-3, 1e6)


def drive_profile(plan, rate: float, *, torque_constant: float | None = None, gear_ratio: float = 1.0):
    """Torque (and motor current) of a plan at a drive's fixed sample rate.

    Samples are exactly ``1 / rate`` apart from t = 0.  When ``tf`` is not a
    multiple of the period, the profile runs on to the first sample at or
    after ``tf``, where the planned torque is exactly zero (the arm is at rest).

    Parameters
    ----------
    rate : float
        Sample rate (Hz), giving :data:`DRIVE_SAMPLES` samples over ``tf``.
    torque_constant : float, optional
        Motor torque constant ``kt`` (N m / A), finite and > 0; gives the
        current ``tau / (kt * N)`` of a motor behind a gear of ratio ``N``.
    gear_ratio : float
        ``N``, finite and > 0.

    Returns
    -------
    t : ndarray (N,), torque : ndarray (N, n - m), current : ndarray (N, n - m) or None

    Examples
    --------
    >>> from flatarm import load_preset
    >>> t, tau, current = drive_profile(load_preset("paper").plan(), 1000.0)
    >>> t.shape, tau.shape, current is None
    ((601,), (601, 2), True)
    """
    lo, hi = DRIVE_SAMPLES[0] / plan.tf, DRIVE_SAMPLES[1] / plan.tf
    if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and lo <= rate <= hi):
        raise FlatarmError(f"rate = {rate!r} Hz must be in [{lo:.6g}, {hi:.6g}] Hz: {DRIVE_SAMPLES[0]} to "
                           f"{DRIVE_SAMPLES[1]} samples over tf = {plan.tf:g} s")
    steps = int(math.ceil(plan.tf * rate - 1e-9))
    t = np.arange(steps + 1) / rate
    tau = plan.torque(t)
    current = None
    for name, value, (lo, hi), unit in (("torque_constant", torque_constant, TORQUE_CONSTANT_RANGE, " N m/A"),
                                        ("gear_ratio", gear_ratio, GEAR_RATIO_RANGE, "")):
        if value is not None and not (isinstance(value, (int, float)) and lo <= value <= hi):
            raise FlatarmError(f"{name} = {value!r}{unit} must be in [{lo:g}, {hi:g}]{unit}")
    if torque_constant is not None:
        current = tau / (torque_constant * gear_ratio)
    return t, tau, current


__all__ = ["drive_profile", "DRIVE_SAMPLES"]


def setpoints(plan, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity set-points of the motor joints at times ``t`` (N,): each (N, n - m) (rad, rad/s).

    What a position-controlled drive follows; with the torques of
    :func:`drive_profile` as feed-forward it runs the plan as planned.
    """
    n_a = plan.arm.n_motors
    return plan.q(t)[:, :n_a], plan.q(t, 1)[:, :n_a]
