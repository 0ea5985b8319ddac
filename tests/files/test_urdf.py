"""URDF: flatarm's arms written and read back exactly; a hand-written URDF read as the arm it describes."""

import logging
import math
import warnings

import numpy as np
import pytest

import flatarm
from flatarm import ConfigError, load_preset, load_scenario, simulate
from flatarm.cli import main
from flatarm.files.urdf import read_urdf, urdf_text, write_model
from flatarm.model.arm import Arm
from flatarm.model.limits import Limits

from ..conftest import balanced_table1_links

#: A round trip writes every number with repr and rebuilds the same products and sums: the inertias agree to a few
#: roundings of numbers of order one (relative); lengths and outlines come back bit-exact.
ROUND_TRIP_RTOL = 1e-12
#: The hand-written arm's inertias against their closed form: a few roundings (relative).
CLOSED_FORM_RTOL = 1e-12
#: Two closed-form simulations of arms equal to ~1e-16: their joint angles agree to rounding (rad).
SIMULATION_ATOL = 1e-12
#: STL stores single-precision vertices: 6e-8 of 0.12 m, and then some (m).
STL_ATOL = 1e-8


def four_link_arm():
    """Four links, two passive joints (the mass conditions hold by construction of the bodies)."""
    return Arm.from_inertias([2e-2, 4e-3, 9e-4, 1e-4], [3e-3, 1e-3], lengths=[0.2, 0.15, 0.1, 0.07],
                             damping_ratio=0.05, name="four-link")


def balanced_arm():
    """Table 1's links with the counterbalances the mass conditions need (the vertical plane's arm)."""
    return Arm.from_links(balanced_table1_links(), 2.6e-3, damping_ratio=0.03, name="balanced")


ARMS = {"paper": lambda: load_preset("paper").arm, "prototype": lambda: load_preset("prototype").arm,
        "four-link": four_link_arm, "balanced-vertical": balanced_arm}


def assert_same_arm(got: Arm, want: Arm) -> None:
    """The same arm to ROUND_TRIP_RTOL: inertias, springs, dampers, lengths, outlines."""
    assert got.n_passive == want.n_passive
    np.testing.assert_allclose(got.inertias, want.inertias, rtol=ROUND_TRIP_RTOL, atol=0)
    np.testing.assert_allclose(got.stiffness, want.stiffness, rtol=ROUND_TRIP_RTOL, atol=0)
    np.testing.assert_allclose(got.damping, want.damping, rtol=ROUND_TRIP_RTOL, atol=0)
    np.testing.assert_allclose(got.lengths, want.lengths, rtol=ROUND_TRIP_RTOL, atol=0)
    for a, b in zip(got.outlines, want.outlines):
        np.testing.assert_allclose(a.points, b.points, rtol=0, atol=ROUND_TRIP_RTOL * max(want.lengths))


@pytest.mark.parametrize("name", ARMS)
def test_round_trip_gives_the_same_arm(tmp_path, name):
    arm = ARMS[name]()
    gravity = 9.80665 if name == "balanced-vertical" else 0.0
    path = write_model(tmp_path / "arm.urdf", arm, gravity_m_s2=gravity, provenance=name)
    imported = read_urdf(path)
    assert_same_arm(imported.arm, arm)
    assert imported.gravity_m_s2 == gravity
    assert imported.passive_joints == tuple(f"joint{i + 1}" for i in range(arm.n_motors, arm.n_links))
    assert imported.zero_offsets_rad == (0.0,) * arm.n_links
    assert imported.outline_sources == ("flatarm",) * arm.n_links
    if arm.links:  # gravity needs the masses: the bodies come back as links with the same inertias
        assert len(imported.arm.links) == arm.n_links


def test_limits_and_friction_round_trip(tmp_path):
    arm = four_link_arm()
    path = write_model(tmp_path / "arm.urdf", arm, limits=Limits(torque_nm=(0.5, 0.2)),
                       joint_torques=(("coulomb_friction", (("torque_nm", 1e-4),)),))
    imported = read_urdf(path)
    assert imported.torque_limits_nm == (0.5, 0.2)
    assert imported.coulomb_friction_nm == (1e-4, 1e-4)


