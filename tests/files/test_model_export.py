"""The model writers' registry: each format by name, one line for what is not there."""

import pytest

from flatarm import load_preset
from flatarm.errors import FlatarmError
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
    assert model.opt.timestep == default_timestep(scenario.arm, scenario.plan())
    assert "scenario paper;" in (tmp_path / "arm.xml").read_text().splitlines()[0]


@pytest.mark.parametrize("fmt, match", [("urdf", "URDF writer is not built yet"), ("sdf", "SDF writer is not built"),
                                        ("step", r"format = 'step' must be one of \('mjcf', 'urdf', 'sdf'\)")])
def test_unknown_or_missing_formats_are_named(tmp_path, fmt, match):
    with pytest.raises(FlatarmError, match=match):
        write_model(tmp_path / "arm", fmt, load_preset("paper").arm)
    assert not list(tmp_path.iterdir())
