"""Scenario TOML files: presets, validation, Cartesian targets; reading never plans; every key round-trips."""

import itertools
import math

import pytest

from flatarm import ConfigError, FlatarmError, ReachError, load_preset, load_scenario, plan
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
    with pytest.raises(ConfigError, match=r"mass conditions violated.*needs 0\.294"):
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
    assert back == s and back.obstacles == s.obstacles and plan(back) == plan(s)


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

MODEL_MOTION = ('[motion]\ntf_s = 0.6\nstart_rad = [0.0, -1.0471975511965976, 0.0]\n'
                'end_rad = [3.141592653589793, 0.7853981633974483, 0.0]\n')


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


# ------------------------------------------------------------------------------------- reading never plans


@pytest.mark.parametrize("robustness, message", [
    ("{ order = 3 }", r"\[motion\]: robustness order 3 needs a longer motion than tf = 0.6 s"),
    ("{ band = [-0.3, 0.3], torque_factor = 1e-3 }", r"\[motion\]: "),
])
def test_a_file_is_read_without_planning_and_its_motion_refused_when_planned(tmp_path, robustness, message):
    """Issue 20: reading a band-robust scenario solved its linear program, and a motion that cannot be planned
    could not even be read.  Now reading plans nothing; planning refuses it in the same one line, naming the file."""
    import time

    from flatarm.files.scenario_file import scenario_to_toml

    path = tmp_path / "arm.toml"
    text = scenario_to_toml(load_preset("paper"))
    path.write_text(text.replace("[motion]\n", f"[motion]\nrobustness = {robustness}\n"))
    started = time.perf_counter()
    scenario = load_scenario(path)
    assert time.perf_counter() - started < READ_SECONDS  # the plans take 0.1-1 s; a read, milliseconds
    assert scenario.source_file == str(path)
    with pytest.raises(ConfigError, match=rf"^{path} {message}") as info:
        plan(scenario)
    assert "\n" not in str(info.value)
    changed = scenario.with_changes(tf=0.61)  # no longer the file's motion: the error names the value alone
    assert changed.source_file == "" and scenario.with_changes().source_file == str(path)
    with pytest.raises(FlatarmError) as info:
        plan(changed)
    assert not isinstance(info.value, ConfigError) and str(path) not in str(info.value)


#: Longest read of a scenario file (s): parsing and checking take milliseconds, any plan at least 0.1 s.
READ_SECONDS = 0.05


# ------------------------------------------------------------------------------------- every key round-trips


def _leaves(model, seen=None) -> list[tuple[str, str]]:
    """``(table class, key)`` of every key of ``model`` and the tables under it whose value is not a table."""
    import typing

    from pydantic import BaseModel

    def tables(annotation):
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            return [annotation]
        return [m for arg in typing.get_args(annotation) for m in tables(arg)]

    seen = set() if seen is None else seen
    out = []
    for key, info in model.model_fields.items():
        nested = tables(info.annotation)
        out += [] if nested else [(model.__name__, key)]
        for table in nested:
            if table not in seen:
                seen.add(table)
                out += _leaves(table, seen)
    return out


def _schema_leaves() -> list[tuple[str, str]]:
    from flatarm.files.schema import ModelScenarioFile, ScenarioFile

    return sorted(set(_leaves(ScenarioFile) + _leaves(ModelScenarioFile)))


REMOVE = object()  # the key left out: its default
PAPER_END = [3.141592653589793, 0.7853981633974483, 0.0]
VIA = {"t_s": 0.3, "q_rad": [1.2, 0.4]}
TIP_VIA = {"t_s": 0.3, "tip_m": [0.1, 0.15]}
BAND = {"band": [-0.2, 0.25]}
SQUARE = [[-0.08, -0.005], [0.08, -0.005], [0.08, 0.005], [-0.08, 0.005]]
TRIANGLE = [[0.2, 0.2], [0.3, 0.2], [0.3, 0.3]]
MOTORS = [{"stall_torque_nm": 0.5, "no_load_speed_rad_s": 30.0, "gear_ratio": 5.0}] * 2
FOUR_LINKS = {"arm": {"inertias_kg_m2": [1e-2, 5e-3, 1e-3, 3.5e-5], "lengths_m": [0.13, 0.13, 0.1, 0.08],
                      "back_lengths_m": None, "n_passive": None},
              "motion": {"start_rad": [0.0, 0.0, 0.0, 0.0], "end_rad": [1.0, 0.5, 0.2, 0.0]}}
