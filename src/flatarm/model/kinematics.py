"""Forward kinematics and link outlines in the work cell.

:func:`link_outlines` is the one function that places every link's outline
for given joint angles; drawings, animations, swept areas and collision
checks all use it; :func:`inverse_kinematics` finds the rest configuration
that puts the tip at a point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..base.errors import FlatarmError, ReachError, check_finite
from .arm import Outline


def joint_positions(lengths, theta: np.ndarray) -> np.ndarray:
    """Positions of joints 1..n and the tip, shape (N, n + 1, 2) (m).

    Parameters
    ----------
    lengths : array_like, shape (n,)
        Joint-to-joint lengths (m).
    theta : ndarray, shape (N, n)
        Absolute link angles (rad).
    """
    steps = np.stack([np.cos(theta), np.sin(theta)], axis=-1) * np.asarray(lengths, dtype=float)[:, None]
    zero = np.zeros(theta.shape[:-1] + (1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


def link_outlines(arm, q: np.ndarray) -> list[np.ndarray]:
    """World coordinates of every link's outline points for joint angles ``q``.

    Parameters
    ----------
    arm : Arm
    q : ndarray, shape (N, n)
        Joint angles (rad).

    Returns
    -------
    list of ndarray
        One array per link, shape (N, k_l, 2) (m): the outline's ``k_l``
        points (2 for a segment, the polygon's vertices otherwise).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if q.shape[-1] != arm.n_links:
        raise FlatarmError(f"q needs {arm.n_links} joint angles per sample, got shape {q.shape}")
    theta = np.cumsum(q, axis=-1)
    joints = joint_positions(arm.lengths, theta)
    return [placed(np.asarray(outline.points), theta[:, i, None], joints[:, i, None, :])
            for i, outline in enumerate(arm.outlines)]


def placed(points: np.ndarray, angle, origin) -> np.ndarray:
    """Points given in a body's frame, in the world: ``origin + R(angle) points``.

    Parameters
    ----------
    points : ndarray (..., 2)
        Points in the body frame (m).
    angle : float or ndarray
        The frame's angle (rad), broadcastable with ``points[..., 0]``.
    origin : ndarray (..., 2)
        The frame's origin in the world (m), broadcastable with ``points``.

    Returns
    -------
    ndarray (..., 2)
        The points in the world (m).
    """
    c, s = np.cos(angle), np.sin(angle)
    x, y = points[..., 0], points[..., 1]
    return np.stack([origin[..., 0] + c * x - s * y, origin[..., 1] + s * x + c * y], axis=-1)


def link_segments(arm, q: np.ndarray) -> np.ndarray:
    """Segments of all links, shape (N, n, 2, 2) (m); every outline must be a segment."""
    outlines = link_outlines(arm, q)
    if any(o.shape[1] != 2 for o in outlines):
        raise FlatarmError("link_segments needs segment outlines; use link_outlines for polygons")
    return np.stack(outlines, axis=1)


def tip_and_back_end(arm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip and back-end (counterweight end) of the last link, each shape (N, 2) (m).

    The tip is joint ``n`` plus ``a_n`` along the last link; the back-end is
    the rearmost point of the last link's outline along its axis.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    # link by link, each a row of samples: the sums of joint_positions in its order (the same values), without
    # its (N, n + 1, 2) stack and its cumulative sums along the short axes (a third of the time)
    n = q.shape[-1]
    theta = np.empty((n, len(q)))  # absolute angles, a row per link
    theta[0] = q[:, 0]
    for i in range(1, n):
        np.add(theta[i - 1], q[:, i], out=theta[i])
    cos, sin = np.cos(theta), np.sin(theta)
    x, y = cos[0] * arm.lengths[0], sin[0] * arm.lengths[0]  # joint i + 1, after link i
    for i in range(1, n - 1):
        x, y = x + cos[i] * arm.lengths[i], y + sin[i] * arm.lengths[i]
    if n == 1:
        x, y = np.zeros(len(q)), np.zeros(len(q))
    back, length = arm.outlines[-1].back, arm.lengths[-1]
    return (np.stack([x + cos[-1] * length, y + sin[-1] * length], axis=-1),
            np.stack([x - back * cos[-1], y - back * sin[-1]], axis=-1))


@dataclass(frozen=True)
class RigidChain:
    """Geometry of a serial chain without dynamics (e.g. the equivalent fully actuated arm).

    Has the ``lengths``, ``outlines`` and ``n_links`` that the kinematic
    functions read from an :class:`~flatarm.model.arm.Arm`.
    """

    lengths: tuple[float, ...]
    outlines: tuple

    @property
    def n_links(self) -> int:
        """Number of links."""
        return len(self.lengths)


def fused_angles(n_motors: int, q) -> np.ndarray:
    """Joint angles of the fused chain (:func:`fused_chain`) at the arm's joint angles.

    Parameters
    ----------
    n_motors : int
        The arm's motor joints; the last motor link and every passive link become one link.
    q : array_like (..., n)
        The arm's joint angles (rad).

    Returns
    -------
    ndarray (..., n_motors)
        The motor joints' angles, the last one plus the passive joints' (rad).
    """
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., : n_motors - 1], q[..., n_motors - 1:].sum(axis=-1, keepdims=True)], axis=-1)


