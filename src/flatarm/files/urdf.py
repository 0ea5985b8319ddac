"""URDF model files of flatarm's arms, written and read (with yourdfpy).

What a written file holds (the model-file contract of ``docs/model-files.rst``):

* ``<link name="world"/>`` (a root named ``world`` fixes the arm in Gazebo), then ``linkI`` on ``jointI``, a
  ``continuous`` hinge about its frame's +z axis (a continuous joint needs no position limits; flatarm's arms
  have none), at ``(a_{i-1}, 0, 0)`` in link ``i - 1``; a massless ``tip`` link on the fixed ``tip_joint`` at
  ``(a_n, 0, 0)`` in the last link.
* Each link's ``<inertial>`` is its body of :func:`flatarm.files.bodies.bodies_of`: mass, centre ``(x, y, 0)``,
  inertia ``diag(Izz, Izz, Izz)`` about it.  ``<dynamics damping= friction=>``: the passive joints' ``c_j`` and
  Coulomb friction, zeros on the motor joints.  ``<limit effort= velocity=>`` when ``[limits]`` gives a torque or a
  speed (URDF wants both attributes: the one not given is written :data:`NO_LIMIT`, SDFormat's "unlimited").
* The stiffness: Gazebo's joint extension ``<gazebo reference="jointJ"><springStiffness>k</springStiffness>
  <springReference>0.0</springReference></gazebo>``, which Gazebo turns into SDFormat's ``spring_stiffness`` and
  ``spring_reference``, and which yourdfpy, urdfdom and the ROS tools skip without a word.
* flatarm's extension element (:mod:`flatarm.files.xml_model`): the passive joints, the gravity vector (URDF has
  none: ``0 -g 0`` for a vertical arm, ``0 0 -9.81`` normal to the plane otherwise) and the exact outlines.
  Viewer geometry (``<visual>`` and ``<collision>``): a cylinder of 1 mm radius along a segment outline, a box for
  a rectangle, a thin box along each edge of another polygon.

Reading (:func:`read_urdf`) takes any URDF of a planar serial chain (:mod:`flatarm.files.chain` says what is
accepted); ``<mimic>`` is refused, and so is any ``<transmission>`` but a SimpleTransmission of one motor joint.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.errors import ConfigError
from ..base.io import write_text
from .bodies import bodies_of
from .chain import ImportedModel, RawBody, RawJoint, RawModel, build_model, refuse
from .shapes import Shape
from .xml_model import (
    FLATARM_NS,
    attr,
    extension_text,
    gravity_vector,
    joint_physics,
    num,
    number,
    numbers,
    nums,
    outline_shapes,
    parse_xml,
    provenance_comment,
    read_extension,
)

#: The value written for a limit URDF requires and the scenario does not give (SDFormat's "unlimited").
NO_LIMIT = 1e16
#: What the provenance comment says the file holds.
CONTENT = ("URDF: hinge joints about z, damping and Coulomb friction in <dynamics>, stiffness in Gazebo's "
           "<springStiffness>, flatarm's extension element")


def _geometry_lines(outline, indent: str) -> list[str]:
    lines = []
    for tag in ("visual", "collision"):
        for kind, size, xyz, rpy in outline_shapes(outline):
            shape = (f'<cylinder radius="{num(size[0])}" length="{num(size[1])}"/>' if kind == "cylinder"
                     else f'<box size="{nums(size)}"/>')
            lines += [f"{indent}<{tag}>", f'{indent}  <origin xyz="{nums(xyz)}" rpy="{nums(rpy)}"/>',
                      f"{indent}  <geometry>{shape}</geometry>", f"{indent}</{tag}>"]
    return lines


def _joint_lines(i: int, parent: str, x: float, phys: dict) -> list[str]:
    lines = [f'  <joint name="joint{i + 1}" type="continuous">', f'    <parent link="{parent}"/>',
             f'    <child link="link{i + 1}"/>', f'    <origin xyz="{nums((x, 0.0, 0.0))}" rpy="0.0 0.0 0.0"/>',
             '    <axis xyz="0.0 0.0 1.0"/>']
    if phys["effort"] is not None or phys["velocity"] is not None:
        effort = phys["effort"] if phys["effort"] is not None else NO_LIMIT
        velocity = phys["velocity"] if phys["velocity"] is not None else NO_LIMIT
        lines.append(f'    <limit effort="{num(effort)}" velocity="{num(velocity)}"/>')
    lines += [f'    <dynamics damping="{num(phys["damping"])}" friction="{num(phys["friction"])}"/>', "  </joint>"]
    return lines


def urdf_text(arm, *, limits=None, gravity_m_s2: float = 0.0, joint_torques=(), provenance: str = "",
              timestep: float | None = None) -> str:
    """The URDF of ``arm`` (see the module docstring).

    Parameters
    ----------
    arm : Arm
    limits : Limits, optional
        ``torque_nm`` becomes the motor joints' ``effort``, ``speed_rad_s`` every joint's ``velocity``.
    gravity_m_s2 : float
        Gravity in a vertical plane (m/s^2); 0: a horizontal arm.
    joint_torques : tuple or dict
        The scenario's nonlinear joint torques: Coulomb friction becomes ``friction``; any other is refused.
    provenance : str
        The scenario's name, for the provenance comment.
    timestep : float, optional
        Ignored: the model writers' common signature (:mod:`flatarm.files.model_export`) has it for MJCF.
    """
    bodies = bodies_of(arm)
    physics = joint_physics(arm, limits, joint_torques, "URDF")
    lines = ['<?xml version="1.0"?>', provenance_comment(arm, provenance, CONTENT),
             f'<robot name={attr(arm.name)} xmlns:flatarm="{FLATARM_NS}">', '  <link name="world"/>']
    for i, (body, phys) in enumerate(zip(bodies, physics)):
        lines += _joint_lines(i, "world" if i == 0 else f"link{i}", arm.lengths[i - 1] if i else 0.0, phys)
        inertia = num(body.inertia_zz)
        lines += [f'  <link name="link{i + 1}">', "    <inertial>",
                  f'      <origin xyz="{nums((*body.com, 0.0))}" rpy="0.0 0.0 0.0"/>',
                  f'      <mass value="{num(body.mass)}"/>',
                  f'      <inertia ixx="{inertia}" ixy="0.0" ixz="0.0" iyy="{inertia}" iyz="0.0" izz="{inertia}"/>',
                  "    </inertial>", *_geometry_lines(arm.outlines[i], "    "), "  </link>"]
    lines += ['  <joint name="tip_joint" type="fixed">', f'    <parent link="link{arm.n_links}"/>',
              '    <child link="tip"/>', f'    <origin xyz="{nums((arm.lengths[-1], 0.0, 0.0))}" rpy="0.0 0.0 0.0"/>',
              "  </joint>", '  <link name="tip"/>']
    for i in range(arm.n_motors, arm.n_links):
        lines += [f'  <gazebo reference="joint{i + 1}">',
                  f"    <springStiffness>{num(physics[i]['stiffness'])}</springStiffness>",
                  "    <springReference>0.0</springReference>", "  </gazebo>"]
    lines += ["  " + line for line in extension_text(arm, gravity=gravity_vector(gravity_m_s2))]
    return "\n".join(lines + ["</robot>", ""])


def write_model(path, arm, **options) -> Path:
    """Write :func:`urdf_text` of ``arm`` to ``path`` atomically; the options are :func:`urdf_text`'s."""
    return write_text(path, urdf_text(arm, **options))


