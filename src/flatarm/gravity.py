"""An arm in a vertical plane: the general Lagrangian model of a planar chain with gravity, and gravity-compensated plans.

The paper's model (constant mass matrix, no gravity) holds in a horizontal
plane when the flatness mass conditions hold.  This module builds the
general equations of a planar serial chain from its links' masses, centres
of mass, counterbalances and inertias (:class:`flatarm.model.LinkMass`), in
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
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

from .errors import FlatarmError

#: Gravity (m/s²) unless given.
STANDARD_GRAVITY = 9.80665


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

    ``M(q) q'' + h(q, q') + G(q) = tau``; call with ``dq`` through
    :func:`accelerations`.  Returns ``(M, coriolis_matrix, G)`` where the
    velocity-product torque is ``D^T (S(theta) theta'^2)`` with the returned
    (N, n, n) matrix ``S``.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    masses, levers, inertia = _point_masses(links)
    theta = np.cumsum(q, axis=1)
    W = np.einsum("p,pj,pk->jk", masses, levers, levers)  # sum_i m_i l_ij l_ik
    diff = theta[:, :, None] - theta[:, None, :]
    M_theta = W * np.cos(diff) + np.diag(inertia)
    S = W * np.sin(diff)  # torque on theta_j from theta_k'^2
    G_theta = g * np.cos(theta) * (masses @ levers)
    T = np.tril(np.ones((q.shape[1], q.shape[1])))  # theta = T q
    M = np.einsum("ji,njk,kl->nil", T, M_theta, T)
    return M, S, G_theta @ T


def accelerations(links, q, dq, tau, g: float = 0.0) -> np.ndarray:
    """Joint accelerations (n,) of the chain at (q, dq) under generalised torques ``tau`` (n,) (N m)."""
    M, S, G = joint_space_model(links, q[None, :], g)
    dtheta = np.cumsum(dq)
    T = np.tril(np.ones((len(q), len(q))))
    h = T.T @ (S[0] @ dtheta ** 2)
    return np.linalg.solve(M[0], tau - h - G[0])


def gravity_torque(links, q, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """Generalised gravity torques ``dV/dq`` (N, n) at joint angles ``q`` (N, n) (N m)."""
    return joint_space_model(links, q, g)[2]


def compensated_torque(plan, links, g: float = STANDARD_GRAVITY):
    """``torque(t) -> (N, n_motors)``: the plan's motor torques plus gravity's along the planned motion (N m).

    Exact when the mass conditions hold (gravity then loads no passive joint);
    otherwise gravity on the passive joints is left uncompensated, which is
    the residual :func:`simulate_lagrangian` measures.
    """
    n_a = plan.arm.n_motors

    def torque(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        inside = (t >= 0) & (t <= plan.tf)
        out = plan.torque(np.clip(t, 0.0, plan.tf)) + gravity_torque(links, plan.q(np.clip(t, 0.0, plan.tf)), g)[:, :n_a]
        return np.where(inside[:, None], out, gravity_torque(links, plan.q([plan.tf]), g)[:, :n_a])

    return torque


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


__all__ = ["STANDARD_GRAVITY", "accelerations", "compensated_torque", "gravity_torque", "joint_space_model",
           "simulate_lagrangian"]
