"""An arm in a vertical plane: a planar chain's general Lagrangian model with gravity, and gravity-compensated plans.

The paper's model (constant mass matrix, no gravity) holds in a horizontal
plane when the flatness mass conditions hold.  This module builds the
general equations of a planar serial chain from its links' masses, centres
of mass, counterbalances and inertias (:class:`flatarm.model.arm.LinkMass`), in
the absolute angles ``theta`` (``q = D theta`` with ``D`` the difference
matrix), with gravity along ``-y``::

    M_theta(theta)_jk = sum_i m_i l_ij l_ik cos(theta_j - theta_k) + J_j delta_jk
    V = g sum_i m_i y_i,   dV / dtheta_j = g cos(theta_j) sum_i m_i l_ij

(``l_ij``: how far point mass ``i`` lies along link ``j``).  When the mass
conditions hold, ``M_theta`` is the constant diagonal of the paper and
gravity loads the first joint only, so flat planning stays exact: the plan's
torques plus the gravity torque along the planned motion move the real arm
exactly as planned (:func:`compensated_torque`, checked by
:func:`simulate_lagrangian`).  A centre of mass off its joint leaves a
residual swing, which :func:`simulate_lagrangian` measures.

:class:`VerticalMotion` is that arm's own motion, torque-driven (the
compensated torques open loop) or servo-driven (the motors follow the plan,
the passive joints obey their rows of the general model), a Motion like any
other: swept areas, collisions and studies of a vertical arm whose mass
conditions fail are those of the motion it really makes.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import integrate
from scipy.optimize import root

from ..base.errors import FlatarmError, check_nonnegative
from ..model.arm import unbalanced_links
from ..model.parameters import STANDARD_GRAVITY_M_S2, check_gravity
from ..model.scenario import DRIVES
from .base import MotionMethods
from .integration import PiecewiseSolution
from .joint_torques import exact_friction, joint_torque
from .ode import OdeMotion
from .servo import locked_amplitude

#: Gravity (m/s²) unless given.
STANDARD_GRAVITY = STANDARD_GRAVITY_M_S2


def _point_masses(links) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masses (P,), their lever ``l`` (P, n) along each link, and the links' own inertias about their centres (n,)."""
    n = len(links)
    masses, levers = [], []
    for i, link in enumerate(links):
        for mass, along in ((link.mass, link.cog_distance), (link.counterbalance_mass, -link.counterbalance_distance)):
            if mass:
                lever = np.zeros(n)
                lever[:i] = [links[j].length for j in range(i)]
                lever[i] = along
                masses.append(mass)
                levers.append(lever)
    return np.array(masses), np.array(levers), np.array([link.inertia_cog for link in links])


def joint_space_model(links, q, g: float = 0.0):
    """Mass matrix (N, n, n), velocity-product torques and gravity torques (N, n) in joint angles ``q`` (N, n).

    ``M(q) q'' + h(q, q') + G(q) = tau``.  Returns ``(M, S, G)``: the
    velocity-product torque ``h`` is ``D^T (S(theta) theta'^2)`` with the
    returned (N, n, n) matrix ``S`` (:func:`velocity_torque`).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    W, inertia, moments, T = _constants(links)
    theta = np.cumsum(q, axis=1)
    diff = theta[:, :, None] - theta[:, None, :]
    M_theta = W * np.cos(diff) + inertia
    S = W * np.sin(diff)  # torque on theta_j from theta_k'^2
    G_theta = g * np.cos(theta) * moments
    M = np.einsum("ji,njk,kl->nil", T, M_theta, T)
    return M, S, G_theta @ T


def _constants(links):
    """:func:`_chain_constants` of ``links``, cached when they can be hashed (``LinkMass`` records are frozen)."""
    key = tuple(links)
    try:
        hash(key)
    except TypeError:  # a mutable record stands in for a link: made each time
        return _chain_constants.__wrapped__(key)
    return _chain_constants(key)


@functools.lru_cache(maxsize=64)
def _chain_constants(links: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`joint_space_model` needs of ``links`` whatever the pose, made once per chain (read-only).

    ``W = sum_i m_i l_ij l_ik`` (n, n), the links' inertias as a diagonal matrix (n, n), the first mass moments
    ``sum_i m_i l_ij`` (n,) and ``T`` (n, n) of ``theta = T q``: an integration evaluates the model thousands of
    times, and these took half of each evaluation.
    """
    masses, levers, inertia = _point_masses(links)
    n = len(links)
    out = (np.einsum("p,pj,pk->jk", masses, levers, levers), np.diag(inertia), masses @ levers,
           np.tril(np.ones((n, n))))
    for x in out:
        x.flags.writeable = False
    return out


