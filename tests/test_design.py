"""Design search in the shipped work cell: the default motion strikes the post, the design passes it (checked
independently on the simulated motion), and infeasible requests are answered in one line."""

import json
from dataclasses import replace

import numpy as np
import pytest
import shapely

from flatarm import evaluate, load_preset, load_scenario
from flatarm.cli import main
from flatarm.design import InfeasibleDesign, design_search
from flatarm.dynamics import ClosedFormMotion
from flatarm.geometry.obstacles import Obstacle
from flatarm.kinematics import link_outlines
from flatarm.limits import Limits


@pytest.fixture(scope="module")
def cell():
    return load_preset("paper-cell")


@pytest.fixture(scope="module")
def found(cell):
    return design_search(cell, workers=1)


def independent_clearance(scenario, samples=20001):
    """Distance of the links to the obstacles on a dense grid of the simulated motion (GEOS, no bisection)."""
    q = ClosedFormMotion(scenario.plan()).q(np.linspace(0.0, scenario.tf, samples))
    outlines = link_outlines(scenario.arm, q)
    return min(float(np.min(shapely.distance(shapely.linestrings(o), ob.geometry)))
               for o in outlines for ob in scenario.obstacles)


def test_the_swept_path_depends_on_tf_over_T_only_and_torques_scale_as_tf_squared(cell):
    a = evaluate(cell.with_changes(natural_period=0.8, tf=0.6), area=False).summary()
    b = evaluate(cell.with_changes(natural_period=1.6, tf=1.2), area=False).summary()
    assert b["min_clearance_m"] == pytest.approx(a["min_clearance_m"], abs=1e-9)
    assert b["max_abs_passive_rad"] == pytest.approx(a["max_abs_passive_rad"], rel=1e-9)
    assert np.asarray(b["peak_torque_nm"]) == pytest.approx(np.asarray(a["peak_torque_nm"]) / 4, rel=1e-9)


def test_default_motion_strikes_the_post(cell):
    s = evaluate(cell, area=False).summary()
    assert s["collision"] and s["min_clearance_m"] == 0.0 and not s["limits_ok"] and s["limiting"] == "clearance_m"


def test_design_passes_the_post_within_the_limits(cell, found):
    design = found.scenario
    assert found.summary["feasible"] and design.tf <= cell.tf
    assert independent_clearance(design) >= cell.limits.clearance_m - 1e-6
    assert found.summary["min_clearance_m"] == pytest.approx(independent_clearance(design), abs=1e-5)
    t = np.linspace(0.0, design.tf, 200001)
    assert np.all(np.abs(design.plan().torque(t)).max(axis=0) <= np.asarray(cell.limits.torque_nm) + 1e-9)
    assert found.summary["stiffness_nm_per_rad"] != cell.arm.stiffness[0]