def test_the_file_says_what_it_is_and_loads_in_yourdfpy_without_a_warning(tmp_path, caplog):
    import yourdfpy

    text = urdf_text(load_preset("paper").arm, provenance="paper")
    assert text.splitlines()[1].startswith("<!-- flatarm ") and "scenario paper; model paper" in text.splitlines()[1]
    assert '<springStiffness>0.0026</springStiffness>' in text
    path = tmp_path / "paper.urdf"
    path.write_text(text)
    with caplog.at_level(logging.DEBUG), warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=True)
    assert [r for r in caplog.records if r.levelno >= logging.WARNING] == []
    assert robot.validate()
    assert [j.type for j in robot.robot.joints] == ["continuous"] * 3 + ["fixed"]


def test_a_torque_the_format_cannot_carry_is_refused():
    with pytest.raises(Exception, match=r"stiffening_spring.*no URDF equivalent"):
        urdf_text(load_preset("paper").arm, joint_torques=(("stiffening_spring", (("beta_per_rad2", 1.0),)),))


# ------------------------------------------------------------------------------------- a URDF written by hand

M = (1.2, 0.5, 0.08)  # masses (kg)
A = (0.3, 0.25, 0.12)  # joint to joint, and joint 3 to the tip (m)
I1 = dict(ixx=0.011, ixy=0.001, ixz=0.0005, iyy=0.012, iyz=0.0008, izz=0.015)  # full tensors (kg m^2)
I2 = dict(ixx=0.002, ixy=0.0001, ixz=0.0002, iyy=0.0021, iyz=0.0001, izz=0.003)
I3 = dict(ixx=0.00005, ixy=0.00001, ixz=0.0, iyy=0.00006, iyz=0.0, izz=0.0001)
ROLL1, PITCH2 = 0.2, 0.1  # inertial frames turned about x (link 1) and y (link 2): they change Izz
TURN = 0.5  # link 2's frame turned about the axis, and link 3's turned back
STIFFNESS, DAMPING = 0.02, 0.0004


def _inertia(values) -> str:
    return " ".join(f'{k}="{v!r}"' for k, v in values.items())


def hand_urdf(**changes) -> str:
    """A 3-link planar arm: offset, turned bodies, full inertia tensors, joint 2 about -z, no stiffness."""
    p3 = (A[1] * math.cos(TURN), -A[1] * math.sin(TURN))  # joint 3 in link 2's turned frame: on link 1's x axis
    c2 = (-M[2] / M[1] * p3[0], -M[2] / M[1] * p3[1])  # links 2..3 balanced on joint 2
    parts = {
        "elbow_type": "continuous", "elbow_extra": "", "wrist_axis": "0 0 1", "fore_inertial": (
            f'<inertial><origin xyz="{c2[0]!r} {c2[1]!r} 0.01" rpy="0 {PITCH2!r} 0"/><mass value="{M[1]!r}"/>'
            f'<inertia {_inertia(I2)}/></inertial>'), "elbow_origin": f'xyz="{A[0]!r} 0 0.02" rpy="0 0 {TURN!r}"',
        "extra": "", "wrist_extra": "", "wrist_damping": repr(DAMPING)}
    parts.update(changes)
    return f"""<?xml version="1.0"?>
<robot name="hand">
  <link name="base_link">
    <inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/><child link="upper"/>
    <origin xyz="0.1 -0.2 0.05" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="2.0" velocity="5"/>
  </joint>
  <link name="upper">
    <inertial><origin xyz="0.04 0 0.01" rpy="{ROLL1!r} 0 0"/><mass value="{M[0]!r}"/>
      <inertia {_inertia(I1)}/></inertial>
  </link>
  <joint name="elbow" type="{parts['elbow_type']}">
    <parent link="upper"/><child link="fore"/>
    <origin {parts['elbow_origin']}/><axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" effort="1.0" velocity="5"/>{parts['elbow_extra']}
  </joint>
  <link name="fore">{parts['fore_inertial']}</link>
  <joint name="wrist" type="continuous">
    <parent link="fore"/><child link="hand"/>
    <origin xyz="{p3[0]!r} {p3[1]!r} 0" rpy="0 0 {-TURN!r}"/><axis xyz="{parts['wrist_axis']}"/>
    <dynamics damping="{parts['wrist_damping']}" friction="0"/>{parts['wrist_extra']}
  </joint>
  <link name="hand">
    <inertial><origin xyz="0 0 0.01"/><mass value="{M[2]!r}"/><inertia {_inertia(I3)}/></inertial>
    <visual><origin xyz="0.06 0 0"/><geometry><box size="0.12 0.02 0.01"/></geometry></visual>
  </link>
  <joint name="tool" type="fixed"><parent link="hand"/><child link="tool0"/><origin xyz="{A[2]!r} 0 0"/></joint>
  <link name="tool0"/>{parts['extra']}
</robot>
"""


