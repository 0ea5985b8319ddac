"""The scenario record: a plain frozen record in the model layer, planned by flatarm.plan, its values defined once."""

import ast
import importlib
import math
import pathlib
import sys

import numpy as np
import pytest

import flatarm
from flatarm import FlatarmError, plan
from flatarm.model.scenario import DRIVES, REFERENCES, RobustBand, Scenario, Via

#: Two plans of the same scenario are the same polynomials: equal to the last bit.
SAME_PLAN_ATOL = 0.0
#: eq. (24) solved for the stiffness and back to the natural period: a few roundings.
PERIOD_RTOL = 1e-12

SCENARIO_MODULE = pathlib.Path(flatarm.__file__).parent / "model" / "scenario.py"


def test_the_record_imports_nothing_above_the_model_layer():
    """Issue 20: the scenario imported geometry and the planners; the record now imports base and model only."""
    tree = ast.parse(SCENARIO_MODULE.read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.level}
    assert imported == {"base.errors", "arm", "control_settings", "limits", "parameters"}  # control_settings: [control]


def test_scenario_plan_warns_and_equals_plan_of_the_scenario(paper):
    """Scenario.plan() stays for one release, with a DeprecationWarning, and plans what flatarm.plan plans."""
    for scenario in (paper, paper.with_robustness(order=1), paper.with_robustness(band=RobustBand(-0.1, 0.1))):
        with pytest.warns(DeprecationWarning, match=r"Scenario\.plan\(\) is deprecated: use flatarm\.plan\(scenario\)"):
            old = scenario.plan()
        assert old == plan(scenario)
        t = np.linspace(0.0, scenario.tf, 201)
        np.testing.assert_allclose(old.torque(t), plan(scenario).torque(t), rtol=0, atol=SAME_PLAN_ATOL)
    assert flatarm.plan is flatarm.planning.plan and "plan" in flatarm.__all__


def test_plan_chooses_the_planner_the_scenario_asks_for(paper):
    from flatarm.planning.plans import plan_motion
    from flatarm.planning.robust import band_robust_plan, robust_plan

    assert plan(paper) == plan_motion(paper.arm, paper.q_start, paper.q_end, paper.tf)
    assert plan(paper.with_robustness(order=2, drive="torque")) == robust_plan(paper, 2, drive="torque")
    band = RobustBand(-0.1, 0.1)
    assert plan(paper.with_robustness(band=band)) == band_robust_plan(paper, band)[0]


def test_each_choice_is_defined_once():
    """Issue 20: DRIVES was defined three times, in two orders; DAMPING_MODELS twice; the schema spelt both again."""
    from typing import get_args

    from flatarm.analysis import sensitivity
    from flatarm.dynamics import gravity
    from flatarm.files import schema
    from flatarm.model.parameters import DAMPING_MODELS, QUANTITIES
    from flatarm.planning import plans, robust

    assert DRIVES == ("servo", "torque") and REFERENCES == ("rigid", "step")
    assert robust.DRIVES is DRIVES and gravity.DRIVES is DRIVES and sensitivity.DRIVES is DRIVES
    assert robust.REFERENCES is REFERENCES and robust.RobustBand is RobustBand
    assert QUANTITIES["damping_model"].choices is DAMPING_MODELS and plans.DAMPING_MODELS is DAMPING_MODELS
    assert get_args(schema.RobustnessTable.model_fields["drive"].annotation) == DRIVES
    assert get_args(schema.RobustnessTable.model_fields["reference"].annotation) == REFERENCES
    assert get_args(schema.MotionTable.model_fields["damping_model"].annotation) == DAMPING_MODELS


def test_the_old_homes_of_the_record_and_its_values_still_serve_them(monkeypatch):
    from flatarm.files import scenario_file
    from flatarm.planning import via

    assert via.Via is Via and scenario_file.Scenario is Scenario and flatarm.Scenario is Scenario
    monkeypatch.delitem(sys.modules, "flatarm.scenario", raising=False)  # as if first imported here
    with pytest.warns(DeprecationWarning, match="flatarm.scenario moved to flatarm.files.scenario_file"):
        assert importlib.import_module("flatarm.scenario").Scenario is Scenario


def test_with_changes_sets_the_spring_by_eq_23_and_24(paper):
    s = paper.with_changes(natural_period=0.8, tf=0.5)
    assert s.arm.natural_period == pytest.approx(0.8, rel=PERIOD_RTOL) and s.tf == 0.5
    assert s.arm.damping_ratios[0] == pytest.approx(paper.damping_ratio, rel=PERIOD_RTOL)  # eq. (23) keeps zeta
    c = paper.with_changes(damping=2e-5)
    assert c.arm.damping == (2e-5,) and c.damping_ratio is None  # a coefficient: the ratio is no longer kept
    assert c.with_changes(stiffness=4e-3).arm.damping == (2e-5,)
    assert paper.with_changes() == paper


