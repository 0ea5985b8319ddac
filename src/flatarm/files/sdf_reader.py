"""SDFormat (1.7 or newer) model files read into flatarm's arms (with the standard library's XML parser).

A file holds a ``<model>``, bare or in a ``<world>`` (whose ``<gravity>`` is the file's gravity; a bare model
says nothing of gravity).  Poses follow SDFormat 1.7's frame semantics: a link's ``<pose>`` is relative to the
model unless ``relative_to`` names a link, joint or ``<frame>``; a joint's to its child link; an ``<axis><xyz>``
is in the joint's frame unless ``expressed_in`` says otherwise; ``degrees="true"`` and ``rotation_format=
"quat_xyzw"`` are read.  A joint's ``<axis><dynamics>`` gives ``damping``, ``friction``, ``spring_reference`` and
``spring_stiffness``; ``<limit><effort>`` > 0 a torque limit.  The passive joints are the scenario's
``passive_joints`` or those of flatarm's extension element; the tip a ``<frame name="tip">`` or a link ``tip``.
Nested models, ``<include>`` and SDFormat before 1.7 are refused.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..base.errors import ConfigError
from .chain import ImportedModel, RawBody, RawJoint, RawModel, build_model, refuse
from .shapes import Shape
from .xml_model import attr, number, numbers, parse_xml, read_extension

#: The oldest SDFormat version read (its frame semantics, ``relative_to``, are the ones implemented).
OLDEST_VERSION = (1, 7)


def _rotation(rpy) -> np.ndarray:
    (cr, sr), (cp, sp), (cy, sy) = [(math.cos(a), math.sin(a)) for a in rpy]
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def quaternion_matrix(w, x, y, z) -> np.ndarray:
    """The rotation of the unit quaternion ``w + x i + y j + z k`` (normalised first)."""
    q = np.array([w, x, y, z], dtype=float)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose_matrix(element, where: str, label: str) -> np.ndarray:
    """The 4x4 transform of a ``<pose>`` element (identity when None)."""
    T = np.eye(4)
    if element is None or not (element.text or "").strip():
        return T
    values = numbers(element.text, None, where, label, "pose")
    if element.get("rotation_format", "euler_rpy") == "quat_xyzw":
        if len(values) != 7:
            raise refuse(where, label, f"pose = {element.text!r} needs 7 numbers (x y z qx qy qz qw)")
        T[:3, :3] = quaternion_matrix(values[6], *values[3:6])
    else:
        if len(values) != 6:
            raise refuse(where, label, f"pose = {element.text!r} needs 6 numbers (x y z roll pitch yaw)")
        angles = np.radians(values[3:]) if element.get("degrees", "false").strip() == "true" else values[3:]
        T[:3, :3] = _rotation(angles)
    T[:3, 3] = values[:3]
    return T


class _Frames:
    """SDFormat 1.7's pose graph: every frame's pose relative to another, resolved exactly along the graph."""

    def __init__(self, model, where: str):
        self.where, self.graph = where, {"__model__": ("world", pose_matrix(model.find("pose"), where, "<model>"))}
        self.links, self.attached = {}, {}
        for kind in ("link", "joint", "frame"):
            for element in model.findall(kind):
                name, label = element.get("name"), f"<{kind} name={attr(element.get('name'))}>"
                if name in self.graph:
                    raise refuse(where, label, f"the name {name!r} is taken by another link, joint or frame")
                self.attached[name] = {"link": name, "joint": (element.findtext("child") or "").strip(),
                                       "frame": element.get("attached_to") or "__model__"}[kind]
                pose = element.find("pose")
                base = pose.get("relative_to") if pose is not None else None
                self.graph[name] = (base or (self.attached[name] if kind != "link" else "__model__"),
                                    pose_matrix(pose, where, label))
                if kind == "link":
                    self.links[name] = element

    def _chain(self, name: str) -> list:
        chain, seen = [name], {name}
        while chain[-1] != "world":
            if chain[-1] not in self.graph:
                raise ConfigError(f"{self.where}: relative_to = {chain[-1]!r} names no link, joint or frame")
            chain.append(self.graph[chain[-1]][0])
            if chain[-1] in seen:
                raise ConfigError(f"{self.where}: the poses of {name!r} are relative to each other in a loop")
            seen.add(chain[-1])
        return chain

    def pose_in(self, name: str, base: str) -> np.ndarray:
        """The pose of frame ``name`` in frame ``base`` (4, 4), through their closest common frame."""
        up, down = self._chain(name), self._chain(base)
        common = next(f for f in up if f in down)

        def below(chain):
            T = np.eye(4)
            for f in reversed(chain[:chain.index(common)]):
                T = T @ self.graph[f][1]
            return T

        return np.linalg.inv(below(down)) @ below(up)

    def link_of(self, name: str) -> str:
        """The link a frame is attached to (a joint's child; a frame's ``attached_to``, followed)."""
        start = name
        for _ in range(len(self.graph) + 1):
            if name in self.links:
                return name
            name = self.attached.get(name, "world")
        raise ConfigError(f"{self.where}: the frame {start!r} is attached to no link")


def _value(element, tag: str, where: str, label: str, default: float) -> float:
    found = element.find(tag) if element is not None else None
    return number(None if found is None else found.text, where, label, tag, default=default)


def _shapes(frames: _Frames, link, base: Path, where: str) -> tuple:
    out, name = [], link.get("name")
    for tag, collision in (("collision", True), ("visual", False)):
        for item in link.findall(tag):
            label = f"<{tag} name={attr(item.get('name'))}> of <link name={attr(name)}>"
            pose_el = item.find("pose")
            rel = pose_el.get("relative_to") if pose_el is not None else None
            pose = (frames.pose_in(rel, name) if rel else np.eye(4)) @ pose_matrix(pose_el, where, label)
            geometry = item.find("geometry")
            kinds = [child.tag for child in (geometry if geometry is not None else [])]
            kind = kinds[0] if kinds else None
            g = geometry.find(kind) if kind else None
            if kind == "box":
                shape = Shape("box", tuple(numbers(g.findtext("size"), 3, where, label, "box size")), pose, collision)
            elif kind in ("cylinder", "capsule"):
                shape = Shape(kind, (_value(g, "radius", where, label, None), _value(g, "length", where, label, None)),
                              pose, collision)
            elif kind == "sphere":
                shape = Shape("sphere", (_value(g, "radius", where, label, None),), pose, collision)
            elif kind == "ellipsoid":
                shape = Shape("ellipsoid", tuple(numbers(g.findtext("radii"), 3, where, label, "radii")), pose,
                              collision)
            elif kind == "mesh":
                shape = Shape("mesh", (), pose, collision, _mesh(g, base, where, label))
            else:
                raise refuse(where, label, f"geometry {kind!r}: flatarm projects box, cylinder, capsule, sphere, "
                             "ellipsoid and mesh")
            out.append(shape)
    return tuple(out)


def _mesh(g, base: Path, where: str, label: str) -> np.ndarray:
    import trimesh

    uri = (g.findtext("uri") or "").strip()
    if "://" in uri.removeprefix("file://"):
        raise refuse(where, label, f"mesh uri = {uri!r}: give a path relative to the SDF file")
    try:
        vertices = np.asarray(trimesh.load(base / uri.removeprefix("file://"), force="mesh").vertices, dtype=float)
    except Exception as exc:  # trimesh raises many kinds for a file it cannot read
        raise refuse(where, label, f"mesh uri = {uri!r} cannot be read ({exc})") from None
    scale = g.findtext("scale")
    return vertices * (numbers(scale, 3, where, label, "scale") if scale else 1.0)


def _body(frames: _Frames, link, base: Path, where: str) -> RawBody:
    name = link.get("name")
    label = f"<link name={attr(name)}>"
    inertial = link.find("inertial")
    shapes = _shapes(frames, link, base, where)
    if inertial is None:  # SDFormat's default is 1 kg with a unit inertia: refused unless the link is the base
        return RawBody(name, label, shapes=shapes)
    pose = pose_matrix(inertial.find("pose"), where, label + " <inertial>")
    mass = _value(inertial, "mass", where, label, 1.0)
    element = inertial.find("inertia")
    if element is None:
        return RawBody(name, label, mass=mass, com=pose[:3, 3], inertia=None, shapes=shapes)
    i = {k: _value(element, k, where, label, 1.0 if k in ("ixx", "iyy", "izz") else 0.0)
         for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    tensor = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])
    R = pose[:3, :3]
    return RawBody(name, label, mass=mass, com=pose[:3, 3], inertia=R @ tensor @ R.T, shapes=shapes)


def _joint(frames: _Frames, joint, where: str) -> RawJoint:
    name = joint.get("name")
    label = f"<joint name={attr(name)}>"
    kind = joint.get("type", "")
    parent, child = (joint.findtext("parent") or "").strip(), (joint.findtext("child") or "").strip()
    for end in (parent, child):
        if end != "world" and end not in frames.links:
            raise refuse(where, label, f"names the link {end!r}, which the file does not define")
    axis = joint.find("axis")
    in_child = frames.pose_in(name, child)
    direction = np.array([0.0, 0.0, 1.0])
    if axis is not None and axis.find("xyz") is not None:
        xyz = axis.find("xyz")
        direction = numbers(xyz.text, 3, where, label, "axis xyz")
        frame = xyz.get("expressed_in")
        R = (frames.pose_in(frame, child) if frame else in_child)[:3, :3]
        direction = R @ direction
    dyn, limit = (axis.find("dynamics"), axis.find("limit")) if axis is not None else (None, None)
    effort = _value(limit, "effort", where, label, -1.0)
    return RawJoint(name, label, {"revolute": "hinge", "continuous": "hinge"}.get(kind, kind), parent, child,
                    frames.pose_in(child, parent), axis=direction, axis_point=in_child[:3, 3],
                    stiffness=_value(dyn, "spring_stiffness", where, label, 0.0),
                    spring_reference=_value(dyn, "spring_reference", where, label, 0.0),
                    damping=_value(dyn, "damping", where, label, 0.0),
                    friction=_value(dyn, "friction", where, label, 0.0), torque_limit=effort if effort > 0 else None)


def _model(root, where: str):
    version = tuple(int(p) for p in root.get("version", "0").split(".") if p.isdigit())
    if version < OLDEST_VERSION:
        raise ConfigError(f"{where} <sdf>: version = {root.get('version')!r}: flatarm reads SDFormat "
                          f"{'.'.join(map(str, OLDEST_VERSION))} or newer (its frame semantics); convert it with "
                          "`gz sdf -p`")
    world = root.find("world")
    models = (world if world is not None else root).findall("model")
    if len(models) != 1:
        raise ConfigError(f"{where}: {len(models)} <model> elements: flatarm reads one")
    for tag in ("model", "include"):
        if models[0].find(tag) is not None:
            raise refuse(where, f"<{tag}>", "a nested model: flatarm reads one flat <model>")
    gravity = None
    if world is not None:
        text = world.findtext("gravity")
        gravity = numbers(text, 3, where, "<gravity>", "gravity") if text else np.array([0.0, 0.0, -9.8])
    return models[0], gravity


def read_sdf(path, *, passive_joints=None, stiffness=None, damping=None, damping_ratio=None) -> ImportedModel:
    """flatarm's arm of an SDF file; the arguments are :func:`flatarm.files.urdf.read_urdf`'s."""
    path = Path(path)
    where = str(path)
    root = parse_xml(path, "SDF")
    if root.tag != "sdf":
        raise ConfigError(f"{where}: the root element is <{root.tag}>, an SDF file's is <sdf>")
    model, gravity = _model(root, where)
    frames = _Frames(model, where)
    joints = tuple(_joint(frames, j, where) for j in model.findall("joint"))
    children = {j.child for j in joints}
    roots = ["world"] if any(j.parent == "world" for j in joints) else [n for n in frames.links if n not in children]
    if not roots:
        raise ConfigError(f"{where}: every link is some joint's child: no fixed base")
    bodies = tuple(_body(frames, link, path.parent, where) for link in frames.links.values())
    for b in bodies:
        if b.mass is None and b.name != roots[0]:
            raise refuse(where, b.element, "has no <inertial>, which SDFormat reads as 1 kg with a unit inertia: give "
                         "its <inertial> (a tip is a <frame name='tip'>)")
    if roots[0] != "world" and gravity is not None:  # the base link's frame is the chain's world
        gravity = frames.pose_in("world", roots[0])[:3, :3] @ gravity
    tip = None
    if "tip" in frames.graph and "tip" not in frames.links:
        body = frames.link_of("tip")
        tip = (body, frames.pose_in("tip", body)[:3, 3])
    extension = read_extension(model, where)
    raw = RawModel(where=where, name=model.get("name", "model"), root=roots[0], bodies=bodies, joints=joints, tip=tip,
                   gravity=gravity, passive=extension["passive"], outlines=extension["outlines"])
    return build_model(raw, passive_joints=passive_joints, stiffness=stiffness, damping=damping,
                       damping_ratio=damping_ratio)