def expected_inertias() -> np.ndarray:
    """I_i* of the hand-written arm, closed form: Izz of a tensor turned by the roll a (about x) is
    s^2 Iyy + 2 s c Iyz + c^2 Izz, by the pitch b (about y) s^2 Ixx - 2 s c Ixz + c^2 Izz."""
    s, c = math.sin(ROLL1), math.cos(ROLL1)
    izz1 = s * s * I1["iyy"] + 2 * s * c * I1["iyz"] + c * c * I1["izz"]
    s, c = math.sin(PITCH2), math.cos(PITCH2)
    izz2 = s * s * I2["ixx"] - 2 * s * c * I2["ixz"] + c * c * I2["izz"]
    x2 = -M[2] * A[1] / M[1]
    J = [izz1 + M[0] * 0.04 ** 2 + (M[1] + M[2]) * A[0] ** 2, izz2 + M[1] * x2 ** 2 + M[2] * A[1] ** 2, I3["izz"]]
    return np.cumsum(J[::-1])[::-1]


SIDECAR = """name = "hand"
[arm]
model_file = "hand.urdf"
passive_joints = ["wrist"]
{spring}
[motion]
tf_s = 0.5
start_rad = [0.0, 0.0, 0.0]
end_rad = [1.0, -0.5, 0.0]
"""


def write_hand(tmp_path, urdf=None, spring=f"[spring]\nstiffness_nm_per_rad = {STIFFNESS!r}\n"):
    (tmp_path / "hand.urdf").write_text(urdf or hand_urdf())
    path = tmp_path / "hand.toml"
    path.write_text(SIDECAR.format(spring=spring))
    return path


def test_a_hand_written_urdf_is_the_arm_it_describes(tmp_path):
    write_hand(tmp_path)
    imported = read_urdf(tmp_path / "hand.urdf", passive_joints=["wrist"], stiffness=STIFFNESS)
    np.testing.assert_allclose(imported.arm.inertias, expected_inertias(), rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(imported.arm.lengths, A, rtol=CLOSED_FORM_RTOL)
    assert imported.arm.damping == (DAMPING,)
    assert imported.axis_signs == (1, -1, 1)  # joint 2 turns about -z: flatarm's q2 is minus the file's
    assert imported.zero_offsets_rad[0] == pytest.approx(0.3, abs=1e-15)  # the base is turned 0.3 rad
    assert imported.zero_offsets_rad[1:] == pytest.approx((0.0, 0.0), abs=1e-15)
    assert imported.torque_limits_nm == (2.0, 1.0)
    assert imported.outline_sources == ("none", "none", "visual")
    np.testing.assert_allclose(sorted(imported.arm.outlines[2].points), [(0, -0.01), (0, 0.01), (0.12, -0.01),
                                                                         (0.12, 0.01)], atol=1e-15)


def test_a_hand_written_urdf_simulates_exactly_like_the_equivalent_toml(tmp_path):
    from_file = load_scenario(write_hand(tmp_path))
    toml = tmp_path / "plain.toml"
    toml.write_text(f"""name = "hand"
[arm]
inertias_kg_m2 = {expected_inertias().tolist()}
lengths_m = {list(A)}
n_passive = 1
[[arm.outlines]]
link = 3
polygon_m = [[0.0, -0.01], [0.12, -0.01], [0.12, 0.01], [0.0, 0.01]]
[spring]
stiffness_nm_per_rad = {STIFFNESS!r}
damping_nm_s_per_rad = {DAMPING!r}
[motion]
tf_s = 0.5
start_rad = [0.0, 0.0, 0.0]
end_rad = [1.0, -0.5, 0.0]
""")
    plain = load_scenario(toml)
    a, b = simulate(flatarm.plan(from_file), t_after=0.5), simulate(flatarm.plan(plain), t_after=0.5)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=SIMULATION_ATOL)
    assert np.abs(a.q).max() > 0.5  # a real motion was compared
    assert from_file.limits.torque_nm == (2.0, 1.0)  # the file's efforts, the TOML giving none


