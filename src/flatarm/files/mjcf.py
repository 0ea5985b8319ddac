"""MJCF (MuJoCo) model files of flatarm's arms: the exact plant, springs and friction included.

The file follows the model-file contract of flatarm's docs (``docs/mujoco.rst``): one body ``linkI`` per link
(from :func:`flatarm.files.bodies.bodies_of`), each with a hinge ``jointI`` about its frame's +z axis; body 1 at
the world origin, body ``i + 1`` at ``(a_i, 0, 0)`` in body ``i``, the chain straight at ``q = 0``; a site
``tip`` at ``(a_n, 0, 0)`` in the last body.  MuJoCo's ``mj_fullM`` of the file is flatarm's constant mass
matrix (the bodies meet the flatness mass conditions), and its bias forces are zero in a horizontal plane and
flatarm's gravity torques in a vertical one.

**The MJCF choices, and why.**

* ``<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>``: every inertia is the explicit
  ``<inertial>`` of the body (mass, centre, ``diaginertia="Izz Izz Izz"``: only ``Izz`` acts in the plane,
  equal values keep MuJoCo's triangle inequality); the geometry is for viewers only.
* Geometry: a capsule of radius 1 mm for a segment outline, an axis-aligned box for a rectangle, a prism mesh
  (the polygon extruded 2 mm, triangulated) for any other polygon; ``contype="0" conaffinity="0"`` (no contact:
  the links overlap at their joints, and a contact would be a force flatarm does not model), ``mass`` unused.
  The exact outlines ride along as ``<custom><text name="flatarm_outline_linkI" data="x1 y1 x2 y2 ..."/>``.
* Passive joints carry ``stiffness`` = k, ``springref="0"``, ``damping`` = c; motor joints neither.
  Motor joints get ``<motor name="motorI" joint="jointI" gear="1"/>`` with ``ctrlrange`` = +-``torque_nm`` of
  ``[limits]`` when it is set (MuJoCo then clamps the control: a plan beyond the limit is not replayed as
  planned), or +- a DC motor line's stall torque at the joint if that is smaller; MuJoCo has no torque actuator
  whose limit falls with speed, so the line itself, and the ``<general>`` actuator that is the motor under
  voltage control, are written in a comment beside the actuator.
* ``<option integrator="RK4" timestep=...>``: flatarm's motion is smooth between the start, tf and the end,
  and RK4 is MuJoCo's only fourth-order integrator; its error falls as ``h^4``.  The timestep
  (:func:`default_timestep`): :data:`STEPS_PER_PERIOD` steps per shortest natural period of the free arm, and
  for a scenario's plan the step whose measured RK4 error, :data:`RK4_ERROR_CONSTANT`
  ``h^4 int max|q^(6)| dt``, is :data:`REPLAY_TOLERANCE_RAD`: the replay of the plan's torques, given at every
  RK4 stage (:mod:`flatarm.analysis.mujoco_replay`), then stays below 1e-9 rad.  MuJoCo's default (Euler,
  2 ms) and torques held over each step cost far more (``docs/mujoco.rst``).
* Gravity: ``0 -g 0`` (in the plane, along flatarm's -y) for a vertical scenario, ``0 0 -9.81`` (normal to
  the plane: no torque on the hinges) for a horizontal one.
* Coulomb friction (the scenario's ``coulomb_friction``) is each passive joint's ``frictionloss``, a soft
  constraint in MuJoCo, made as hard as MuJoCo allows: ``solreffriction`` (:func:`friction_solref`) with a
  time constant of two timesteps and a damping ratio of 1 (a shorter time constant is raised to two steps by
  MuJoCo's ``refsafe``; a direct, negative ``solreffriction`` damping above ``1 / h`` makes the stuck joint
  chatter: measured, neither is harder), ``solimpfriction`` (:data:`FRICTION_SOLIMP`) at MuJoCo's largest
  impedance, 0.9999, and :data:`NOSLIP_ITERATIONS` of MuJoCo's noslip post-processor, which stops the creep
  of the soft constraint (without it a stuck joint keeps sliding towards the spring's zero).  ``cone`` acts on
  contacts only.  What the soft constraint still costs against flatarm's exact stick-slip
  (:mod:`flatarm.dynamics.stick_slip`) is measured in ``docs/mujoco.rst``: the passive joint's rest angle off the exact
  one, as a share of the dead band ``tau_c / k``.
* Provenance: an XML comment at the top, ``flatarm <version>; scenario <name>; model <arm.name>; <content>``.
  Every number is written with ``repr(float)``, so a reader gets the same floats back.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import shapely

from ..base.errors import FlatarmError
from ..base.io import write_text
from .bodies import Body, bodies_of
from .xml_model import OUTLINE_RADIUS_M, comment, coulomb_friction_nm, gravity_vector, num, nums, provenance_comment

#: Steps of the RK4 integrator per shortest natural period of the free arm, at least: RK4's phase error on a
#: free vibration is about ``(2 pi / STEPS)^4 2 pi / 120`` of its amplitude per period, 5e-12 here.
STEPS_PER_PERIOD = 2000
#: The replay error a plan's timestep is chosen for (rad): a tenth of the 1e-9 rad a replay must reach.
REPLAY_TOLERANCE_RAD = 1e-10
#: MuJoCo's RK4 error on a plan (rad) over ``h^4 int_0^tf max_j |q_j^(6)| dt``: measured between 4e-5 and
#: 5.2e-4 on the paper arm (tf 0.3-1.5 s, k 1e-3-1e-2 N m/rad, both damping models), the prototype, a 4-link arm
#: with 2 passive joints (tf 0.8, 2 s) and the balanced vertical arm; 7.3e-3 on a one-motor arm in a vertical
#: plane, whose held torque after tf balances gravity only marginally (the error grows after tf); twice that.
RK4_ERROR_CONSTANT = 1.5e-2
#: Samples of the sixth derivative over [0, tf] for its integral (trapezoids; a polynomial of degree < 30).
SIXTH_DERIVATIVE_SAMPLES = 2001
#: ``solimpfriction``: impedance 0.9999 at every violation, MuJoCo's largest (it clamps any larger value to it;
#: 1 would be a rigid, singular constraint).
FRICTION_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: ``solreffriction`` damping ratio: critically damped; its time constant is :data:`FRICTION_TIMECONST_STEPS`
#: timesteps.
FRICTION_DAMPING_RATIO = 1.0
#: Iterations of MuJoCo's noslip post-processor with Coulomb friction: it removes the creep of the soft
#: ``frictionloss`` constraint (measured: one joint's friction converges in one; a few for coupled joints).
NOSLIP_ITERATIONS = 10
#: The smallest time constant MuJoCo takes for a soft constraint, in timesteps (its ``refsafe`` rule).
FRICTION_TIMECONST_STEPS = 2.0


def default_timestep(arm, plan=None, *, tolerance: float = REPLAY_TOLERANCE_RAD) -> float:
    """The RK4 timestep of an exported arm (s).

    At most the shortest natural period of the free arm (every joint free: how the torque-driven arm
    vibrates) over :data:`STEPS_PER_PERIOD`.  With a ``plan``, also small enough that the replay of its
    torques stays within ``tolerance`` (rad): RK4's error is about :data:`RK4_ERROR_CONSTANT`
    ``h^4 int_0^tf max_j |q_j^(6)| dt``, so ``h = (tolerance / (C int max|q^(6)|))^(1/4)``.
    """
    h = 1.0 / float(np.max(arm.natural_frequencies)) / STEPS_PER_PERIOD
    if plan is not None:
        t = np.linspace(0.0, plan.tf, SIXTH_DERIVATIVE_SAMPLES)
        sixth = float(np.trapezoid(np.abs(plan.q(t, 6)).max(axis=1), t))
        if sixth > 0:
            h = min(h, (float(tolerance) / (RK4_ERROR_CONSTANT * sixth)) ** 0.25)
    return h


def friction_solref(timestep: float) -> tuple[float, float]:
    """``solreffriction`` (time constant (s), damping ratio) for ``timestep`` (s): the hardest MuJoCo honours."""
    return FRICTION_TIMECONST_STEPS * float(timestep), FRICTION_DAMPING_RATIO


def _box(points) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Centre and half sizes of an axis-aligned rectangle outline, or None."""
    pts = np.asarray(points, dtype=float)
    if len(pts) != 4:
        return None
    xs, ys = np.unique(pts[:, 0]), np.unique(pts[:, 1])
    if len(xs) != 2 or len(ys) != 2 or len({tuple(p) for p in pts.tolist()}) != 4:
        return None
    return ((xs.mean(), ys.mean()), ((xs[1] - xs[0]) / 2, (ys[1] - ys[0]) / 2))


