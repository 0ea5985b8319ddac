"""The one configuration schema: every file's unknown keys, types and rules give one line naming file, key, value."""

import shutil

import pytest

from flatarm import load_scenario
from flatarm.analysis.study import load_study
from flatarm.base.errors import ConfigError, MeasurementError
from flatarm.files.obstacles_file import load_obstacles
from flatarm.files.scenario_file import preset_path
from flatarm.files.schema import CalibrationFile, RunFile, StudyFile, UncertaintyFile, grid_values, validated

PAPER_TOML = preset_path("paper").read_text()


def scenario_with(tmp_path, old, new):
    assert old in PAPER_TOML
    path = tmp_path / "arm.toml"
    path.write_text(PAPER_TOML.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, message", [
    ("tf_s = 0.6", 'tf_s = "0.6"', r"arm\.toml \[motion\]: tf_s = '0\.6' must be a number"),
    ("tf_s = 0.6", "tf_s = true", r"\[motion\]: tf_s = True must be a number"),
    ("tf_s = 0.6", "tf_s = inf", r"\[motion\]: tf_s = inf must be a finite number"),
    ("tf_s = 0.6", "tf_s = 0", r"\[motion\]: tf_s = 0 must be > 0"),
    ("tf_s = 0.6", "tf_s = 0.6\nspeed = 2", r"\[motion\]: unknown key 'speed'; allowed keys: damping_model, end_elbow"),
    ("damping_ratio = 0.03", "damping_ratio = 1.5", r"\[spring\]: damping_ratio = 1\.5 must be < 1"),
    ("damping_ratio = 0.03", "damping_ratio = 0.03\ndamping_nm_s_per_rad = 1e-5",
     r"\[spring\]: give damping_ratio or damping_nm_s_per_rad, not both"),
    ('damping_model = "exact"', 'damping_model = "taylor"',
     r"damping_model = 'taylor' must be one of 'exact' or 'paper'"),
    ("smoothness = [5, 2]", "smoothness = [5, 2, 1]", r"\[motion\]: smoothness = \[5, 2, 1\] needs at most 2 values"),
    ("lengths_m = [0.13, 0.13, 0.08]", "lengths_m = [0.13, 0.13]",
     r"\[arm\]: lengths_m = \[0\.13, 0\.13\] needs 3 values \(one per link\), got 2"),
    ("lengths_m = [0.13, 0.13, 0.08]", 'lengths_m = [0.13, "x", 0.08]',
     r"\[arm\]: lengths_m item 2 = 'x' must be a number"),
])
def test_scenario_file_errors_name_file_table_key_value(tmp_path, old, new, message):
    with pytest.raises(ConfigError, match=message):
        load_scenario(scenario_with(tmp_path, old, new))


def test_scenario_rules_across_keys(tmp_path):
    start = next(line for line in PAPER_TOML.splitlines() if line.startswith("start_rad"))
    with pytest.raises(ConfigError, match=r"\[motion\]: give exactly one of start_rad, start_tip_m$"):
        load_scenario(scenario_with(tmp_path, start, ""))
    with pytest.raises(ConfigError, match=r"\[motion\]: give exactly one of start_rad, start_tip_m \(got start_rad, "
                                          r"start_tip_m\)"):
        load_scenario(scenario_with(tmp_path, start, start + "\nstart_tip_m = [0.2, 0.1]"))
    with pytest.raises(ConfigError, match=r"arm\.toml: unknown key 'springs' \(did you mean 'spring'\?\)$"):
        load_scenario(scenario_with(tmp_path, "[spring]", "[springs]"))


def test_obstacle_and_outline_tables(tmp_path):
    path = tmp_path / "cell.toml"
    path.write_text('[[obstacles]]\npolygon_m = [[0, 0], [1, 0], [1, "a"]]\n')
    with pytest.raises(ConfigError, match=r"cell\.toml \[obstacles #1\]: polygon_m item 3\.2 = 'a' must be a number"):
        load_obstacles(path)
    path.write_text('[[obstacles]]\npolygon_m = [[0, 0], [1, 0], [1, 1]]\n[[obstacles]]\ndxf = "a.dxf"\npolygon_m = '
                    '[[0, 0], [1, 0], [1, 1]]\n')
    with pytest.raises(ConfigError, match=r"\[obstacles #2\]: give exactly one of polygon_m, dxf"):
        load_obstacles(path)
    arm = scenario_with(tmp_path, "n_passive = 1", "n_passive = 1\n[[arm.outlines]]\nlink = 4\nwidth_m = 0.01")
    with pytest.raises(ConfigError, match=r"\[arm.outlines\] #1: link = 4 must be an integer in \[1, 3\]"):
        load_scenario(arm)


