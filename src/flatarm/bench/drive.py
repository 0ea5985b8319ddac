"""Drive profiles: a plan's motor torques (and currents) and joint set-points on a drive's fixed sample clock."""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import FlatarmError


#: Fewest samples a drive profile may have over the motion, and most (memory and drive buffers).
DRIVE_SAMPLES = (10, 10_000_000)
#: Motor torque constants (N m/A) and gear ratios a drive profile accepts: far beyond any real motor.
TORQUE_CONSTANT_RANGE = (1e-6, 1e3)
GEAR_RATIO_RANGE = (1e-3, 1e6)


#: How a drive reads the rows between samples: ``linear`` (rows chosen so that the linear interpolant has the
#: torque's integral over every period to O(h^5)), or ``none`` (the torque's values at the sample times).
INTERPOLATIONS = ("linear", "none")


def interpolation_correction(torque, t: np.ndarray, tf: float) -> np.ndarray:
    """``-h^2/12 tau''(t)`` (N, n_a): what makes linear interpolation between rows integrate the torque exactly.

    The trapezoid over a period h overshoots ``int tau dt`` by ``h^3/12 tau''``;
    rows ``tau - h^2/12 tau''`` remove it, so a drive (or MuJoCo) that
    interpolates linearly gets the torque's impulse over every period to
    O(h^5) and ends on target (1e-10 rad at 10 kHz against 3e-6 rad with the
    plain samples on the paper arm, tests/test_outputs.py).  ``tau''`` by a
    second difference of step h/8, one-sided near t = 0 and tf (the torque
    kinks there: the arm is at rest outside the motion).  Rows from tf on are
    the exact holding torque, which a drive keeps after the profile ends.
    """
    h = float(t[1] - t[0])
    d = h / 8
    shift = np.where(t < d, d, np.where(t > tf - d, -d, 0.0))[:, None]  # centre of the stencil
    c = t + shift[:, 0]
    second = (torque(c - d) - 2 * torque(c) + torque(c + d)) / d ** 2
    return np.where((t < tf)[:, None], -h ** 2 / 12 * second, 0.0)


def drive_profile(plan, rate: float, *, torque_constant: float | None = None, gear_ratio: float = 1.0,
                  torque=None, interpolation: str = "linear"):
    """Torque (and motor current) of a plan at a drive's fixed sample rate.

    Samples are exactly ``1 / rate`` apart from t = 0.  When ``tf`` is not a
    multiple of the period, the profile runs on to the first sample at or
    after ``tf``, where the arm is at rest: the torque is then the one that
    holds it (zero in a horizontal plane, gravity's in a vertical one), and
    a drive holds the last row after the profile ends.

    Parameters
    ----------
    rate : float
        Sample rate (Hz), giving :data:`DRIVE_SAMPLES` samples over ``tf``.
    torque_constant : float, optional
        Motor torque constant ``kt`` (N m / A), finite and > 0; gives the
        current ``tau / (kt * N)`` of a motor behind a gear of ratio ``N``.
    gear_ratio : float
        ``N``, finite and > 0.
    torque : callable, optional
        ``torque(t) -> (N, n - m)``, the motor torques the arm needs (N m);
        default the plan's.  For a vertical plane,
        :func:`flatarm.dynamics.gravity.drive_torque` (gravity included).
    interpolation : {'linear', 'none'}
        ``linear``: rows a drive interpolates linearly
        (:func:`interpolation_correction`: at most 2e-5 N m off the
        torque at 1 kHz on the paper arm, 2e-7 N m at 10 kHz); ``none``: the torque's values at the times.

    Returns
    -------
    t : ndarray (N,), torque : ndarray (N, n - m), current : ndarray (N, n - m) or None

    Examples
    --------
    >>> from flatarm import load_preset, plan
    >>> t, tau, current = drive_profile(plan(load_preset("paper")), 1000.0)
    >>> t.shape, tau.shape, current is None
    ((601,), (601, 2), True)
    """
    lo, hi = DRIVE_SAMPLES[0] / plan.tf, DRIVE_SAMPLES[1] / plan.tf
    if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and lo <= rate <= hi):
        raise FlatarmError(f"rate = {rate!r} Hz must be in [{lo:.6g}, {hi:.6g}] Hz: {DRIVE_SAMPLES[0]} to "
                           f"{DRIVE_SAMPLES[1]} samples over tf = {plan.tf:g} s")
    if interpolation not in INTERPOLATIONS:
        raise FlatarmError(f"interpolation = {interpolation!r} must be one of {INTERPOLATIONS}")
    steps = int(math.ceil(plan.tf * rate - 1e-9))
    t = np.arange(steps + 1) / rate
    torque = plan.torque if torque is None else torque
    tau = torque(t)
    if interpolation == "linear":
        tau = tau + interpolation_correction(torque, t, plan.tf)
    current = None
    for name, value, (lo, hi), unit in (("torque_constant", torque_constant, TORQUE_CONSTANT_RANGE, " N m/A"),
                                        ("gear_ratio", gear_ratio, GEAR_RATIO_RANGE, "")):
        if value is not None and not (isinstance(value, (int, float)) and lo <= value <= hi):
            raise FlatarmError(f"{name} = {value!r}{unit} must be in [{lo:g}, {hi:g}]{unit}")
    if torque_constant is not None:
        current = tau / (torque_constant * gear_ratio)
    return t, tau, current


__all__ = ["DRIVE_SAMPLES", "INTERPOLATIONS", "drive_profile", "interpolation_correction"]


def setpoints(plan, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity set-points of the motor joints at times ``t`` (N,): each (N, n - m) (rad, rad/s).

    What a position-controlled drive follows; with the torques of
    :func:`drive_profile` as feed-forward it runs the plan as planned.
    """
    n_a = plan.arm.n_motors
    return plan.q(t)[:, :n_a], plan.q(t, 1)[:, :n_a]
