"""The scenario files ``min-time`` and ``experiment identify`` write, and ``min-time``'s folder."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

import flatarm
from flatarm.files.design_file import MIN_TIME_FILES, write_identified_scenario, write_min_time_files
from flatarm.files.scenario_file import load_scenario

#: A scenario file's numbers are exact (TOML floats round-trip).
EXACT = 0.0


@pytest.fixture
def shorter(paper):
    """A min-time result as the writer reads it: a shorter motion with a stiffer spring."""
    design = paper.with_changes(tf=0.5, stiffness=3.1e-3)
    return SimpleNamespace(tf=0.5, stiffness=(3.1e-3,), plan=flatarm.plan(design))


def test_min_time_folder_holds_drive_design_and_summary(paper, shorter, tmp_path):
    summary = {"tf_s": 0.5, "degree": 0}
    out = write_min_time_files(tmp_path / "mt", paper, shorter, summary)
    assert summary == {"tf_s": 0.5, "degree": 0}  # the caller's summary is not changed
    assert out == {**summary, "drive_file": str(tmp_path / "mt" / "drive.csv"),
                   "design_file": str(tmp_path / "mt" / "design.toml")}
    assert json.loads((tmp_path / "mt" / MIN_TIME_FILES["summary"]).read_text()) == out
    design = load_scenario(tmp_path / "mt" / "design.toml")
    assert design.tf == 0.5 and design.arm.stiffness == (3.1e-3,)
    assert design == paper.with_changes(tf=0.5, stiffness=3.1e-3)
    drive = np.loadtxt(tmp_path / "mt" / "drive.csv", delimiter=",", comments="#", skiprows=7)
    assert drive[-1, 0] == pytest.approx(0.5, abs=1e-12)  # the shorter motion's profile, not the scenario's 0.6 s


def test_a_plan_with_extra_terms_gets_no_scenario_file(paper, shorter, tmp_path):
    out = write_min_time_files(tmp_path, paper, shorter, {"degree": 2}, extra_terms=2)
    assert "design_file" not in out and not (tmp_path / "design.toml").exists()
    assert (tmp_path / "drive.csv").exists()


@pytest.mark.parametrize("inertia", [None, 9.5e-5])
def test_the_identified_scenario_carries_the_fit(prototype, tmp_path, inertia):
    fit = SimpleNamespace(stiffness_nm_per_rad=2.9e-3, damping_nm_s_per_rad=4e-6, inertia_kg_m2=inertia)
    path = write_identified_scenario(tmp_path / "id.toml", prototype, fit, "runs/r1")
    identified = load_scenario(path)
    assert identified.arm.stiffness == (2.9e-3,) and abs(identified.arm.damping[0] - 4e-6) <= EXACT
    if inertia is not None:
        assert identified.arm.link_inertias[-1] == pytest.approx(inertia, rel=1e-12)
    else:
        assert identified.arm.inertias == pytest.approx(prototype.arm.inertias, rel=1e-12)
    assert identified.name == "prototype-identified" and "identified from runs/r1" in identified.description
    assert identified.q_end == prototype.q_end and identified.tf == prototype.tf
