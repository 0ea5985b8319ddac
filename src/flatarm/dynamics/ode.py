"""The ODE motion: eq. (1) plus nonlinear joint torques, integrated once and evaluable at any time of its span.

:class:`OdeMotion` is ``solve_ivp``'s dense output of the whole arm's state,
with the named joint torques of :mod:`flatarm.dynamics.joint_torques` (and
any smooth ``extra_torque``) added to the springs and dampers.  Exact Coulomb
friction makes it a hybrid system, integrated phase by phase between stick
and slip events (:mod:`flatarm.dynamics.stick_slip`); where the joint then
comes to rest is :func:`flatarm.dynamics.settling.rest_offsets`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..base.errors import FlatarmError, check_nonnegative
from ..base.polynomials import polyval_rows
from ..planning.plans import Plan
from .base import FullStateMethods
from .closed_form import free_vibration_amplitude
from .integration import PiecewiseSolution
from .joint_torques import coulomb_parameters, exact_friction, joint_torque
from .settling import rest_offsets
from .stick_slip import MAX_RHS_CALLS, StickSlipSolution, negligible_friction

# MAX_RHS_CALLS (from stick_slip, shared by the smooth and the stick-slip integrations): the most right-hand-side
# evaluations an ODE motion may take (a few seconds); beyond, the joint torques make it too stiff for an explicit
# integrator (or the span too long), and it stops with an error instead of running for hours.


class _TooStiff(Exception):
    """Raised inside the integrator when :data:`MAX_RHS_CALLS` is reached, with the time reached (s)."""


# ---------------------------------------------------------------------------
# the ODE motion


def _smooth_forces(plan: Plan, extra_torque: Callable | None) -> tuple[Callable, Callable]:
    """The smooth generalised forces ``f(t, q, dq) -> (n,)`` (N m) up to tf and after it."""
    arm, n_a = plan.arm, plan.arm.n_motors
    K, C, tau_poly = arm.stiffness_matrix, arm.damping_matrix, plan.torque_poly()

    def after(time, q, dq):
        force = -C @ dq - K @ q
        return force if extra_torque is None else force + np.asarray(extra_torque(time, q, dq), dtype=float)

    def during(time, q, dq):
        force = after(time, q, dq)
        force[:n_a] += polyval_rows(tau_poly, plan.normalised_time([time]))[0]
        return force

    return during, after


class OdeMotion(FullStateMethods):
    """Eq. (1) plus nonlinear joint torques, integrated once by ``solve_ivp`` (DOP853), evaluable at any time.

    Exact Coulomb friction makes it a hybrid system, integrated phase by
    phase between stick and slip events; with one passive joint and friction
    alone its motion after tf is the closed form
    :class:`flatarm.dynamics.settling.StickSlipDecay`, so it comes to rest exactly at
    :func:`flatarm.dynamics.settling.coulomb_rest_angle`.

    Parameters
    ----------
    plan : Plan
        Its torques drive the arm from rest; zero after ``tf``.
    extra_torque : callable, optional
        ``extra_torque(t, q, dq) -> (n,)`` generalised joint torques (N m),
        e.g. from :func:`flatarm.dynamics.joint_torques.joint_torque`, or gravity's on a balanced vertical arm.
    joint_torques : dict, optional
        Beside ``extra_torque``: named torques ``{name: {parameter: value}}``
        of :data:`flatarm.dynamics.joint_torques.JOINT_TORQUES`, kept as :attr:`joint_torques`.  Coulomb
        friction is exact (the hybrid stick-slip integration of
        :class:`flatarm.dynamics.stick_slip.StickSlipSolution`, any duration, any
        friction: a large one locks the joint) unless ``smoothing_rad_s > 0``
        asks for the smoothed ``tanh`` model; the others are smooth torques
        added in every stick or slip phase.
    t_after : float
        How long past ``tf`` the motion is integrated (s).
    rtol, atol : float
        Integrator tolerances.
    integrator : str
        A ``solve_ivp`` method.
    """

    method = "ode"
    options = frozenset({"joint_torques", "t_after"})

    def __init__(self, plan: Plan, *, extra_torque: Callable | None = None, joint_torques: dict | None = None,
                 t_after: float = 0.0, rtol: float = 1e-10, atol: float = 1e-12, integrator: str = "DOP853"):
        self.joint_torques = dict(joint_torques or {})  # by name: what the rest offset reads
        self.extra_torque = extra_torque
        joint_torque(plan.arm, self.joint_torques)  # every name and parameter checked
        smooth, friction_nm = exact_friction(self.joint_torques)
        named = joint_torque(plan.arm, smooth)
        if extra_torque is not None and named is not None:  # both: their sum, the friction exact beside them
            given = extra_torque
            extra_torque = lambda t, q, dq: given(t, q, dq) + named(t, q, dq)
        extra_torque = extra_torque if extra_torque is not None else named
        self.plan, self.arm = plan, plan.arm
        arm, n, n_a = plan.arm, plan.arm.n_links, plan.arm.n_motors
        self.t_end = plan.tf + check_nonnegative("t_after", t_after, unit="s")
        during, after = _smooth_forces(plan, extra_torque)
        x0 = np.concatenate([plan.q_start, np.zeros(n)])
        closed_form_after = arm.n_passive == 1 and extra_torque is None  # the stick-slip decay after tf
        if extra_torque is None and not closed_form_after and negligible_friction(arm, friction_nm, self.t_end, atol):
            friction_nm = 0.0  # it moves no joint by atol over the whole span: the linear motion, without events
        if friction_nm:  # exact Coulomb friction: the hybrid stick-slip integration
            friction = np.where(np.arange(n) >= n_a, friction_nm, 0.0)
            self._solution = StickSlipSolution(arm, (during, after), x0, plan.tf, self.t_end, friction=friction,
                                               closed_form_after=closed_form_after, rtol=rtol, atol=atol,
                                               method=integrator)
        else:
            self._solution = self._smooth(during, after, x0, rtol, atol, integrator)
        x_tf = self._solution.x_split
        self.q_end, self.dq_end = x_tf[:n], x_tf[n:]
        self._y_end = np.concatenate([x_tf[n_a:n], x_tf[n + n_a:] * plan.half])

    def _smooth(self, during: Callable, after: Callable, x0, rtol: float, atol: float, integrator: str):
        """The motion under smooth torques alone: one ``solve_ivp`` each side of tf."""
        n, tf, calls = self.arm.n_links, self.plan.tf, [0]
        M_inv = np.linalg.inv(self.arm.mass_matrix)

        def rhs(time, x):
            calls[0] += 1
            if calls[0] > MAX_RHS_CALLS:
                raise _TooStiff(time)
            return np.concatenate([x[n:], M_inv @ (during if time <= tf else after)(time, x[:n], x[n:])])

        try:  # the torque switch-off at tf is a step boundary: two pieces
            return PiecewiseSolution(rhs, x0, tf, self.t_end, rtol=rtol, atol=atol, method=integrator,
                                     what="ODE motion")
        except _TooStiff as stop:
            raise FlatarmError(f"the ODE motion needs more than {MAX_RHS_CALLS} evaluations by t = "
                               f"{stop.args[0]:.6g} s (of {self.t_end:g} s): a shorter t_after, or the joint torques "
                               "make it too stiff (smaller stiffening or stops; exact friction: no smoothing_rad_s)"
                               ) from None

    @property
    def residual_amplitude(self) -> float:
        """Envelope amplitude of the passive joints' linear free vibration from the state at tf (rad)."""
        return free_vibration_amplitude(self.arm, self.plan.half, self._y_end)

    def final_passive_offset(self) -> np.ndarray:
        """Where each passive joint comes to rest after the motion (rad), (m,).

        A linear (or stiffening) spring without friction brings it back to 0.
        Exact Coulomb friction alone, without an extra torque: the exact
        stick-slip decay from the state at tf
        (:func:`flatarm.dynamics.settling.rest_offsets`).  Friction with other
        torques (a stiffening spring, a smoothing, an extra torque) has no
        closed form: the angles at the last time of the motion, ``t_end``.
        """
        spec, n_a = self.joint_torques, self.arm.n_motors
        if "coulomb_friction" not in spec:
            return np.zeros(self.arm.n_passive)
        friction_nm, smoothing = coulomb_parameters(**dict(spec["coulomb_friction"]))
        if set(spec) == {"coulomb_friction"} and not smoothing and self.extra_torque is None:
            return np.asarray(rest_offsets(self, friction_nm), dtype=float)
        return self.q([self.t_end])[0, n_a:]


__all__ = ["OdeMotion"]