def test_the_sidecar_spring_overrides_the_file(tmp_path):
    spring = "[spring]\nstiffness_nm_per_rad = 0.03\ndamping_ratio = 0.1\n"
    scenario = load_scenario(write_hand(tmp_path, spring=spring))
    assert scenario.arm.stiffness == (0.03,)
    assert scenario.arm.damping_ratios[0] == pytest.approx(0.1, rel=1e-12)  # on the stiffness used
    assert scenario.damping_ratio == 0.1


# ------------------------------------------------------------------------------------- what is refused

REFUSED = {
    "prismatic": (dict(elbow_type="prismatic"), r'<joint name="elbow">: type = \'prismatic\''),
    "branch": (dict(extra='<joint name="extra" type="continuous"><parent link="upper"/><child link="x"/>'
                          '<axis xyz="0 0 1"/></joint><link name="x"><inertial><mass value="1"/><inertia ixx="1" '
                          'ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'), r"a branch: .*'extra'"),
    "spatial": (dict(wrist_axis="0 1 0"), r'<joint name="wrist">: axis .* off .*a spatial chain'),
    "mimic": (dict(elbow_extra='<mimic joint="shoulder"/>'), r'<joint name="elbow">: <mimic joint="shoulder">'),
    "transmission": (dict(extra='<transmission name="t"><type>transmission_interface/DifferentialTransmission</type>'
                                '<joint name="elbow"/></transmission>'), r'<transmission name="t">: type = .*Differ'),
    "driven passive": (dict(extra='<transmission name="t"><type>transmission_interface/SimpleTransmission</type>'
                                  '<joint name="wrist"/></transmission>'), r'<joint name="wrist">: is passive but'),
    "not finite": (dict(elbow_origin='xyz="0.3 nan 0.02"'), r'<joint name="elbow"> <origin>: xyz = \'0\.3 nan 0\.02\' '
                                                            r"must be finite numbers"),
    "no inertia": (dict(fore_inertial=""), r'<link name="fore">: has no mass'),
    "unbalanced": (dict(fore_inertial=f'<inertial><mass value="0.5"/><inertia {_inertia(I2)}/></inertial>'),
                   r"centre of mass of links 2\.\.3 is \(0\.0344828, 0\) m from joint 2"),  # m3 a2 / (m2 + m3)
    "motor damping": (dict(elbow_extra='<dynamics damping="0.1"/>'),
                      r'<joint name="elbow">: damping = 0\.1 on a motor'),
}


