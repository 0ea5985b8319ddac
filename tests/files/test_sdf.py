"""SDF: flatarm's arms written and read back exactly; a hand-written SDF (frames, quaternions, degrees, a vertical
plane) read as the arm it describes."""

import math

import numpy as np
import pytest

from flatarm import ConfigError, load_scenario
from flatarm.cli import main
from flatarm.files.sdf import sdf_text, write_model
from flatarm.files.sdf_reader import read_sdf
from flatarm.files.shapes import ROUND_SIDES
from flatarm.model.limits import Limits

from .test_urdf import ARMS, ROUND_TRIP_RTOL, assert_same_arm, four_link_arm

#: The hand-written arm's inertias and lengths against their closed form: a few roundings (relative).
CLOSED_FORM_RTOL = 1e-12


@pytest.mark.parametrize("name", ARMS)
def test_round_trip_gives_the_same_arm(tmp_path, name):
    arm = ARMS[name]()
    gravity = 9.80665 if name == "balanced-vertical" else 0.0
    imported = read_sdf(write_model(tmp_path / "arm.sdf", arm, gravity_m_s2=gravity, provenance=name))
    assert_same_arm(imported.arm, arm)
    assert imported.gravity_m_s2 == pytest.approx(gravity, rel=ROUND_TRIP_RTOL)
    assert imported.zero_offsets_rad == (0.0,) * arm.n_links
    assert imported.outline_sources == ("flatarm",) * arm.n_links


def test_the_file_has_sdf_springs_and_limits():
    text = sdf_text(four_link_arm(), limits=Limits(torque_nm=0.5),
                    joint_torques=(("coulomb_friction", (("torque_nm", 1e-4),)),), provenance="four")
    assert '<sdf version="1.7"' in text and "scenario four; model four-link" in text.splitlines()[1]
    assert "<spring_stiffness>0.003</spring_stiffness>" in text and "<spring_reference>0.0</spring_reference>" in text
    assert text.count("<effort>0.5</effort>") == 2 and text.count("<friction>0.0001</friction>") == 2
    assert '<frame name="tip" attached_to="link4">' in text


def test_limits_and_friction_round_trip(tmp_path):
    path = write_model(tmp_path / "arm.sdf", four_link_arm(), limits=Limits(torque_nm=(0.5, 0.2)),
                       joint_torques=(("coulomb_friction", (("torque_nm", 1e-4),)),))
    imported = read_sdf(path)
    assert imported.torque_limits_nm == (0.5, 0.2) and imported.coulomb_friction_nm == (1e-4, 1e-4)


# ------------------------------------------------------------------------------------- an SDF written by hand

M = (1.0, 0.4, 0.05)
A = (0.3, 0.25, 0.1)
JOINT2_BEHIND = 0.02  # joint 2's frame is 2 cm behind link 2's origin
I1 = dict(ixx=0.01, ixy=0.001, ixz=0.002, iyy=0.02, iyz=0.003, izz=0.015)
I2 = dict(ixx=0.001, ixy=0.0001, ixz=0.0001, iyy=0.002, iyz=0.0002, izz=0.0015)
I3 = dict(ixx=0.0001, ixy=0.00001, ixz=0.0, iyy=0.0002, iyz=0.0, izz=0.00015)
ROLL1_DEG = 30.0
STIFFNESS, DAMPING = 0.03, 0.0006


def _inertia(values) -> str:
    return "".join(f"<{k}>{v!r}</{k}>" for k, v in values.items())


def hand_sdf(version="1.9", j2_type="revolute", l2_inertial=None, extra="") -> str:
    """An arm in the world's x-z plane (axes along y, default gravity -z: a vertical arm) pointing along -x,
    link 1 turned half a turn about z, link 2 half a turn about its x (a quaternion), joint 2 behind link 2, link
    2's centre 1 cm off the plane (along the axis)."""
    c2 = -M[2] * A[1] / M[1] - JOINT2_BEHIND  # links 2..3 balanced on joint 2, in link 2's frame
    l2_inertial = l2_inertial if l2_inertial is not None else (
        f"<inertial><pose>{c2!r} 0.01 0 0 0 0</pose><mass>{M[1]!r}</mass><inertia>{_inertia(I2)}</inertia></inertial>")
    return f"""<?xml version="1.0"?>
<sdf version="{version}">
  <world name="w">
    <model name="sdfarm">
      <pose>0 0 1 0 0 0</pose>
      <link name="l1">
        <pose>0 0 0 0 0 3.141592653589793</pose>
        <inertial><pose degrees="true">0.05 0 0 {ROLL1_DEG!r} 0 0</pose><mass>{M[0]!r}</mass>
          <inertia>{_inertia(I1)}</inertia></inertial>
      </link>
      <joint name="j1" type="revolute">
        <parent>world</parent><child>l1</child>
        <axis><xyz expressed_in="__model__">0 1 0</xyz>
          <limit><lower>-3</lower><upper>3</upper><effort>3</effort></limit></axis>
      </joint>
      <link name="l2">
        <pose relative_to="l1" rotation_format="quat_xyzw">{A[0] + JOINT2_BEHIND!r} 0 0 1 0 0 0</pose>
        {l2_inertial}
      </link>
      <joint name="j2" type="{j2_type}">
        <pose>{-JOINT2_BEHIND!r} 0 0 0 0 0</pose>
        <parent>l1</parent><child>l2</child>
        <axis><xyz>0 1 0</xyz></axis>
      </joint>
      <link name="l3">
        <pose relative_to="l2">{A[1] - JOINT2_BEHIND!r} 0 0 0 0 0</pose>
        <inertial><mass>{M[2]!r}</mass><inertia>{_inertia(I3)}</inertia></inertial>
        <collision name="rod"><pose>0.05 0 0 0 0 0</pose>
          <geometry><cylinder><radius>0.01</radius><length>0.1</length></cylinder></geometry></collision>
      </link>
      <joint name="j3" type="revolute">
        <parent>l2</parent><child>l3</child>
        <axis><xyz>0 1 0</xyz><dynamics><damping>{DAMPING!r}</damping><spring_reference>0</spring_reference>
          <spring_stiffness>{STIFFNESS!r}</spring_stiffness></dynamics></axis>
      </joint>
      <frame name="tip" attached_to="l3"><pose relative_to="l3">{A[2]!r} 0 0 0 0 0</pose></frame>{extra}
    </model>
  </world>
</sdf>
"""