def _prism(points) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (2 P, 3) and faces (F, 3) of the polygon extruded over ``z = +-OUTLINE_RADIUS_M``."""

    pts = np.asarray(points, dtype=float)
    polygon = shapely.Polygon(pts)
    if not polygon.exterior.is_ccw:
        pts, polygon = pts[::-1], shapely.Polygon(pts[::-1])
    index = {tuple(p): i for i, p in enumerate(pts.tolist())}
    tris = [[index[tuple(c)] for c in np.asarray(t.exterior.coords)[:3].tolist()]
            for t in shapely.constrained_delaunay_triangles(polygon).geoms]
    tris = [t if shapely.Polygon(pts[t]).exterior.is_ccw else t[::-1] for t in tris]
    P = len(pts)
    top = [[a + P, b + P, c + P] for a, b, c in tris]
    bottom = [[a, c, b] for a, b, c in tris]
    sides = [f for i in range(P) for f in ([i, (i + 1) % P, (i + 1) % P + P], [i, (i + 1) % P + P, i + P])]
    z = np.full(P, OUTLINE_RADIUS_M)
    vertices = np.vstack([np.column_stack([pts, -z]), np.column_stack([pts, z])])
    return vertices, np.array(top + bottom + sides)


def _geometry(i: int, outline) -> tuple[str, str]:
    """The viewer geometry of link ``i`` (1-based): its ``<geom>`` and any ``<mesh>`` asset."""
    common = f'name="outline{i}" contype="0" conaffinity="0" group="1" rgba="0.4 0.5 0.8 1"'
    if outline.is_segment:
        (x1, y1), (x2, y2) = outline.points
        return (f'<geom {common} type="capsule" size="{num(OUTLINE_RADIUS_M)}" '
                f'fromto="{nums((x1, y1, 0.0, x2, y2, 0.0))}"/>', "")
    box = _box(outline.points)
    if box is not None:
        (cx, cy), (hx, hy) = box
        return (f'<geom {common} type="box" pos="{nums((cx, cy, 0.0))}" '
                f'size="{nums((hx, hy, OUTLINE_RADIUS_M))}"/>', "")
    vertices, faces = _prism(outline.points)
    mesh = (f'<mesh name="outline{i}" vertex="{nums(vertices.ravel())}" '
            f'face="{" ".join(str(int(k)) for k in faces.ravel())}"/>')
    return f'<geom {common} type="mesh" mesh="outline{i}"/>', mesh


def _joint(i: int, arm, friction_nm: float) -> str:
    """``<joint>`` of joint ``i`` (1-based): a hinge about z; a passive one with its spring, damper, friction."""
    text = f'<joint name="joint{i}" type="hinge" axis="0 0 1" pos="0 0 0"'
    j = i - 1 - arm.n_motors
    if j < 0:
        return text + "/>"
    text += f' stiffness="{num(arm.stiffness[j])}" springref="0" damping="{num(arm.damping[j])}"'
    if friction_nm:
        text += f' frictionloss="{num(friction_nm)}"'
    return text + "/>"


def _body_lines(bodies: tuple[Body, ...], arm, friction_nm: float) -> tuple[list[str], list[str]]:
    """The nested ``<body>`` lines of the chain and the mesh assets its geometry needs."""
    lines, assets, n = [], [], len(bodies)
    for i, body in enumerate(bodies, start=1):
        pad = "  " * (i + 1)
        pos = (0.0, 0.0, 0.0) if i == 1 else (bodies[i - 2].length, 0.0, 0.0)
        geom, mesh = _geometry(i, arm.outlines[i - 1])
        assets += [mesh] if mesh else []
        lines += [f'{pad}<body name="link{i}" pos="{nums(pos)}">',
                  f'{pad}  {_joint(i, arm, friction_nm)}',
                  f'{pad}  <inertial pos="{nums((*body.com, 0.0))}" mass="{num(body.mass)}" '
                  f'diaginertia="{nums((body.inertia_zz,) * 3)}"/>',
                  f'{pad}  {geom}']
        if i == n:
            lines.append(f'{pad}  <site name="tip" pos="{nums((body.length, 0.0, 0.0))}" size="0.002"/>')
    lines += ["  " * (i + 1) + "</body>" for i in range(n, 0, -1)]
    return lines, assets


def _control_limits(arm, limits) -> np.ndarray | None:
    """Each motor's largest torque (n_motors,) (N m): ``torque_nm`` and the DC line's stall at the joint, the
    smaller."""
    if limits is None:
        return None
    limits.check_arm(arm)
    bounds = []
    if limits.torque_nm is not None:
        bounds.append(np.broadcast_to(np.asarray(limits.torque_nm, dtype=float), (arm.n_motors,)))
    if limits.motors is not None:
        bounds.append(np.array([line.load_stall_torque_nm for line in limits.motors]))
    return np.minimum.reduce(bounds) if bounds else None


def _actuators(arm, limits) -> list[str]:
    """One ``<motor>`` per motor joint, ``ctrlrange`` +- its largest torque (:func:`_control_limits`) when one is set.

    MuJoCo has no torque-controlled actuator whose force limit falls with speed, so a DC motor line
    (``[limits] motors``) gives the control range its stall torque at the joint, ``T``, and a comment the line
    itself and the ``<general>`` actuator that is the motor's own line under voltage control (``tau = T u - s
    omega``, ``|u| <= 1``): equal to flatarm's line when driving, looser when braking.
    """
    torque = _control_limits(arm, limits)
    lines = []
    for i in range(1, arm.n_motors + 1):
        limit = "" if torque is None else f' ctrlrange="{nums((-torque[i - 1], torque[i - 1]))}"'
        if limits is not None and limits.motors is not None:
            line = limits.motors[i - 1]
            T, s = line.load_stall_torque_nm, line.slope_nm_s_per_rad
            lines.append("    " + comment(
                f"motor{i}: DC line |tau| <= {T!r} (1 - |omega| / {line.load_no_load_speed_rad_s!r}) N m at the joint "
                f"(stall {line.stall_torque_nm!r} N m, no-load {line.no_load_speed_rad_s!r} rad/s, gear "
                f"{line.gear_ratio!r}); MuJoCo's torque actuator cannot follow the speed term; under voltage control "
                f'the motor is <general joint="joint{i}" gainprm="{T!r}" biastype="affine" biasprm="0 0 {-s!r}" '
                f'ctrlrange="-1 1"/>'))
        lines.append(f'    <motor name="motor{i}" joint="joint{i}" gear="1"{limit}/>')
    return lines


def mjcf_text(arm, *, limits=None, gravity_m_s2: float = 0.0, joint_torques=(), timestep: float | None = None,
              provenance: str = "") -> str:
    """The MJCF text of ``arm`` (see the module's docstring for every choice).

    Parameters
    ----------
    arm : Arm
    limits : Limits, optional
        ``torque_nm`` becomes each motor's ``ctrlrange``.
    gravity_m_s2 : float
        Above 0: a vertical plane, gravity ``(0, -g, 0)``; 0: horizontal, gravity normal to the plane (m/s^2).
    joint_torques : tuple or dict
        The scenario's named joint torques (``Scenario.joint_torques`` or ``{name: {parameter: value}}``);
        ``coulomb_friction`` becomes ``frictionloss``, any other is refused.
    timestep : float, optional
        RK4 timestep (s); default :func:`default_timestep` of the arm.
    provenance : str
        The scenario's name, for the comment at the top.

    Returns
    -------
    str
        The MJCF document, ending with a newline.
    """
    friction = coulomb_friction_nm(joint_torques, "MJCF")
    gravity = gravity_vector(gravity_m_s2)
    h = default_timestep(arm) if timestep is None else float(timestep)
    if not (math.isfinite(h) and 0 < h <= 0.1):
        raise FlatarmError(f"timestep = {timestep!r} s must be in (0, 0.1] s")
    bodies = bodies_of(arm)
    body_lines, meshes = _body_lines(bodies, arm, friction)
    holds = (f"MJCF of {arm.n_links} links ({arm.n_motors} motor joints, {arm.n_passive} passive), RK4 at "
             f"{h:.4g} s, gravity {'in' if gravity_m_s2 else 'normal to'} the plane"
             + (f", Coulomb friction {friction:g} N m" if friction else ""))
    lines = [provenance_comment(arm, provenance, holds),
             f"<mujoco model={quoteattr(arm.name)}>",
             '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
             f'  <option integrator="RK4" timestep="{num(h)}" gravity="{nums(gravity)}"'
             + (f' noslip_iterations="{NOSLIP_ITERATIONS}"/>' if friction else "/>")]
    if friction:
        solref = friction_solref(h)
        lines.append(f'  <default><joint solreffriction="{nums(solref)}" '
                     f'solimpfriction="{nums(FRICTION_SOLIMP)}"/></default>')
    lines.append("  <custom>")
    lines += [f'    <text name="flatarm_outline_link{i}" data="{nums(np.ravel(o.points))}"/>'
              for i, o in enumerate(arm.outlines, start=1)]
    lines.append("  </custom>")
    if meshes:
        lines += ["  <asset>"] + [f"    {m}" for m in meshes] + ["  </asset>"]
    lines += ["  <worldbody>"] + body_lines + ["  </worldbody>", "  <actuator>"]
    lines += _actuators(arm, limits) + ["  </actuator>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def write_model(path: str | Path, arm, **options) -> Path:
    """Write :func:`mjcf_text` of ``arm`` to ``path`` atomically; ``options`` as :func:`mjcf_text`'s."""
    return write_text(path, mjcf_text(arm, **options))


__all__ = ["FRICTION_SOLIMP", "NOSLIP_ITERATIONS", "STEPS_PER_PERIOD", "default_timestep", "friction_solref",
           "mjcf_text", "write_model"]
