"""MJCF read through MuJoCo's compiled model: a hand-written file (euler, quat, fullinertia, ref, actuators) and a
file in flatarm's model-file contract."""

import math

import numpy as np
import pytest

from flatarm import ConfigError, load_preset, load_scenario
from flatarm.cli import main
from flatarm.files.bodies import bodies_of
from flatarm.files.mjcf_reader import read_mjcf
from flatarm.files.shapes import ROUND_SIDES

from .test_urdf import ARMS, assert_same_arm

#: The hand-written arm against its closed form: MuJoCo diagonalises a fullinertia and turns it back (relative).
CLOSED_FORM_RTOL = 1e-12


def hand_mjcf(j2="hinge", j3='stiffness="0.05" damping="0.001" frictionloss="0.0002"', l3_extra="", actuators="",
              root_extra="", world_extra="",
              l2_inertial='<inertial pos="0 0.03 0" mass="0.5" diaginertia="0.001 0.001 0.002"/>') -> str:
    """Three links about z: a base turned 30 degrees, link 2 turned 90 degrees (a quaternion) with its joint
    written at ref = 10 degrees, link 3 turned back (euler); motors on j1 and j2, j3 passive."""
    return f"""<mujoco model="hand">
  <compiler angle="degree"/>
  <option gravity="0 0 -9.81"/>{root_extra}
  <worldbody>{world_extra}
    <body name="base" pos="0.5 0.2 0.1" euler="0 0 30">
      <body name="l1">
        <joint name="j1" type="hinge" axis="0 0 1"/>
        <inertial pos="0.02 0 0.01" mass="1" fullinertia="0.01 0.012 0.02 0.001 0.0005 0.0007"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.01" contype="0" conaffinity="0" mass="0"/>
        <body name="l2" pos="0.2 0 0" quat="0.7071067811865476 0 0 0.7071067811865476">
          <joint name="j2" type="{j2}" axis="0 0 1" ref="10"/>
          {l2_inertial}
          <body name="l3" pos="0 -0.15 0" euler="0 0 -90">
            <joint name="j3" type="hinge" axis="0 0 1" {j3}/>
            <inertial pos="0 0 0" mass="0.1" fullinertia="0.00012 0.00011 0.0002 0 0 0.00001"/>
            <geom type="box" size="0.05 0.01 0.005" pos="0.05 0 0" mass="0"/>
            <site name="tip" pos="0.1 0 0"/>{l3_extra}
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="j1" gear="1" ctrlrange="-2 2"/>
    <motor joint="j2" gear="2" ctrlrange="-0.5 0.5"/>{actuators}</actuator>
</mujoco>
"""