# ---------------------------------------------------------------------------------------------------- reading


def _label(kind: str, name) -> str:
    return f"<{kind} name={attr(name)}>"


#: Attributes of URDF elements that hold numbers (checked finite before yourdfpy reads them).
NUMERIC = ("xyz", "rpy", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz", "damping", "friction", "effort",
           "velocity", "lower", "upper", "size", "radius", "length", "scale", "multiplier", "offset")


def _check_numbers(root, where: str) -> None:
    """Every numeric attribute of every link and joint finite, or a one-line error naming it."""
    for kind in ("link", "joint"):
        for owner in root.findall(kind):
            for element in owner.iter():
                for key in NUMERIC:
                    if element.get(key) is not None:
                        label = _label(kind, owner.get("name")) + (f" <{element.tag}>" if element is not owner else "")
                        numbers(element.get(key), None, where, label, key)


def _springs(root, where: str) -> dict:
    """Gazebo's joint springs: joint name -> (stiffness, reference)."""
    out = {}
    for element in root.findall("gazebo"):
        ref, label = element.get("reference"), f"<gazebo reference={attr(element.get('reference'))}>"
        k, r = element.find("springStiffness"), element.find("springReference")
        if k is not None or r is not None:
            out[ref] = (number(None if k is None else k.text, where, label, "springStiffness", default=0.0),
                        number(None if r is None else r.text, where, label, "springReference", default=0.0))
    return out


