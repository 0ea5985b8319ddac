"""Scenario TOML files: presets, validation, Cartesian targets."""

import math

import pytest

from flatarm import ConfigError, ReachError, load_preset, load_scenario
from flatarm.scenario import preset_path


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
    from flatarm.kinematics import tip_and_back_end
    import numpy as np

    tip, _ = tip_and_back_end(s.arm, np.array([s.q_start]))
    assert tip[0] == pytest.approx([0.2, -0.1], abs=1e-12)
    far = text.replace("start_tip_m = [0.2, -0.1]", "start_tip_m = [0.5, 0.0]")
    with pytest.raises(ConfigError, match="reachable distances"):
        load_scenario(_write(tmp_path, far))
    assert issubclass(ConfigError, ValueError) and not issubclass(ReachError, ConfigError)


def test_not_toml(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "[arm\n"))
