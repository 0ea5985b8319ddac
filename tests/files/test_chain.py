"""The generic part of every reader: bodies and joints of any file -> flatarm's planar chain."""

import math

import numpy as np
import pytest

from flatarm import ConfigError
from flatarm.files.chain import RawBody, RawJoint, RawModel, build_model
from flatarm.files.shapes import ROUND_SIDES, Shape, outline_of, projected_points

#: Sums and products of a few numbers of order one (relative).
RTOL = 1e-13
#: A circumscribed polygon of ROUND_SIDES sides reaches 1 / cos(pi / sides) of the radius.
GROW = 1 / math.cos(math.pi / ROUND_SIDES)


def pose(x=0.0, y=0.0, z=0.0, yaw=0.0, flip=False) -> np.ndarray:
    """A transform: a turn ``yaw`` about z (after half a turn about x when ``flip``), then a shift."""
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ (np.diag([1.0, -1.0, -1.0]) if flip else np.eye(3))
    T[:3, 3] = (x, y, z)
    return T


def body(name, mass=None, com=(0.0, 0.0, 0.0), izz=0.0, shapes=()):
    inertia = None if mass is None else np.diag([izz, izz, izz])
    return RawBody(name, f"<link name='{name}'>", mass=mass, com=np.array(com, dtype=float), inertia=inertia,
                   shapes=tuple(shapes))


def joint(name, parent, child, T, kind="hinge", **physics):
    return RawJoint(name, f"<joint name='{name}'>", kind, parent, child, T, **physics)


def two_links(**changes):
    """Link 1 (1 kg on its joint) and link 2 (a 0.2 kg body plus a 0.05 kg weight fixed 2 cm behind joint 2,
    together centred on it), a 0.1 m tip, joint 2 passive."""
    parts = dict(
        bodies=[body("base"), body("l1", 1.0, (0, 0, 0), 0.01), body("l2", 0.2, (0.005, 0, 0), 0.001),
                body("w", 0.05, (0, 0, 0), 0.0), body("tip")],
        joints=[joint("j1", "base", "l1", pose()), joint("j2", "l1", "l2", pose(0.3), stiffness=0.01, damping=1e-4),
                joint("weld", "l2", "w", pose(-0.02), kind="fixed"),
                joint("tipj", "l2", "tip", pose(0.1), kind="fixed")])
    parts.update(changes)
    return RawModel(where="arm.file", name="two", root="base", bodies=tuple(parts["bodies"]),
                    joints=tuple(parts["joints"]), passive=("j2",))


def test_fixed_bodies_are_one_link_with_their_masses_combined():
    imported = build_model(two_links())
    # link 2: 0.2 kg at +5 mm and 0.05 kg at -20 mm: centred on joint 2; J2 = 0.001 + 0.2 (5e-3)^2 + 0.05 (2e-2)^2
    J2 = 0.001 + 0.2 * 0.005 ** 2 + 0.05 * 0.02 ** 2
    J1 = 0.01 + 0.25 * 0.3 ** 2
    np.testing.assert_allclose(imported.arm.inertias, [J1 + J2, J2], rtol=RTOL)
    assert imported.arm.lengths == (0.3, 0.1)
    assert imported.arm.links[1].mass == pytest.approx(0.25, rel=RTOL)


def test_an_axis_turned_over_counts_angles_the_other_way():
    model = two_links()
    joints = list(model.joints)
    joints[1] = joint("j2", "l1", "l2", pose(0.3, flip=True), stiffness=0.01)  # link 2 upside down: axis along -z
    joints[3] = joint("tipj", "l2", "tip", pose(0.1), kind="fixed")
    imported = build_model(two_links(joints=joints))
    assert imported.axis_signs == (1, -1)
    assert imported.arm.lengths == pytest.approx((0.3, 0.1), rel=RTOL)


def test_a_bent_zero_is_an_offset():
    joints = list(two_links().joints)
    joints[1] = joint("j2", "l1", "l2", pose(0.3, yaw=0.4), stiffness=0.01, spring_reference=-0.4)
    imported = build_model(two_links(joints=joints))
    assert imported.zero_offsets_rad == pytest.approx((0.0, 0.4), abs=1e-15)  # the spring rests in line
    np.testing.assert_allclose(imported.to_file_angles([0.0, 0.0]), [0.0, -0.4], atol=1e-15)


