"""What any plan can do against the spring's error: lower bounds on the worst residual, over every trajectory.

On the servo-driven arm the passive joint obeys ``J q'' + c q' + k q = -J a(t)``
(``a``: the acceleration of the link it hangs from, the sum of the motors'
accelerations).  Two facts make "how robust can a plan be?" a linear
program over every trajectory, not only over a family of polynomials:

* On an arm whose spring is off by ``e`` (``k -> k (1 + e)``, ``c`` kept),
  the deviation ``d`` from the nominal passive trajectory ``q`` obeys
  ``J d'' + c d' + k (1 + e) d = -e k q``, and ``d`` at tf is the residual
  (``q`` ends at rest).  So the residual is linear in ``q``.
* The motors' rest-to-rest move of ``delta = sum(q_end - q_start)`` over
  the motors fixes two moments of ``q``: ``integral q dt = 0`` and
  ``integral t q dt = J delta / k`` (integrate the equation twice).

So the least worst V over a band, with the passive swing within ``swing``,
is a linear program over ``q`` on a fine grid (piecewise constant: the
grid's value converges from above, to 2e-4 relative at the default grid on
the paper's arm).  With the drive acceleration ``|a| <= accel`` instead,
the program is over ``a`` (moments ``integral a dt = 0``,
``integral (tf - t) a dt = delta``, nominal end at rest).  Every plan,
polynomial or not, at any torque, does no better.  V is against the rigid
plan (:func:`flatarm.planning.robust.rigid_residuals`, the issue's definition) or,
with ``reference='step'``, against the step (the input-shaping textbooks'
convention, where the EI and ZVD bands are quoted).  One passive joint.

On the torque drive the passive joint is the reduced oscillator of
:mod:`flatarm.planning.robust` (inertia ``mu = J_p J_h / (J_p + J_h)``): the deviation
obeys ``mu d'' + c d' + k (1 + e) d = -e k q`` and the same two moments hold
(link ``h`` moves by ``delta`` at rest at both ends), so the swing bound
covers it too.

Examples
--------
>>> from flatarm import load_preset
>>> s = load_preset("paper")
>>> round(least_worst_v(s, (-0.3, 0.3), swing=2.0956), 1)   # the plain plan's swing: the goal's 5 % is out of reach
11.7
>>> round(least_limit(s, (-0.3, 0.3), 5.0, "swing"), 1)     # the swing V <= 5 % needs (rad)
15.5
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linprog

from ..base.errors import FlatarmError
from ..model.scenario import Scenario
from .robust import _passive_state_rows, drive_inertia, reference_residuals

#: Cells of the grid the trajectory is piecewise constant on, stiffness errors over the band, polygon sides.
CELLS, BAND_SAMPLES, SIDES = 600, 25, 24
KINDS = ("swing", "accel")


def _program(scenario: Scenario, band, kind: str, cells: int, reference: str = "rigid", drive: str = "servo"):
    """Residual rows (V per unit, per error and polygon side), equality rows and values, over the grid values."""
    arm, tf = scenario.arm, scenario.tf
    if arm.n_passive != 1:
        raise FlatarmError(f"robustness bounds are for one passive joint; this arm has {arm.n_passive}")
    if kind not in KINDS:
        raise FlatarmError(f"kind = {kind!r} must be one of {KINDS}")
    if kind == "accel" and drive != "servo":
        raise FlatarmError(f"the drive-acceleration bound is for the servo drive (drive = {drive!r}); the swing "
                           "bound covers both drives")
    mu = drive_inertia(arm, drive)  # the oscillator's inertia: the passive link's, or the reduced one
    lo, hi = (float(x) for x in band)
    if not (-0.9 < lo <= 0.0 <= hi < 10.0 and hi > lo):
        raise FlatarmError(f"band = {list(band)!r} must be stiffness errors [low, high] with "
                           "-0.9 < low <= 0 <= high < 10")
    J, k = arm.link_inertias[-1], arm.stiffness[0]
    t = (np.arange(cells) + 0.5) * tf / cells
    w = np.full(cells, tf / cells)
    delta = float(np.sum(np.asarray(scenario.q_end[:arm.n_motors], float)
                         - np.asarray(scenario.q_start[:arm.n_motors], float)))
    errors = np.linspace(lo, hi, BAND_SAMPLES)
    reference = reference_residuals(scenario, errors, reference, drive)
    sides = np.linspace(0.0, 2 * np.pi, SIDES, endpoint=False)
    directions = np.column_stack([np.cos(sides), np.sin(sides)])
    # the polygon's sides bound the envelope amplitude from below: the program's V never exceeds the arm's
    # the deviation is the drive's oscillator's, driven by e k q / mu (swing) or by a itself (accel)
    scale = (errors * k / mu if kind == "swing" else np.ones_like(errors)) / reference
    G = (directions @ _passive_state_rows(arm, errors, tf, t, w, mu)) * scale[:, None, None]  # (E, sides, cells)
    if kind == "swing":  # the same moments under either drive
        A_eq, b_eq = np.array([w, w * t]), np.array([0.0, J * delta / k])
    else:
        A_eq = np.vstack([w, w * (tf - t), _passive_state_rows(arm, 0.0, tf, t, w)])
        b_eq = np.array([0.0, delta, 0.0, 0.0])
    return G.reshape(-1, cells), A_eq, b_eq


def _solve(c, A_ub, b_ub, A_eq, b_eq, bounds, what: str):

    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
    if res.status != 0:
        raise FlatarmError(f"the bound on {what} failed: {res.message}")
    return float(res.x[-1])


def least_worst_v(scenario: Scenario, band, *, swing: float | None = None, accel: float | None = None,
                  reference: str = "rigid", drive: str = "servo", cells: int = CELLS) -> float:
    """The least worst V (%) over ``band`` that any plan can have within a swing or drive limit.

    Parameters
    ----------
    scenario : Scenario
        The arm, the motion's ends and tf.
    band : (float, float)
        Relative stiffness errors ``low <= 0 <= high``.
    swing : float, optional
        Largest passive swing allowed (rad).
    accel : float, optional
        Largest acceleration of the link the passive one hangs from (rad/s²).  Give exactly one limit.
    reference : {'rigid', 'step'}
        What V is relative to (:func:`flatarm.planning.robust.reference_residuals`).
    drive : {'servo', 'torque'}
        The drive the arm is moved by (the swing bound only for the torque drive).
    cells : int
        Grid cells over [0, tf].

    Returns
    -------
    float
        The bound (%): every plan whose swing (or drive acceleration) stays within the limit has a worst V over
        the band's samples at least this large.
    """
    given = [(name, v) for name, v in (("swing", swing), ("accel", accel)) if v is not None]
    if len(given) != 1 or not (math.isfinite(given[0][1]) and given[0][1] > 0):
        raise FlatarmError(f"give exactly one positive limit, swing (rad) or accel (rad/s²); got {dict(given)!r}")
    kind, limit = given[0]
    G, A_eq, b_eq = _program(scenario, band, kind, cells, reference, drive)
    A_ub = np.hstack([G, -np.ones((len(G), 1))])
    A_eq = np.hstack([A_eq, np.zeros((len(A_eq), 1))])
    bounds = [(-limit, limit)] * cells + [(0.0, None)]
    return 100.0 * _solve(np.r_[np.zeros(cells), 1.0], A_ub, np.zeros(len(G)), A_eq, b_eq, bounds,
                          f"the worst V within {kind} {limit!r}")


def least_limit(scenario: Scenario, band, v_pct: float, kind: str, *, reference: str = "rigid",
                drive: str = "servo", cells: int = CELLS) -> float:
    """The least passive swing (rad, ``kind='swing'``) or drive acceleration (rad/s², ``'accel'``) for V <= ``v_pct``.

    Every plan that keeps V within ``v_pct`` over the band's
    samples swings (or accelerates the passive link's parent) at least this
    much.  See :func:`least_worst_v` for the other arguments.
    """
    if not (math.isfinite(v_pct) and v_pct > 0):
        raise FlatarmError(f"v_pct = {v_pct!r} must be a positive percentage")
    G, A_eq, b_eq = _program(scenario, band, kind, cells, reference, drive)
    eye = np.eye(cells)
    A_ub = np.vstack([np.hstack([G, np.zeros((len(G), 1))]),
                      np.hstack([eye, -np.ones((cells, 1))]), np.hstack([-eye, -np.ones((cells, 1))])])
    b_ub = np.r_[np.full(len(G), v_pct / 100.0), np.zeros(2 * cells)]
    A_eq = np.hstack([A_eq, np.zeros((len(A_eq), 1))])
    return _solve(np.r_[np.zeros(cells), 1.0], A_ub, b_ub, A_eq, b_eq, [(None, None)] * cells + [(0.0, None)],
                  f"the least {kind} for V <= {v_pct!r} %")
