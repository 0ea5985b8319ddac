"""Via points as conditions: joint angles (or a tip position) the arm passes through at given times, without stopping.

A via point (the value, :class:`flatarm.model.scenario.Via`) is a set of linear conditions on the planner's free
coefficients (:mod:`flatarm.planning.planner`): the joint angles at ``t``, all of
them or only the motors' (the passive joints then swing as they will), and
optionally their velocities.  A tip position is turned into joint angles by
the inverse kinematics with the passive joints straight (at their spring's
rest angle), so a tip via point is met exactly too.  The plan gets as many
free coefficients as the conditions need (plus ``extra``) and spends the
rest on smoothness; both damping models and any number of passive joints
go through the same rows.

Examples
--------
>>> from flatarm import load_preset
>>> from flatarm.planning.plans import plan_motion
>>> s = load_preset("paper")
>>> plan = plan_motion(s.arm, s.q_start, s.q_end, s.tf, via=[Via(0.3, q=(1.2, 0.4))])
>>> bool(np.allclose(plan.q([0.3])[0, :2], [1.2, 0.4], atol=1e-9))
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..base.errors import FlatarmError, ReachError
from ..model.kinematics import inverse_kinematics, tip_and_back_end
from ..model.scenario import Via
from .planner import ConditionError, FlatPlanner


def joint_targets(arm, via: Via, label: str) -> tuple[np.ndarray, np.ndarray]:
    """The joints a via point fixes (0-based indices) and their angles (rad).

    Raises
    ------
    FlatarmError
        Naming the via point, for a wrong number of angles or an unreachable tip.
    """
    n, n_a = arm.n_links, arm.n_motors
    if via.tip is not None:
        try:
            q = inverse_kinematics(arm, via.tip, elbow=via.elbow, orientation=via.orientation)
        except FlatarmError as exc:
            kind = ReachError if isinstance(exc, ReachError) else FlatarmError
            raise kind(f"{label}: tip = {list(via.tip)} m: {exc}") from None
        return np.arange(n), q
    if len(via.q) not in (n, n_a):
        raise FlatarmError(f"{label}: q = {list(via.q)} needs {n} joint angles (every joint) or {n_a} (the motors, "
                           "passive joints free)")
    return np.arange(len(via.q)), np.asarray(via.q)


def free_terms(arm, vias: Sequence[Via], extra: int = 0) -> tuple[int, int]:
    """Free terms ``(k_z, k_y)`` enough for the vias' conditions, plus ``extra`` on each flat output.

    ``z`` enters every joint from the last motor on, so it gets one term per
    condition; the other flat outputs one per condition on their own joint.
    """
    conditions = [(len(joint_targets(arm, v, v.label or f"via {i + 1}")[0]), 1 if v.dq is not None else 0)
                  for i, v in enumerate(vias)]
    k_z = sum(m * (1 + d) for m, d in conditions)
    k_y = sum(1 + d for _, d in conditions)
    return k_z + extra, k_y + extra


def add_via_conditions(planner: FlatPlanner, arm, vias: Sequence[Via]) -> None:
    """Add each via point's joint-angle (and velocity) rows to ``planner``, named by the via point."""
    for k, via in enumerate(vias):
        label = via.label or f"via {k + 1}"
        joints, angles = joint_targets(arm, via, label)
        if via.dq is not None and len(via.dq) != len(joints):
            raise FlatarmError(f"{label}: dq = {list(via.dq)} needs {len(joints)} values, one per joint it fixes")
        try:
            for j, angle in zip(joints, angles):
                planner.add(planner.joint_row(int(j), via.t), float(angle), f"{label}: q{j + 1} at t = {via.t:g} s")
            for j, speed in zip(joints, via.dq or ()):
                planner.add(planner.joint_row(int(j), via.t, 1), float(speed),
                            f"{label}: dq{j + 1} at t = {via.t:g} s")
        except ConditionError as exc:
            if "inside the motion" in str(exc):  # the time is wrong: name the via point
                raise ConditionError(f"{label}: {exc}") from None
            raise


def via_errors(arm, vias: Sequence[Via], q_of) -> tuple[float, float]:
    """Largest joint error (rad) and tip error (m) of a motion ``q_of(t) -> (N, n)`` at its via times.

    The joint error is over the joints each via point fixes, simulated minus
    requested; the tip error is the distance between the tip of the motion
    and the tip of the requested configuration (the requested tip for a tip
    via point).  Both are NaN without via points.
    """
    if not vias:
        return math.nan, math.nan
    joint_err, tip_err = 0.0, 0.0
    for k, via in enumerate(vias):
        joints, angles = joint_targets(arm, via, via.label or f"via {k + 1}")
        q = q_of(np.array([via.t]))[0]
        joint_err = max(joint_err, float(np.max(np.abs(q[joints] - angles))))
        if len(joints) == arm.n_links:
            tip = tip_and_back_end(arm, q[None, :])[0][0]
            wanted = np.asarray(via.tip) if via.tip is not None else tip_and_back_end(arm, angles[None, :])[0][0]
            tip_err = max(tip_err, float(np.hypot(*(tip - wanted))))
    return joint_err, tip_err