START_TIP = {("motion", "start_rad"): REMOVE, ("motion", "start_tip_m"): [0.2, -0.1]}
END_TIP = {("motion", "end_rad"): REMOVE, ("motion", "end_tip_m"): [-0.2, 0.1]}

#: (table, key) -> (base file, other keys it needs, the key's path, a value, another value that must read otherwise).
CASES = {
    ("ScenarioFile", "name"): ("paper", {}, ("name",), "cell", REMOVE),
    ("ScenarioFile", "description"): ("paper", {}, ("description",), "a cell", ""),
    ("ModelScenarioFile", "name"): ("model", {}, ("name",), "robot", REMOVE),
    ("ModelScenarioFile", "description"): ("model", {}, ("description",), "its arm", ""),
    ("ArmTable", "inertias_kg_m2"): ("paper", {}, ("arm", "inertias_kg_m2"), [9.8e-3, 5.3e-4, 4e-5],
                                     [9.8e-3, 5.3e-4, 3.5e-5]),
    ("ArmTable", "lengths_m"): ("paper", {}, ("arm", "lengths_m"), [0.13, 0.13, 0.09], [0.13, 0.13, 0.08]),
    ("ArmTable", "back_lengths_m"): ("paper", {}, ("arm", "back_lengths_m"), [0.0, 0.02, 0.08], REMOVE),
    ("ArmTable", "n_passive"): ("paper", {}, ("arm", "n_passive"), 2, 1),
    ("ArmTable", "enforce_mass_conditions"): ("links", {}, ("arm", "enforce_mass_conditions"), False, REMOVE),
    ("ArmTable", "model_file"): ("model", {}, ("arm", "model_file"), "robot.urdf", "stiffer.urdf"),
    ("ArmTable", "passive_joints"): ("sdf", {}, ("arm", "passive_joints"), ["j3"], REMOVE),
    **{("LinkTable", key): ("links", {}, ("arm", "links", i, key), value, other) for key, i, value, other in [
        ("mass_kg", 2, 9e-3, 8.7e-3), ("counterbalance_mass_kg", 1, 0.2, 0.18), ("inertia_cog_kg_m2", 2, 4e-5, 3.5e-5),
        ("length_m", 2, 0.09, 0.08), ("cog_distance_m", 0, 0.07, 0.071), ("counterbalance_distance_m", 1, 0.02, 0.01)]},
    ("OutlineTable", "link"): ("paper", {("arm", "outlines", 0, "width_m"): 0.01}, ("arm", "outlines", 0, "link"),
                               3, 2),
    ("OutlineTable", "width_m"): ("paper", {("arm", "outlines", 0, "link"): 3}, ("arm", "outlines", 0, "width_m"),
                                  0.012, 0.01),
    ("OutlineTable", "polygon_m"): ("paper", {("arm", "outlines", 0, "link"): 3}, ("arm", "outlines", 0, "polygon_m"),
                                    SQUARE, [[x, 2 * y] for x, y in SQUARE]),
    ("OutlineTable", "dxf"): ("paper", {("arm", "outlines", 0, "link"): 3}, ("arm", "outlines", 0, "dxf"), "a.dxf",
                              "layers.dxf"),
    ("OutlineTable", "layer"): ("paper", {("arm", "outlines", 0, "link"): 3,
                                          ("arm", "outlines", 0, "dxf"): "layers.dxf"},
                                ("arm", "outlines", 0, "layer"), "small", REMOVE),
    ("OutlineTable", "chord_tolerance_m"): ("paper", {("arm", "outlines", 0, "link"): 3,
                                                      ("arm", "outlines", 0, "dxf"): "circle.dxf"},
                                            ("arm", "outlines", 0, "chord_tolerance_m"), 1e-3, REMOVE),
    ("SpringTable", "stiffness_nm_per_rad"): ("paper", {}, ("spring", "stiffness_nm_per_rad"), 3e-3, 2.6e-3),
    ("SpringTable", "damping_ratio"): ("paper", {}, ("spring", "damping_ratio"), 0.05, 0.03),
    ("SpringTable", "damping_nm_s_per_rad"): ("paper", {("spring", "damping_ratio"): REMOVE},
                                              ("spring", "damping_nm_s_per_rad"), [1e-5], [2e-5]),
    **{(table, key): (base, {}, ("spring", key), value, REMOVE)
       for table, base in (("SpringTable", "paper"), ("ModelSpringTable", "model"))
       for key, value in (("linear_range_rad", 1.5), ("coulomb_friction_nm", 1e-4), ("stiffening_per_rad2", 0.5),
                          ("stops_rad", 1.0))},
    **{("ModelSpringTable", key): ("model", {}, ("spring", key), value, REMOVE)
       for key, value in (("stiffness_nm_per_rad", 3e-3), ("damping_ratio", 0.05), ("damping_nm_s_per_rad", [1e-5]))},
    **{("ViaTable", key): ("paper", {("motion", "via"): [via]}, ("motion", "via", 0, key), value, other)
       for key, via, value, other in [
           ("t_s", VIA, 0.3, 0.35), ("q_rad", VIA, [1.2, 0.4], [1.1, 0.4]), ("dq_rad_s", VIA, [0.1, 0.0], REMOVE),
           ("tip_m", TIP_VIA, [0.1, 0.15], [0.12, 0.15]), ("elbow", TIP_VIA, "cw", REMOVE),
           ("orientation_rad", TIP_VIA, 0.5, REMOVE), ("name", VIA, "gap", REMOVE)]},
    **{("MotorTable", key): ("paper", {("limits", "motors"): MOTORS}, ("limits", "motors", 0, key), value, other)
       for key, value, other in (("stall_torque_nm", 0.6, 0.5), ("no_load_speed_rad_s", 40.0, 30.0),
                                 ("gear_ratio", 6.0, 5.0))},
    **{("LimitsTable", key): ("paper", {}, ("limits", key), value, REMOVE)
       for key, value in (("torque_nm", [1.0, 0.5]), ("speed_rad_s", [20.0]), ("passive_range_rad", [1.0]),
                          ("clearance_m", 0.01))},
    ("RobustnessTable", "order"): ("paper", {}, ("motion", "robustness", "order"), 1, 2),
    ("RobustnessTable", "band"): ("paper", {}, ("motion", "robustness", "band"), [-0.2, 0.25], [-0.3, 0.3]),
    **{("RobustnessTable", key): ("paper", {("motion", "robustness", "band"): BAND["band"]},
                                  ("motion", "robustness", key), value, REMOVE)
       for key, value in (("swing_factor", 1.2), ("torque_factor", 2.0), ("accel_cap_rad_s2", 50.0),
                          ("reference", "step"))},
    ("RobustnessTable", "drive"): ("paper", {("motion", "robustness", "order"): 1}, ("motion", "robustness", "drive"),
                                   "torque", REMOVE),
    ("MotionTable", "tf_s"): ("paper", {}, ("motion", "tf_s"), 0.7, 0.6),
    ("MotionTable", "start_rad"): ("paper", {}, ("motion", "start_rad"), [0.0, -1.0, 0.0], [0.0, -1.1, 0.0]),
    ("MotionTable", "end_rad"): ("paper", {}, ("motion", "end_rad"), [3.0, 0.7, 0.0], PAPER_END),
    ("MotionTable", "start_tip_m"): ("paper", START_TIP, ("motion", "start_tip_m"), [0.2, -0.1], [0.2, -0.12]),
    ("MotionTable", "end_tip_m"): ("paper", END_TIP, ("motion", "end_tip_m"), [-0.2, 0.1], [-0.2, 0.12]),
    ("MotionTable", "start_elbow"): ("paper", START_TIP, ("motion", "start_elbow"), "cw", REMOVE),
    ("MotionTable", "end_elbow"): ("paper", END_TIP, ("motion", "end_elbow"), "cw", REMOVE),
    ("MotionTable", "start_orientation_rad"): ("four", START_TIP, ("motion", "start_orientation_rad"), 0.3, 0.5),
    ("MotionTable", "end_orientation_rad"): ("four", {**END_TIP, ("motion", "end_tip_m"): [0.3, 0.1]},
                                             ("motion", "end_orientation_rad"), 0.3, 0.5),
    ("MotionTable", "smoothness"): ("paper", {}, ("motion", "smoothness"), [6, 2], [5, 2]),
    ("MotionTable", "damping_model"): ("paper", {}, ("motion", "damping_model"), "paper", "exact"),
    ("EnvironmentTable", "plane"): ("links", {}, ("environment", "plane"), "vertical", REMOVE),
    ("EnvironmentTable", "gravity_m_s2"): ("links", {("environment", "plane"): "vertical"},
                                           ("environment", "gravity_m_s2"), 9.0, REMOVE),
    **{("ControlTable", key): ("paper", {}, ("control", key), value, REMOVE)
       for key, value in (("rate_hz", 500.0), ("delay_samples", 2), ("encoder_counts", [4096, 4096, 8192]),
                          ("noise_rad", 1e-4), ("seed", 3), ("settle_tolerance_rad", 2e-3), ("decay_rate_per_s", 10.0),
                          ("feedforward", "held"), ("estimate_spring", False))},
    ("ControlWeightsTable", "state"): ("paper", {("control", "weights", "torque"): [50.0, 50.0]},
                                       ("control", "weights", "state"), [1e6, 1e6, 1e8, 1e3, 1e3, 1e5], [1e6] * 6),
    ("ControlWeightsTable", "torque"): ("paper", {("control", "weights", "state"): [1e6] * 6},
                                        ("control", "weights", "torque"), [[2.0, 0.1], [0.1, 1.0]], [50.0, 50.0]),
    ("ObstacleTable", "polygon_m"): ("paper", {}, ("obstacles", 0, "polygon_m"), TRIANGLE,
                                     [[x + 0.1, y] for x, y in TRIANGLE]),
    ("ObstacleTable", "name"): ("paper", {("obstacles", 0, "polygon_m"): TRIANGLE}, ("obstacles", 0, "name"), "post",
                                REMOVE),
    ("ObstacleTable", "dxf"): ("paper", {}, ("obstacles", 0, "dxf"), "a.dxf", "layers.dxf"),
    ("ObstacleTable", "layer"): ("paper", {("obstacles", 0, "dxf"): "layers.dxf"}, ("obstacles", 0, "layer"), "small",
                                 REMOVE),
    ("ObstacleTable", "chord_tolerance_m"): ("paper", {("obstacles", 0, "dxf"): "circle.dxf"},
                                             ("obstacles", 0, "chord_tolerance_m"), 1e-3, REMOVE),
}


