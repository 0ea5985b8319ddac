"""MJCF (MuJoCo) model files read into flatarm's arms, from MuJoCo's own compiled model.

MuJoCo compiles the file (``mujoco.MjModel.from_xml_path``: defaults, classes, ``euler``/``axisangle``/
``fullinertia``, degrees and ``fromto`` resolved), and the reader takes its arrays: ``body_pos``/``body_quat``
(each body in its parent, at ``qpos0``), ``body_ipos``/``body_iquat``/``body_inertia``/``body_mass``, ``jnt_type``,
``jnt_pos``/``jnt_axis`` (in the body), ``qpos0`` (a joint's ``ref``), ``jnt_stiffness``, ``qpos_spring``
(``springref``), ``dof_damping``, ``dof_frictionloss``, ``actuator_trnid`` and the geoms.

* A body with no joint is welded to its parent (one link with it); one with a hinge is a link; any other joint, or
  two in one body, is refused.
* The passive joints are the hinges without an actuator; an actuator on anything but a joint, ``<equality>``
  constraints, ``<tendon>`` and ``armature`` (an inertia flatarm's links do not have) are refused.
* A motor joint's torque limit: ``|gear| * gain * max |ctrlrange|`` of a ``<motor>`` with ``ctrllimited``, within
  its ``forcerange``, and the joint's ``actuatorfrcrange``.
* The tip is the ``<site name="tip">``; gravity is ``<option gravity>``; the exact outlines are the
  ``<custom><text name="flatarm_outline_linkI">`` of flatarm's files; otherwise the geoms with contacts, else all.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.errors import ConfigError
from .chain import ImportedModel, RawBody, RawJoint, RawModel, build_model, refuse
from .sdf_reader import quaternion_matrix
from .shapes import Shape
from .xml_model import attr, numbers, parse_xml

#: MuJoCo's geom types flatarm projects, and the shape kinds they become.
GEOM_KINDS = {2: "sphere", 3: "capsule", 4: "ellipsoid", 5: "cylinder", 6: "box", 7: "mesh"}
#: MuJoCo's joint types by number (``mjtJoint``).
JOINT_TYPES = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}
#: Prefix of flatarm's exact-outline texts.
OUTLINE_TEXT = "flatarm_outline_"


def _name(model, kind: str, index: int) -> str:
    import mujoco

    obj = {"body": mujoco.mjtObj.mjOBJ_BODY, "joint": mujoco.mjtObj.mjOBJ_JOINT,
           "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR, "geom": mujoco.mjtObj.mjOBJ_GEOM}[kind]
    return mujoco.mj_id2name(model, obj, index) or f"{kind}{index}"


def _label(model, kind: str, index: int) -> str:
    return f"<{kind} name={attr(_name(model, kind, index))}>"


def _pose(pos, quat) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = quaternion_matrix(*quat), pos
    return T


def _shapes(model, body: int, where: str) -> tuple:
    out = []
    for g in np.flatnonzero(model.geom_bodyid == body):
        kind, size = GEOM_KINDS.get(int(model.geom_type[g])), model.geom_size[g]
        if kind is None:
            raise refuse(where, _label(model, "geom", g), f"type {int(model.geom_type[g])} (a plane, height field or "
                         "SDF) on a moving body: flatarm projects spheres, capsules, ellipsoids, cylinders, boxes and "
                         "meshes")
        sizes = {"sphere": (size[0],), "capsule": (size[0], 2 * size[1]), "ellipsoid": tuple(size),
                 "cylinder": (size[0], 2 * size[1]), "box": tuple(2 * size), "mesh": ()}[kind]
        vertices = None
        if kind == "mesh":
            mesh = int(model.geom_dataid[g])
            start = int(model.mesh_vertadr[mesh])
            vertices = np.asarray(model.mesh_vert[start:start + int(model.mesh_vertnum[mesh])], dtype=float)
        contact = bool(model.geom_contype[g] or model.geom_conaffinity[g])
        out.append(Shape(kind, tuple(float(s) for s in sizes), _pose(model.geom_pos[g], model.geom_quat[g]), contact,
                         vertices))
    return tuple(out)


def _body(model, b: int, where: str) -> RawBody:
    R = quaternion_matrix(*model.body_iquat[b])
    return RawBody(_name(model, "body", b), _label(model, "body", b), mass=float(model.body_mass[b]),
                   com=np.array(model.body_ipos[b], dtype=float), inertia=R @ np.diag(model.body_inertia[b]) @ R.T,
                   shapes=_shapes(model, b, where))


def _torque_limits(model, where: str) -> tuple[dict, dict]:
    """Joint id -> the actuator driving it (its label), and -> its torque limit (N m) when MuJoCo bounds it."""
    driven, limits = {}, {}
    for a in range(model.nu):
        label = _label(model, "actuator", a)
        if int(model.actuator_trntype[a]) != 0:
            raise refuse(where, label, "drives a tendon, site or body: flatarm's motors drive joints")
        j = int(model.actuator_trnid[a, 0])
        if j in driven:
            raise refuse(where, label, f"drives {_label(model, 'joint', j)} with {driven[j]}: flatarm's joints have "
                         "one motor each")
        driven[j] = label
        bounds = []
        gain = abs(float(model.actuator_gear[a, 0]))
        motor = (int(model.actuator_gaintype[a]), int(model.actuator_biastype[a]), int(model.actuator_dyntype[a])) \
            == (0, 0, 0)
        if motor and model.actuator_ctrllimited[a]:
            bounds.append(gain * abs(model.actuator_gainprm[a, 0]) * np.abs(model.actuator_ctrlrange[a]).max())
        if model.actuator_forcelimited[a]:
            bounds.append(gain * np.abs(model.actuator_forcerange[a]).max())
        if model.jnt_actfrclimited[j]:
            bounds.append(np.abs(model.jnt_actfrcrange[j]).max())
        if bounds and min(bounds) > 0:
            limits[j] = float(min(bounds))
    return driven, limits


def _joint(model, b: int, driven: dict, limits: dict, where: str) -> RawJoint:
    count, first = int(model.body_jntnum[b]), int(model.body_jntadr[b])
    parent, child = _name(model, "body", int(model.body_parentid[b])), _name(model, "body", b)
    pose = _pose(model.body_pos[b], model.body_quat[b])
    if count == 0:
        return RawJoint(f"weld of {child}", _label(model, "body", b), "fixed", parent, child, pose)
    if count > 1:
        raise refuse(where, _label(model, "body", b), f"has {count} joints: flatarm's links turn about one hinge each")
    j = first
    label, qpos, dof = _label(model, "joint", j), int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
    if model.dof_armature[dof] != 0:
        raise refuse(where, label, f"armature = {float(model.dof_armature[dof])!r}: an inertia flatarm's joints do not "
                     "have; set it to 0")
    return RawJoint(_name(model, "joint", j), label, JOINT_TYPES.get(int(model.jnt_type[j]), "unknown"), parent, child,
                    pose, axis=np.array(model.jnt_axis[j], dtype=float), axis_point=np.array(model.jnt_pos[j]),
                    written_angle=float(model.qpos0[qpos]), stiffness=float(model.jnt_stiffness[j]),
                    spring_reference=float(model.qpos_spring[qpos]), damping=float(model.dof_damping[dof]),
                    friction=float(model.dof_frictionloss[dof]), torque_limit=limits.get(j), driven_by=driven.get(j))


def _texts(model) -> dict:
    out = {}
    for t in range(model.ntext):
        import mujoco

        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, t) or ""
        if name.startswith(OUTLINE_TEXT):
            start = int(model.text_adr[t])
            data = bytes(model.text_data[start:start + int(model.text_size[t]) - 1]).decode()
            out[name[len(OUTLINE_TEXT):]] = data
    return out


#: MJCF attributes that hold names or text, not numbers (skipped by the scan for non-finite numbers).
TEXT_ATTRIBUTES = {"name", "class", "childclass", "file", "joint", "joint1", "joint2", "body", "body1", "body2", "site",
                   "tendon", "mesh", "material", "texture", "hfield", "target", "prefix", "meshdir", "texturedir",
                   "assetdir", "content_type", "data", "model", "type", "objtype", "objname"}


def _scan_numbers(path: Path, where: str) -> None:
    """Refuse a non-finite number in the file's attributes before MuJoCo reads it (it would only warn)."""

    for element in parse_xml(path, "MJCF").iter():
        for key, text in element.attrib.items():
            if key in TEXT_ATTRIBUTES:
                continue
            try:
                values = [float(t) for t in text.split()]
            except ValueError:
                continue
            if not all(np.isfinite(values)):
                name = element.get("name")
                label = f"<{element.tag}" + (f" name={attr(name)}" if name else "") + ">"
                raise refuse(where, label, f"{key} = {text!r} must be finite numbers")


