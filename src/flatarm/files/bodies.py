"""Physical bodies of an arm: the masses, centres of mass and inertias a model file needs.

flatarm's dynamics need only the link inertias ``J_i`` (``Arm.link_inertias``) and the flatness mass
conditions (the centre of mass of links ``i..n`` on joint axis ``i`` for ``i >= 2``).  A model file
(MJCF, URDF, SDF) needs one rigid body per link.  Each body's frame sits on its joint: x along the link
towards the next joint (or the tip), z along the joint axis, y completing a right-handed frame.

* An arm built from its links' masses (``Arm.links``, the paper's Table 1) that meets the mass conditions
  gets each link and its counterbalance merged into one body.
* An arm given only by its inertias (or by links that do not meet the conditions) gets the bodies of
  :func:`balanced_bodies`: masses and centres of mass chosen so that the conditions hold exactly and each
  ``J_i`` is matched, half by the masses and half by the body's own inertia about its centre.

Either way a body-level engine sees flatarm's mass matrix ``M[a, b] = I*_{max(a, b)}``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError
from ..model.arm import Arm, LinkMass, unbalanced_links

#: Share of each link inertia ``J_i`` (i < n) that :func:`balanced_bodies` gives to point masses (the
#: later links lumped at the next joint, and the body's own offset centre); the rest is the body's inertia
#: about its centre.  One half keeps both parts positive and of the same order.
MASS_SHARE = 0.5


@dataclass(frozen=True)
class Body:
    """One rigid link in its joint frame.

    Attributes
    ----------
    mass : float
        Mass of the link with everything fixed to it (kg).
    com : tuple of float, (2,)
        Centre of mass ``(x, y)`` in the link frame (m).
    inertia_zz : float
        Moment of inertia about the joint-parallel axis through the centre of mass (kg m^2).
    length : float
        Joint-to-joint length ``a_i``; the last link's is joint to tip (m).
    """

    mass: float
    com: tuple[float, float]
    inertia_zz: float
    length: float

    def inertia_about_joint(self) -> float:
        """``I_zz + m |com|^2``: the body's inertia about its own joint axis (kg m^2)."""
        return self.inertia_zz + self.mass * (self.com[0] ** 2 + self.com[1] ** 2)


def body_from_link(link: LinkMass) -> Body:
    """One body from a link and its counterbalance (point mass ``m_c`` at ``-a_c`` on the link axis)."""
    mass = link.mass + link.counterbalance_mass
    x = (link.mass * link.cog_distance - link.counterbalance_mass * link.counterbalance_distance) / mass
    inertia = (link.inertia_cog + link.mass * (link.cog_distance - x) ** 2
               + link.counterbalance_mass * (link.counterbalance_distance + x) ** 2)
    return Body(mass=mass, com=(x, 0.0), inertia_zz=inertia, length=link.length)


def balanced_bodies(arm: Arm) -> tuple[Body, ...]:
    """Bodies that meet the mass conditions exactly and have the arm's link inertias ``J_i``.

    With ``M_i`` the mass of links ``i..n``, the conditions put body ``i``'s centre (i >= 2) at
    ``x_i = -M_{i+1} a_i / m_i``, so its point-mass part of ``J_i`` is ``M_{i+1} a_i^2 M_i / m_i``.  The
    masses are chosen from the base outwards so that this part is ``MASS_SHARE * J_i``: ``M_2 a_1^2 =
    MASS_SHARE J_1`` (body 1's centre on its joint), then ``M_{i+1} = M_i s / (1 + s)`` with
    ``s = MASS_SHARE J_i / (a_i^2 M_i)``, always between 0 and ``M_i``.  The last body's centre is on its
    joint and its inertia is ``J_n``.

    Returns
    -------
    tuple of Body, length n
    """
    J, a, n = arm.link_inertias, np.asarray(arm.lengths), arm.n_links
    chain = np.empty(n + 1)  # chain[i] = M_{i+1} in 1-based words: the mass of links i..n (0-based i)
    chain[n] = 0.0
    chain[1] = MASS_SHARE * J[0] / a[0] ** 2
    for i in range(1, n - 1):
        s = MASS_SHARE * J[i] / (a[i] ** 2 * chain[i])
        chain[i + 1] = chain[i] * s / (1.0 + s)
    chain[0] = 2.0 * chain[1]  # body 1's own mass: any value; its centre is on the fixed joint
    bodies = []
    for i in range(n):
        mass = chain[i] - chain[i + 1]
        x = 0.0 if i == 0 else -chain[i + 1] * a[i] / mass
        inertia = J[i] - mass * x ** 2 - chain[i + 1] * a[i] ** 2
        bodies.append(Body(mass=float(mass), com=(float(x), 0.0), inertia_zz=float(inertia), length=float(a[i])))
    return tuple(bodies)


def bodies_of(arm: Arm) -> tuple[Body, ...]:
    """The bodies a model file gets for ``arm``: its own links when they are balanced, else :func:`balanced_bodies`.

    Links that violate the mass conditions are not what flatarm simulates (it lumps them as if the
    conditions held), so a file of them would simulate another arm: the balanced equivalent is written
    instead, with a warning.
    """
    if arm.links:
        bad = unbalanced_links(arm.links)
        if not bad:
            return tuple(body_from_link(link) for link in arm.links)
        warnings.warn(f"links {[i + 1 for i in bad]} of {arm.name!r} violate the flatness mass conditions; the model "
                      "file gets the balanced bodies with the same link inertias, which flatarm simulates",
                      stacklevel=2)
    return balanced_bodies(arm)


def chain_inertias(bodies) -> np.ndarray:
    """The inertias ``I_i*`` of eq. (1) of balanced bodies, shape (n,) (kg m^2).

    ``J_i`` is body ``i``'s inertia about its joint plus the later bodies' mass at the next joint.
    """
    mass = np.array([b.mass for b in bodies])
    after = np.concatenate([np.cumsum(mass[::-1])[::-1][1:], [0.0]])
    J = np.array([b.inertia_about_joint() for b in bodies]) + after * np.array([b.length for b in bodies]) ** 2
    return np.cumsum(J[::-1])[::-1]


def mass_condition_offsets(bodies) -> np.ndarray:
    """Where the centre of mass of links ``i..n`` lies in link ``i``'s frame, shape (n, 2) (m).

    The mass conditions ask for zero from the second row on; row 0 is the whole arm's centre.
    """
    n = len(bodies)
    out = np.zeros((n, 2))
    moment, mass = np.zeros(2), 0.0
    for i in range(n - 1, -1, -1):  # the later chain is a point mass at the next joint once its own condition holds
        b = bodies[i]
        moment = b.mass * np.asarray(b.com) + mass * np.array([b.length, 0.0])
        mass += b.mass
        out[i] = moment / mass
    return out


def check_balanced(bodies, *, where: str, rtol: float = 1e-9) -> None:
    """Raise a FlatarmError naming the first link (from the second) whose chain centre is off its joint."""
    offsets = mass_condition_offsets(bodies)
    scale = max(b.length for b in bodies)
    for i in range(1, len(bodies)):
        if np.hypot(*offsets[i]) > rtol * scale:
            raise FlatarmError(f"{where}: the centre of mass of links {i + 1}..{len(bodies)} is "
                               f"({offsets[i][0]:.6g}, {offsets[i][1]:.6g}) m from joint {i + 1}; flatarm's arms need "
                               "it on the joint axis (the flatness mass conditions)")
