"""What the URDF and SDF writers and readers share: numbers, provenance, link geometry, joint physics, and
flatarm's own extension element.

flatarm's extension element (namespace :data:`FLATARM_NS`, prefix ``flatarm``) carries what neither format
has a place for, and every other tool skips it (yourdfpy and urdfdom read only ``<link>``, ``<joint>`` and
``<material>``; SDFormat copies namespaced elements without reading them)::

    <flatarm:model passive_joints="joint3" gravity="0.0 -9.80665 0.0">
      <flatarm:outline link="link1" data="x1 y1 x2 y2 ..."/>
    </flatarm:model>

``passive_joints`` names the passive joints (space-separated), ``gravity`` the world's gravity vector (URDF only:
an SDF world has its own ``<gravity>``), and each ``outline`` a link's exact outline in its frame (the points of
``Arm.outlines``, ``repr``-exact), which a reader prefers to the geometry.
"""

from __future__ import annotations

import math
from xml.etree import ElementTree
from xml.sax.saxutils import quoteattr

import numpy as np

import flatarm

from ..base.errors import ConfigError, FlatarmError
from ..dynamics.joint_torques import coulomb_parameters

#: The namespace of flatarm's extension element.
FLATARM_NS = "urn:flatarm:model-file:1"
#: Gravity (m/s^2) normal to the plane of a horizontal arm (the files' convention): no torque on hinges about z.
HORIZONTAL_GRAVITY_M_S2 = 9.81
#: Radius of the cylinder drawn for a segment outline, and half the thickness of a polygon's boxes (m).
OUTLINE_RADIUS_M = 1e-3


def num(x: float) -> str:
    """``repr(float(x))``: the shortest text that reads back as the same float (``-0.0`` written ``0.0``)."""
    value = float(x) + 0.0
    if not math.isfinite(value):
        raise FlatarmError(f"model file: the number {value!r} is not finite")
    return repr(value)


def nums(values) -> str:
    """Numbers separated by spaces, each :func:`num`."""
    return " ".join(num(v) for v in values)


def attr(value) -> str:
    """An XML attribute value, quoted and escaped."""
    return quoteattr(str(value))


def comment(text: str) -> str:
    """An XML comment of ``text`` (a double hyphen is not allowed inside one)."""
    return "<!-- " + text.replace("--", "- -") + " -->"


def provenance_comment(arm, provenance: str, content: str) -> str:
    """``<!-- flatarm <version>; scenario <name>; model <arm.name>; <content> -->``."""

    return comment(f"flatarm {flatarm.__version__}; scenario {provenance or '-'}; model {arm.name}; {content}")


def gravity_vector(gravity_m_s2: float) -> tuple[float, float, float]:
    """The files' gravity: ``(0, -g, 0)`` in a vertical plane, ``(0, 0, -9.81)`` (normal to it) for g = 0."""
    g = float(gravity_m_s2)
    if not (math.isfinite(g) and g >= 0):
        raise FlatarmError(f"gravity_m_s2 = {gravity_m_s2!r} must be a finite number >= 0 (m/s^2; 0: horizontal plane)")
    return (0.0, -g, 0.0) if g else (0.0, 0.0, -HORIZONTAL_GRAVITY_M_S2)


def coulomb_friction_nm(joint_torques, fmt: str) -> float:
    """The Coulomb friction (N m) of a scenario's joint torques; any other named torque is refused for ``fmt``."""
    spec = dict(joint_torques.items() if isinstance(joint_torques, dict) else joint_torques)
    other = sorted(set(spec) - {"coulomb_friction"})
    if other:
        raise FlatarmError(f"joint torques {other} have no {fmt} equivalent (its joints have linear springs, dampers "
                           "and Coulomb friction only): export the scenario without them")
    if not spec:
        return 0.0

    params = dict(spec["coulomb_friction"])
    params.pop("smoothing_rad_s", None)  # a numerical option of flatarm's ODE; the physics is the torque
    return coulomb_parameters(**params)[0]


def _per(values, count: int, name: str):
    if values is None:
        return [None] * count
    values = list(values)
    if len(values) not in (1, count):
        raise FlatarmError(f"limits: {name} = {values} needs 1 or {count} values")
    return values * count if len(values) == 1 else values


def joint_physics(arm, limits, joint_torques, fmt: str) -> list[dict]:
    """Each joint's ``stiffness``, ``damping``, ``friction`` (N m), ``effort`` and ``velocity`` limits (or None).

    Motor joints have no spring, damper or friction (their motors' torques are flatarm's); passive joint j has
    ``k_j``, ``c_j`` and the scenario's Coulomb friction.  ``effort`` is ``[limits] torque_nm`` (motors only),
    ``velocity`` ``[limits] speed_rad_s``.
    """
    friction = coulomb_friction_nm(joint_torques, fmt)
    torque = _per(getattr(limits, "torque_nm", None), arm.n_motors, "torque_nm")
    speed = _per(getattr(limits, "speed_rad_s", None), arm.n_links, "speed_rad_s")
    out = []
    for i in range(arm.n_links):
        j = i - arm.n_motors
        out.append({"stiffness": arm.stiffness[j] if j >= 0 else 0.0, "damping": arm.damping[j] if j >= 0 else 0.0,
                    "friction": friction if j >= 0 else 0.0, "effort": torque[i] if j < 0 else None,
                    "velocity": speed[i]})
    return out


