"""A PLC cam table of the motor joints: quintic segments, continuous in position, velocity and acceleration.

PLCopen's motion blocks (``MC_CamTableSelect``, ``MC_CamIn``) leave the table's form to the vendor, and no vendor
publishes a cam *file* format; what they do specify is the table in the PLC's memory, and two of them take
exactly these segments:

* CODESYS SoftMotion: a cam of type ``SMC_CAM_TYPE.XYVA`` (master X, slave Y, velocity V, acceleration A at
  each point; fifth-degree polynomials between them), or ``SM3_CamBuilder``'s ``Poly5`` segments;
* Beckhoff TwinCAT (Tc2_MC2_Camming): ``MC_MotionFunctionPoint`` with ``MOTIONFUNCTYPE_POLYNOM5_MM`` (order 5,
  motion to motion) between points of ``MasterPos``, ``SlavePos``, ``SlaveVelo``, ``SlaveAcc``.

So the file is a documented CSV (:func:`write_poly5`): one row per segment, ``t0``, ``t1`` and six coefficients
per motor joint in the local time ``t - t0``; a row's ``(t0, c0, c1, 2 c2)`` is its starting point in either
vendor's terms.  The master axis is time from the start of the motion (s); scale it for another master.

The segments are the quintic Hermite interpolants of the plan: on a segment of length ``h`` each one is within
``max |q^(6)| h^6 / 46080`` of the plan (the error ``q^(6)(xi) / 6! (t - t0)^3 (t - t1)^3``, largest at the
middle); the knots are spaced from that bound and a tolerance, then the deviation is measured on the continuous
functions (:func:`flatarm.base.extrema.max_abs`) and written in the header.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError
from ..base.extrema import max_abs
from ..base.io import write_text
from .plan_export import Provenance, check_exportable, joint_names

#: Position tolerances a cam table accepts (rad): from rounding's reach (the segments' own evaluation is good to
#: 1e-15 rad) to a coarse 10 mrad.
TOLERANCE_RANGE = (1e-12, 1e-2)
#: Default tolerance (rad): 1 urad, below any encoder of a small arm.
DEFAULT_TOLERANCE = 1e-6
#: Most segments of one table (PLC cam memory).
MAX_SEGMENTS = 10_000
#: ``6! * 2^6``: the quintic Hermite bound is ``max|q^(6)| h^6 / HERMITE_DIVISOR``.
HERMITE_DIVISOR = 46080.0
#: Probe points per segment where the deviation is measured (one extremum per segment, refined on the function).
PROBES_PER_SEGMENT = 32


def quintic_coefficients(h, y0, v0, a0, y1, v1, a1) -> np.ndarray:
    """Coefficients ``c0..c5`` (ascending, in the local time ``0..h``) of the quintics through both ends' values.

    Each argument broadcasts (say segments (K, 1) by joints (K, J)); returns shape (6, ...).  ``c0 = y0``,
    ``c1 = v0``, ``c2 = a0 / 2`` and the last three meet ``y1, v1, a1`` at ``h``.
    """
    dy = y1 - y0
    c3 = (20 * dy - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h ** 2) / (2 * h ** 3)
    c4 = (-30 * dy + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h ** 2) / (2 * h ** 4)
    c5 = (12 * dy - 6 * (v1 + v0) * h - (a0 - a1) * h ** 2) / (2 * h ** 5)
    return np.array(np.broadcast_arrays(y0, v0, a0 / 2, c3, c4, c5))


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class CamTable:
    """Quintic segments of the motor joints and how far they are from the plan.

    Attributes
    ----------
    knots : ndarray, shape (K + 1,)
        Segment ends from 0 to tf (s).
    coefficients : ndarray, shape (K, J, 6)
        ``q_j(t) = sum_i c[k, j, i] (t - knots[k])^i`` on segment k (rad, rad/s, ... rad/s^5).
    deviation, velocity_deviation, acceleration_deviation : ndarray, shape (J,)
        Largest distance from the plan over [0, tf] of each joint's position (rad), velocity (rad/s) and
        acceleration (rad/s^2).
    """

    knots: np.ndarray
    coefficients: np.ndarray
    deviation: np.ndarray
    velocity_deviation: np.ndarray
    acceleration_deviation: np.ndarray

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """The segments' ``order``-th time derivative at times ``t`` (N,) clipped to [0, tf]; shape (N, J)."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.knots[0], self.knots[-1])
        k = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.knots) - 2)
        c = self.coefficients[k]  # (N, J, 6)
        powers = np.arange(6)
        if order:
            factor = np.prod([powers - i for i in range(order)], axis=0)  # d^order tau^p = p!/(p-order)! tau^(p-order)
            c = (c * factor)[..., order:]
        tau = (t - self.knots[k])[:, None]
        out = np.zeros(c.shape[:2])
        for i in range(c.shape[2] - 1, -1, -1):  # Horner over the six coefficients, vectorised over samples
            out = out * tau + c[..., i]
        return out