def _transmissions(root, where: str) -> dict:
    """Joint name -> the SimpleTransmission driving it; any other transmission is refused."""
    out = {}
    for element in root.findall("transmission"):
        label = _label("transmission", element.get("name"))
        kind = (element.findtext("type") or element.get("type") or "").strip()
        joints = [j.get("name") for j in element.findall("joint")]
        if not kind.endswith("SimpleTransmission") or len(joints) != 1:
            raise refuse(where, label, f"type = {kind!r} on joints {joints}: flatarm honours a SimpleTransmission of "
                         "one motor joint only (its torque is the joint's)")
        out[joints[0]] = label
    return out


def _mesh_vertices(mesh, base: Path, where: str, label: str) -> np.ndarray:
    import trimesh

    name = mesh.filename
    if name.startswith("package://"):
        raise refuse(where, label, f"mesh filename = {name!r}: package:// needs ROS; give a path relative to the URDF")
    path = base / name.removeprefix("file://")
    try:
        vertices = np.asarray(trimesh.load(path, force="mesh").vertices, dtype=float)
    except Exception as exc:  # trimesh raises many kinds for a file it cannot read
        raise refuse(where, label, f"mesh filename = {name!r} cannot be read ({exc})") from None
    scale = np.ones(3) if mesh.scale is None else np.broadcast_to(np.asarray(mesh.scale, dtype=float), (3,))
    return vertices * scale


def _shapes(link, base: Path, where: str) -> tuple:
    label, out = _label("link", link.name), []
    for items, collision in ((link.collisions, True), (link.visuals, False)):
        for item in items:
            g = item.geometry
            pose = np.eye(4) if item.origin is None else np.asarray(item.origin, dtype=float)
            if g.box is not None:
                shape = Shape("box", tuple(np.asarray(g.box.size, dtype=float)), pose, collision)
            elif g.cylinder is not None:
                shape = Shape("cylinder", (g.cylinder.radius, g.cylinder.length), pose, collision)
            elif g.sphere is not None:
                shape = Shape("sphere", (g.sphere.radius,), pose, collision)
            elif g.mesh is not None:
                shape = Shape("mesh", (), pose, collision, _mesh_vertices(g.mesh, base, where, label))
            else:
                raise refuse(where, label, "a <geometry> flatarm cannot project (box, cylinder, sphere or mesh)")
            if not (np.all(np.isfinite(shape.pose)) and np.all(np.isfinite(np.asarray(shape.size, dtype=float)))):
                raise refuse(where, label, "a <visual> or <collision> with a number that is not finite")
            out.append(shape)
    return tuple(out)