@pytest.mark.parametrize("text, message", [
    ('[study]\nrtol = "small"\n[parameters]\nk3 = [1e-3]\n', r"s\.toml \[study\]: rtol = 'small' must be a number"),
    ('[parameters]\nk3 = {start = 1e-3, stop = 2e-3}\n', r"s\.toml \[parameters\]: k3: missing key 'num'"),
    ('[parameters]\nk3 = [1e-3, "soft"]\n', r"k3 = \[0\.001, 'soft'\] must hold finite numbers"),
    ('[parameters]\nstifness = [1e-3]\n', r"parameter 'stifness' is not one of"),
    ('[parameters]\n', r"s\.toml: parameters = \{\} needs at least 1 values"),
    ('[study]\n[parameters]\ndamping_model = ["exact", "taylor"]\n',
     r"damping_model = \['exact', 'taylor'\] must be names"),
])
def test_study_file_errors(tmp_path, text, message):
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_study(path)


def test_grid_values_of_every_kind():
    assert grid_values("tf", {"start": 0.4, "stop": 0.8, "num": 3}) == (0.4, 0.6000000000000001, 0.8)
    assert grid_values("damping_model", ["exact", "paper"]) == ("exact", "paper")
    assert grid_values("q_end", [[1, 2, 3]]) == ((1.0, 2.0, 3.0),)
    doc = validated(StudyFile, {"parameters": {"k3": [1, 2]}}, where="s.toml")
    assert doc.parameters == {"k3": (1.0, 2.0)} and doc.study.scenario == "paper"


def test_bench_files_raise_measurement_errors(synthetic_run, tmp_path):
    run = tmp_path / "r"
    shutil.copytree(synthetic_run, run)
    (run / "run.toml").write_text((run / "run.toml").read_text().replace("[timing]", "[timing]\nalign = 3\n", 1)
                                  .replace('align = "xcorr"\n', ""))
    from flatarm.bench import load_run

    with pytest.raises(MeasurementError, match=r"run\.toml \[timing\]: align = 3 must be one of 'xcorr' or 'trigger'"):
        load_run(run)
    shutil.copy(synthetic_run / "run.toml", run / "run.toml")
    (run / "calibration.toml").write_text("[camera]\nmm_per_px = 0.3\nhomography = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n")
    with pytest.raises(MeasurementError, match=r"\[camera\]: give exactly one of mm_per_px, homography"):
        load_run(run)


# ---------------------------------------------------------------------------
# issue 19: a misspelt key is named first, with the key it was meant to be (not "missing key" for the right one)

TABLE1_TOML = preset_path("paper-table1").read_text()


@pytest.mark.parametrize("text, old, new, table, typo, meant", [
    (PAPER_TOML, "stiffness_nm_per_rad =", "stifness_nm_per_rad =", "spring", "stifness_nm_per_rad",
     "stiffness_nm_per_rad"),  # a required key: it was reported as missing
    (PAPER_TOML, "tf_s = 0.6", "tf = 0.6", "motion", "tf", "tf_s"),
    (PAPER_TOML, "lengths_m =", "lenghts_m =", "arm", "lenghts_m", "lengths_m"),
    (PAPER_TOML, "damping_ratio =", "damping_ration =", "spring", "damping_ration", "damping_ratio"),  # optional
    (PAPER_TOML, 'damping_model = "exact"', 'damping_model = "exact"\nrobustness = {oder = 1}', "motion.robustness",
     "oder", "order"),
    (PAPER_TOML, "n_passive = 1", "n_passive = 1\n[limits]\ntorque_n = 0.5", "limits", "torque_n", "torque_nm"),
    (PAPER_TOML, "n_passive = 1", "n_passive = 1\n[environment]\nplan = 'vertical'", "environment", "plan", "plane"),
    (TABLE1_TOML, "inertia_cog_kg_m2 = 4.5e-5", "inertia_cog_kg_m = 4.5e-5", "arm.links #1", "inertia_cog_kg_m",
     "inertia_cog_kg_m2"),
])
def test_a_misspelt_scenario_key_is_named_with_the_closest_key(tmp_path, text, old, new, table, typo, meant):
    assert old in text
    path = tmp_path / "arm.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path} [{table}]: unknown key {typo!r} (did you mean {meant!r}?)"


