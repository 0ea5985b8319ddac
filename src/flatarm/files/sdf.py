"""SDFormat (SDF 1.7) model files of flatarm's arms: the same physics as the URDF, in SDF's own elements.

What a written file holds (see ``docs/model-files.rst``):

* ``<sdf version="1.7">`` with a ``<world name="flatarm">`` that has the scenario's ``<gravity>`` (``0 -g 0`` in
  a vertical plane, ``0 0 -9.81`` normal to a horizontal one) and one ``<model>`` (``gz sim`` runs the file as it
  is; a reader takes a bare ``<model>`` too).
* ``linkI`` at ``(a_{i-1}, 0, 0)`` relative to link ``i - 1`` (``<pose relative_to=...>``, so the numbers are
  flatarm's, unsummed); ``jointI`` a ``revolute`` hinge about +z of its child link, its parent ``world`` for
  joint 1.  Its ``<axis>``: ``<limit>`` with ``lower``/``upper`` at SDFormat's "unlimited" +-1e16, the
  ``effort`` of ``[limits] torque_nm`` (motor joints) and the ``velocity`` of ``speed_rad_s`` (-1, SDFormat's
  "unlimited", when not given); ``<dynamics>`` with ``damping`` c_j, ``friction`` (Coulomb), ``spring_reference``
  0 and ``spring_stiffness`` k_j on the passive joints, zeros on the motor joints.
* Each link's ``<inertial>``: the body of :func:`flatarm.files.bodies.bodies_of` (mass, centre, inertia
  ``diag(Izz, Izz, Izz)``).  The tip is a ``<frame name="tip">`` on the last link at ``(a_n, 0, 0)``: a link
  without ``<inertial>`` would weigh SDFormat's default 1 kg.
* flatarm's extension element (:mod:`flatarm.files.xml_model`) in the model: the passive joints and the exact
  outlines; the viewer geometry is the URDF's.
"""

from __future__ import annotations

from pathlib import Path

from ..base.io import write_text
from .bodies import bodies_of
from .xml_model import (
    FLATARM_NS,
    attr,
    extension_text,
    gravity_vector,
    joint_physics,
    num,
    nums,
    outline_shapes,
    provenance_comment,
)

#: The SDFormat version written.
SDF_VERSION = "1.7"
#: SDFormat's "unlimited" position limit (rad), and its "unlimited" effort and velocity.
UNLIMITED_RANGE = 1e16
UNLIMITED = -1.0
CONTENT = "SDF 1.7: revolute joints about z, <axis><dynamics> damping, friction, spring_reference, spring_stiffness"


def _geometry_lines(outline, indent: str) -> list[str]:
    lines = []
    for tag in ("collision", "visual"):
        for k, (kind, size, xyz, rpy) in enumerate(outline_shapes(outline)):
            shape = (f"<cylinder><radius>{num(size[0])}</radius><length>{num(size[1])}</length></cylinder>"
                     if kind == "cylinder" else f"<box><size>{nums(size)}</size></box>")
            lines += [f'{indent}<{tag} name="outline{k}">', f"{indent}  <pose>{nums((*xyz, *rpy))}</pose>",
                      f"{indent}  <geometry>{shape}</geometry>", f"{indent}</{tag}>"]
    return lines


def _joint_lines(i: int, phys: dict) -> list[str]:
    parent = "world" if i == 0 else f"link{i}"
    effort = phys["effort"] if phys["effort"] is not None else UNLIMITED
    velocity = phys["velocity"] if phys["velocity"] is not None else UNLIMITED
    return [f'      <joint name="joint{i + 1}" type="revolute">', f"        <parent>{parent}</parent>",
            f"        <child>link{i + 1}</child>", "        <axis>", "          <xyz>0.0 0.0 1.0</xyz>",
            f"          <limit><lower>{num(-UNLIMITED_RANGE)}</lower><upper>{num(UNLIMITED_RANGE)}</upper>"
            f"<effort>{num(effort)}</effort><velocity>{num(velocity)}</velocity></limit>",
            f"          <dynamics><damping>{num(phys['damping'])}</damping><friction>{num(phys['friction'])}</friction>"
            f"<spring_reference>0.0</spring_reference><spring_stiffness>{num(phys['stiffness'])}</spring_stiffness>"
            "</dynamics>", "        </axis>", "      </joint>"]


def sdf_text(arm, *, limits=None, gravity_m_s2: float = 0.0, joint_torques=(), provenance: str = "",
             timestep: float | None = None) -> str:
    """The SDF of ``arm`` (see the module docstring); the arguments are :func:`flatarm.files.urdf.urdf_text`'s."""
    bodies = bodies_of(arm)
    physics = joint_physics(arm, limits, joint_torques, "SDF")
    lines = ['<?xml version="1.0"?>', provenance_comment(arm, provenance, CONTENT),
             f'<sdf version="{SDF_VERSION}" xmlns:flatarm="{FLATARM_NS}">', '  <world name="flatarm">',
             f"    <gravity>{nums(gravity_vector(gravity_m_s2))}</gravity>", f"    <model name={attr(arm.name)}>"]
    for i, (body, phys) in enumerate(zip(bodies, physics)):
        pose = (f"      <pose>{nums((0.0,) * 6)}</pose>" if i == 0 else
                f'      <pose relative_to="link{i}">{nums((arm.lengths[i - 1],) + (0.0,) * 5)}</pose>')
        inertia = num(body.inertia_zz)
        lines += [f'      <link name="link{i + 1}">', "  " + pose, "        <inertial>",
                  f"          <pose>{nums((*body.com,) + (0.0,) * 4)}</pose>",
                  f"          <mass>{num(body.mass)}</mass>",
                  f"          <inertia><ixx>{inertia}</ixx><ixy>0.0</ixy><ixz>0.0</ixz><iyy>{inertia}</iyy>"
                  f"<iyz>0.0</iyz><izz>{inertia}</izz></inertia>", "        </inertial>",
                  *_geometry_lines(arm.outlines[i], "        "), "      </link>", *_joint_lines(i, phys)]
    n = arm.n_links
    lines += [f'      <frame name="tip" attached_to="link{n}">',
              f'        <pose relative_to="link{n}">{nums((arm.lengths[-1],) + (0.0,) * 5)}</pose>', "      </frame>"]
    lines += ["      " + line for line in extension_text(arm)]
    return "\n".join(lines + ["    </model>", "  </world>", "</sdf>", ""])


def write_model(path, arm, **options) -> Path:
    """Write :func:`sdf_text` of ``arm`` to ``path`` atomically; the options are :func:`sdf_text`'s."""
    return write_text(path, sdf_text(arm, **options))
