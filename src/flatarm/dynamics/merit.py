"""Figures of merit of a motion: torque cost, peak and RMS torques, energy, passive excursion (section 5).

They are those of the torques the motion's motors really apply
(``motion.motor_torque``): exact polynomial roots and integrals when those
are the plan's, quadrature and refined extrema of the continuous torques
otherwise (gravity in a vertical plane, a servo drive's inverse dynamics).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P

from ..base.extrema import integral, max_abs
from ..planning.plans import Plan
from .simulation import ClosedFormMotion, SimulationResult


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class Merit:
    """Figures of merit of a planned and simulated motion.

    Attributes
    ----------
    torque_cost : float
        ``sum_i int_0^tf tau_i^2 dt`` (N^2 m^2 s), section 5.
    peak_torque, rms_torque : ndarray, shape (n - m,)
        Per motor (N m).
    energy : ndarray, shape (n - m,)
        ``int_0^tf |tau_i q_i'| dt`` per motor along the planned motion (J).
    max_abs_passive : ndarray, shape (m,)
        Largest abs(q) of each passive joint in the simulation (rad).
    """

    torque_cost: float
    peak_torque: np.ndarray
    rms_torque: np.ndarray
    energy: np.ndarray
    max_abs_passive: np.ndarray


def _abs_integral(coef: np.ndarray) -> float:
    """Exact ``int_{-1}^{1} |p(v)| dv`` of a polynomial: split at its real roots in (-1, 1)."""
    coef = np.trim_zeros(coef, "b")
    if coef.size == 0:
        return 0.0
    roots = P.polyroots(coef) if coef.size > 1 else np.array([])
    real = np.sort(roots.real[(np.abs(roots.imag) < 1e-9) & (roots.real > -1) & (roots.real < 1)])
    knots = np.concatenate([[-1.0], real, [1.0]])
    antider = P.polyint(coef)
    return float(np.sum(np.abs(np.diff(P.polyval(knots, antider)))))


def _abs_max(coef: np.ndarray) -> float:
    """Exact ``max_{-1<=v<=1} |p(v)|``: at the ends or a root of p' in (-1, 1)."""
    d = P.polyder(coef)
    roots = P.polyroots(d) if np.any(d) and d.size > 1 else np.array([])
    inside = (np.abs(roots.imag) < 1e-9) & (roots.real > -1) & (roots.real < 1)
    cand = np.concatenate([[-1.0, 1.0], roots.real[inside]])
    return float(np.max(np.abs(P.polyval(cand, coef))))


def figures_of_merit(plan: Plan, result: SimulationResult, motion=None) -> Merit:
    """Torque cost, peak and RMS torques, energy and passive-joint excursion.

    Torque cost, peaks, RMS and energy are those of the torques the motion's
    motors apply (``motion.motor_torque``): exact (polynomial roots and
    integrals over the plan) when they are the plan's, by quadrature and
    refined extrema on the continuous torques otherwise (gravity, a servo).
    The passive excursion is the largest ``|q|`` of the continuous motion over the span of ``result`` (refined at every
    turning point, so it does not depend on the output sampling); ``motion``
    defaults to the plan's closed form, and only an ODE result without a
    motion falls back to its samples.
    """
    n_a = plan.arm.n_motors
    if motion is None and result.method == "closed-form":  # an ODE result without its motion: its samples
        motion = ClosedFormMotion(plan)
    if motion is not None:
        passive = max_abs(lambda t: motion.q(t)[:, n_a:], float(result.t[0]), float(result.t[-1]))
    else:
        passive = np.max(np.abs(result.q[:, n_a:]), axis=0)
    if motion is not None and not getattr(motion, "applies_plan_torque", True):
        cost, peak, energy = _motion_torque_merit(motion, plan.tf)
    else:
        tau, dq = plan.torque_poly(), plan.q_poly(1)[:n_a]
        cost, peak = plan.torque_integrals(), np.array([_abs_max(r) for r in tau])
        energy = np.array([_abs_integral(P.polymul(a, b)) for a, b in zip(tau, dq)]) * plan.half
    return Merit(torque_cost=float(cost.sum()), peak_torque=peak, rms_torque=np.sqrt(cost / plan.tf), energy=energy,
                 max_abs_passive=passive)


def _motion_torque_merit(motion, tf: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``int tau^2 dt``, peak ``|tau|`` and ``int |tau q'| dt`` over [0, tf] per motor of a motion's own torques.

    For a drive whose torques are not the plan's polynomials (gravity, a
    servo's inverse dynamics): quadrature and refined extrema on the
    continuous torques.
    """
    n_a = motion.arm.n_motors
    power = lambda t: motion.motor_torque(t) * motion.dq(t)[:, :n_a]
    return (integral(lambda t: motion.motor_torque(t) ** 2, 0.0, tf), max_abs(motion.motor_torque, 0.0, tf),
            integral(power, 0.0, tf, absolute=True))


__all__ = ["Merit", "figures_of_merit"]