@pytest.fixture(scope="module")
def files_dir(tmp_path_factory):
    """Model files and DXF drawings the cases name: a URDF of the paper's arm and a stiffer one, an SDF, and three
    drawings (a rectangle; a large and a small one on two layers; a circle)."""
    import ezdxf

    from flatarm.files import urdf
    from flatarm.model.limits import Limits

    from .test_sdf import hand_sdf

    folder = tmp_path_factory.mktemp("scenario_keys")
    arm = load_preset("paper").arm
    for name, model in (("robot.urdf", arm), ("stiffer.urdf", arm.with_spring(4e-3))):
        urdf.write_model(folder / name, model, limits=Limits())
    (folder / "arm.sdf").write_text(hand_sdf())
    for name, shapes in (("a.dxf", [("0", 80, 5)]), ("layers.dxf", [("large", 80, 8), ("small", 60, 4)])):
        doc = ezdxf.new()
        doc.header["$INSUNITS"] = 4  # mm
        for layer, half, width in shapes:
            doc.modelspace().add_lwpolyline([(-half, -width), (half, -width), (half, width), (-half, width)],
                                            close=True, dxfattribs={"layer": layer})
        doc.saveas(folder / name)
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_circle((40, 0), 30)
    doc.saveas(folder / "circle.dxf")
    return folder