def _segments(plan, knots: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Coefficients (K, J, 6) of the Hermite quintics of the plan's ``joints`` between ``knots``."""
    y, v, a = (plan.q(knots, order)[:, joints] for order in range(3))
    h = np.diff(knots)[:, None]
    coef = quintic_coefficients(h, y[:-1], v[:-1], a[:-1], y[1:], v[1:], a[1:])  # (6, K, J)
    return np.moveaxis(coef, 0, -1)


def hermite_table(plan, knots) -> CamTable:
    """The quintic Hermite segments of the plan's motor joints between ``knots`` (from 0 to tf), measured."""
    knots = np.asarray(knots, dtype=float)
    joints = np.arange(plan.arm.n_motors)
    coef = _segments(plan, knots, joints)
    table = CamTable(knots, coef, *(np.zeros(joints.size),) * 3)
    probe = max(2049, PROBES_PER_SEGMENT * (len(knots) - 1) + 1)
    deviations = [max_abs(lambda t, o=order: plan.q(t, o)[:, joints] - table.evaluate(t, o), 0.0, plan.tf,
                          probe=probe) for order in range(3)]
    return CamTable(knots, coef, *deviations)


def cam_table(plan, tolerance: float = DEFAULT_TOLERANCE) -> CamTable:
    """Uniform quintic segments of the plan's motor joints within ``tolerance`` (rad) of the plan.

    The spacing ``h = (46080 tolerance / max|q^(6)|)^(1/6)`` (:data:`HERMITE_DIVISOR`), over the motor joints'
    sixth derivative's continuous maximum; the measured deviation is then checked (and the segments doubled
    should rounding have crossed the tolerance).

    Raises
    ------
    FlatarmError
        For a tolerance outside :data:`TOLERANCE_RANGE`, or one that needs more than :data:`MAX_SEGMENTS`.
    """
    lo, hi = TOLERANCE_RANGE
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not lo <= tolerance <= hi:
        raise FlatarmError(f"tolerance = {tolerance!r} rad must be in [{lo:g}, {hi:g}] rad")
    check_exportable(plan)
    n_a = plan.arm.n_motors
    sixth = float(np.max(max_abs(lambda t: plan.q(t, 6)[:, :n_a], 0.0, plan.tf)))
    count = 1 if sixth == 0 else math.ceil(plan.tf / (HERMITE_DIVISOR * tolerance / sixth) ** (1 / 6))
    while count <= MAX_SEGMENTS:
        table = hermite_table(plan, np.append(np.arange(count) / count * plan.tf, plan.tf))
        if np.all(table.deviation <= tolerance):
            return table
        count *= 2
    raise FlatarmError(f"tolerance = {tolerance!r} rad needs more than {MAX_SEGMENTS} segments over tf = "
                       f"{plan.tf:g} s; give a larger tolerance")


def _number(x: float) -> str:
    return repr(float(x))


def write_poly5(path: str | Path, plan, *, provenance: Provenance, tolerance: float = DEFAULT_TOLERANCE) -> Path:
    """The motor joints' cam table (:func:`cam_table`) as a CSV of quintic segments, exact decimal numbers.

    Parameters
    ----------
    path : path
        The file, written atomically.
    plan : Plan
    provenance : Provenance
    tolerance : float
        Largest position deviation from the plan (rad), in :data:`TOLERANCE_RANGE`.

    Returns
    -------
    Path
    """
    table = cam_table(plan, tolerance)
    names = joint_names(plan.arm.n_motors)
    units = ["rad", "rad/s", "rad/s^2", "rad/s^3", "rad/s^4", "rad/s^5"]
    cols = ["segment", "t0 [s]", "t1 [s]"] + [f"c{i}_{name} [{units[i]}]" for name in names for i in range(6)]
    h = np.diff(table.knots)
    lists = lambda x: "[" + ", ".join(f"{v:.3g}" for v in x) + "]"
    comments = [
        provenance.line(f"PLC cam table of quintic segments (poly5) of the motor joints {', '.join(names)}"),
        ("master: time from the start of the motion (s); slaves: the motor joints (rad); after t1 of the last row "
         "the arm is at rest"),
        ("row k on [t0, t1]: q_j(t) = sum_i ci_j (t - t0)^i; position, velocity and acceleration continuous at the "
         "knots"),
        ("a row's (t0, c0, c1, 2 c2), and the last row's end, are the points of a CODESYS SMC_CAM_TYPE.XYVA cam or "
         "Beckhoff MC_MotionFunctionPoint (MasterPos, SlavePos, SlaveVelo, SlaveAcc) with MOTIONFUNCTYPE_POLYNOM5_MM"),
        (f"{len(h)} segments of {float(h[0])!r} s from tolerance {tolerance:g} rad (quintic Hermite bound "
         "max|q^(6)| h^6 / 46080)"),
        (f"measured max deviation from the plan per joint: position {lists(table.deviation)} rad, velocity "
         f"{lists(table.velocity_deviation)} rad/s, acceleration {lists(table.acceleration_deviation)} rad/s^2"),
    ]
    rows = [",".join([str(k), _number(table.knots[k]), _number(table.knots[k + 1])]
                     + [_number(c) for c in table.coefficients[k].reshape(-1)]) for k in range(len(h))]
    return write_text(path, "\n".join([f"# {c}" for c in comments] + [",".join(cols)] + rows) + "\n")
