"""The equivalent fully actuated arm as a motion: the reference the paper compares the swept area with.

The last motor link and the passive links are fused into one rigid link (the
paper's ``a'_2 = a_2 + a_3``, :func:`flatarm.model.kinematics.fused_chain`),
and every joint follows the straight line in joint space with the degree-5
rest-to-rest profile of eq. (22).  It follows no flatarm plan (``plan`` is
None, as the Motion contract allows for a reference motion), so it applies
no torques of its own (``motor_torque`` is None): it is drawn and swept,
not evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import fused_angles, fused_chain
from ..planning.plans import rest_to_rest_polynomial
from .base import MotionMethods


@dataclass(frozen=True, eq=False)
class EquivalentArmMotion(MotionMethods):
    """The equivalent fully actuated arm moving from ``q_start`` to ``q_end`` in ``tf``, as a motion to draw.

    Every joint of the fused chain (:func:`flatarm.model.kinematics.fused_chain`)
    follows the straight line in joint space with the degree-5 rest-to-rest
    profile of eq. (22).  It has no plan and no torques of its own (``plan``
    and ``motor_torque`` are None), no passive joint, and no vibration.

    Attributes
    ----------
    arm : Arm
        The fused chain (n_motors links, every joint a motor).
    q_start, q_end : ndarray (n_motors,)
        Its joint angles at rest before and after the move (rad).
    tf : float
        Motion time (s).

    Examples
    --------
    >>> from flatarm import load_preset
    >>> s = load_preset("paper")
    >>> m = EquivalentArmMotion.of(s.arm, s.q_start, s.q_end, s.tf)
    >>> bool(np.allclose(m.q([0.0, s.tf]), [s.q_start[:2], [s.q_end[0], sum(s.q_end[1:])]]))
    True
    """

    arm: object
    q_start: np.ndarray
    q_end: np.ndarray
    tf: float
    plan: None = None

    method = "equivalent"
    #: It applies no torques of its own: figures of merit and drive files have nothing to read.
    applies_plan_torque = False
    motor_torque = None

    @classmethod
    def of(cls, arm, q_start, q_end, tf: float) -> EquivalentArmMotion:
        """The equivalent arm of ``arm`` between joint configurations of ``arm`` (rad), over ``tf`` (s)."""
        n_a = arm.n_motors
        return cls(fused_chain(arm), fused_angles(n_a, q_start), fused_angles(n_a, q_end), float(tf))

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (rad) and velocities (rad/s) of the fused chain at times ``t`` (N,), each (N, n_motors);
        at rest outside [0, tf]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        profile = rest_to_rest_polynomial(2)
        u = np.clip(t / self.tf, 0.0, 1.0)
        s = np.polynomial.polynomial.polyval(u, profile)
        ds = np.where((t > 0) & (t < self.tf), np.polynomial.polynomial.polyval(u, np.polynomial.polynomial.polyder(
            profile)) / self.tf, 0.0)
        move = self.q_end - self.q_start
        return self.q_start + s[:, None] * move, ds[:, None] * move

    @property
    def dq_end(self) -> np.ndarray:
        """Joint velocities at tf (rad/s), (n_motors,): at rest."""
        return np.zeros_like(np.asarray(self.q_end, dtype=float))

    @property
    def residual_amplitude(self) -> float:
        """No passive joint, no vibration after tf (rad): 0."""
        return 0.0

    def final_passive_offset(self) -> np.ndarray:
        """No passive joint: an empty array (rad), (0,)."""
        return np.zeros(0)


__all__ = ["EquivalentArmMotion"]