def _base(name: str) -> dict:
    import copy
    import tomllib

    motion = {"tf_s": 0.6, "start_rad": [0.0, -1.0471975511965976, 0.0], "end_rad": PAPER_END}
    if name in ("paper", "four"):
        doc = tomllib.loads(preset_path("paper").read_text())
        if name == "four":
            for table, values in FOUR_LINKS.items():
                doc[table] = {k: v for k, v in {**doc[table], **values}.items() if v is not None}
        return doc
    if name == "links":
        return tomllib.loads(preset_path("paper-table1").read_text())
    arm = {"model_file": "robot.urdf"} if name == "model" else {"model_file": "arm.sdf", "passive_joints": ["j3"]}
    return copy.deepcopy({"arm": arm, "motion": motion if name == "model" else {**motion, "end_rad": [0.5, 0.2, 0.0]}})


def _document(base: str, settings: dict, path: tuple, value) -> dict:
    doc = _base(base)
    for where, v in {**settings, path: value}.items():
        node = doc
        for step, following in itertools.pairwise(where):
            if isinstance(node, list):
                node.extend({} for _ in range(step + 1 - len(node)))
            elif step not in node:
                node[step] = [] if isinstance(following, int) else {}
            node = node[step]
        if v is REMOVE:
            node.pop(where[-1], None)
        else:
            node[where[-1]] = v
    return doc