def fused_chain(arm) -> RigidChain:
    """The equivalent fully actuated arm: the last motor link and the passive links fused into one.

    The fused link reaches from the last motor link's back end to the tip
    (length ``a_{n-m} + ... + a_n``), as the paper's ``a'_2 = a_2 + a_3``.
    """

    n_a = arm.n_motors
    back = arm.outlines[n_a - 1].back
    length = float(sum(arm.lengths[n_a - 1:]))
    return RigidChain(tuple(arm.lengths[: n_a - 1]) + (length,),
                      tuple(arm.outlines[: n_a - 1]) + (Outline.segment(back, length),))


def inverse_kinematics(
    arm,
    tip: Sequence[float],
    *,
    elbow: Literal["ccw", "cw"] = "ccw",
    orientation: float | None = None,
) -> np.ndarray:
    """Joint angles at rest (passive joints straight) that put the tip at ``tip``.

    At rest the passive links are aligned with the last motor link, so the
    arm acts as an ``n - m`` link arm whose last link reaches to the tip.

    Parameters
    ----------
    tip : (x, y)
        Tip position (m).
    elbow : {'ccw', 'cw'}
        Sign of the elbow joint angle for a two-link reduced arm (ccw: q_2 > 0).
    orientation : float, optional
        Absolute angle of the last link (rad); needed when ``n - m = 3``.

    Returns
    -------
    ndarray, shape (n,)
    """
    x, y = (float(v) for v in np.asarray(tip, dtype=float).reshape(2))
    check_finite("tip", (x, y))
    if elbow not in ("ccw", "cw"):
        raise FlatarmError(f"elbow = {elbow!r} must be 'ccw' or 'cw'")
    n_a = arm.n_motors
    lengths = list(arm.lengths[: n_a - 1]) + [sum(arm.lengths[n_a - 1:])]
    q = np.zeros(arm.n_links)
    r = math.hypot(x, y)
    if n_a == 1:
        if abs(r - lengths[0]) > 1e-9 * lengths[0]:
            raise ReachError(f"tip = ({x:g}, {y:g}) m is {r:.6g} m from the base; a one-motor arm reaches only "
                             f"r = {lengths[0]:.6g} m")
        q[0] = math.atan2(y, x)
        return q
    if n_a == 3:
        if orientation is None:
            raise FlatarmError("orientation (absolute angle of the last link) is needed for a 3-motor arm")
        x, y = x - lengths[2] * math.cos(orientation), y - lengths[2] * math.sin(orientation)
        r = math.hypot(x, y)
    elif n_a > 3:
        raise FlatarmError(f"inverse_kinematics supports 1 to 3 motor joints, the arm has {n_a}")
    L1, L2 = lengths[0], lengths[1]
    lo, hi = abs(L1 - L2), L1 + L2
    if not lo - 1e-12 <= r <= hi + 1e-12:
        raise ReachError(f"tip = ({x:g}, {y:g}) m is {r:.6g} m from the base; reachable distances are "
                         f"[{lo:.6g}, {hi:.6g}] m")
    cos_q2 = np.clip((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2), -1.0, 1.0)
    q2 = math.acos(cos_q2) * (1 if elbow == "ccw" else -1)
    q1 = math.atan2(y, x) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
    q[0], q[1] = q1, q2
    if n_a == 3:
        q[2] = orientation - q1 - q2
    return q
