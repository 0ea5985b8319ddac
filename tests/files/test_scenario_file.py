"""Scenario TOML files: presets, validation, Cartesian targets."""

import math

import pytest

from flatarm import ConfigError, ReachError, load_preset, load_scenario
from flatarm.files.scenario_file import preset_path


def test_presets_load(paper, prototype):
    assert paper.arm.inertias == (9.8e-3, 5.3e-4, 3.5e-5)
    assert paper.tf == 0.6 and paper.arm.stiffness == (2.6e-3,)
    assert paper.q_end == pytest.approx((math.pi, math.pi / 4, 0.0))
    assert prototype.arm.n_links == 2 and prototype.arm.n_motors == 1
    # the prototype is the last two links: same natural frequency as the full arm (eq. 4)
    assert prototype.arm.natural_frequencies == pytest.approx(paper.arm.natural_frequencies, rel=1e-12)


def test_table1_preset_loads_with_conditions_off():
    s = load_preset("paper-table1")
    assert s.arm.source == "links"
    assert s.arm.inertias[2] == pytest.approx(9.068e-5, rel=1e-9)


def _write(tmp_path, text):
    p = tmp_path / "arm.toml"
    p.write_text(text)
    return p


def test_user_file_has_preset_form(tmp_path):
    p = _write(tmp_path, preset_path("paper").read_text())
    assert load_scenario(p).arm == load_preset("paper").arm


def test_unknown_key_is_named(tmp_path):
    text = preset_path("paper").read_text().replace("n_passive = 1", "n_passive = 1\nstifness = 3")
    with pytest.raises(ConfigError, match=r"arm\.toml \[arm\]: unknown key 'stifness'"):
        load_scenario(_write(tmp_path, text))


def test_bad_value_is_named(tmp_path):
    text = preset_path("paper").read_text().replace("tf_s = 0.6", "tf_s = -1")
    with pytest.raises(ConfigError, match=r"tf_s = -1.* must be > 0"):
        load_scenario(_write(tmp_path, text))


def test_mass_conditions_enforced_by_default(tmp_path):
    text = preset_path("paper-table1").read_text().replace("enforce_mass_conditions = false", "")
    with pytest.raises(ConfigError, match="mass conditions violated.*needs 0.294"):
        load_scenario(_write(tmp_path, text))


def test_cartesian_targets(tmp_path):
    text = preset_path("paper").read_text()
    text = text.replace("start_rad = [0.0, -1.0471975511965976, 0.0]", 'start_tip_m = [0.2, -0.1]\nstart_elbow = "cw"')
    s = load_scenario(_write(tmp_path, text))
    import numpy as np

    from flatarm.model.kinematics import tip_and_back_end

    tip, _ = tip_and_back_end(s.arm, np.array([s.q_start]))
    assert tip[0] == pytest.approx([0.2, -0.1], abs=1e-12)
    far = text.replace("start_tip_m = [0.2, -0.1]", "start_tip_m = [0.5, 0.0]")
    with pytest.raises(ConfigError, match="reachable distances"):
        load_scenario(_write(tmp_path, far))
    assert issubclass(ConfigError, ValueError) and not issubclass(ReachError, ConfigError)


def test_not_toml(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "[arm\n"))


@pytest.mark.parametrize("name", ["paper", "prototype", "paper-table1"])
def test_scenario_written_back_reads_equal(tmp_path, name):
    """A scenario written as TOML loads back equal (arm, springs, motion, outlines, obstacles)."""
    from dataclasses import replace

    from flatarm.files.scenario_file import load_preset, load_scenario, scenario_to_toml
    from flatarm.geometry.obstacles import Obstacle
    from flatarm.model.arm import Outline

    s = load_preset(name).with_changes(tf=0.65)
    arm = s.arm
    s = replace(s, arm=replace(arm, outlines=arm.outlines[:-1] + (Outline.bar(0.08, 0.08, 0.012),)),
                obstacles=(Obstacle(((0.2, 0.2), (0.3, 0.2), (0.3, 0.3)), "box"),))
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(s))
    back = load_scenario(path)
    assert back == s and back.obstacles == s.obstacles and back.plan() == s.plan()