@pytest.mark.parametrize("case, match", [
    ("loop", r"<joint name='j3'>: child 'l2' is the child of 'j2' too: a closed loop"),
    ("free body", r"<link name='loose'>: is joined to nothing"),
    ("no tip", r"the last link 'l2' has no tip"),
    ("one hinge", r"1 hinge joint\(s\): flatarm's arms have at least two links"),
    ("zero length", r"<joint name='j1'>: 'j2' lies on its axis: link 'l1' has no length"),
    ("not physical", r"<link name='l1'>: inertia with principal moments .* is not a physical inertia"),
    ("unknown link", r"<joint name='j3'>: names the link 'nowhere'"),
])
def test_shapes_flatarm_cannot_take_are_named(case, match):
    model = two_links()
    bodies, joints = list(model.bodies), list(model.joints)
    if case == "loop":
        joints.append(joint("j3", "base", "l2", pose()))
    elif case == "free body":
        bodies.append(body("loose", 1.0, izz=1.0))
    elif case == "no tip":
        joints, bodies = joints[:3], bodies[:4]
    elif case == "one hinge":
        joints[1] = joint("j2", "l1", "l2", pose(0.3), kind="fixed")
    elif case == "zero length":
        joints[1] = joint("j2", "l1", "l2", pose(0.0, 0.0, 0.1), stiffness=0.01)
    elif case == "not physical":
        bodies[1] = RawBody("l1", "<link name='l1'>", 1.0, np.zeros(3), np.diag([1.0, 1.0, -1.0]))
    else:
        joints.append(joint("j3", "l2", "nowhere", pose()))
    with pytest.raises(ConfigError, match=match):
        build_model(two_links(bodies=bodies, joints=joints))


def test_the_spring_overrides_and_its_checks():
    assert build_model(two_links(), stiffness=0.02).arm.stiffness == (0.02,)
    ratio = build_model(two_links(), stiffness=0.02, damping_ratio=0.1).arm.damping_ratios[0]
    assert ratio == pytest.approx(0.1, rel=RTOL)
    with pytest.raises(ConfigError, match=r"stiffness = \[0.1, 0.2\] needs 1 or 1 values"):
        build_model(two_links(), stiffness=[0.1, 0.2])


# ------------------------------------------------------------------------------------- shapes projected

XY = np.eye(3)[:2]  # the plane z = 0, seen from +z


@pytest.mark.parametrize("shape, bounds", [
    (Shape("box", (0.2, 0.1, 0.05), pose(0.1), True), (0.0, 0.2, -0.05, 0.05)),
    (Shape("sphere", (0.1,), pose(), True), (-0.1 * GROW, 0.1 * GROW, -0.1 * GROW, 0.1 * GROW)),
    (Shape("cylinder", (0.1, 0.3), pose(), True), (-0.1 * GROW, 0.1 * GROW, -0.1 * GROW, 0.1 * GROW)),  # a disc
    (Shape("ellipsoid", (0.2, 0.1, 0.5), pose(), True), (-0.2 * GROW, 0.2 * GROW, -0.1 * GROW, 0.1 * GROW)),
])
def test_round_shapes_are_circumscribed_polygons(shape, bounds):
    points = projected_points(shape, XY, np.zeros(2))
    assert [points[:, 0].min(), points[:, 0].max(), points[:, 1].min(), points[:, 1].max()] == pytest.approx(
        bounds, abs=1e-15)


def test_a_capsule_across_the_plane_is_a_stadium_and_two_shapes_one_outline():
    capsule = Shape("capsule", (0.01, 0.2), pose(0.1) @ np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0],
                                                                 [0, 0, 0, 1.0]]), True)  # its axis along x
    box = Shape("box", (0.05, 0.05, 0.05), pose(0.2), True)
    outline = outline_of([projected_points(s, XY, np.zeros(2)) for s in (capsule, box)])
    x, y = np.asarray(outline.points).T
    assert x.min() == pytest.approx(-0.01 * GROW, rel=1e-12) and x.max() == pytest.approx(0.225, rel=1e-12)
    assert y.max() == pytest.approx(0.025, rel=1e-12)  # the box, wider than the capsule


def test_a_flat_projection_is_a_segment():
    flat = Shape("box", (0.2, 0.0, 0.1), pose(0.1), True)  # no width in the plane
    assert outline_of([projected_points(flat, XY, np.zeros(2))]).points == ((0.0, 0.0), (0.2, 0.0))