@pytest.mark.parametrize("changes, message", [
    ({"natural_period": 0.8, "period": 0.8}, "give natural_period or period"),
    ({"damping": 1e-5, "damping_ratio": 0.1}, "give damping_ratio .* or damping .*not both"),
    ({"stiffness": 1e-3, "natural_period": 0.8}, "give stiffness or natural_period, not both"),
    ({"tf": -1.0}, r"tf = -1.0 must be finite and > 0 s"),
    ({"damping_model": "taylor"}, r"damping_model = 'taylor' must be one of \('exact', 'paper'\)"),
])
def test_with_changes_refuses_in_one_line(paper, changes, message):
    with pytest.raises(FlatarmError, match=message):
        paper.with_changes(**changes)


def test_with_robustness_and_its_label(paper):
    assert paper.plan_label == "flat plan"
    assert paper.with_robustness(order=2).plan_label == "robust flat plan, order 2"
    torque = paper.with_robustness(band=RobustBand(-0.2, 0.25), drive="torque")
    assert torque.plan_label == "band-robust flat plan, -20% to +25% (torque drive)"
    assert torque.with_robustness().robust_band is None and torque.with_robustness().robust_drive == "torque"
    refused = ((4, None, None, "order = 4 must be 0-3"), (1, RobustBand(), None, "0 with a band"),
               (True, None, None, "order = True"),
               (0, None, "position", r"drive = 'position' must be one of \('servo', 'torque'\)"))
    for order, band, drive, message in refused:
        with pytest.raises(FlatarmError, match=message):
            paper.with_robustness(order, band, drive)


def test_torque_spec_is_the_joint_torques_by_name(paper):
    from dataclasses import replace

    torques = (("coulomb_friction", (("torque_nm", 1e-4),)), ("hard_stops", (("stops_rad", 1.0),)))
    s = replace(paper, joint_torques=torques)
    assert s.torque_spec == {"coulomb_friction": {"torque_nm": 1e-4}, "hard_stops": {"stops_rad": 1.0}}
    assert hash(s) != hash(paper)  # hashable, and the torques count


def test_the_file_a_scenario_names_is_the_one_it_is_exactly_as_read_from(paper, tmp_path):
    from dataclasses import replace

    from flatarm.files.scenario_file import preset_path

    assert paper.source_file == str(preset_path("paper"))
    assert replace(paper, tf=0.7).source_file == "" and paper.with_changes(tf=0.7).source_file == ""
    built = Scenario("s", "", paper.arm, paper.q_start, paper.q_end, 0.6)
    assert built.source_file == "" and built.as_read_from("x.toml").source_file == "x.toml"


@pytest.mark.parametrize("kwargs, message", [
    ({}, "give exactly one of q and tip"),
    ({"q": (1.0,), "tip": (0.1, 0.1)}, "give exactly one of q and tip"),
    ({"q": (1.0, math.nan)}, r"q = \[1.0, nan\] must be finite"),
])
def test_a_via_point_is_checked_when_made(kwargs, message):
    with pytest.raises(FlatarmError, match=message):
        Via(0.3, **kwargs)
    with pytest.raises(FlatarmError, match="t = 'a' must be a finite time"):
        Via("a", q=(1.0,))
    assert Via(0.3, q=np.array([1, 2])).q == (1.0, 2.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"low": 0.1}, r"band = \[0.1, 0.3\] must be stiffness errors"),
    ({"torque_factor": 0.0}, "torque_factor = 0.0 must be a positive number"),
    ({"reference": "none"}, r"reference = 'none' must be one of \('rigid', 'step'\)"),
])
def test_a_band_is_checked_when_made(kwargs, message):
    with pytest.raises(FlatarmError, match=message):
        RobustBand(**kwargs)



def test_the_controllers_settings_compare_hash_and_print_by_value():
    """Issue 21: the record holds ControlSettings ([control]); equal settings make equal scenarios, and the repr (what
    a study's fingerprint reads) carries every weight exactly, where numpy's repr of the matrix rounds to 8 digits."""
    from flatarm.model.control_settings import ControlSettings

    a = ControlSettings(weights=([1.0] * 6, [50.0, 50.0]))
    b = ControlSettings(weights=(np.eye(6), np.diag([50.0, 50.0])))
    assert a == b and hash(a) == hash(b) and a != ControlSettings()
    nudged = ControlSettings(weights=([1.0 + 1e-12] * 6, [50.0, 50.0]))
    assert nudged != a and repr(nudged) != repr(a) and "1.000000000001" in repr(nudged)