def expected_inertias() -> np.ndarray:
    """I_i* of the hand-written arm: the plane's normal is each link's y axis, so Izz is each tensor's Iyy, link 1's
    turned by the roll r about x: c^2 Iyy - 2 s c Iyz + s^2 Izz."""
    s, c = math.sin(math.radians(ROLL1_DEG)), math.cos(math.radians(ROLL1_DEG))
    iyy1 = c * c * I1["iyy"] - 2 * s * c * I1["iyz"] + s * s * I1["izz"]
    x2 = -M[2] * A[1] / M[1]  # link 2's centre from joint 2
    J = [iyy1 + M[0] * 0.05 ** 2 + (M[1] + M[2]) * A[0] ** 2, I2["iyy"] + M[1] * x2 ** 2 + M[2] * A[1] ** 2, I3["iyy"]]
    return np.cumsum(J[::-1])[::-1]


def test_a_hand_written_sdf_is_the_arm_it_describes(tmp_path):
    path = tmp_path / "arm.sdf"
    path.write_text(hand_sdf())
    imported = read_sdf(path, passive_joints=["j3"])
    np.testing.assert_allclose(imported.arm.inertias, expected_inertias(), rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(imported.arm.lengths, A, rtol=CLOSED_FORM_RTOL)
    assert imported.arm.stiffness == (STIFFNESS,) and imported.arm.damping == (DAMPING,)
    assert imported.gravity_m_s2 == 9.8  # SDFormat's default world gravity, all of it in the x-z plane
    assert imported.axis_signs == (1, 1, 1)
    np.testing.assert_allclose(imported.zero_offsets_rad, 0.0, atol=1e-15)  # flatarm's x is the world's -x
    assert imported.torque_limits_nm is None  # joint 2 has no effort limit
    assert len(imported.arm.links) == 3  # link 1's centre on its axis: the masses gravity needs
    # the rod's axis lies in the plane across the link: a 0.1 m wide band, 2 r (circumscribed) along it
    x, y = np.asarray(imported.arm.outlines[2].points).T
    grow = 1 / math.cos(math.pi / ROUND_SIDES)
    np.testing.assert_allclose([x.min(), x.max(), y.min(), y.max()],
                               [0.05 - 0.01 * grow, 0.05 + 0.01 * grow, -0.05, 0.05], atol=1e-15)


def test_a_vertical_sdf_scenario_gets_the_files_gravity(tmp_path):
    (tmp_path / "arm.sdf").write_text(hand_sdf())
    toml = tmp_path / "arm.toml"
    toml.write_text('[arm]\nmodel_file = "arm.sdf"\npassive_joints = ["j3"]\n[motion]\ntf_s = 1.0\n'
                    'start_rad = [0.0, 0.0, 0.0]\nend_rad = [0.5, 0.2, 0.0]\n')
    scenario = load_scenario(toml)
    assert scenario.gravity_m_s2 == 9.8 and scenario.damping_ratio is None
    toml.write_text(toml.read_text() + '[environment]\nplane = "horizontal"\n')
    assert load_scenario(toml).gravity_m_s2 == 0.0  # the scenario's [environment] says otherwise


REFUSED = {
    "version": (dict(version="1.6"), r"<sdf>: version = '1\.6': flatarm reads SDFormat 1\.7 or newer"),
    "ball": (dict(j2_type="ball"), r'<joint name="j2">: type = \'ball\''),
    "no inertial": (dict(l2_inertial=""), r'<link name="l2">: has no <inertial>, which SDFormat reads as 1 kg'),
    "nested": (dict(extra='<model name="inner"/>'), r"<model>: a nested model"),
    "not finite": (dict(l2_inertial='<inertial><mass>nan</mass></inertial>'),
                   r"<link name=\"l2\">: mass = 'nan' must be a finite number"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_what_flatarm_cannot_honour_is_one_line(tmp_path, case, capsys):
    changes, match = REFUSED[case]
    path = tmp_path / "arm.sdf"
    path.write_text(hand_sdf(**changes))
    with pytest.raises(ConfigError, match=match) as info:
        read_sdf(path, passive_joints=["j3"])
    assert "\n" not in str(info.value) and str(path) in str(info.value)
    assert main(["simulate", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flatarm: error: ") and "arm.sdf" in err[0]
