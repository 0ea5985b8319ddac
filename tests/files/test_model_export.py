"""The model writers' registry: each format by name, one line for what is not there."""

import pytest

from flatarm import load_preset, plan
from flatarm.base.errors import FlatarmError
from flatarm.files.model_export import MODEL_FORMATS, WRITERS, write_model, write_scenario_model


def test_formats_and_writers():
    assert MODEL_FORMATS == ("mjcf", "urdf", "sdf") and set(WRITERS) <= set(MODEL_FORMATS)


def test_mjcf_is_written_through_the_registry(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    path = write_model(tmp_path / "arm.xml", "mjcf", load_preset("prototype").arm, provenance="prototype")
    assert mujoco.MjModel.from_xml_path(str(path)).njnt == 2


def test_a_scenario_file_gets_the_timestep_its_plan_needs(tmp_path):
    from flatarm.files.mjcf import default_timestep

    mujoco = pytest.importorskip("mujoco")
    scenario = load_preset("paper")
    model = mujoco.MjModel.from_xml_path(str(write_scenario_model(tmp_path / "arm.xml", "mjcf", scenario)))
    assert model.opt.timestep == default_timestep(scenario.arm, plan(scenario))
    assert "scenario paper;" in (tmp_path / "arm.xml").read_text().splitlines()[0]


@pytest.mark.parametrize("fmt, suffix", [("mjcf", ".xml"), ("urdf", ".urdf"), ("sdf", ".sdf")])
def test_every_format_reads_back_into_the_scenarios_arm(tmp_path, fmt, suffix):
    from flatarm.files.model_import import read_model_file

    scenario = load_preset("paper")
    path = write_scenario_model(tmp_path / f"arm{suffix}", fmt, scenario)
    arm = read_model_file(path).arm  # flatarm's own files name their passive joints
    assert arm == scenario.arm  # inertias, springs, dampers, lengths and outlines, every float


def test_an_unknown_format_is_named(tmp_path):
    with pytest.raises(FlatarmError, match=r"format = 'step' must be one of \('mjcf', 'urdf', 'sdf'\)"):
        write_model(tmp_path / "arm", "step", load_preset("paper").arm)
    assert not list(tmp_path.iterdir())
