"""MJCF export: MuJoCo's own mass matrix, bias forces and joint parameters of the file are flatarm's."""

import re
import warnings
from dataclasses import replace

import numpy as np
import pytest

from flatarm import (
    load_preset,
    plan,
)
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.gravity import STANDARD_GRAVITY, gravity_torque
from flatarm.files.mjcf import (
    FRICTION_SOLIMP,
    NOSLIP_ITERATIONS,
    default_timestep,
    friction_solref,
    mjcf_text,
    write_model,
)
from flatarm.model.arm import Arm, Outline
from flatarm.model.limits import Limits

from ..conftest import balanced_table1_links

mujoco = pytest.importorskip("mujoco")

#: MuJoCo's composite-rigid-body mass matrix against flatarm's constant one: sums of a few products of numbers
#: of order one (relative to the largest entry), the issue's 1e-12.
MASS_MATRIX_RTOL = 1e-12
#: Gravity and velocity-product torques against flatarm's, relative to the largest gravity torque: the same rounding.
BIAS_RTOL = 1e-12
#: Random configurations per arm (a seeded generator: the same ones every run).
CONFIGURATIONS = 20


def four_link_arm():
    """A 4-link arm with 2 passive joints (given by its inertias: the writer chooses balanced bodies)."""
    return Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], damping_ratio=0.05, lengths=[0.1] * 4,
                             name="four-link")


def balanced_arm():
    return Arm.from_links(balanced_table1_links(), 2.6e-3, damping_ratio=0.03, name="balanced")


ARMS = {"paper": lambda: load_preset("paper").arm, "prototype": lambda: load_preset("prototype").arm,
        "four-link": four_link_arm, "balanced": balanced_arm}


def _model(arm, **options):
    return mujoco.MjModel.from_xml_string(mjcf_text(arm, **options))


def _configurations(arm, seed=0):
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (CONFIGURATIONS, arm.n_links))


@pytest.mark.parametrize("name", list(ARMS))
def test_mujoco_mass_matrix_is_flatarms(name):
    arm = ARMS[name]()
    model = _model(arm)
    data = mujoco.MjData(model)
    full = np.zeros((model.nv, model.nv))
    for q in _configurations(arm):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        np.testing.assert_allclose(full, arm.mass_matrix, rtol=0, atol=MASS_MATRIX_RTOL * arm.inertias[0])


@pytest.mark.parametrize("name", list(ARMS))
def test_no_velocity_torques_and_no_gravity_in_a_horizontal_plane(name):
    """Balanced bodies have a kinetic energy diagonal in the absolute angles with constant inertias: MuJoCo's bias
    force (Coriolis, centrifugal, gravity normal to the plane) is zero at any state."""
    arm = ARMS[name]()
    model = _model(arm)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    for q in _configurations(arm):
        data.qpos[:], data.qvel[:] = q, rng.uniform(-10, 10, arm.n_links)
        mujoco.mj_forward(model, data)
        scale = arm.inertias[0] * 100.0  # the inertial torques of 10 rad/s velocities squared
        assert np.abs(data.qfrc_bias).max() <= BIAS_RTOL * scale


def test_gravity_in_a_vertical_plane_is_flatarms():
    arm = balanced_arm()
    model = _model(arm, gravity_m_s2=STANDARD_GRAVITY)
    data = mujoco.MjData(model)
    q = _configurations(arm, seed=2)
    expected = gravity_torque(arm.links, q, STANDARD_GRAVITY)
    scale = np.abs(expected).max()
    assert scale > 0.1  # the balanced paper arm's first joint carries the whole arm
    for qi, tau in zip(q, expected):
        data.qpos[:], data.qvel[:] = qi, 0.0
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.qfrc_bias, tau, rtol=0, atol=BIAS_RTOL * scale)
    assert np.abs(expected[:, 1:]).max() <= BIAS_RTOL * scale  # the mass conditions: gravity loads joint 1 only