def _same(a, b) -> bool:
    """Equal scenarios, the fields equality leaves out included (obstacles, the links' masses; not the model file's
    joint names, which a written scenario does not keep)."""
    return a == b and a.obstacles == b.obstacles and a.arm.links == b.arm.links


def test_every_key_has_a_round_trip_case():
    assert not set(CASES) - set(_schema_leaves()), "cases of keys the schema no longer has"


@pytest.mark.parametrize("table, key", _schema_leaves())
def test_every_key_survives_write_and_read(files_dir, table, key):
    """Issue 20: every key of every scenario table, set to a value it does not default to, is read into the
    record (another value reads otherwise) and written back: load -> to_dict / to_toml -> load is the same
    scenario.  A key added to the schema without the record's support fails here (no case, no effect, or lost)."""
    from flatarm.files.scenario_file import scenario_from_dict, scenario_to_dict, scenario_to_toml

    assert (table, key) in CASES, f"{table}.{key}: add a round-trip case (a value, and another read otherwise)"
    base, settings, path, value, other = CASES[table, key]
    read = lambda doc: scenario_from_dict(doc, where="case.toml", base_dir=files_dir)
    scenario = read(_document(base, settings, path, value))
    try:
        otherwise = read(_document(base, settings, path, other))
    except ConfigError:  # without the value, the file is refused: it was read
        otherwise = None
    assert otherwise is None or not _same(scenario, otherwise), f"{table}.{key} = {value!r} changes nothing"
    again = files_dir / f"{table}.{key}.toml"
    again.write_text(scenario_to_toml(scenario))
    assert _same(load_scenario(again), scenario)
    assert _same(read(scenario_to_dict(scenario)), scenario)