def velocity_torque(S, dq) -> np.ndarray:
    """Velocity-product torques ``D^T (S theta'^2)`` (N, n) from :func:`joint_space_model`'s ``S`` and ``dq`` (N, n)."""
    dtheta = np.cumsum(dq, axis=1)
    h_theta = np.einsum("njk,nk->nj", S, dtheta ** 2)
    return np.cumsum(h_theta[:, ::-1], axis=1)[:, ::-1]  # D^T: the sum over the links beyond each joint


def accelerations(links, q, dq, tau, g: float = 0.0) -> np.ndarray:
    """Joint accelerations (n,) of the chain at (q, dq) under generalised torques ``tau`` (n,) (N m)."""
    M, S, G = joint_space_model(links, q[None, :], g)
    return np.linalg.solve(M[0], tau - velocity_torque(S, dq[None, :])[0] - G[0])


def gravity_torque(links, q, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """Generalised gravity torques ``dV/dq`` (N, n) at joint angles ``q`` (N, n) (N m).

    :func:`joint_space_model`'s third part, formed as it forms it (the same values), without its mass matrix.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    _, _, moments, T = _constants(links)
    return (g * np.cos(np.cumsum(q, axis=1)) * moments) @ T


def compensated_torque(plan, links, g: float = STANDARD_GRAVITY):
    """``torque(t) -> (N, n_motors)``: the plan's motor torques plus gravity's along the planned motion (N m).

    Exact when the mass conditions hold (gravity then loads no passive joint);
    otherwise gravity on the passive joints is left uncompensated, which is
    the residual :func:`simulate_lagrangian` measures.
    """
    n_a = plan.arm.n_motors
    held = gravity_torque(links, plan.q([plan.tf]), g)[:, :n_a]  # after tf: made once, not at every evaluation

    def torque(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        inside = (t >= 0) & (t <= plan.tf)
        clipped = np.clip(t, 0.0, plan.tf)
        out = plan.torque(clipped) + gravity_torque(links, plan.q(clipped), g)[:, :n_a]
        return np.where(inside[:, None], out, held)

    return torque


def drive_torque(plan, *, g: float = 0.0, links=None):
    """``torque(t) -> (N, n_motors)``: the motor torques a plan needs (N m), gravity included when ``g > 0``.

    What leaves flatarm for a drive (``export-torques``, ``drive.csv``, the
    servo drive's feed-forward): in a horizontal plane the plan's torques,
    zero outside [0, tf]; in a vertical plane :func:`compensated_torque`
    along the plan of the arm's ``links`` (default the plan's arm's), which
    holds the end pose after tf.
    """
    if not g:
        return plan.torque
    return compensated_torque(plan, plan.arm.links if links is None else links, g)


def simulate_lagrangian(plan, links, *, g: float = STANDARD_GRAVITY, torque=None, t_end: float | None = None,
                        rtol: float = 1e-11, atol: float = 1e-13) -> np.ndarray:
    """State ``(q, dq)`` (2 n,) at ``t_end`` (default tf) of the general chain in a vertical plane, torque-driven.

    The motors get ``torque(t)`` (default :func:`compensated_torque`; held at its
    value at tf after it); the passive joints carry the arm's springs and dampers.
    """
    arm = plan.arm
    if len(links) != arm.n_links:
        raise FlatarmError(f"links: {len(links)} given for an arm of {arm.n_links} links")
    n, n_a = arm.n_links, arm.n_motors
    torque = compensated_torque(plan, links, g) if torque is None else torque
    K, C = arm.stiffness_matrix, arm.damping_matrix

    def rhs(t, x):
        q, dq = x[:n], x[n:]
        tau = -K @ q - C @ dq
        tau[:n_a] += torque(t)[0]
        return np.concatenate([dq, accelerations(links, q, dq, tau, g)])

    t_end = plan.tf if t_end is None else float(t_end)
    x0 = np.concatenate([np.asarray(plan.q_start, float), np.zeros(n)])
    sol = integrate.solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:
        raise FlatarmError(f"the vertical-plane simulation failed: {sol.message}")
    return sol.y[:, -1]


class VerticalMotion(MotionMethods):
    """The general chain in a vertical plane moved by a plan: torque-driven or servo-driven.

    Parameters
    ----------
    plan : Plan
    links : sequence of LinkMass, optional
        The real arm's links (default the plan's arm's): a centre of mass off
        its joint is what this motion shows.
    g : float
        Gravity along -y (m/s²).
    drive : {'torque', 'servo'}, optional
        Default :attr:`default_drive` (``torque``; ``servo`` for
        :class:`VerticalServoMotion`).  ``torque``: the motors get :func:`compensated_torque` open loop (held
        at its value at tf after it).  ``servo``: the motors follow the plan's
        joints exactly and hold their end angles after tf; the passive joints
        obey ``M_pa q_a'' + M_pp q_p'' + h_p + G_p = -K_p q_p - C_p q_p'``.
    joint_torques : dict, optional
        Named nonlinear joint torques (:data:`flatarm.dynamics.joint_torques.JOINT_TORQUES`).
    t_after : float
        How long past tf the motion is integrated (s).
    """

    method = "vertical-torque"
    options = frozenset({"joint_torques", "gravity_m_s2", "t_after"})
    required_options = frozenset({"gravity_m_s2"})
    #: The drive :meth:`from_options` builds (the registry's ``vertical-torque``; :class:`VerticalServoMotion`'s servo).
    default_drive = "torque"

    @classmethod
    def from_options(cls, plan, *, gravity_m_s2: float, joint_torques: dict | None = None,
                     t_after: float = 0.0) -> VerticalMotion:
        """The plan's motion in a vertical plane of gravity ``gravity_m_s2`` (m/s^2), by :attr:`default_drive`."""
        return cls(plan, g=gravity_m_s2, joint_torques=joint_torques, t_after=t_after)

    def __init__(self, plan, links=None, *, g: float = STANDARD_GRAVITY, drive: str | None = None,
                 joint_torques: dict | None = None, t_after: float = 0.0, rtol: float = 1e-10, atol: float = 1e-12):
        drive = self.default_drive if drive is None else drive
        if drive not in DRIVES:
            raise FlatarmError(f"drive = {drive!r} must be one of {DRIVES}")
        g = check_gravity("g", g)  # as the scenario file's bound
        self.plan, self.arm, self.drive = plan, plan.arm, drive
        self.links = tuple(plan.arm.links if links is None else links)
        if len(self.links) != self.arm.n_links:
            raise FlatarmError(f"links: {len(self.links)} given for an arm of {self.arm.n_links} links (a vertical "
                               "plane needs the arm's links' masses)")
        self.g, self.method = float(g), f"vertical-{drive}"
        self.joint_torques = dict(joint_torques or {})
        self._extra = joint_torque(self.arm, self.joint_torques)
        self._K, self._C = self.arm.stiffness_matrix, self.arm.damping_matrix  # made once: each evaluation uses them
        self.t_end = plan.tf + check_nonnegative("t_after", t_after, unit="s")
        if exact_friction(self.joint_torques)[1]:  # Coulomb friction without a smoothing: the stick-slip model
            self._solution = self._stick_slip(drive, t_after, rtol, atol)
        else:
            rhs, x0 = self._torque_driven() if drive == "torque" else self._servo_driven()
            self._solution = PiecewiseSolution(rhs, x0, plan.tf, self.t_end, rtol=rtol, atol=atol,
                                               what=f"vertical-plane {drive}-driven motion")
        self.q_end, self.dq_end = (x[0] for x in self.state([plan.tf]))

    def _stick_slip(self, drive: str, t_after: float, rtol: float, atol: float):
        """Exact Coulomb friction (:class:`flatarm.dynamics.ode.OdeMotion`'s stick-slip integration), gravity's
        residual as a smooth torque: the mass conditions keep the mass matrix constant, which that integration needs."""
        bad = unbalanced_links(self.links)
        M = joint_space_model(self.links, np.asarray(self.plan.q_start, float)[None, :])[0][0]
        other = not np.allclose(M, self.arm.mass_matrix, rtol=1e-9, atol=0.0)  # the integration uses the plan's arm
        if drive != "torque" or bad or other:
            why = f"link(s) {', '.join(str(i + 1) for i in bad)} break the mass conditions" if bad else \
                "links other than the plan's arm's" if other else "the servo drive"
            raise FlatarmError(f"coulomb friction in a vertical plane is simulated exactly for the torque drive of an "
                               f"arm that meets the mass conditions, not for {why}: balance the arm, use the torque "
                               "drive, or give the friction a smoothing_rad_s")
        links, g, plan, n_a = self.links, self.g, self.plan, self.arm.n_motors
        held = lambda t: plan.q(np.array([min(t, plan.tf)]))

        def gravity_left(t, q, dq):  # the motors' compensation along the plan, less gravity where the arm is
            out = -gravity_torque(links, q[None, :], g)[0]
            out[:n_a] += gravity_torque(links, held(t), g)[0, :n_a]
            return out

        return OdeMotion(plan, extra_torque=gravity_left, joint_torques=self.joint_torques, t_after=t_after,
                         rtol=rtol, atol=atol)._solution

    def _passive_torque(self, t, q, dq) -> np.ndarray:
        """Spring, damper and named joint torques (N, n) at times ``t`` (N,) and states ``q, dq`` (N, n)."""
        tau = -q @ self._K.T - dq @ self._C.T
        if self._extra is not None:
            tau = tau + np.array([self._extra(ti, qi, dqi) for ti, qi, dqi in zip(t, q, dq)], dtype=float)
        return tau

    def _torque_driven(self):
        n, n_a = self.arm.n_links, self.arm.n_motors
        motors = compensated_torque(self.plan, self.links, self.g)

        def rhs(t, x):
            q, dq = x[:n], x[n:]
            tau = self._passive_torque([t], q[None, :], dq[None, :])[0]
            tau[:n_a] += motors(t)[0]
            return np.concatenate([dq, accelerations(self.links, q, dq, tau, self.g)])

        return rhs, np.concatenate([np.asarray(self.plan.q_start, float), np.zeros(n)])

    def _servo_driven(self):
        n_a, m = self.arm.n_motors, self.arm.n_passive

        def rhs(t, x):
            q, dq, ddq_a = self._motors(np.array([t]), x[None, :m], x[None, m:])
            return np.concatenate([x[m:], self._passive_acceleration([t], q, dq, ddq_a)[0]])

        return rhs, np.concatenate([np.asarray(self.plan.q_start, float)[n_a:], np.zeros(m)])

    def _motors(self, t, q_p, dq_p):
        """Full joint angles and velocities (N, n) and motor accelerations (N, n_a), the motors on the plan."""
        plan, n_a = self.plan, self.arm.n_motors
        tm = np.clip(t, 0.0, plan.tf)
        moving = (t < plan.tf)[:, None]
        q = np.column_stack([plan.q(tm)[:, :n_a], q_p])
        dq = np.column_stack([np.where(moving, plan.q(tm, 1)[:, :n_a], 0.0), dq_p])
        return q, dq, np.where(moving, plan.q(tm, 2)[:, :n_a], 0.0)

    def _passive_acceleration(self, t, q, dq, ddq_a, model=None) -> np.ndarray:
        """The passive rows of the general model solved for q_p'' (N, n_p), the motors' q_a'' (N, n_a) prescribed.

        ``model``: :func:`joint_space_model` at ``q`` if already computed.
        """
        n_a = self.arm.n_motors
        M, S, G = joint_space_model(self.links, q, self.g) if model is None else model
        rest = velocity_torque(S, dq) + G - self._passive_torque(t, q, dq)
        rhs = -np.einsum("npa,na->np", M[:, n_a:, :n_a], ddq_a) - rest[:, n_a:]
        return np.linalg.solve(M[:, n_a:, n_a:], rhs[..., None])[..., 0]

    def state(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and velocities at times ``t`` (N,) in [0, tf + t_after]; each (N, n) (rad, rad/s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x = self._solution(t)
        if self.drive == "torque":
            n = self.arm.n_links
            return x[:, :n], x[:, n:]
        m = self.arm.n_passive
        q, dq, _ = self._motors(t, x[:, :m], x[:, m:])
        return q, dq

    applies_plan_torque = False

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the motion takes at times ``t`` (N m): the general model's inverse dynamics."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.drive == "torque":
            return compensated_torque(self.plan, self.links, self.g)(t)
        n_a, m = self.arm.n_motors, self.arm.n_passive
        x = self._solution(t)
        q, dq, ddq_a = self._motors(t, x[:, :m], x[:, m:])
        M, S, G = model = joint_space_model(self.links, q, self.g)
        ddq = np.column_stack([ddq_a, self._passive_acceleration(t, q, dq, ddq_a, model)])
        tau = np.einsum("nij,nj->ni", M, ddq) + velocity_torque(S, dq) + G
        return tau[:, :n_a] - self._passive_torque(t, q, dq)[:, :n_a]

    @property
    def rest_offset(self) -> np.ndarray:
        """Where the passive joints come to rest (rad), the motors at their end angles: ``K q_p + G_p(q) = 0``."""
        n_a = self.arm.n_motors
        q_a = np.asarray(self.plan.q_end, float)[:n_a]
        K = np.asarray(self.arm.stiffness, float)

        def balance(q_p):
            return K * q_p + gravity_torque(self.links, np.r_[q_a, q_p][None, :], self.g)[0, n_a:]

        sol = root(balance, np.zeros(self.arm.n_passive), tol=1e-14)
        if not sol.success:
            raise FlatarmError(f"no rest angle of the passive joints under gravity: {sol.message}")
        return sol.x

    @property
    def residual_amplitude(self) -> float:
        """Envelope amplitude of the passive joints' free vibration after tf about their rest angle (rad).

        The linear vibration of the passive joints with the motors locked
        (:func:`flatarm.dynamics.servo.locked_amplitude`), from the state at tf.
        """
        n_a = self.arm.n_motors
        return locked_amplitude(self.arm, self.q_end[n_a:] - self.rest_offset, self.dq_end[n_a:])

    def final_passive_offset(self) -> np.ndarray:
        """Where each passive joint comes to rest after the motion (rad), (m,).

        Without friction, where gravity and the linear spring balance, the
        motors at their end angles (:attr:`rest_offset`); with Coulomb friction
        (no closed form under gravity) the angles at the last time of the motion.
        """
        if "coulomb_friction" not in self.joint_torques:
            return self.rest_offset
        return self.q([self.t_end])[0, self.arm.n_motors:]


class VerticalServoMotion(VerticalMotion):
    """:class:`VerticalMotion` servo-driven: what the registry's ``vertical-servo`` builds (``drive='servo'``)."""

    method = "vertical-servo"
    default_drive = "servo"


__all__ = ["DRIVES", "STANDARD_GRAVITY", "VerticalMotion", "VerticalServoMotion", "accelerations", "compensated_torque",
           "drive_torque", "gravity_torque",
           "joint_space_model", "simulate_lagrangian", "velocity_torque"]