def test_joint_parameters_read_back_from_mujoco():
    arm = four_link_arm()
    limits = Limits(torque_nm=(0.5, 0.25))
    spec = {"coulomb_friction": {"torque_nm": 1e-4}}
    model = _model(arm, limits=limits, gravity_m_s2=3.7, joint_torques=spec, timestep=1e-4)
    n_a = arm.n_motors
    assert model.njnt == 4 and model.nu == 2 and list(model.jnt_type) == [mujoco.mjtJoint.mjJNT_HINGE] * 4
    np.testing.assert_array_equal(model.jnt_axis, np.tile([0.0, 0.0, 1.0], (4, 1)))
    np.testing.assert_array_equal(model.jnt_stiffness, [0.0, 0.0, *arm.stiffness])
    np.testing.assert_array_equal(model.dof_damping, [0.0, 0.0, *arm.damping])
    np.testing.assert_array_equal(model.qpos_spring, np.zeros(4))
    np.testing.assert_array_equal(model.dof_frictionloss, [0.0, 0.0, 1e-4, 1e-4])
    np.testing.assert_array_equal(model.actuator_ctrlrange, [[-0.5, 0.5], [-0.25, 0.25]])
    assert list(model.actuator_ctrllimited) == [1, 1] and list(model.actuator_trnid[:, 0]) == list(range(n_a))
    np.testing.assert_array_equal(model.actuator_gear[:, 0], [1.0, 1.0])
    np.testing.assert_array_equal(model.opt.gravity, [0.0, -3.7, 0.0])
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and model.opt.timestep == 1e-4
    np.testing.assert_array_equal(model.dof_solref[n_a:], [friction_solref(1e-4)] * 2)
    np.testing.assert_array_equal(model.dof_solimp[n_a:], [FRICTION_SOLIMP] * 2)
    assert model.opt.noslip_iterations == NOSLIP_ITERATIONS
    np.testing.assert_array_equal(model.body_pos[1:], [[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0], [0.1, 0, 0]])
    tip = model.site("tip")
    assert model.body(tip.bodyid[0]).name == "link4" and tip.pos.tolist() == [0.1, 0.0, 0.0]


def test_a_horizontal_arm_has_gravity_normal_to_the_plane_and_no_limits():
    model = _model(load_preset("paper").arm)
    np.testing.assert_array_equal(model.opt.gravity, [0.0, 0.0, -9.81])
    assert list(model.actuator_ctrllimited) == [0, 0] and not model.dof_frictionloss.any()


def test_outlines_ride_along_repr_exact_and_polygons_compile():
    arm = load_preset("paper").arm
    triangle = Outline(((-0.01, -0.02), (0.13, 0.0), (-0.01, 0.02 + 1e-17), (0.05, 0.001)))  # not convex
    outlines = (Outline.bar(0.0, 0.13, 0.03), triangle, arm.outlines[2])
    arm = replace(arm, outlines=outlines)
    text = mjcf_text(arm, provenance="shapes")
    model = mujoco.MjModel.from_xml_string(text)
    for i, outline in enumerate(outlines, start=1):
        data = re.search(rf'name="flatarm_outline_link{i}" data="([^"]*)"', text).group(1)
        assert np.array_equal(np.array(data.split(), dtype=float).reshape(-1, 2), np.asarray(outline.points))
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, f"flatarm_outline_link{i}")
        stored = bytes(model.text_data[model.text_adr[k]:model.text_adr[k] + model.text_size[k] - 1]).decode()
        assert stored == data
    types = [model.geom(f"outline{i}").type[0] for i in (1, 2, 3)]
    assert types == [mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_CAPSULE]
    assert model.mesh_facenum[0] == 2 * 2 + 2 * 4  # two triangles on each face, two per side
    assert not model.geom_contype.any() and not model.geom_conaffinity.any()
    np.testing.assert_allclose(model.geom_size[0], [0.065, 0.015, 1e-3], rtol=1e-15)


def test_provenance_comment_and_atomic_file(tmp_path):
    import flatarm

    path = write_model(tmp_path / "sub" / "arm.xml", four_link_arm(), provenance="four")
    first = path.read_text().splitlines()[0]
    assert first.startswith(f"<!-- flatarm {flatarm.__version__}; scenario four; model four-link; MJCF of 4 links")
    assert mujoco.MjModel.from_xml_path(str(path)).nbody == 5
    assert [p.name for p in path.parent.iterdir()] == ["arm.xml"]  # no temporary file left


