"""Simulations sampled for output: :func:`simulate` (any Motion, the closed form by default) and :func:`simulate_ode`.

A :class:`SimulationResult` is a motion sampled on a time grid, with the
end-state errors and the residual vibration of the continuous motion (never
of the samples).  The motions themselves are in :mod:`flatarm.dynamics.closed_form`
(the exact response of eq. (1)), :mod:`flatarm.dynamics.ode`,
:mod:`flatarm.dynamics.servo` and :mod:`flatarm.dynamics.gravity`, chosen by
:func:`flatarm.dynamics.models.make_motion`; :func:`simulate_ode` integrates
eq. (1) by ``solve_ivp`` as the independent check of the closed form.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError, check_nonnegative, check_positive
from ..base.extrema import max_abs
from ..model.kinematics import tip_and_back_end
from ..planning.plans import Plan
from .closed_form import ClosedFormMotion
from .ode import OdeMotion

#: Memory a simulation's output may take (bytes).
MEMORY_BUDGET = 2 ** 31
#: Longest simulated free vibration after the motion, in natural periods.
T_AFTER_PERIODS = 1e6


class SpringRangeWarning(UserWarning):
    """The passive joint rotates beyond the spring's linear range (section 6.3)."""


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class SimulationResult:
    """Simulated joint motion under the planned torques.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times (s).
    q, dq : ndarray, shape (N, n)
        Joint angles (rad) and velocities (rad/s).
    torque : ndarray, shape (N, n - m)
        Motor torques the motion applies (N m): the plan's (zero after ``tf``)
        for the torque-driven horizontal arm, gravity included in a vertical
        plane (the holding torque after ``tf``), a servo's inverse dynamics.
    tip, back_end : ndarray, shape (N, 2)
        Positions of the last link's tip and back-end (m).
    final_joint_error : ndarray, shape (n,)
        Simulated minus target joint angles at ``tf`` (rad).
    final_velocity : ndarray, shape (n,)
        Joint velocities at ``tf`` (rad/s); zero for a perfect rest-to-rest motion.
    final_tip_error : float
        Distance between simulated and target tip at ``tf`` (m).
    residual_amplitude : float
        Largest amplitude of the passive joints' free vibration after ``tf`` (rad).
    method : str
        ``closed-form`` or ``ode``.
    success : bool
    status : int
        0 on success, -1 if the integrator failed.
    message : str
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    torque: np.ndarray
    tip: np.ndarray
    back_end: np.ndarray
    final_joint_error: np.ndarray
    final_velocity: np.ndarray
    final_tip_error: float
    residual_amplitude: float
    method: str
    success: bool = True
    status: int = 0
    message: str = "ok"


def simulate(
    plan: Plan,
    t: np.ndarray | None = None,
    *,
    samples: int = 1000,
    t_after: float = 0.0,
    linear_range: float | None = None,
    motion=None,
) -> SimulationResult:
    """Simulate eq. (1) under the planned torques from the planned start state, in closed form.

    Parameters
    ----------
    plan : Plan
    t : ndarray, shape (N,), optional
        Times (s), ascending, >= 0.  Default: ``samples`` points on
        ``[0, tf + t_after]``.
    samples : int
        Number of samples if ``t`` is not given (>= 2).
    t_after : float
        How long to continue past ``tf`` with zero torque (s).
    linear_range : float, optional
        Spring's linear range (rad); a :class:`SpringRangeWarning` is issued
        when a passive joint exceeds it.
    motion : Motion, optional
        The plan's motion if already built (it is then not built again): a
        :class:`~flatarm.dynamics.closed_form.ClosedFormMotion` or any :class:`flatarm.dynamics.base.Motion`
        (an ODE motion with nonlinear joint torques, say).

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> from flatarm import load_preset, plan_motion
    >>> s = load_preset("paper")
    >>> result = simulate(plan_motion(s.arm, s.q_start, s.q_end, s.tf), samples=101)
    >>> result.q.shape, bool(abs(result.final_joint_error).max() < 1e-9)
    ((101, 3), True)
    """
    t = _time_grid(plan, t, samples, t_after)
    motion = ClosedFormMotion(plan) if motion is None else motion
    if isinstance(motion, ClosedFormMotion):  # the samples and the torques from one product with the powers of v
        q, dq, torque = motion.sampled(t)
    else:
        (q, dq), torque = motion.state(t), motion.motor_torque(t)
    peak = None
    if linear_range is not None:  # the continuous motion's excursion, not the samples'
        peak = float(np.max(max_abs(lambda tt: motion.q(tt)[:, plan.arm.n_motors:], float(t[0]), float(t[-1]))))
    return _result(plan, t, q, dq, motion.q_end, motion.dq_end, motion.residual_amplitude,
                   getattr(motion, "method", "closed-form"), linear_range, peak, torque)


def max_samples(plan: Plan) -> int:
    """Most time samples a simulation of ``plan`` may have within :data:`MEMORY_BUDGET`."""
    n, n_a = plan.arm.n_links, plan.arm.n_motors
    floats = 2 * n + n_a + 8 + plan.theta_coef.shape[1] + 4  # q, dq, torque, paths, powers of v
    return int(MEMORY_BUDGET // (8 * floats * 4))  # about four temporaries of each


def _time_grid(plan: Plan, t, samples: int, t_after: float) -> np.ndarray:
    limit = max_samples(plan)
    if t is None:
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 2 <= samples <= limit:
            raise FlatarmError(f"samples = {samples!r} must be an integer in [2, {limit}] (the memory budget of "
                               f"{MEMORY_BUDGET / 2 ** 30:g} GiB)")
        t_after = check_nonnegative("t_after", t_after, unit="s")
        if t_after > T_AFTER_PERIODS * plan.arm.natural_period + plan.tf:
            raise FlatarmError(f"t_after = {t_after!r} s must be in "
                               f"[0, {T_AFTER_PERIODS * plan.arm.natural_period + plan.tf:.6g}] s "
                               f"({T_AFTER_PERIODS:g} natural periods past the motion)")
        return np.linspace(0.0, plan.tf + t_after, int(samples))
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.size < 1 or t.size > limit or not np.all(np.isfinite(t)) or np.any(t < 0) or np.any(np.diff(t) < 0):
        raise FlatarmError(f"t must hold 1 to {limit} finite, non-negative, ascending times (s)")
    return t


def _result(plan, t, q, dq, q_end, dq_end, amplitude, method, linear_range, peak=None, torque=None) -> SimulationResult:
    arm = plan.arm
    tips, backs = tip_and_back_end(arm, np.vstack([q, q_end, plan.q_end]))
    tip, back, tip_end, tip_target = tips[:-2], backs[:-2], tips[-2:-1], tips[-1:]
    if linear_range is not None:
        check_positive("linear_range", linear_range, unit="rad")
        peak = float(np.max(np.abs(q[:, arm.n_motors:]))) if peak is None else peak
        if peak > linear_range:
            warnings.warn(f"passive joint reaches |q| = {peak:.3f} rad, beyond the spring's linear range "
                          f"{linear_range:.3f} rad", SpringRangeWarning, stacklevel=3)
    torque = plan.torque(t) if torque is None else torque
    return SimulationResult(
        t=t, q=q, dq=dq, torque=torque, tip=tip, back_end=back,
        final_joint_error=q_end - plan.q_end, final_velocity=dq_end,
        final_tip_error=float(np.linalg.norm(tip_end[0] - tip_target[0])),
        residual_amplitude=amplitude, method=method,
    )


# ---------------------------------------------------------------------------
# ODE path


def simulate_ode(
    plan: Plan,
    t: np.ndarray | None = None,
    *,
    samples: int = 1000,
    t_after: float = 0.0,
    extra_torque: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-14,
    method: str = "DOP853",
    linear_range: float | None = None,
) -> SimulationResult:
    """Integrate eq. (1) with ``scipy.integrate.solve_ivp``: the independent check of :func:`simulate`.

    Parameters
    ----------
    extra_torque : callable, optional
        ``extra_torque(t, q, dq) -> (n,)`` generalised joint torques added to
        the right-hand side (N m): gravity, a nonlinear spring correction,
        Coulomb friction.
    rtol, atol : float
        Integrator tolerances.
    """
    t = _time_grid(plan, t, samples, t_after)
    motion = OdeMotion(plan, extra_torque=extra_torque, t_after=max(float(t[-1]) - plan.tf, 0.0), rtol=rtol,
                       atol=atol, integrator=method)
    q, dq = motion.state(t)
    return _result(plan, t, q, dq, motion.q_end, motion.dq_end, motion.residual_amplitude, "ode", linear_range)


__all__ = ["MEMORY_BUDGET", "T_AFTER_PERIODS", "ClosedFormMotion", "SimulationResult", "SpringRangeWarning",
           "max_samples", "simulate", "simulate_ode"]
