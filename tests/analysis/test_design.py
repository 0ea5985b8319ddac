"""Design search in the shipped work cell: the default motion strikes the post, the design passes it (checked
independently on the simulated motion), and infeasible requests are answered in one line."""

import json
from dataclasses import replace

import numpy as np
import pytest
import shapely

import flatarm
from flatarm import evaluate, load_preset, load_scenario
from flatarm.analysis.design import InfeasibleDesign, design_search
from flatarm.base.errors import FlatarmError
from flatarm.cli import main
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.geometry.obstacles import Obstacle
from flatarm.model.kinematics import link_outlines
from flatarm.model.limits import Limits

from .test_min_time import dense_max as min_time_dense_max


@pytest.fixture(scope="module")
def cell():
    return load_preset("paper-cell")


@pytest.fixture(scope="module")
def found(cell):
    return design_search(cell, workers=1)


def independent_clearance(scenario, samples=20001):
    """Distance of the links to the obstacles on a dense grid of the simulated motion (GEOS, no bisection)."""
    q = ClosedFormMotion(flatarm.plan(scenario)).q(np.linspace(0.0, scenario.tf, samples))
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
    assert np.all(dense_max(flatarm.plan(design).torque, design.tf) <= np.asarray(cell.limits.torque_nm) + 1e-9)
    assert found.summary["stiffness_nm_per_rad"] != cell.arm.stiffness[0]