def _body(link, base: Path, where: str) -> RawBody:
    label, inertial = _label("link", link.name), link.inertial
    if inertial is None:
        return RawBody(link.name, label, shapes=_shapes(link, base, where))
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    mass = inertial.mass
    inertia = None if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    values = [mass if mass is not None else 0.0, *origin.ravel(), *([] if inertia is None else inertia.ravel())]
    if not np.all(np.isfinite(values)):
        raise refuse(where, label, f"<inertial> has a number that is not finite (mass = {mass!r})")
    R = origin[:3, :3]
    return RawBody(link.name, label, mass=None if mass is None else float(mass), com=origin[:3, 3],
                   inertia=None if inertia is None else R @ inertia @ R.T, shapes=_shapes(link, base, where))


def _joint(joint, springs: dict, driven: dict, where: str) -> RawJoint:
    label = _label("joint", joint.name)
    if joint.mimic is not None:
        raise refuse(where, label, f"<mimic joint={attr(joint.mimic.joint)}>: flatarm's joints move independently")
    kind = {"revolute": "hinge", "continuous": "hinge", "fixed": "fixed"}.get(joint.type, joint.type)
    pose = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
    axis = np.asarray(joint.axis, dtype=float)
    if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(axis))):
        raise refuse(where, label, "<origin> or <axis> has a number that is not finite")
    dyn, limit = joint.dynamics, joint.limit
    effort = None if limit is None or limit.effort is None else number(limit.effort, where, label, "limit effort")
    k, ref = springs.get(joint.name, (0.0, 0.0))
    return RawJoint(joint.name, label, kind, joint.parent, joint.child, pose, axis=axis, stiffness=k,
                    spring_reference=ref, damping=number(getattr(dyn, "damping", None), where, label,
                                                          "dynamics damping", default=0.0),
                    friction=number(getattr(dyn, "friction", None), where, label, "dynamics friction", default=0.0),
                    torque_limit=effort if effort is not None and effort > 0 else None,
                    driven_by=driven.get(joint.name))


def read_urdf(path, *, passive_joints=None, stiffness=None, damping=None, damping_ratio=None) -> ImportedModel:
    """flatarm's arm of a URDF file (see :mod:`flatarm.files.chain` for what is accepted).

    Parameters
    ----------
    path : str or Path
    passive_joints : sequence of str, optional
        The passive joints; default: those flatarm's extension element names (refused when there are none).
    stiffness, damping, damping_ratio
        Overrides of the file's springs (see :func:`flatarm.files.chain.build_model`).
    """
    import yourdfpy

    path = Path(path)
    where = str(path)
    root = parse_xml(path, "URDF")
    if root.tag != "robot":
        raise ConfigError(f"{where}: the root element is <{root.tag}>, a URDF's is <robot>")
    _check_numbers(root, where)
    try:
        robot = yourdfpy.URDF.load(where, build_scene_graph=False, load_meshes=False,
                                   build_collision_scene_graph=False, load_collision_meshes=False).robot
    except Exception as exc:  # yourdfpy raises what its XML handling meets; the message names it
        raise ConfigError(f"{where}: yourdfpy cannot read it ({type(exc).__name__}: {exc})") from None
    springs, driven = _springs(root, where), _transmissions(root, where)
    names = {j.name for j in robot.joints}
    for name, label in [*driven.items(), *((n, f"<gazebo reference={attr(n)}>") for n in springs)]:
        if name not in names:
            raise refuse(where, label, f"names the joint {name!r}, which the file does not define")
    children = {j.child for j in robot.joints}
    roots = [link.name for link in robot.links if link.name not in children]
    if not roots:
        raise ConfigError(f"{where}: every link is some joint's child: no fixed base")
    extension = read_extension(root, where)
    raw = RawModel(where=where, name=robot.name, root=roots[0],
                   bodies=tuple(_body(link, path.parent, where) for link in robot.links),
                   joints=tuple(_joint(j, springs, driven, where) for j in robot.joints),
                   gravity=extension["gravity"], passive=extension["passive"], outlines=extension["outlines"])
    return build_model(raw, passive_joints=passive_joints, stiffness=stiffness, damping=damping,
                       damping_ratio=damping_ratio)
