"""Drive profiles: a plan's motor torques (and currents) and joint set-points on a drive's fixed sample clock, and
the CSV file a drive reads them from (``flatarm export-torques``, ``drive.csv`` of ``min-time`` and ``design``).

Moved here from ``flatarm.bench.drive`` (which still serves the names): a drive profile is a file format, and the
files layer writes it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError
from ..base.io import write_csv
from ..dynamics.gravity import drive_torque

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
    steps = math.ceil(plan.tf * rate - 1e-9)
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


def setpoints(plan, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity set-points of the motor joints at times ``t`` (N,): each (N, n - m) (rad, rad/s).

    What a position-controlled drive follows; with the torques of
    :func:`drive_profile` as feed-forward it runs the plan as planned.
    """
    n_a = plan.arm.n_motors
    return plan.q(t)[:, :n_a], plan.q(t, 1)[:, :n_a]


def plan_comments(scenario, plan) -> list[str]:
    """Header lines naming a plan's parameters (for CSV files)."""
    arm = plan.arm
    return [
        f"flatarm plan: scenario {scenario.name}, damping model {plan.damping_model}",
        f"tf = {plan.tf:.9g} s, stiffness = {list(arm.stiffness)} N m/rad, damping = {list(arm.damping)} N m s/rad",
        f"inertias I* = {list(arm.inertias)} kg m^2, natural period T = {arm.natural_period:.9g} s",
        f"q_start = {plan.q_start.tolist()} rad, q_end = {plan.q_end.tolist()} rad",
    ]


#: Sample rate of the drive files ``min-time`` and ``design`` write (Hz): torques interpolated linearly between
#: its rows reproduce the motion to 1e-6 rad (tests/drawing/test_outputs.py); 1 kHz leaves about 1e-3 rad.
DRIVE_FILE_RATE_HZ = 10_000.0


def write_drive_profile(path: str | Path, scenario, plan, rate: float = DRIVE_FILE_RATE_HZ, *,
                        torque_constant: float | None = None, gear_ratio: float = 1.0) -> tuple[Path, int]:
    """A drive profile as CSV: times, the torques the arm needs (gravity included in a vertical plane), motor
    currents (with ``torque_constant``) and the motor joints' position and velocity set-points.

    The one writer of ``export-torques``, and of ``drive.csv`` of ``min-time`` and ``design``.

    Parameters
    ----------
    path : str or Path
        The CSV file, written atomically.
    scenario : Scenario
        Its name, gravity and links (the torque a vertical arm needs) head the file.
    plan : Plan
        The motion sampled.
    rate : float
        Sample rate (Hz), see :func:`drive_profile`.
    torque_constant, gear_ratio : float
        Motor ``kt`` (N m/A) and gear ratio ``N``: with ``kt``, the motor currents ``tau / (kt N)`` (A) too.

    Returns
    -------
    path : Path
        The file written: ``# `` comment lines, a header ``t [s], tau1 [N m], ..., [current1 [A], ...,] q1 [rad],
        ..., dq1 [rad/s], ...``, then one row per sample.
    samples : int
        Its rows.
    """
    t, tau, current = drive_profile(plan, rate, torque_constant=torque_constant, gear_ratio=gear_ratio,
                                    torque=drive_torque(plan, g=scenario.gravity_m_s2, links=scenario.arm.links))
    n_a = tau.shape[1]
    gravity = f", gravity {scenario.gravity_m_s2:g} m/s^2 included (vertical plane)" if scenario.gravity_m_s2 else ""
    cols = ["t [s]"] + [f"tau{i + 1} [N m]" for i in range(n_a)]
    data = [t[:, None], tau]
    comments = plan_comments(scenario, plan) + [f"sample rate {rate:g} Hz; torques at the joint (load side){gravity}"]
    if current is not None:
        cols += [f"current{i + 1} [A]" for i in range(n_a)]
        data.append(current)
        comments.append(f"motor current = tau / (kt * N), kt = {torque_constant:g} N m/A, gear ratio N = "
                        f"{gear_ratio:g}")
    position, velocity = setpoints(plan, t)
    cols += [f"q{i + 1} [rad]" for i in range(n_a)] + [f"dq{i + 1} [rad/s]" for i in range(n_a)]
    data += [position, velocity]
    comments.append("q, dq: position and velocity set-points of the motor joints; tau: the torque feed-forward, "
                    "rows for linear interpolation (the torque minus h^2/12 of its second derivative); after the last "
                    "row, hold it")
    return write_csv(path, cols, np.hstack(data), comments=comments), len(t)


__all__ = ["DRIVE_FILE_RATE_HZ", "DRIVE_SAMPLES", "INTERPOLATIONS", "drive_profile", "interpolation_correction",
           "plan_comments", "setpoints", "write_drive_profile"]