def test_a_hand_written_mjcf_is_the_arm_it_describes(tmp_path):
    path = tmp_path / "hand.xml"
    path.write_text(hand_mjcf())
    imported = read_mjcf(path)
    J = [0.02 + 1.0 * 0.02 ** 2 + 0.6 * 0.2 ** 2, 0.002 + 0.5 * 0.03 ** 2 + 0.1 * 0.15 ** 2, 0.0002]
    np.testing.assert_allclose(imported.arm.inertias, np.cumsum(J[::-1])[::-1], rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(imported.arm.lengths, (0.2, 0.15, 0.1), rtol=CLOSED_FORM_RTOL)
    assert imported.passive_joints == ("j3",) and imported.joint_names == ("j1", "j2", "j3")
    assert imported.arm.stiffness == (0.05,) and imported.arm.damping == (0.001,)
    assert imported.coulomb_friction_nm == (0.0002,)
    assert imported.torque_limits_nm == (2.0, 1.0)  # gear 2 times the control's 0.5
    assert imported.gravity_m_s2 == 0.0  # normal to the plane
    # flatarm's q = q_file + offset: the base is turned 30 degrees, joint 2 written at its ref of 10 degrees
    np.testing.assert_allclose(imported.zero_offsets_rad, np.radians([30.0, -10.0, 0.0]), atol=1e-15)
    assert imported.outline_sources == ("visual", "none", "collision")
    np.testing.assert_allclose(sorted(imported.arm.outlines[2].points), [(0, -0.01), (0, 0.01), (0.1, -0.01),
                                                                         (0.1, 0.01)], atol=1e-15)
    x, y = np.asarray(imported.arm.outlines[0].points).T  # the capsule: r <= its reach <= r / cos(pi / sides)
    grow = 1 / math.cos(math.pi / ROUND_SIDES)
    assert -0.01 * grow - 1e-15 <= x.min() <= -0.01 and 0.21 <= x.max() <= 0.2 + 0.01 * grow + 1e-15
    assert -0.01 * grow - 1e-15 <= y.min() <= -0.01 and 0.01 <= y.max() <= 0.01 * grow + 1e-15


def test_file_angles_and_flatarm_angles(tmp_path):
    path = tmp_path / "hand.xml"
    path.write_text(hand_mjcf())
    imported = read_mjcf(path)
    q = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(imported.from_file_angles(imported.to_file_angles(q)), q, atol=1e-15)
    np.testing.assert_allclose(imported.to_file_angles(np.zeros(3)), -np.radians([30.0, -10.0, 0.0]), atol=1e-15)


def convention_mjcf(arm) -> str:
    """An MJCF of ``arm`` as the model-file contract says (bodies_of, outline texts, a tip site, motors)."""
    bodies = bodies_of(arm)
    texts = "".join(f'<text name="flatarm_outline_link{i + 1}" '
                    f'data="{" ".join(repr(v) for p in o.points for v in p)}"/>' for i, o in enumerate(arm.outlines))
    inner = f'<site name="tip" pos="{arm.lengths[-1]!r} 0 0"/>'
    for i in reversed(range(arm.n_links)):
        b, j = bodies[i], i - arm.n_motors
        spring = (f'stiffness="{arm.stiffness[j]!r}" springref="0" damping="{arm.damping[j]!r}"' if j >= 0 else "")
        pos = f"{arm.lengths[i - 1]!r} 0 0" if i else "0 0 0"
        inner = (f'<body name="link{i + 1}" pos="{pos}"><joint name="joint{i + 1}" type="hinge" axis="0 0 1" '
                 f'{spring}/><inertial pos="{b.com[0]!r} {b.com[1]!r} 0" mass="{b.mass!r}" diaginertia='
                 f'"{b.inertia_zz!r} {b.inertia_zz!r} {b.inertia_zz!r}"/>{inner}</body>')
    motors = "".join(f'<motor joint="joint{i + 1}" gear="1"/>' for i in range(arm.n_motors))
    return (f'<mujoco model="{arm.name}"><compiler angle="radian" inertiafromgeom="false"/><custom>{texts}</custom>'
            f"<worldbody>{inner}</worldbody><actuator>{motors}</actuator></mujoco>")


@pytest.mark.parametrize("name", ["paper", "prototype", "four-link"])
def test_a_file_in_flatarms_contract_reads_back_the_arm(tmp_path, name):
    arm = ARMS[name]()
    path = tmp_path / "arm.xml"
    path.write_text(convention_mjcf(arm))
    imported = read_mjcf(path)
    assert_same_arm(imported.arm, arm)
    assert imported.outline_sources == ("flatarm",) * arm.n_links


def test_a_scenario_takes_its_arm_from_an_mjcf(tmp_path):
    (tmp_path / "arm.xml").write_text(convention_mjcf(load_preset("paper").arm))
    toml = tmp_path / "arm.toml"
    toml.write_text('[arm]\nmodel_file = "arm.xml"\n[spring]\nstiffness_nm_per_rad = 0.004\ndamping_ratio = 0.03\n'
                    '[motion]\ntf_s = 0.6\nstart_rad = [0.0, -1.0471975511965976, 0.0]\n'
                    'end_rad = [3.141592653589793, 0.7853981633974483, 0.0]\n')
    scenario = load_scenario(toml)
    want = load_preset("paper").with_changes(stiffness=0.004)
    assert_same_arm(scenario.arm, want.arm)
    assert scenario.damping_ratio == 0.03


REFUSED = {
    "slide": (dict(j2="slide"), r'<joint name="j2">: type = \'slide\''),
    "free": (dict(world_extra='<body name="loose"><freejoint name="f"/><geom size="0.01"/></body>'),
             r"<joint name=\"f\">: type = 'free'"),
    "equality": (dict(root_extra='<equality><joint joint1="j1" joint2="j2"/></equality>'), r"<equality>: 1 of them"),
    "tendon": (dict(root_extra='<tendon><fixed name="t"><joint joint="j1" coef="1"/><joint joint="j2" coef="1"/>'
                               '</fixed></tendon>'), r"<tendon>: 1 of them"),
    "armature": (dict(j3='stiffness="0.05" armature="0.001"'), r'<joint name="j3">: armature = 0\.001'),
    "all driven": (dict(actuators='<motor joint="j3"/>'), r"no passive joint among the hinges \['j1', 'j2', 'j3'\]"),
    "no stiffness": (dict(j3='damping="0.001"'), r'<joint name="j3">: a passive joint with no stiffness'),
    "spring off": (dict(j3='stiffness="0.05" springref="20"'), r'<joint name="j3">: spring reference = 0\.349'),
    "unbalanced": (dict(l2_inertial='<inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.002"/>'),
                   r"centre of mass of links 2\.\.3 is \(0\.025, 0\) m from joint 2"),  # m3 a2 / (m2 + m3)
    "site actuator": (dict(actuators='<general site="tip" gear="1 0 0 0 0 0"/>'), r"drives a tendon, site or body"),
    "two joints": (dict(l3_extra='<body name="b2" pos="0.1 0 0"><joint name="ja" axis="0 0 1"/><joint name="jb" '
                                 'axis="0 1 0"/><geom size="0.01"/></body>'), r'<body name="b2">: has 2 joints'),
    "not finite": (dict(l2_inertial='<inertial pos="0 nan 0" mass="0.5" diaginertia="0.001 0.001 0.002"/>'),
                   r"<inertial>: pos = '0 nan 0' must be finite numbers"),
    "no compile": (dict(j2="slider"), r"MuJoCo cannot compile it \(XML Error: invalid keyword: 'slider'"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_what_flatarm_cannot_honour_is_one_line(tmp_path, case, capsys):
    changes, match = REFUSED[case]
    path = tmp_path / "hand.xml"
    path.write_text(hand_mjcf(**changes))
    with pytest.raises(ConfigError, match=match) as info:
        read_mjcf(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)
    assert main(["simulate", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flatarm: error: ") and "hand.xml" in err[0]


def test_mjcf_says_which_joints_are_passive(tmp_path):
    (tmp_path / "hand.xml").write_text(hand_mjcf())
    toml = tmp_path / "arm.toml"
    toml.write_text('[arm]\nmodel_file = "hand.xml"\npassive_joints = ["j3"]\n[motion]\ntf_s = 1.0\n'
                    'start_rad = [0.0, 0.0, 0.0]\nend_rad = [0.0, 0.0, 0.0]\n')
    with pytest.raises(ConfigError, match=r"passive_joints = \['j3'\]: an MJCF file's passive joints are its hinges "
                                          "without an actuator"):
        load_scenario(toml)


@pytest.mark.parametrize("name", list(ARMS))
def test_flatarms_own_mjcf_writer_reads_back_the_same_arm(tmp_path, name):
    from flatarm.files.mjcf import write_model
    from flatarm.model.limits import Limits

    arm = ARMS[name]()
    gravity = 9.81 if arm.links else 0.0
    path = write_model(tmp_path / "arm.xml", arm, limits=Limits(torque_nm=(0.7,) * arm.n_motors),
                       gravity_m_s2=gravity, joint_torques={"coulomb_friction": {"torque_nm": 2e-4}})
    imported = read_mjcf(path)
    assert_same_arm(imported.arm, arm)
    assert imported.torque_limits_nm == (0.7,) * arm.n_motors
    assert imported.coulomb_friction_nm == (2e-4,) * arm.n_passive
    assert imported.gravity_m_s2 == gravity
    assert imported.zero_offsets_rad == (0.0,) * arm.n_links and imported.axis_signs == (1,) * arm.n_links