def _compile(path: Path):
    import mujoco

    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # MuJoCo's parser and compiler raise ValueError with several lines
        text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise ConfigError(f"{path}: MuJoCo cannot compile it ({text})") from None


def _check_finite(model, where: str) -> None:
    for name in ("body_pos", "body_quat", "body_ipos", "body_iquat", "body_inertia", "body_mass", "jnt_axis", "jnt_pos",
                 "jnt_stiffness", "qpos_spring", "qpos0", "dof_damping", "dof_frictionloss", "geom_size", "geom_pos",
                 "opt.gravity"):
        values = np.asarray(model.opt.gravity if name == "opt.gravity" else getattr(model, name))
        if not np.all(np.isfinite(values)):
            raise ConfigError(f"{where}: {name} (compiled) = {values.tolist()} has a number that is not finite")


def read_mjcf(path, *, passive_joints=None, stiffness=None, damping=None, damping_ratio=None) -> ImportedModel:
    """flatarm's arm of an MJCF file; the passive joints are its hinges without an actuator.

    ``stiffness``, ``damping`` and ``damping_ratio`` override the file's (see
    :func:`flatarm.files.chain.build_model`); ``passive_joints`` is refused (MJCF says which joints are passive).
    """
    path = Path(path)
    where = str(path)
    if passive_joints is not None:
        raise ConfigError(f"{where}: passive_joints = {list(passive_joints)}: an MJCF file's passive joints are its "
                          "hinges without an actuator; remove passive_joints")
    _scan_numbers(path, where)
    model = _compile(path)
    _check_finite(model, where)
    for count, tag in ((model.neq, "<equality>"), (model.ntendon, "<tendon>")):
        if count:
            raise ConfigError(f"{where} {tag}: {count} of them couple the joints; flatarm's joints move independently")
    driven, limits = _torque_limits(model, where)
    bodies = tuple(_body(model, b, where) for b in range(1, model.nbody))
    joints = tuple(_joint(model, b, driven, limits, where) for b in range(1, model.nbody))
    hinges = [j for j in joints if j.kind == "hinge"]
    tip = None
    for s in range(model.nsite):
        if _name_of_site(model, s) == "tip":
            tip = (_name(model, "body", int(model.site_bodyid[s])), np.array(model.site_pos[s], dtype=float))
    outlines = {}
    for link, data in _texts(model).items():
        label = f"<text name={attr(OUTLINE_TEXT + link)}>"
        values = numbers(data, None, where, label, "data")
        if len(values) < 4 or len(values) % 2:
            raise ConfigError(f"{where} {label}: data needs an even count >= 4 of numbers (x y pairs), got "
                              f"{len(values)}")
        outlines[link] = values.reshape(-1, 2)
    model_name = bytes(model.names).split(b"\0", 1)[0].decode() or path.stem
    raw = RawModel(where=where, name=model_name, root=_name(model, "body", 0), bodies=bodies, joints=joints, tip=tip,
                   gravity=np.array(model.opt.gravity, dtype=float),
                   passive=tuple(j.name for j in hinges if j.driven_by is None), outlines=outlines)
    return build_model(raw, stiffness=stiffness, damping=damping, damping_ratio=damping_ratio)


def _name_of_site(model, s: int) -> str:
    import mujoco

    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s) or ""