def test_synthesize_any_one_motor_scenario(tmp_path):
    """Issue 10: synthesize(scenario=...) always failed, after writing three files."""
    from flatarm import FlatarmError
    from flatarm.bench import load_run
    from flatarm.bench.synthetic import synthesize
    from flatarm.files.scenario_file import load_preset

    proto = load_preset("prototype").with_changes(stiffness=3e-3)
    run = load_run(synthesize(tmp_path / "r", scenario=proto, tf=0.7), interpolate_gaps=True)
    assert run.scenario == proto.with_changes(tf=0.7)
    with pytest.raises(FlatarmError, match="one-motor arm"):
        synthesize(tmp_path / "p", scenario=load_preset("paper"))
    assert not (tmp_path / "p").exists()


# ------------------------------------------------------------------------------------- [arm] model_file

MODEL_MOTION = '[motion]\ntf_s = 0.6\nstart_rad = [0.0, -1.0471975511965976, 0.0]\nend_rad = [3.141592653589793, 0.7853981633974483, 0.0]\n'


def _model_scenario(tmp_path, arm_lines, rest="", limits=None, friction=0.0):
    from flatarm.files.urdf import write_model
    from flatarm.model.limits import Limits

    torques = (("coulomb_friction", (("torque_nm", friction),)),) if friction else ()
    write_model(tmp_path / "robot.urdf", load_preset("paper").arm, limits=limits or Limits(), joint_torques=torques)
    return _write(tmp_path, "[arm]\n" + arm_lines + "\n" + rest + MODEL_MOTION)


def test_a_scenario_takes_its_arm_from_a_model_file(tmp_path, paper):
    from dataclasses import replace

    from flatarm.model.limits import Limits

    scenario = load_scenario(_model_scenario(tmp_path, 'model_file = "robot.urdf"', limits=Limits(torque_nm=(0.7, 0.3)),
                                             friction=1e-4))
    assert scenario.arm.name == "scenario"  # the scenario's name, as for any arm
    assert replace(scenario.arm, name="paper") == paper.arm  # the passive joints of the file's extension element
    assert scenario.limits.torque_nm == (0.7, 0.3)  # the file's efforts: the TOML gives none
    assert scenario.joint_torques == (("coulomb_friction", (("torque_nm", 1e-4),)),)
    assert scenario.damping_ratio is None  # the file's damping coefficients are kept when the spring changes
    toml = _model_scenario(tmp_path, 'model_file = "robot.urdf"', rest="[limits]\ntorque_nm = 0.5\n")
    assert load_scenario(toml).limits.torque_nm == (0.5,)  # the TOML's limits win


@pytest.mark.parametrize("arm_lines, match", [
    ('model_file = "robot.urdf"\ninertias_kg_m2 = [1.0, 0.5]\nlengths_m = [1.0, 1.0]',
     r"\[arm\]: model_file = 'robot.urdf' gives the arm: remove inertias_kg_m2, lengths_m"),
    ('inertias_kg_m2 = [1.0, 0.5]\nlengths_m = [1.0, 1.0]\npassive_joints = ["joint2"]',
     r"\[arm\]: passive_joints names the passive joints of a model_file: give model_file too"),
    ('model_file = "missing.urdf"', r"arm\.toml \[arm\]: model_file = '.*missing\.urdf': no such file"),
    ('model_file = "robot.step"', r"arm\.toml \[arm\]: model_file = '.*robot\.step': the suffix must be one of"),
    ('model_file = "robot.urdf"\npassive_joints = ["joint9"]', r"'joint9' is not one of the file's hinges"),
    ('model_file = "robot.urdf"\n[[arm.outlines]]\nlink = 2\nwidth_m = 0.01',
     r"\[arm.outlines\] #1: link = 2: the model file gives that link's outline \(flatarm outline\)"),
])
def test_a_model_file_scenario_refuses_in_one_line(tmp_path, arm_lines, match):
    with pytest.raises(ConfigError, match=match) as info:
        load_scenario(_model_scenario(tmp_path, arm_lines))
    assert "\n" not in str(info.value)


def test_a_model_files_spring_is_overridden_by_the_scenarios(tmp_path):
    scenario = load_scenario(_model_scenario(tmp_path, 'model_file = "robot.urdf"',
                                             rest="[spring]\nstiffness_nm_per_rad = 0.004\ndamping_ratio = 0.05\n"))
    assert scenario.arm.stiffness == (0.004,) and scenario.damping_ratio == 0.05
    assert scenario.arm.damping_ratios[0] == pytest.approx(0.05, rel=1e-12)