def test_design_file_reproduces_the_design(found, tmp_path, capsys):
    from flatarm.analysis.frames import design_view
    from flatarm.drawing.outputs import write_design_outputs

    files = write_design_outputs(design_view(found, evaluate(load_preset("paper-cell"), equivalent=False)), tmp_path)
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
    plan = flatarm.plan(d.scenario)  # the verified design's own, densely sampled
    dense = dense_max(lambda t: plan.q(t, 1), d.scenario.tf)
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
    (["--preset", "paper-cell", "--free", "k3,mass"], "must name some of stiffness (the spring; k3 is its earlier"),
    (["--preset", "paper-cell", "--free", "tf"], "frees the spring (stiffness); add it"),
    (["--preset", "paper-cell", "--free", "stiffness,via"], "--free via needs --via-count N"),
    (["--preset", "paper-cell", "--tf-range", "0.5"], "--tf-range = '0.5' must be LOW:HIGH (s)"),
    (["--preset", "paper-cell", "--tf-range", "0.6:0.3"], "must be 0 < low <= high"),
    # --free is authoritative: an option the search would ignore is refused
    (["--preset", "paper-cell", "--via-count", "2"], "--via-count = 2 needs via in --free"),
    (["--preset", "paper-cell", "--stiffness", "1e-3"], "--stiffness = 0.001: flatarm design chooses the spring"),
    (["--preset", "paper-cell", "--natural-period", "0.7"], "--natural-period = 0.7: flatarm design chooses"),
    (["--preset", "paper-cell", "--free", "k3", "--tf-range", "0.3:0.5"], "--tf-range = '0.3:0.5' needs tf in --free"),
    (["--preset", "paper-cell", "--tf", "0.5", "--tf-range", "0.3:0.5"], "--tf = 0.5 with --tf-range = '0.3:0.5'"),
])
def test_bad_design_input(capsys, argv, message):
    assert main(["design", *argv, "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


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


# --- issue 19 -------------------------------------------------------------------------------------------------------

#: A short scan keeps each search below a few seconds; the refinement still lands on the feasible window.
SHORT_SCAN = 12
#: Dense samples of a plan: a sampled peak within ~1e-9 relative of the continuous one (polynomials of degree 11).
DENSE = 200001
#: The dense peaks sample a uniform grid of COARSE times, then FINE times across the two steps around every local
#: maximum of abs(f) on it within 1 % of its column's largest: near each peak as finely as DENSE uniform times
#: (2 (tf / 2000) / 200 = tf / 200000), at a fortieth of their evaluations, independently of flatarm's extrema.
#: A peak of these motions reads at most 1e-4 low on the coarse grid (checked), far inside the 1 %.
COARSE, FINE = 2001, 201
#: The design aims a hair (1e-9) inside each limit; a dense check of it may read up to this much over.
AT_LIMIT_RTOL = 1e-6
#: Simpson on the search's 2049 probe points across the kinks of |tau omega| (O(h^2) there; measured 3e-6).
ENERGY_RTOL = 1e-5


def dense_max(f, tf):
    """Largest abs(f(t)) (M,) over [0, tf] of ``f(t) -> (N, M)``, sampled as finely as DENSE times near every peak."""
    return min_time_dense_max(f, tf, COARSE, FINE)


def motor_torque(scenario, plan):
    """``torque(t) -> (N, n_motors)`` the motors apply along ``plan``: gravity's included if vertical."""
    from flatarm.dynamics.gravity import compensated_torque

    return compensated_torque(plan, scenario.arm.links, scenario.gravity_m_s2) if scenario.gravity_m_s2 \
        else plan.torque


def dense_peak_torque(scenario):
    """Largest |motor torque| (n_motors,) of the scenario's plan, densely sampled, gravity's included if vertical."""
    plan = flatarm.plan(scenario)
    return dense_max(motor_torque(scenario, plan), scenario.tf)


@pytest.fixture(scope="module")
def two_passive_cell(cell):
    """One motor, two passive joints (springs 2.6e-2 and 4e-2 N m/rad), a post at 45 degrees near the reach: the
    links must lag enough to clear it, and the motor may not exceed 1 N m."""
    import math

    from flatarm import Arm

    arm = Arm.from_inertias(cell.arm.inertias, [2.6e-2, 4e-2], damping_ratio=0.03, lengths=cell.arm.lengths,
                            back_lengths=[0.0, 0.01, 0.08], n_passive=2)
    post = Obstacle(((0.2354, 0.2354), (0.2454, 0.2354), (0.2454, 0.2454), (0.2354, 0.2454)), "post at 45 degrees")
    return replace(cell, arm=arm, q_start=(0.0, 0.0, 0.0), q_end=(math.pi, 0.0, 0.0), obstacles=(post,),
                   limits=Limits(torque_nm=(1.0,), clearance_m=0.005))


def test_two_passive_joints_scale_both_springs_and_the_design_passes_the_post(two_passive_cell):
    base = two_passive_cell
    d = design_search(base, workers=1, points=SHORT_SCAN)
    k = np.asarray(d.scenario.arm.stiffness)
    assert k[0] / k[1] == pytest.approx(2.6 / 4.0, rel=1e-12)  # one common scale: the springs' ratio kept
    assert d.scenario.tf / d.scenario.arm.natural_period == pytest.approx(d.summary["ratio_tf_over_period"], rel=1e-9)
    assert independent_clearance(d.scenario) >= base.limits.clearance_m - 1e-6
    assert dense_peak_torque(d.scenario)[0] <= 1.0 * (1 + AT_LIMIT_RTOL)
    assert d.summary["limits_ok"] and d.summary["stiffness_nm_per_rad"] == pytest.approx(k.tolist(), rel=1e-12)


def test_a_cell_no_ratio_of_which_can_be_planned_is_refused_in_one_line(two_passive_cell):
    with pytest.raises(InfeasibleDesign, match=r"no ratio r = tf / T in \[0.25, 3\] can be planned and evaluated "
                                               r"\(12 of 12 refused\), e.g. r = 0.25: robust plans are for one "
                                               r"passive"):
        design_search(two_passive_cell.with_robustness(1), workers=1, points=SHORT_SCAN)


@pytest.mark.parametrize("limits", [Limits(torque_nm=(0.7, 0.3)), Limits()], ids=["no clearance limit", "no limits"])
def test_without_a_clearance_limit_the_design_still_never_touches_the_post(cell, limits):
    d = design_search(replace(cell, limits=limits), workers=1, points=SHORT_SCAN)
    assert not d.summary.get("collision") and d.summary["min_clearance_m"] > 0
    assert independent_clearance(d.scenario) > 0  # dense GEOS distances on the simulated motion: no contact
    if limits.torque_nm is not None:
        assert np.all(dense_peak_torque(d.scenario) <= np.asarray(limits.torque_nm) * (1 + AT_LIMIT_RTOL))


def test_no_evaluation_is_spent_on_a_ratio_whose_plan_already_breaks_a_limit(cell, monkeypatch):
    """A robust plan at low tf / T swings the passive joint hundreds of radians (r = 0.25: 1070 rad, an evaluation of
    80 s); its torques at tf_max are far over the limit already, which no shorter motion can meet, and its swing is
    past a full turn: the search must not evaluate it (the spy refuses such evaluations at once and counts them)."""
    import importlib
    import math

    from flatarm.base.errors import FlatarmError

    full_turn = 2 * math.pi  # the swing a design admits without [limits] passive_range_rad (MAX_PASSIVE_SWING_RAD)

    # the package exports the function under this name
    evaluate_module = importlib.import_module("flatarm.analysis.evaluate")
    real, wound, seen = evaluate_module.evaluate, [], []

    def spy(scenario, **kwargs):
        plan = kwargs.get("plan") or flatarm.plan(scenario)
        swing = float(np.abs(plan.q(np.linspace(0.0, scenario.tf, 20001))[:, -1]).max())
        seen.append(swing)
        if swing > full_turn:
            wound.append((round(scenario.tf / scenario.arm.natural_period, 4), swing))
            raise FlatarmError("refused by the spy: the real evaluation takes seconds to minutes")
        return real(scenario, **kwargs)

    # where the search looks it up: the scan's study engine and the refinement (each imported the function itself,
    # so the module's own name alone is never called: this test could not fail while it patched only that)
    for module in (evaluate_module, importlib.import_module("flatarm.analysis.study"),
                   importlib.import_module("flatarm.analysis.design")):
        monkeypatch.setattr(module, "evaluate", spy)
    with pytest.raises(InfeasibleDesign, match="blocked by clearance_m"):  # order 1 strikes the post at every ratio
        design_search(cell.with_robustness(1), workers=1, points=6)
    assert seen and wound == []  # the spy saw the search's evaluations, and none of a wound spring


@pytest.fixture(scope="module")
def vertical_cell(cell):
    """Table 1's links with the counterbalances the mass conditions need, the paper-cell's move and post, in a
    vertical plane: gravity loads motor 1 by up to 0.44 N m (at the start and end poses) on top of its inertia's."""
    import tomllib

    from flatarm.files.scenario_file import preset_path
    from flatarm.model.arm import Arm, LinkMass, required_counterbalance_masses

    doc = tomllib.loads(preset_path("paper-table1").read_text())
    links = [LinkMass(x["mass_kg"], x["counterbalance_mass_kg"], x["inertia_cog_kg_m2"], x["length_m"],
                      x["cog_distance_m"], x["counterbalance_distance_m"]) for x in doc["arm"]["links"]]
    need = required_counterbalance_masses(links)
    links = [link if i == 0 else replace(link, counterbalance_mass=float(need[i])) for i, link in enumerate(links)]
    return replace(cell, arm=Arm.from_links(links, 2.6e-3, damping_ratio=0.03), gravity_m_s2=9.80665)


def test_gravity_torques_of_a_ratio_at_any_motion_time(vertical_cell):
    """At fixed tf / T the motors' torques at tf are (tf_ref / tf)^2 times the plan's at tf_ref plus gravity's along
    the same path: checked against the gravity-compensated torques of the plan made at tf itself."""
    from flatarm.analysis.design import MotorTorques, at_ratio
    from flatarm.dynamics.gravity import compensated_torque

    s, g = vertical_cell, vertical_cell.gravity_m_s2
    torques = MotorTorques(flatarm.plan(at_ratio(s, 1.1, 0.6)), s.arm.links, g)
    plan = flatarm.plan(at_ratio(s, 1.1, 0.45))
    t = np.linspace(0.0, 0.45, DENSE)
    tau = compensated_torque(plan, s.arm.links, g)(t)
    scale = (0.6 / 0.45) ** 2
    assert torques.peak(scale) == pytest.approx(np.abs(tau).max(axis=0), rel=1e-9)  # refined peak vs dense grid
    assert torques.cost(scale) == pytest.approx(np.trapezoid(tau ** 2, t, axis=0).sum(), rel=1e-8)
    power = np.abs(tau * plan.q(t, 1)[:, :2])  # |tau omega|: kinks where it changes sign, trapezoid error ~1e-9
    assert torques.energy(scale) == pytest.approx(np.trapezoid(power, t, axis=0), rel=ENERGY_RTOL)


def test_vertical_design_within_a_tight_motor_limit_is_refused_with_the_gravity_included_shortfall(vertical_cell):
    tight = replace(vertical_cell, limits=Limits(torque_nm=(0.6, 0.3), clearance_m=0.005))
    with pytest.raises(InfeasibleDesign, match=r"blocked by torque_nm") as err:
        design_search(tight, workers=1, points=SHORT_SCAN)
    import re

    from flatarm.analysis.design import at_ratio

    ratio, short = map(float, re.search(r"r = ([\d.]+) .*short by ([\d.]+) %", str(err.value)).groups())
    from flatarm.base.extrema import max_abs
    from flatarm.dynamics.gravity import compensated_torque

    def motor_one_peak(tf):  # the continuous peak of the plan made at tf, gravity-compensated
        plan = flatarm.plan(at_ratio(tight, ratio, tf))
        return max_abs(compensated_torque(plan, tight.arm.links, tight.gravity_m_s2), 0.0, tf)[0]

    # independently: at that ratio no motion time in [0.3, 0.6] s keeps motor 1 within 0.6 N m, gravity included,
    # and the least it needs is what the message says (a 4 significant digit ratio, a grid of 31 motion times)
    least = min(motor_one_peak(tf) for tf in np.linspace(0.3, 0.6, 31))
    assert least > 0.6 and least / 0.6 - 1 == pytest.approx(short / 100, rel=5e-3)


def test_shortest_vertical_design_puts_motor_one_at_its_limit_gravity_included(vertical_cell):
    limited = replace(vertical_cell, limits=Limits(torque_nm=(0.85, 0.3), clearance_m=0.005))
    d = design_search(limited, objective="tf", workers=1, points=SHORT_SCAN)
    peak = dense_peak_torque(d.scenario)  # compensated_torque of the design's own plan, on a dense grid
    assert peak[0] == pytest.approx(0.85, rel=AT_LIMIT_RTOL) and peak[1] <= 0.3
    assert d.summary["peak_torque_nm"] == pytest.approx(peak.tolist(), rel=1e-8) and d.summary["limits_ok"]
    from flatarm.dynamics.gravity import compensated_torque

    t = np.linspace(0.0, d.scenario.tf, DENSE)  # the summary's cost and energy are the motors' own, gravity's included
    tau = compensated_torque(flatarm.plan(d.scenario), limited.arm.links, limited.gravity_m_s2)(t)
    assert d.summary["torque_cost"] == pytest.approx(np.trapezoid(tau ** 2, t, axis=0).sum(), rel=1e-8)
    power = np.abs(tau * flatarm.plan(d.scenario).q(t, 1)[:, :2])
    assert d.summary["energy_j"] == pytest.approx(np.trapezoid(power, t, axis=0), rel=1e-7)
    plain = dense_max(flatarm.plan(d.scenario).torque, d.scenario.tf)
    assert plain[0] < 0.7 * 0.85  # without gravity's torque motor 1 would have room to spare: the 1/tf^2 scaling
    assert d.scenario.tf < limited.tf and independent_clearance(d.scenario) >= 0.005 - 1e-6


def test_a_vertical_arm_off_its_mass_conditions_is_refused(vertical_cell):
    """Off the mass conditions gravity swings the passive joint, the motion depends on tf and T apart and the
    search's reduction to tf / T does not hold: refused in one line, before any evaluation."""
    from flatarm.base.errors import FlatarmError
    from flatarm.model.arm import Arm

    links = list(vertical_cell.arm.links)
    links[1] = replace(links[1], counterbalance_mass=0.9 * links[1].counterbalance_mass)
    off = replace(vertical_cell, arm=Arm.from_links(links, 2.6e-3, damping_ratio=0.03, enforce_mass_conditions=False))
    with pytest.raises(FlatarmError,
                       match=r"needs a vertical arm that meets the flatness mass conditions; links \[2\]"):
        design_search(off, workers=1, points=4)


def test_the_energy_objective_scales_as_the_evaluated_energy(paper):
    """int |tau omega| dt scales as tf^-2 at a fixed tf / T (it was taken as tf^-3)."""
    from flatarm.analysis.design import Candidate
    from flatarm.analysis.design_scaling import objective_value
    from flatarm.analysis.evaluate import evaluate

    ratio = paper.tf / paper.arm.natural_period
    energy = lambda tf: float(np.sum(evaluate(paper.with_changes(tf=tf, natural_period=tf / ratio),
                                              area=False).summary()["energy_j"]))
    c = Candidate(ratio, np.inf, 1.0, (1.0, 1.0), 1.0, energy(paper.tf), np.nan, (1.0, 1.0), ())
    assert objective_value(c, 0.45, paper.tf, "energy", None) == pytest.approx(energy(0.45), rel=1e-9)


# ---------------------------------------------------------------------------
# issue 22: DC motor lines |tau| + s |omega| <= T in the design search, scaled with tf at fixed tf / T

from flatarm.model.limits import MotorLine  # noqa: E402

#: Motors for the paper-cell: T = 1.0 N m, W = 36 rad/s at joint 1; T = 0.3 N m, W = 50 rad/s at joint 2 (the
#: designs drive joint 2 at 28 to 29 rad/s: its line, not its stall, binds: the shortest design takes 0.5748 s,
#: 0.5064 s with the stalls alone as torque limits).
CELL_LINES = (MotorLine(0.04, 900.0, 25.0), MotorLine(0.01, 1500.0, 30.0))


def dense_line_usage(scenario, lines=CELL_LINES):
    """Dense (|tau| + s |omega|) / T of each motor (n_motors,) on the scenario's plan, gravity's torque included."""
    plan = flatarm.plan(scenario)
    tau = motor_torque(scenario, plan)
    s = np.array([m.slope_nm_s_per_rad for m in lines])
    T = np.array([m.load_stall_torque_nm for m in lines])
    return dense_max(lambda t: (np.abs(tau(t)) + s * np.abs(plan.q(t, 1)[:, :len(lines)])) / T, scenario.tf)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_motor_line_use_of_a_ratio_at_any_motion_time(cell, vertical_cell, plane):
    """At fixed tf / T the line's use at tf comes from the plan at tf_ref: torques (tf_ref / tf)^2 (plus gravity's),
    speeds tf_ref / tf; checked against the plan made at tf itself, densely sampled."""
    from flatarm.analysis.design import MotorLines, at_ratio

    s = cell if plane == "horizontal" else vertical_cell
    lines = MotorLines(flatarm.plan(at_ratio(s, 1.1, 0.6)), CELL_LINES, s.arm.links, s.gravity_m_s2)
    for tf in (0.45, 0.6, 0.8):
        dense = dense_line_usage(at_ratio(s, 1.1, tf), CELL_LINES).max()
        assert lines.usage((0.6 / tf) ** 2) == pytest.approx(dense, rel=1e-9)
    if plane == "horizontal":  # the shortest tf within the lines: the plan made there touches them
        shortest = lines.shortest(0.6)
        assert dense_line_usage(at_ratio(s, 1.1, shortest), CELL_LINES).max() == pytest.approx(1.0, rel=AT_LIMIT_RTOL)


def test_shortest_design_within_motor_lines_puts_a_motor_on_its_line(cell):
    lined = replace(cell, limits=Limits(motors=CELL_LINES, clearance_m=0.005))
    d = design_search(lined, objective="tf", workers=1)
    usage = dense_line_usage(d.scenario)
    assert usage.max() == pytest.approx(1.0, rel=AT_LIMIT_RTOL) and usage.max() <= 1 + 1e-9  # measured tf 0.57476 s
    assert d.summary["limits_ok"] and min(d.summary["motor_line_margin_nm"]) == pytest.approx(0.0, abs=1e-8)
    peak = dense_max(flatarm.plan(d.scenario).torque, d.scenario.tf)
    assert peak[1] < 0.8 * CELL_LINES[1].load_stall_torque_nm  # the line binds at speed, far from the stall
    assert independent_clearance(d.scenario) >= 0.005 - 1e-6 and d.scenario.tf < cell.tf


def test_shortest_vertical_design_within_motor_lines_counts_gravity(vertical_cell):
    lined = replace(vertical_cell, limits=Limits(motors=CELL_LINES, clearance_m=0.005))
    d = design_search(lined, objective="tf", workers=1, points=SHORT_SCAN)
    usage = dense_line_usage(d.scenario)  # gravity-compensated torques: motor 1 is on its line (measured 0.53617 s)
    assert usage.max() == pytest.approx(1.0, rel=AT_LIMIT_RTOL) and usage.max() <= 1 + 1e-9
    assert d.summary["limits_ok"] and independent_clearance(d.scenario) >= 0.005 - 1e-6


def test_motor_lines_no_motion_in_the_cell_meets_are_the_blocking_constraint(cell):
    weak = (MotorLine(0.02, 600.0, 25.0), MotorLine(0.005, 800.0, 30.0))  # T = 0.5, 0.15 N m; W = 24, 26.7 rad/s
    with pytest.raises(InfeasibleDesign, match=r"not evaluated: its plan at the longest tf already breaks a limit\), "
                                               r"blocked by motors \(short by"):
        design_search(replace(cell, limits=Limits(motors=weak, clearance_m=0.005)), workers=1)


def test_a_scenario_without_a_damping_ratio_is_told_the_registrys_option(cell):
    """The message said ``--zeta``, an earlier spelling; it names the registry's option now."""
    coefficient = cell.with_changes(damping=cell.arm.damping)
    assert coefficient.damping_ratio is None
    with pytest.raises(FlatarmError, match=r"give \[spring\] damping_ratio \(or --damping-ratio\)$"):
        design_search(coefficient, workers=1)