def rectangle(points):
    """Centre ``(x, y)`` and full sizes ``(w, h)`` of an axis-aligned rectangle outline, or None."""
    pts = np.asarray(points, dtype=float)
    if len(pts) != 4 or len({tuple(p) for p in pts.tolist()}) != 4:
        return None
    xs, ys = np.unique(pts[:, 0]), np.unique(pts[:, 1])
    if len(xs) != 2 or len(ys) != 2:
        return None
    return (float(xs.mean()), float(ys.mean())), (float(xs[1] - xs[0]), float(ys[1] - ys[0]))


def outline_shapes(outline) -> list[tuple]:
    """Viewer geometry of an outline in the link frame, as ``(kind, size, xyz, rpy)``.

    A segment is a cylinder of radius :data:`OUTLINE_RADIUS_M` along it (``size = (radius, length)``), an
    axis-aligned rectangle one box (``size = (w, h, t)``), any other polygon a thin box along each edge (its
    outline in a viewer; a reader of the geometry gets the polygon grown by half the box width).
    """
    pts = np.asarray(outline.points, dtype=float)
    thick = 2 * OUTLINE_RADIUS_M
    if len(pts) == 2:
        return [_bar(pts[0], pts[1], "cylinder")]
    box = rectangle(pts)
    if box is not None:
        (cx, cy), (w, h) = box
        return [("box", (w, h, thick), (cx, cy, 0.0), (0.0, 0.0, 0.0))]
    return [_bar(p, q, "box") for p, q in zip(pts, np.roll(pts, -1, axis=0)) if np.hypot(*(q - p)) > 0]


def _bar(p, q, kind: str) -> tuple:
    """A cylinder (axis z turned onto x) or a box along the segment ``p -> q``."""
    mid, d = (p + q) / 2, q - p
    length, yaw = float(np.hypot(*d)), float(math.atan2(d[1], d[0]))
    xyz = (float(mid[0]), float(mid[1]), 0.0)
    if kind == "cylinder":  # rpy = Rz(yaw) Ry(pitch) Rx(roll): the pitch pi/2 turns the axis z onto x, the yaw onto d
        return ("cylinder", (OUTLINE_RADIUS_M, length), xyz, (0.0, math.pi / 2, yaw))
    return ("box", (length + 2 * OUTLINE_RADIUS_M, 2 * OUTLINE_RADIUS_M, 2 * OUTLINE_RADIUS_M), xyz, (0.0, 0.0, yaw))


def extension_text(arm, passive: bool = True, gravity=None) -> list[str]:
    """Lines of flatarm's extension element for ``arm`` (passive joints, outlines, optionally gravity)."""
    names = " ".join(f"joint{i + 1}" for i in range(arm.n_motors, arm.n_links))
    grav = f" gravity={attr(nums(gravity))}" if gravity is not None else ""
    lines = [f"<flatarm:model passive_joints={attr(names)}{grav}>" if passive else f"<flatarm:model{grav}>"]
    lines += [f"  <flatarm:outline link=\"link{i + 1}\" data={attr(nums(np.ravel(o.points)))}/>"
              for i, o in enumerate(arm.outlines)]
    return lines + ["</flatarm:model>"]


# ---------------------------------------------------------------------------------------------------- reading


def parse_xml(path, fmt: str) -> ElementTree.Element:
    """The root element of an XML file, or a :class:`ConfigError` naming the file and the parse error."""
    try:
        return ElementTree.parse(path).getroot()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the {fmt} file ({exc.strerror or exc})") from None
    except ElementTree.ParseError as exc:
        raise ConfigError(f"{path}: not a well-formed {fmt} file ({exc})") from None


def number(text, where: str, element: str, what: str, *, default: float | None = None) -> float:
    """A finite number from an attribute or element text, or a one-line :class:`ConfigError`."""
    if text is None:
        if default is None:
            raise ConfigError(f"{where} {element}: {what} is missing")
        return default
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ConfigError(f"{where} {element}: {what} = {text!r} must be a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"{where} {element}: {what} = {text!r} must be a finite number")
    return value


def numbers(text, count: int | None, where: str, element: str, what: str) -> np.ndarray:
    """Space-separated finite numbers (``count`` of them unless None), or a one-line :class:`ConfigError`."""
    parts = (text or "").split()
    if count is not None and len(parts) != count:
        raise ConfigError(f"{where} {element}: {what} = {text!r} needs {count} numbers")
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        raise ConfigError(f"{where} {element}: {what} = {text!r} must be numbers") from None
    if not np.all(np.isfinite(values)):
        raise ConfigError(f"{where} {element}: {what} = {text!r} must be finite numbers")
    return values


def read_extension(root: ElementTree.Element, where: str) -> dict:
    """What flatarm's extension element under ``root`` says: ``passive`` (tuple or None), ``gravity`` ((3,) or
    None) and ``outlines`` (link name -> points (k, 2))."""
    out = {"passive": None, "gravity": None, "outlines": {}}
    element = root.find(f"{{{FLATARM_NS}}}model")
    if element is None:
        return out
    tag = "<flatarm:model>"
    if element.get("passive_joints") is not None:
        out["passive"] = tuple(element.get("passive_joints").split())
    if element.get("gravity") is not None:
        out["gravity"] = numbers(element.get("gravity"), 3, where, tag, "gravity")
    for item in element.findall(f"{{{FLATARM_NS}}}outline"):
        link, label = item.get("link"), f"<flatarm:outline link={attr(item.get('link'))}>"
        values = numbers(item.get("data"), None, where, label, "data")
        if len(values) < 4 or len(values) % 2:
            raise ConfigError(f"{where} {label}: data needs an even count >= 4 of numbers (x y pairs), got "
                              f"{len(values)}")
        out["outlines"][link] = values.reshape(-1, 2)
    return out