def test_design_file_reproduces_the_design(found, tmp_path, capsys):
    from flatarm.outputs import write_design_outputs

    files = write_design_outputs(found, evaluate(load_preset("paper-cell"), equivalent=False), tmp_path)
    assert {p.name for p in files} >= {"design.toml", "design.json", "design.png", "front.csv", "front.png"}
    assert main(["simulate", "--config", str(tmp_path / "design.toml"), "--json", "--no-area"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not out["collision"] and out["limits_ok"]
    assert out["min_clearance_m"] == pytest.approx(found.summary["min_clearance_m"], abs=1e-9)
    assert load_scenario(tmp_path / "design.toml").tf == found.scenario.tf


@pytest.fixture(scope="module")
def fastest(cell):
    return design_search(cell, objective="tf", workers=1)


def test_shortest_time_design_uses_the_torque(cell, fastest):
    d = fastest
    usage = np.max(np.asarray(d.summary["peak_torque_nm"]) / np.asarray(cell.limits.torque_nm))
    assert usage == pytest.approx(1.0, rel=1e-6) and d.scenario.tf < cell.tf


def test_speeds_scale_as_one_over_tf_and_a_speed_limit_sets_the_shortest_time(cell, fastest):
    a = evaluate(cell.with_changes(natural_period=0.8, tf=0.6), area=False).summary()
    b = evaluate(cell.with_changes(natural_period=1.6, tf=1.2), area=False).summary()
    assert np.asarray(b["peak_speed_rad_s"]) == pytest.approx(np.asarray(a["peak_speed_rad_s"]) / 2, rel=1e-9)
    # a speed limit the torque-limited design breaks by 2 %: the shortest design is slower, within every limit, and
    # at one of them (speeds scale as 1 / tf, torques as 1 / tf^2, so the shortest tf meets one exactly)
    limit = float(np.max(fastest.summary["peak_speed_rad_s"][:2])) / 1.02
    slow = replace(cell, limits=replace(cell.limits, speed_rad_s=(limit, limit, 1e3)))
    d = design_search(slow, objective="tf", workers=1)
    speed = np.asarray(d.summary["peak_speed_rad_s"])
    t = np.linspace(0.0, d.scenario.tf, 200001)  # the verified design, checked on a dense grid of its plan
    dense = np.abs(d.scenario.plan().q(t, 1)).max(axis=0)
    usage = max(np.max(speed[:2]) / limit, np.max(np.asarray(d.summary["peak_torque_nm"]) / cell.limits.torque_nm))
    assert dense == pytest.approx(speed, rel=1e-8) and np.max(speed[:2]) <= limit * (1 + 1e-6)
    assert d.summary["limits_ok"] and d.scenario.tf > fastest.scenario.tf and usage == pytest.approx(1.0, rel=1e-6)


def test_nothing_feasible_names_the_closest_miss(cell):
    far = replace(cell, limits=replace(cell.limits, clearance_m=0.05))
    with pytest.raises(InfeasibleDesign, match=r"closest miss is r = .* blocked by clearance_m"):
        design_search(far, workers=1, points=12)


def test_obstacle_on_the_start_pose_is_refused(cell):
    on_start = Obstacle(((0.10, -0.02), (0.14, -0.02), (0.14, 0.02), (0.10, 0.02)), "on the base link")
    with pytest.raises(InfeasibleDesign, match="'on the base link' is 0 mm from the start pose"):
        design_search(replace(cell, obstacles=(on_start,)), workers=1)


@pytest.mark.parametrize("argv, message", [
    (["--preset", "paper"], "flatarm design needs obstacles"),
    (["--preset", "paper-cell", "--free", "k3,via"], "--free via needs --via-count N"),
    (["--preset", "paper-cell", "--free", "tf"], "the search always frees the spring"),
    (["--preset", "paper-cell", "--free", "k3,mass"], "must name some of k3"),
    (["--preset", "paper-cell", "--tf-range", "0.5"], "--tf-range = '0.5' must be LOW:HIGH (s)"),
    (["--preset", "paper-cell", "--tf-range", "0.6:0.3"], "must be 0 < low <= high"),
])
def test_bad_design_input(capsys, argv, message):
    assert main(["design", *argv, "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_limits_need_a_torque_limit_for_the_shortest_time(cell):
    with pytest.raises(Exception, match="objective 'tf' needs torque or speed limits"):
        design_search(replace(cell, limits=Limits(clearance_m=0.005)), objective="tf", workers=1)


def test_a_via_point_searched_too_improves_the_design(cell, found, tmp_path, capsys):
    assert main(["design", "--preset", "paper-cell", "--free", "k3,tf,via", "--via-count", "1", "--workers", "1",
                 "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["via"]) == 1 and 0 < out["via"][0]["t_s"] < out["tf_s"]
    assert out["torque_cost"] <= found.summary["torque_cost"]  # the search starts from the design without vias
    design = load_scenario(tmp_path / "design.toml")
    assert len(design.via) == 1 and independent_clearance(design) >= cell.limits.clearance_m - 1e-6
    summary = evaluate(design, area=False).summary()
    assert summary["via_error_rad"] < 1e-9 and summary["limits_ok"]