def test_the_plan_timestep_follows_its_sixth_derivative():
    """The motion is linear in its amplitude: twice the move doubles int max|q^(6)| dt, so the step shrinks by
    2^(1/4); without a plan the step is the shortest free period over 2000."""
    scenario = load_preset("paper")
    twice = replace(scenario, q_end=tuple(2 * np.asarray(scenario.q_end) - np.asarray(scenario.q_start)))
    h = default_timestep(scenario.arm, plan(scenario))
    assert h / default_timestep(scenario.arm, plan(twice)) == pytest.approx(2 ** 0.25, rel=1e-12)
    assert h < default_timestep(scenario.arm) == pytest.approx(scenario.arm.natural_period / 2000, rel=1e-12)


def test_unbalanced_links_get_their_balanced_equivalent():
    arm = load_preset("paper-table1").arm
    with pytest.warns(UserWarning, match="mass conditions"):
        model = _model(arm)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((3, 3))
    mujoco.mj_fullM(model, data, full)
    np.testing.assert_allclose(full, arm.mass_matrix, rtol=0, atol=MASS_MATRIX_RTOL * arm.inertias[0])


@pytest.mark.parametrize("options, match", [
    (dict(joint_torques={"stiffening_spring": {"beta_per_rad2": 1.0}}), r"\['stiffening_spring'\] have no MJCF"),
    (dict(joint_torques=(("hard_stops", (("stops_rad", 0.5),)),)), r"\['hard_stops'\] have no MJCF"),
    (dict(joint_torques={"coulomb_friction": {"torque_nm": -1.0}}), "coulomb_friction.torque_nm = -1.0"),
    (dict(gravity_m_s2=-9.81), "gravity_m_s2 = -9.81 must be"),
    (dict(gravity_m_s2=float("nan")), "gravity_m_s2 = nan must be"),
    (dict(timestep=0.0), r"timestep = 0.0 s must be in \(0, 0.1\]"),
    (dict(timestep=float("inf")), "timestep = inf"),
    (dict(limits=Limits(torque_nm=(1.0, 2.0, 3.0))), "torque_nm = .* needs 1 or 2 values"),
])
def test_bad_options_are_named(options, match):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(FlatarmError, match=match):
            mjcf_text(load_preset("paper").arm, **options)


def test_a_dc_motor_line_is_the_stall_range_and_its_voltage_actuator_is_the_line():
    from flatarm.files.mjcf import mjcf_text
    from flatarm.model.limits import MotorLine

    arm = load_preset("paper").arm
    lines = (MotorLine(0.02, 600.0, 25.0), MotorLine(0.005, 800.0, 30.0))  # T = 0.5 and 0.15 N m at the joints
    text = mjcf_text(arm, limits=Limits(torque_nm=(0.4, 0.3), motors=lines), timestep=1e-4)
    model = mujoco.MjModel.from_xml_string(text)
    np.testing.assert_array_equal(model.actuator_ctrlrange, [[-0.4, 0.4], [-0.15, 0.15]])  # the smaller of the two
    # the <general> actuator the comment gives, put in place of the motors, is the line under voltage control
    general = re.findall(r"<general [^>]*/>", text)
    assert len(general) == 2
    swapped = re.sub(r"<actuator>.*</actuator>", "<actuator>" + "".join(general) + "</actuator>", text, flags=re.S)
    model = mujoco.MjModel.from_xml_string(swapped)
    data = mujoco.MjData(model)
    omega = np.array([7.0, -4.0])
    data.qvel[:2], data.ctrl[:] = omega, 1.0
    mujoco.mj_forward(model, data)
    expected = [line.load_stall_torque_nm * (1 - omega[i] / line.load_no_load_speed_rad_s)
                for i, line in enumerate(lines)]
    np.testing.assert_allclose(data.actuator_force, expected, rtol=1e-14)
    assert expected[0] == pytest.approx(lines[0].peak_torque_nm(omega[0]))  # driving: the line itself