@pytest.mark.parametrize("case", REFUSED)
def test_what_flatarm_cannot_honour_is_one_line_naming_file_element_value(tmp_path, case, capsys):
    changes, match = REFUSED[case]
    toml = write_hand(tmp_path, hand_urdf(**changes))
    with pytest.raises(ConfigError, match=match) as info:
        load_scenario(toml)
    message = str(info.value)
    assert "\n" not in message and str(tmp_path / "hand.urdf") in message
    assert main(["simulate", "--config", str(toml), "--no-area"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flatarm: error: ") and "hand.urdf" in err[0]


def test_a_passive_joint_without_stiffness_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=r'<joint name="wrist">: a passive joint with no stiffness'):
        load_scenario(write_hand(tmp_path, spring=""))


def test_passive_joints_must_be_the_last(tmp_path):
    (tmp_path / "hand.urdf").write_text(hand_urdf())
    with pytest.raises(ConfigError, match=r"passive joints \['elbow'\] .* motor joints first"):
        read_urdf(tmp_path / "hand.urdf", passive_joints=["elbow"], stiffness=STIFFNESS)


def test_a_urdf_on_the_command_line_needs_its_passive_joints_named(tmp_path, capsys):
    (tmp_path / "hand.urdf").write_text(hand_urdf())
    assert main(["simulate", "--config", str(tmp_path / "hand.urdf")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "which joints are passive?" in err[0] and 'passive_joints = ["wrist"]' in err[0]


def test_a_flatarm_urdf_on_the_command_line_moves_to_end_rad(tmp_path, capsys):
    import json

    path = write_model(tmp_path / "paper.urdf", load_preset("paper").arm)
    assert main(["simulate", "--config", str(path), "--end-rad", "3.141592653589793,0.7853981633974483,0",
                 "--tf", "0.6", "--no-area", "--json"]) == 0
    from_file = json.loads(capsys.readouterr().out)
    from dataclasses import replace

    from flatarm import evaluate

    paper = load_preset("paper")  # the same move from rest at zero: the file's start
    want = evaluate(replace(paper, q_start=(0.0, 0.0, 0.0)), area=False).summary()
    assert from_file["peak_torque_nm"] == pytest.approx(want["peak_torque_nm"], rel=ROUND_TRIP_RTOL)


def test_a_mesh_is_projected_onto_the_plane(tmp_path):
    import trimesh

    trimesh.creation.box(extents=(0.12, 0.02, 0.01)).export(tmp_path / "hand.stl")
    mesh = '<collision><origin xyz="0.06 0 0"/><geometry><mesh filename="hand.stl"/></geometry></collision>'
    (tmp_path / "hand.urdf").write_text(hand_urdf().replace("  </link>\n  <joint name=\"tool\"",
                                                            f"    {mesh}\n  </link>\n  <joint name=\"tool\""))
    imported = read_urdf(tmp_path / "hand.urdf", passive_joints=["wrist"], stiffness=STIFFNESS)
    assert imported.outline_sources[2] == "collision"  # collision geometry before the visual box
    np.testing.assert_allclose(sorted(imported.arm.outlines[2].points), [(0, -0.01), (0, 0.01), (0.12, -0.01),
                                                                         (0.12, 0.01)], atol=STL_ATOL)
    (tmp_path / "hand.urdf").write_text((tmp_path / "hand.urdf").read_text().replace('"hand.stl"',
                                                                                     '"package://arm/hand.stl"'))
    with pytest.raises(ConfigError, match=r'<link name="hand">: mesh filename = \'package://arm/hand.stl\': package://'):
        read_urdf(tmp_path / "hand.urdf", passive_joints=["wrist"], stiffness=STIFFNESS)


def test_a_trajectory_for_the_robot_is_in_its_own_angles_and_names(tmp_path, capsys):
    import yaml

    config = write_hand(tmp_path)
    scenario = load_scenario(config)
    model = scenario.model
    assert model.axis_signs == (1, -1, 1) and model.zero_offsets_rad[0] == pytest.approx(0.3)
    out = tmp_path / "plan.yaml"
    assert main(["export-plan", "--config", str(config), "--format", "ros2-yaml", "--out", str(out)]) == 0
    message = yaml.safe_load(out.read_text())
    assert message["joint_names"] == list(model.joint_names[:2])
    t = np.array([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in message["points"]])
    t[-1] = scenario.tf
    plan = flatarm.plan(scenario)
    want = model.to_file_angles(plan.q(t))[:, :2]
    np.testing.assert_allclose([p["positions"] for p in message["points"]], want, rtol=0, atol=SIMULATION_ATOL)
    np.testing.assert_allclose([p["velocities"] for p in message["points"]], plan.q(t, 1)[:, :2] * [1, -1],
                               rtol=0, atol=SIMULATION_ATOL)
    assert abs(want[0, 0] - plan.q_start[0]) == pytest.approx(0.3)  # the file's zero is turned: not flatarm's angle
    capsys.readouterr()
    # the C header holds flatarm's angles: refused for this robot, in one line
    assert main(["export-plan", "--config", str(config), "--format", "c", "--out", str(tmp_path / "plan.h")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not flatarm's straight chain" in err[0] and not (tmp_path / "plan.h").exists()