@pytest.mark.parametrize("model, data, where, table, typo, meant", [
    (StudyFile, {"study": {"chunksize": 4}, "parameters": {"tf": [0.5]}}, "s.toml", "study", "chunksize", "chunk_size"),
    (RunFile, {"markers": {"positions_link": [[0, 0], [1, 0], [0, 1]]}}, "run.toml", "markers", "positions_link",
     "positions_link_m"),
    (CalibrationFile, {"camera": {"mm_per_pix": 0.3}}, "calibration.toml", "camera", "mm_per_pix", "mm_per_px"),
    (UncertaintyFile, {"uncertainty": {"stiffnes_rel": 0.1}}, "u.toml", "uncertainty", "stiffnes_rel", "stiffness_rel"),
])
def test_a_misspelt_key_of_any_file_is_named_with_the_closest_key(model, data, where, table, typo, meant):
    error = MeasurementError if model in (RunFile, CalibrationFile) else ConfigError
    with pytest.raises(error) as info:
        validated(model, data, where=where, error=error)
    assert str(info.value) == f"{where} [{table}]: unknown key {typo!r} (did you mean {meant!r}?)"


def test_a_misspelt_grid_key_and_an_unknown_key_with_nothing_close(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[parameters]\ntf = {start = 0.4, stop = 0.8, nmu = 3}\n")
    with pytest.raises(ConfigError, match=r"\[parameters\]: tf: unknown key 'nmu' \(did you mean 'num'\?\)$"):
        load_study(path)
    with pytest.raises(ConfigError, match=r"\[spring\]: unknown key 'colour'; allowed keys: coulomb_friction_nm, "):
        load_scenario(scenario_with(tmp_path, "damping_ratio = 0.03", "damping_ratio = 0.03\ncolour = 'red'"))


# ---------------------------------------------------------------------------
# [limits] motors: DC motor lines, one table of exactly three keys per motor

MOTOR = "{stall_torque_nm = 0.02, no_load_speed_rad_s = 600.0, gear_ratio = 25.0}"


@pytest.mark.parametrize("motors, message", [
    (f"[{MOTOR}]", r"arm\.toml \[limits\]: motors has 1 motor line\(s\), needs 2 \(one per motor, in joint order\)"),
    (f"[{MOTOR}, {MOTOR}, {MOTOR}]", r"arm\.toml \[limits\]: motors has 3 motor line\(s\), needs 2"),
    (f"[{MOTOR}, {MOTOR.replace('0.02', '-0.02')}]",
     r"arm\.toml \[limits\.motors #2\]: stall_torque_nm = -0\.02 must be > 0"),
    (f"[{MOTOR.replace('gear_ratio', 'gear_ration')}, {MOTOR}]",
     r"arm\.toml \[limits\.motors #1\]: unknown key 'gear_ration' \(did you mean 'gear_ratio'\?\)"),
    (f"[{MOTOR.replace('}', ', current_a = 1.0}')}, {MOTOR}]",
     r"\[limits\.motors #1\]: unknown key 'current_a'; allowed keys: gear_ratio, no_load_speed_rad_s, stall_torque_nm"),
    (f"[{MOTOR.replace('600.0', 'inf')}, {MOTOR}]",
     r"\[limits\.motors #1\]: no_load_speed_rad_s = inf must be a finite number"),
    (f"[{MOTOR.replace('600.0', 'nan')}, {MOTOR}]",
     r"\[limits\.motors #1\]: no_load_speed_rad_s = nan must be a finite"),
    (f"[{MOTOR.replace(', gear_ratio = 25.0', '')}, {MOTOR}]", r"\[limits\.motors #1\]: missing key 'gear_ratio'"),
    ("[]", r"\[limits\]: motors = \[\] needs at least 1 values"),
    (MOTOR, r"\[limits\]: motors = \{.*\} must be a list"),
])
def test_bad_motor_lines_give_one_line_and_exit_2(tmp_path, capsys, motors, message):
    from flatarm.cli import main

    path = scenario_with(tmp_path, 'damping_model = "exact"', f'damping_model = "exact"\n\n[limits]\nmotors = {motors}')
    with pytest.raises(ConfigError, match=message):
        load_scenario(path)
    assert main(["simulate", "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "motors" in err


def test_motor_lines_round_trip_through_a_scenario_file(tmp_path):
    from flatarm.files.scenario_file import scenario_to_toml

    path = scenario_with(tmp_path, 'damping_model = "exact"',
                         f'damping_model = "exact"\n\n[limits]\ntorque_nm = 0.4\nmotors = [{MOTOR}, '
                         '{stall_torque_nm = 0.005, no_load_speed_rad_s = 800.0, gear_ratio = 30.0}]')
    scenario = load_scenario(path)
    assert [m.load_stall_torque_nm for m in scenario.limits.motors] == pytest.approx([0.5, 0.15], rel=1e-15)
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(scenario))
    assert load_scenario(again).limits == scenario.limits
