"""A serial planar chain of hinges read from any model file: the generic part of every reader.

Each reader (URDF :mod:`~flatarm.files.urdf`, MJCF :mod:`~flatarm.files.mjcf_reader`, SDF
:mod:`~flatarm.files.sdf_reader`) turns its file into a :class:`RawModel`: rigid bodies with their mass
properties and shapes in their own frames, and the joints between them with their poses at the configuration
the file is written in.  :func:`build_model` makes flatarm's arm of it, the same way for every format:

* Bodies joined by fixed joints are one link (their masses, centres and inertia tensors combined); the hinges
  must form one serial chain from the fixed base (a body with two hinges below it is a branch, refused).
* The hinge axes must be parallel (to :data:`ANGLE_TOL`): they are the normal ``n`` of the plane of motion.
  flatarm's origin is joint 1's axis; its y axis is against the gravity the file gives in that plane (a vertical
  arm), else the projection of the world's y axis; x completes the frame.
* Each link's frame is flatarm's: origin on its joint, x towards the next joint (the last link: towards its
  tip, a body named ``tip``, an MJCF site or SDF frame ``tip``, or a single massless body fixed to the last link).
  flatarm's angles are ``q = axis_signs * q_file + zero_offsets_rad`` (zero: the chain straight).
* Inertias are projected on ``n`` through each link's centre; the bodies must meet the flatness mass
  conditions (to :data:`flatarm.model.arm.MASS_CONDITION_RTOL`, as ``[[arm.links]]``).
* Passive joints are the last ones; each has a spring (from the file, or the scenario's ``[spring]``) resting
  with the links in line; motor joints have no spring, damper or friction.

Every refusal is a :class:`~flatarm.base.errors.ConfigError` of one line naming the file, the element and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..base.errors import ConfigError, FlatarmError
from ..model.arm import MASS_CONDITION_RTOL, Arm, LinkMass, Outline
from .bodies import Body, chain_inertias, check_balanced
from .shapes import Shape, outline_of, projected_points

#: Largest angle (rad) between two hinge axes taken as parallel, and between a spring's rest angle and the
#: straight chain; what a file of 6-digit numbers can meet, and a coupling flatarm's results do not see.
ANGLE_TOL = 1e-6


@dataclass(frozen=True)
class RawBody:
    """A rigid body as the file gives it (body frame; SI units).

    ``mass`` None: the file gives no inertial (a frame-like body such as a tip); ``inertia`` (3, 3) is about
    the centre ``com`` (3,), None when the file gives none.
    """

    name: str
    element: str
    mass: float | None = None
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray | None = None
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class RawJoint:
    """A joint as the file gives it: ``kind`` 'hinge', 'fixed' or the file's name of any other type.

    ``pose`` (4, 4) is the child's frame in the parent's at the written configuration, where the hinge's angle
    is ``written_angle`` (MJCF's ``ref``; 0 elsewhere); ``axis`` and ``axis_point`` (3,) are in the child's frame.
    ``driven_by`` names an actuator or transmission on it (None: none).
    """

    name: str
    element: str
    kind: str
    parent: str
    child: str
    pose: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    axis_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    written_angle: float = 0.0
    stiffness: float = 0.0
    spring_reference: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    torque_limit: float | None = None
    driven_by: str | None = None


@dataclass(frozen=True)
class RawModel:
    """A model file as its reader saw it.

    ``tip`` is (body, point (3,) in its frame) or None; ``gravity`` the world's gravity (3,) or None when the
    file says nothing; ``passive`` the passive joints the file names (MJCF: hinges without actuator) or None;
    ``outlines`` exact outlines by link name (flatarm's channel: points (k, 2) in flatarm's link frame).
    """

    where: str
    name: str
    root: str
    bodies: tuple[RawBody, ...]
    joints: tuple[RawJoint, ...]
    tip: tuple | None = None
    gravity: np.ndarray | None = None
    passive: tuple[str, ...] | None = None
    outlines: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ImportedModel:
    """flatarm's arm read from a model file, and what else the file says.

    Attributes
    ----------
    arm : Arm
        Built from the links' masses (:meth:`Arm.from_links`) when every centre is on its link axis.
    joint_names : tuple of str, length n
        The hinges from the base out.
    passive_joints : tuple of str, length m
        The last m of them.
    zero_offsets_rad, axis_signs : tuple, length n
        flatarm's angles are ``axis_signs * q_file + zero_offsets_rad`` (rad); zero offsets: the file's zero is
        flatarm's straight chain.
    coulomb_friction_nm : tuple of float or None, length m
        The passive joints' Coulomb friction (N m), None when the file gives none.
    torque_limits_nm : tuple of float or None, length n - m
        The motors' torque limits (N m), None unless the file limits every motor.
    gravity_m_s2 : float or None
        Gravity in the plane of motion (m/s^2; 0: normal to it), None when the file says nothing.
    outline_sources : tuple of str, length n
        Where each outline comes from: 'flatarm' (the exact channel), 'collision', 'visual' or 'none'.
    path : str
    """

    arm: Arm
    joint_names: tuple[str, ...]
    passive_joints: tuple[str, ...]
    zero_offsets_rad: tuple[float, ...]
    axis_signs: tuple[int, ...]
    coulomb_friction_nm: tuple[float, ...] | None
    torque_limits_nm: tuple[float, ...] | None
    gravity_m_s2: float | None
    outline_sources: tuple[str, ...]
    path: str

    def to_file_angles(self, q) -> np.ndarray:
        """flatarm's joint angles ``q`` (..., n) as the file's (rad)."""
        return np.asarray(self.axis_signs) * (np.asarray(q, dtype=float) - np.asarray(self.zero_offsets_rad))

    def from_file_angles(self, q_file) -> np.ndarray:
        """The file's joint angles (..., n) as flatarm's (rad)."""
        return np.asarray(self.axis_signs) * np.asarray(q_file, dtype=float) + np.asarray(self.zero_offsets_rad)


def refuse(where: str, element: str, text: str) -> ConfigError:
    """The one-line error of a reader: ``<file> <element>: <text>``."""
    return ConfigError(f"{where} {element}: {text}".replace("\n", " "))


def _wrap(angle: float) -> float:
    return float((angle + math.pi) % (2 * math.pi) - math.pi)


def _rot2(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


# ------------------------------------------------------------------------------------------ the chain's shape


def _joints_below(raw: RawModel, names: set[str]) -> dict:
    """The joints hanging from each body, every joint checked: a hinge or fixed joint between known links, one
    parent per link."""
    below, parent_joint = {}, {}
    for j in raw.joints:
        if j.kind not in ("hinge", "fixed"):
            raise refuse(raw.where, j.element, f"type = {j.kind!r}: flatarm's arms have hinge joints (revolute, "
                         "continuous) joined by fixed ones only")
        for end in (j.parent, j.child):
            if end not in names:
                raise refuse(raw.where, j.element, f"names the link {end!r}, which the file does not define")
        if j.child in parent_joint:
            raise refuse(raw.where, j.element, f"child {j.child!r} is the child of {parent_joint[j.child]!r} too: a "
                         "closed loop, not a serial chain")
        parent_joint[j.child] = j.name
        below.setdefault(j.parent, []).append(j)
    return below


def _tree(raw: RawModel):
    """The hinges from the base out, each link's bodies, and every body's pose in the world at the written
    configuration."""
    names = {b.name for b in raw.bodies} | {raw.root}
    below = _joints_below(raw, names)
    # world: each body's pose in the world; local: in its link's first body (exact products for a straight
    # chain, whatever its place in the world); step: the next link's first body in this link's
    world, local, step = {raw.root: np.eye(4)}, {raw.root: np.eye(4)}, {}
    groups, hinges = [[raw.root]], []
    stack = [(raw.root, 0)]
    while stack:
        body, g = stack.pop()
        for j in below.get(body, []):
            world[j.child] = world[body] @ j.pose
            local[j.child] = local[body] @ j.pose if j.kind == "fixed" else np.eye(4)
            if j.kind == "fixed":
                groups[g].append(j.child)
                stack.append((j.child, g))
                continue
            out = [h for h, src in hinges if src == g]
            if out:
                raise refuse(raw.where, j.element, f"a branch: {out[0].name!r} and {j.name!r} both hang from "
                             f"{groups[g][0]!r}; flatarm's arms are serial chains")
            hinges.append((j, g))
            step[j.name] = local[body] @ j.pose
            groups.append([j.child])
            stack.append((j.child, len(groups) - 1))
    loose = sorted(names - set(world))
    if loose:
        body = next(b for b in raw.bodies if b.name == loose[0])
        raise refuse(raw.where, body.element, "is joined to nothing (a free body): flatarm's arms are one chain on a "
                     "fixed base")
    order, g = [], 0  # follow the chain from the base: the hinge below link g moves link g + 1
    while any(src == g for _, src in hinges):
        j, _ = next((h, src) for h, src in hinges if src == g)
        order.append(j)
        g = next(k for k, grp in enumerate(groups) if grp[0] == j.child)
    if len(order) < 2:
        raise ConfigError(f"{raw.where}: {len(order)} hinge joint(s): flatarm's arms have at least two links (a "
                          "motor joint and a passive one)")
    link_groups = [next(grp for grp in groups if grp[0] == j.child) for j in order]
    return order, link_groups, world, local, step


def _plane(raw: RawModel, hinges, world):
    """The plane's normal (3,) and in-plane basis (2, 3) in the world, the axis signs, and gravity in the plane."""
    axes = []
    for j in hinges:
        norm = float(np.linalg.norm(j.axis))
        if not norm > 0:
            raise refuse(raw.where, j.element, f"axis = {list(j.axis)} must be a non-zero vector")
        axes.append(world[j.child][:3, :3] @ (np.asarray(j.axis) / norm))
    n = axes[0]
    signs = []
    for j, u in zip(hinges, axes):
        tilt = math.asin(min(1.0, float(np.linalg.norm(np.cross(n, u)))))
        if tilt > ANGLE_TOL:
            raise refuse(raw.where, j.element, f"axis {np.round(u, 9).tolist()} (in the world) is {tilt:.3g} rad "
                         f"off the axis {np.round(n, 9).tolist()} of {hinges[0].name!r}: a spatial chain; flatarm's "
                         f"arms are planar (parallel axes, to {ANGLE_TOL:g} rad)")
        signs.append(1 if float(u @ n) > 0 else -1)
    gravity = None
    ey = None
    if raw.gravity is not None:
        g = np.asarray(raw.gravity, dtype=float)
        in_plane = g - (g @ n) * n
        gravity = float(np.linalg.norm(in_plane))
        if gravity <= ANGLE_TOL * max(float(np.linalg.norm(g)), 1.0):
            gravity = 0.0
        else:
            ey = -in_plane / gravity
    if ey is None:
        world = np.eye(3)[1] if abs(n[1]) < 1 - ANGLE_TOL else np.eye(3)[2]
        ey = world - (world @ n) * n
        ey /= np.linalg.norm(ey)
    ex = np.cross(ey, n)
    return n, np.vstack([ex, ey]), signs, gravity


def _tip(raw: RawModel, last_group, local):
    """The tip's position (3,) in the last link's first body: the file's tip, a body 'tip', or the one massless
    body."""
    bodies = {b.name: b for b in raw.bodies}
    if raw.tip is not None:
        body, point = raw.tip
        if body not in last_group:
            raise ConfigError(f"{raw.where}: the tip is on {body!r}, not on the last link {last_group[0]!r}")
        return local[body][:3, :3] @ np.asarray(point) + local[body][:3, 3]
    frames = [b for b in last_group[1:] if b == "tip"] or [b for b in last_group[1:] if bodies[b].mass is None]
    if len(frames) != 1:
        raise ConfigError(f"{raw.where}: the last link {last_group[0]!r} has no tip: add a massless link 'tip' on a "
                          "fixed joint (URDF), a <frame name='tip'> (SDF) or a <site name='tip'> (MJCF) at its end")
    return local[frames[0]][:3, 3]


# ------------------------------------------------------------------------------------------ the links' physics


def _link_body(raw: RawModel, group, local, n, A, b, length) -> Body:
    """One link's body in flatarm's link frame (``y = A x + b`` from its first body's, whose frame has the plane's
    normal ``n``): its bodies combined."""
    bodies = [bb for bb in raw.bodies if bb.name in group]
    massive = [bb for bb in bodies if bb.mass is not None and bb.mass > 0]
    element = next((bb.element for bb in bodies if bb.name == group[0]), repr(group[0]))
    for body in bodies:
        if body.mass is not None and body.mass > 0 and body.inertia is None:
            raise refuse(raw.where, body.element, f"mass = {body.mass!r} kg but no inertia: give its inertia tensor")
        if body.inertia is not None:
            w = np.linalg.eigvalsh((body.inertia + body.inertia.T) / 2)
            if w.min() < -1e-12 * max(float(abs(w).max()), 1e-300):
                raise refuse(raw.where, body.element, f"inertia with principal moments {w.tolist()} kg m^2 is not "
                             "a physical inertia (they must be >= 0)")
    if not massive:
        raise refuse(raw.where, element, "has no mass (no inertial): flatarm needs every moving link's mass, centre "
                     "of mass and inertia")
    mass = sum(bb.mass for bb in massive)
    centres = [local[bb.name][:3, :3] @ bb.com + local[bb.name][:3, 3] for bb in massive]
    com = sum(bb.mass * c for bb, c in zip(massive, centres)) / mass
    inertia = np.zeros((3, 3))
    for body, c in zip(massive, centres):  # about the link's centre: each tensor turned, then Steiner
        R, r = local[body.name][:3, :3], c - com
        inertia += R @ body.inertia @ R.T + body.mass * (r @ r * np.eye(3) - np.outer(r, r))
    x = A @ com + b
    return Body(mass=float(mass), com=(float(x[0]), float(x[1])), inertia_zz=max(float(n @ inertia @ n), 0.0),
                length=float(length))


def _plane_map(plane, rotation, axis_point, theta):
    """The affine map ``y = A x + b`` from a link's first body (turned by ``rotation`` in the world, its joint's
    axis through ``axis_point``) to flatarm's link frame."""
    A = _rot2(-theta) @ plane @ rotation
    return A, -A @ axis_point


def _outline(raw: RawModel, group, local, A, b):
    """A link's outline: flatarm's channel, else its collision shapes, else its visual ones; and its source."""
    if group[0] in raw.outlines:
        return Outline(tuple(map(tuple, np.asarray(raw.outlines[group[0]]).tolist()))), "flatarm"
    for collision, source in ((True, "collision"), (False, "visual")):
        points = [projected_points(s, A @ local[body.name][:3, :3], A @ local[body.name][:3, 3] + b)
                  for body in raw.bodies if body.name in group for s in body.shapes if s.collision == collision]
        if points:
            return outline_of(points), source
    return None, "none"


# ------------------------------------------------------------------------------------------ the arm


def _geometry(raw: RawModel, hinges, groups, world, local, step):
    """The chain in the plane: normal, signs, gravity, lengths, link angles at the written configuration, maps."""
    n, plane, signs, gravity = _plane(raw, hinges, world)
    ends = [(step[j.name] @ np.append(j.axis_point, 1.0))[:3] for j in hinges[1:]] + [_tip(raw, groups[-1], local)]
    rotations = [world[grp[0]][:3, :3] for grp in groups]
    arms = [plane @ R @ (e - j.axis_point) for R, e, j in zip(rotations, ends, hinges)]
    scale = max(float(np.hypot(*d)) for d in arms)
    lengths, thetas = [], []
    for i, d in enumerate(arms):
        length = float(np.hypot(*d))
        if not length > 1e-9 * scale:
            nxt = repr(hinges[i + 1].name) if i + 1 < len(hinges) else "the tip"
            raise refuse(raw.where, hinges[i].element, f"{nxt} lies on its axis: link {groups[i][0]!r} has no "
                         "length in the plane of motion")
        lengths.append(length)
        thetas.append(math.atan2(d[1], d[0]))
    maps = [_plane_map(plane, R, j.axis_point, t) for R, j, t in zip(rotations, hinges, thetas)]
    normals = [R.T @ n for R in rotations]
    return normals, signs, gravity, lengths, thetas, maps


def _passive(raw: RawModel, names, passive_joints):
    """The passive joints: the scenario's list, else the file's; they must be the last ones."""
    passive = tuple(passive_joints) if passive_joints is not None else raw.passive
    if passive is None:
        raise ConfigError(f"{raw.where}: which joints are passive? name them in a scenario file beside it: [arm] "
                          f"model_file = ... and passive_joints = [\"{names[-1]}\"] (its hinges: {list(names)})")
    unknown = [p for p in passive if p not in names]
    if unknown:
        raise ConfigError(f"{raw.where}: passive_joints = {list(passive)}: {unknown[0]!r} is not one of the file's "
                          f"hinges {list(names)}")
    m = len(set(passive))
    if m == 0:
        raise ConfigError(f"{raw.where}: no passive joint among the hinges {list(names)} (every one has an actuator): "
                          "flatarm's arms end in passive, elastic joints")
    if m == len(names) or set(passive) != set(names[len(names) - m:]):
        raise ConfigError(f"{raw.where}: passive joints {list(passive)} of the hinges {list(names)}: flatarm's arms "
                          "have motor joints first and passive ones after, at least one of each")
    return names[len(names) - m:]


def _check_motor_joint(raw: RawModel, j) -> None:
    """A motor joint carries no spring, damper or friction (the motor's torque is flatarm's)."""
    for what, value in (("stiffness", j.stiffness), ("damping", j.damping), ("friction", j.friction)):
        if value != 0:
            raise refuse(raw.where, j.element, f"{what} = {value!r} on a motor joint: flatarm's motor joints "
                         "have no spring, damper or friction (the motor's torque is flatarm's); set it to 0 "
                         "or name the joint passive")


def _check_passive_joint(raw: RawModel, j, offset: float, sign: float) -> None:
    """A passive joint: no actuator, no negative coefficient, a spring resting with the links in line."""
    if j.driven_by:
        raise refuse(raw.where, j.element, f"is passive but {j.driven_by} drives it")
    for what, value in (("stiffness", j.stiffness), ("damping", j.damping), ("friction", j.friction)):
        if value < 0:
            raise refuse(raw.where, j.element, f"{what} = {value!r} must be >= 0")
    rest = _wrap(offset + sign * j.spring_reference)
    if abs(rest) > ANGLE_TOL:
        raise refuse(raw.where, j.element, f"spring reference = {j.spring_reference!r} rad rests the spring "
                     f"{rest:.6g} rad from the straight chain (the file's angle "
                     f"{_wrap(-sign * offset):.9g} rad): flatarm's springs rest with the links in line")


def _springs(raw: RawModel, hinges, passive, offsets, signs, stiffness):
    """The passive joints' stiffness (the scenario's if given), damping and friction, every joint checked."""
    k_file = []
    for i, j in enumerate(hinges):
        if j.name not in passive:
            _check_motor_joint(raw, j)
        else:
            _check_passive_joint(raw, j, offsets[i], signs[i])
            k_file.append((j, j.stiffness))
    m = len(k_file)
    if stiffness is not None:
        k = [float(x) for x in np.atleast_1d(stiffness)]
        if len(k) not in (1, m):
            raise ConfigError(f"{raw.where}: stiffness = {k} needs 1 or {m} values (one per passive joint)")
        return tuple(k * m if len(k) == 1 else k)
    for j, k in k_file:
        if not k > 0:
            raise refuse(raw.where, j.element, "a passive joint with no stiffness: give it a spring in the file or "
                         "[spring] stiffness_nm_per_rad in the scenario")
    return tuple(k for _, k in k_file)


def build_model(raw: RawModel, *, passive_joints=None, stiffness=None, damping=None,
                damping_ratio: float | None = None) -> ImportedModel:
    """flatarm's arm of a model file (see the module docstring); the spring arguments override the file's.

    Parameters
    ----------
    raw : RawModel
    passive_joints : sequence of str, optional
        The passive joints (the scenario's ``[arm] passive_joints``); default: what the file names.
    stiffness, damping : float or sequence of float, optional
        The passive joints' springs (N m/rad) and dampers (N m s/rad), one value or one per passive joint.
    damping_ratio : float, optional
        The damping instead, by eq. (23), on the stiffness used.
    """
    hinges, groups, world, local, step = _tree(raw)
    normals, signs, gravity, lengths, thetas, maps = _geometry(raw, hinges, groups, world, local, step)
    names = tuple(j.name for j in hinges)
    offsets = tuple(_wrap(t - (thetas[i - 1] if i else 0.0) - signs[i] * hinges[i].written_angle)
                    for i, t in enumerate(thetas))
    bodies = [_link_body(raw, grp, local, n, A, b, a) for grp, n, (A, b), a in zip(groups, normals, maps, lengths)]
    try:
        check_balanced(bodies, where=raw.where, rtol=MASS_CONDITION_RTOL)
    except FlatarmError as exc:
        raise ConfigError(f"{exc} (links {[grp[0] for grp in groups]})") from None
    passive = _passive(raw, names, passive_joints)
    k = _springs(raw, hinges, passive, offsets, signs, stiffness)
    files_damping = [j.damping for j in hinges if j.name in passive]
    if damping is None and damping_ratio is None:
        damping = files_damping
    found = [_outline(raw, grp, local, A, b) for grp, (A, b) in zip(groups, maps)]
    outlines = [o if o is not None else Outline.segment(0.0, a) for (o, _), a in zip(found, lengths)]
    try:
        if abs(bodies[0].com[1]) <= MASS_CONDITION_RTOL * max(lengths):  # on the link axis: the masses gravity needs
            links = [LinkMass(b.mass, 0.0, b.inertia_zz, b.length, b.com[0], 0.0) for b in bodies]
            arm = Arm.from_links(links, k, damping=damping, damping_ratio=damping_ratio, outlines=outlines,
                                 enforce_mass_conditions=False, name=raw.name)
        else:
            arm = Arm.from_inertias(chain_inertias(bodies), k, damping=damping, damping_ratio=damping_ratio,
                                    lengths=lengths, outlines=outlines, name=raw.name)
    except FlatarmError as exc:
        raise ConfigError(f"{raw.where}: {exc}") from None
    friction = tuple(float(j.friction) for j in hinges if j.name in passive)
    limits = [j.torque_limit for j in hinges if j.name not in passive]
    return ImportedModel(arm=arm, joint_names=names, passive_joints=tuple(passive), zero_offsets_rad=offsets,
                         axis_signs=tuple(signs), coulomb_friction_nm=friction if any(friction) else None,
                         torque_limits_nm=tuple(limits) if all(x is not None for x in limits) else None,
                         gravity_m_s2=gravity, outline_sources=tuple(src for _, src in found), path=raw.where)
