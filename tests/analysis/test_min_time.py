"""Minimum time: plans that touch their active limit, a shorter tf that breaks it, and the bang-bang bound."""

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest

import flatarm
from flatarm import load_scenario
from flatarm.analysis.min_time import bang_bang_bound, least_usage_plan, min_time
from flatarm.base.errors import FlatarmError
from flatarm.cli import main
from flatarm.model.limits import Limits

LIMITS = Limits(torque_nm=(0.3, 0.1))
#: A minimum-time plan's peak may sit this far below its limit (the bisection's width, 1e-4 s, in usage).
TOUCH_RTOL = 1e-3


#: The dense checks sample a uniform grid of COARSE times, then FINE times across the two steps around every local
#: maximum of abs(f) on it within 1 % of its column's largest: near each peak as finely as 400001 uniform times
#: (2 (tf / 4000) / 200 = tf / 400000), at a fiftieth of their evaluations, independently of flatarm's extrema.
#: A peak of these motions reads at most 1e-4 low on the coarse grid (checked below), far inside the 1 %.
COARSE, FINE = 4001, 201


def dense_max(f, tf, coarse=COARSE, fine=FINE):
    """Largest abs(f(t)) (M,) over [0, tf] of ``f(t) -> (N, M)``: ``coarse`` uniform times, then ``fine`` times across
    the two steps around every coarse peak (the defaults: as finely as 400001 times near every peak)."""
    t = np.linspace(0.0, tf, coarse)
    y = np.abs(f(t))
    edge = np.full((1, y.shape[1]), -np.inf)
    bumps = (y >= np.vstack([edge, y[:-1]])) & (y >= np.vstack([y[1:], edge])) & (y >= 0.99 * y.max(axis=0)) & (y > 0)
    step = tf / (coarse - 1)
    near = np.clip(t[np.unique(np.nonzero(bumps)[0]), None] + np.linspace(-step, step, fine), 0.0, tf).reshape(-1)
    peak = np.maximum(y.max(axis=0), np.abs(f(near)).max(axis=0))
    assert np.all(peak <= y.max(axis=0) * (1 + 1e-4))  # the coarse grid saw every peak: none hides between its times
    return peak


def dense_peak(plan):
    return dense_max(plan.torque, plan.tf)


@pytest.mark.parametrize("degree", [0, 4])
def test_min_time_plans_touch_their_limit_and_a_shorter_one_breaks_it(paper, degree):
    result = min_time(paper, LIMITS, extra_terms=degree)
    usage = dense_peak(result.plan) / np.asarray(LIMITS.torque_nm)
    assert 1 - TOUCH_RTOL < usage.max() <= 1 + 1e-9  # an independent dense check of the continuous peak
    shorter = (flatarm.plan(paper.with_changes(tf=result.tf - 1e-4)) if degree == 0 else
               least_usage_plan(paper, result.tf - 1e-4, LIMITS, degree)[0])
    assert (dense_peak(shorter) / np.asarray(LIMITS.torque_nm)).max() > 1.0
    assert result.limiting == "torque_nm" and result.usage_below > 1.0


def test_more_free_coefficients_come_within_10_percent_of_the_bound(paper):
    fixed, free = min_time(paper, LIMITS), min_time(paper, LIMITS, extra_terms=8)
    bound = bang_bang_bound(paper.arm, paper.q_start, paper.q_end, LIMITS.torque_nm, tf_high=fixed.tf)
    assert bound < free.tf < fixed.tf
    assert free.tf / bound < 1.10 < fixed.tf / bound


def test_bang_bang_bound_of_a_nearly_rigid_arm_is_the_double_integrator_time(prototype):
    """With a stiff spring the prototype is one rigid body of inertia I1*: t = 2 sqrt(angle I1* / torque)."""
    arm = prototype.arm.with_spring(5.0)
    angle = abs(prototype.q_end[0] - prototype.q_start[0])
    rigid = 2 * np.sqrt(angle * arm.inertias[0] / 0.05)
    bound = bang_bang_bound(arm, prototype.q_start, prototype.q_end, (0.05,), intervals=200, tf_high=2 * rigid)
    assert bound == pytest.approx(rigid, rel=0.01)


def test_speed_and_passive_limits(paper):
    result = min_time(paper, Limits(speed_rad_s=(12.0,), passive_range_rad=(0.5,)))
    speed = dense_max(lambda t: result.plan.q(t, 1), result.tf).max() / 12.0
    passive = dense_max(lambda t: result.plan.q(t)[:, 2:], result.tf).max() / 0.5
    assert 1 - TOUCH_RTOL < max(speed, passive) <= 1 + 1e-9
    assert result.limiting == ("speed_rad_s" if speed > passive else "passive_range_rad")


def test_min_time_command_writes_a_design_that_reproduces(tmp_path, capsys):
    assert main(["min-time", "--torque-limit", "0.3,0.1", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"tf_s", "k3_nm_per_rad", "peak_torque_nm", "limiting", "bound_tf_s"} <= set(out)
    design = load_scenario(tmp_path / "design.toml")
    assert design.tf == out["tf_s"]
    assert dense_peak(flatarm.plan(design)).tolist() == pytest.approx(out["peak_torque_nm"], rel=1e-9)
    rows = [line for line in (tmp_path / "drive.csv").read_text().splitlines() if not line.startswith("#")][1:]
    drive = np.array([[float(v) for v in row.split(",")] for row in rows])
    # the torque columns; their rows are for linear interpolation (10 kHz): at most 1e-6 N m off the torque
    assert np.abs(drive[:, 1:3]).max(axis=0).max() <= 0.3 + 1e-6


@pytest.mark.parametrize("argv, message", [
    (["--torque-limit", "soft"], "--torque-limit = 'soft' must be numbers"),
    (["--torque-limit", "0.3,0.1,0.2"], "torque_nm = [0.3, 0.1, 0.2] needs 1 or 2 values"),
    (["--torque-limit", "-1"], "torque_nm = [-1.0] must be finite numbers > 0"),
    ([], "minimum time needs a torque, speed or passive-range limit"),
    (["--torque-limit", "0.3", "--stiffness-range", "1e-3"], "must be LOW:HIGH"),
])
def test_bad_min_time_input(capsys, argv, message):
    assert main(["min-time", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_stiffness_free_is_no_slower_than_the_scenario_spring(paper):
    from flatarm.analysis.min_time import min_time_over_stiffness

    fixed = min_time(paper, LIMITS)
    free = min_time_over_stiffness(paper, (1e-3, 1e-2), LIMITS)
    assert free.tf <= fixed.tf + 1e-4 and 1e-3 <= free.stiffness[0] <= 1e-2


def test_unbounded_limits_are_refused(paper):
    with pytest.raises(FlatarmError, match="do not bound the motion time"):
        min_time(replace(paper, via=()), Limits(torque_nm=(1e30,)))


# ---------------------------------------------------------------------------
# issue 19: the least-usage plans of each degree, robust plans and gravity

MIN_TIME_TOL = 1e-4  # the bisection's width, min_time's default (s)
#: Dense samples of the independent lower bound: any set of samples relaxes the continuous limits, so the least
#: sampled usage over the family bounds its continuous one from below, and fewer samples can only make it lower
#: (never let a search that is not the family's shortest pass).  At tf - 2 tol it reads 1.00132 to 1.00177 over
#: degrees 4 to 14 with 8001 samples and within 6e-6 of that with 2001: 200 times that under its margin over 1.
BOUND_SAMPLES = 2001
#: The highest degree accepted (flatarm.analysis.min_time.MAX_EXTRA_TERMS), and those searched on paper-cell up to it.
MAX_DEGREE = 14
DEGREES = (0, 4, 8, 12, MAX_DEGREE)
#: How far from its target a plan may end (rad): a tenth of flatarm.dynamics.simulation.END_STATE_ATOL, the
#: simulation's.
END_ATOL = 1e-8


def family_lower_bound(scenario, tf, degree, limits):
    """Least largest |torque| / limit on dense samples over every plan of ``degree`` free terms (a linear program)."""
    from scipy.optimize import linprog

    from flatarm.planning.plans import flat_planner, linearised

    planner = flat_planner(scenario.arm, scenario.q_start, scenario.q_end, tf, damping_model=scenario.damping_model,
                           smoothness=scenario.smoothness, free=(degree, degree))
    t = np.linspace(0.0, tf, BOUND_SAMPLES)[1:-1]
    base, G = linearised(planner, lambda plan: (plan.torque(t) / np.asarray(limits.torque_nm)).reshape(-1))
    k = G.shape[1]
    ones = np.ones((len(base), 1))
    res = linprog(np.r_[np.zeros(k), 1.0], A_ub=np.vstack([np.hstack([G, -ones]), np.hstack([-G, -ones])]),
                  b_ub=np.r_[-base, base], bounds=[(None, None)] * k + [(0, None)], method="highs")
    assert res.status == 0
    return res.fun


@pytest.fixture(scope="module")
def cell_by_degree():
    from flatarm import load_preset

    cell = load_preset("paper-cell")
    return cell, {d: min_time(cell, extra_terms=d) for d in DEGREES}


def test_each_degree_gives_the_minimum_of_its_family_with_a_limit_touched(cell_by_degree):
    """Issue 19: --degree 40 gave 0.888 s with no limit touched where 20 gave 0.454 s."""
    cell, results = cell_by_degree
    limit = np.asarray(cell.limits.torque_nm)
    times = [results[d].tf for d in DEGREES]
    assert all(b <= a for a, b in itertools.pairwise(times))  # nested families: a higher degree is never slower
    assert times[-1] < 0.462  # measured 0.46119 s at 14 (0.55157 s at 0, the bang-bang bound 0.4410 s)
    for d in DEGREES:
        result = results[d]
        assert 1 - TOUCH_RTOL < (dense_peak(result.plan) / limit).max() <= 1 + 1e-9
        end = np.abs(result.plan.q([result.tf])[0] - result.plan.q_end).max()
        assert result.usage_below > 1.0 and end <= END_ATOL
        if d:  # no plan of the family is within the limits a little earlier (the search found the family's least)
            assert family_lower_bound(cell, result.tf - 2 * MIN_TIME_TOL, d, cell.limits) > 1.0


def test_degrees_beyond_the_verified_range_are_refused(capsys):
    from flatarm import load_preset

    with pytest.raises(FlatarmError, match=rf"degree \(extra terms\) = {MAX_DEGREE + 1} must be an integer in "
                                           rf"\[0, {MAX_DEGREE}\]"):
        min_time(load_preset("paper-cell"), extra_terms=MAX_DEGREE + 1)
    assert main(["min-time", "--preset", "paper-cell", "--degree", "40"]) == 2
    err = capsys.readouterr().err
    assert f"--degree = 40 must be an integer in [0, {MAX_DEGREE}]" in err and err.count("\n") == 1


def test_robust_min_time_scans_only_the_times_its_order_supports(capsys):
    """Issue 19: --robust 1 failed on 'tf = 0.024 s', a time of the scan's own."""
    from flatarm import load_preset
    from flatarm.planning.robust import RobustBand

    robust = load_preset("paper-cell").with_robustness(1)
    result = min_time(robust)
    assert result.plan == flatarm.plan(robust.with_changes(tf=result.tf))  # the robust plan of that time
    limit = np.asarray(robust.limits.torque_nm)
    assert 1 - TOUCH_RTOL < (dense_peak(result.plan) / limit).max() <= 1 + 1e-9
    shorter = flatarm.plan(robust.with_changes(tf=result.tf - MIN_TIME_TOL))
    assert (dense_peak(shorter) / limit).max() > 1.0
    # free terms on top of the order's conditions: no slower; and a band-robust plan (it failed on 'tf = 0.0265 s')
    assert min_time(robust, extra_terms=4).tf < result.tf  # measured 0.7693 s against 0.8408 s
    band = min_time(load_preset("paper-cell").with_robustness(band=RobustBand(-0.05, 0.05)))
    assert 1 - TOUCH_RTOL < (dense_peak(band.plan) / limit).max() <= 1 + 1e-9  # measured tf = 0.9515 s
    # limits loose enough that only the order bounds the time: refused, naming the order and the limits
    assert main(["min-time", "--preset", "paper-cell", "--robust", "3", "--torque-limit", "100,100"]) == 2
    err = capsys.readouterr().err
    assert "robust to order 3" in err and "torque_nm = [100.0, 100.0]" in err and err.count("\n") == 1


@pytest.fixture
def vertical(vertical_paper):
    """The paper's move in a vertical plane on Table 1's balanced links (tests/conftest.py)."""
    return vertical_paper


VERTICAL_LIMITS = Limits(torque_nm=(0.6, 0.5))


def gravity_peak(scenario, plan):
    """Dense peak |torque| / limit of a torque-driven vertical arm along ``plan``, gravity's included."""
    from flatarm.dynamics.gravity import compensated_torque

    torque = compensated_torque(plan, scenario.arm.links, scenario.gravity_m_s2)
    return (dense_max(torque, plan.tf) / np.asarray(VERTICAL_LIMITS.torque_nm)).max()


@pytest.mark.parametrize("degree", [0, 2])
def test_min_time_of_a_vertical_arm_counts_gravity(vertical, degree):
    """Issue 19: 0.4925 s 'within' 0.6 N m, where the arm needs 1.04 N m with gravity; measured 0.8459 s (0.7556 s
    at degree 2)."""
    result = min_time(vertical, VERTICAL_LIMITS, extra_terms=degree)
    assert 1 - TOUCH_RTOL < gravity_peak(vertical, result.plan) <= 1 + 1e-9
    assert result.usage["torque_nm"] == pytest.approx(gravity_peak(vertical, result.plan), abs=1e-9)
    if degree == 0:
        assert gravity_peak(vertical, flatarm.plan(vertical.with_changes(tf=result.tf - MIN_TIME_TOL))) > 1.0
    else:
        assert result.tf < 0.80 and result.usage_below > 1.0


def test_min_time_command_writes_gravitys_torques(vertical, tmp_path, capsys):
    from flatarm.dynamics.gravity import gravity_torque
    from flatarm.files.scenario_file import scenario_to_toml

    path = tmp_path / "vertical.toml"
    path.write_text(scenario_to_toml(vertical))
    assert main(["min-time", "--config", str(path), "--torque-limit", "0.6,0.5", "--json", "--out",
                 str(tmp_path / "out")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["peak_torque_nm"][0] == pytest.approx(0.6, rel=TOUCH_RTOL) and "bound_tf_s" not in out
    rows = [line for line in (tmp_path / "out" / "drive.csv").read_text().splitlines() if not line.startswith("#")]
    drive = np.array([[float(v) for v in row.split(",")] for row in rows[1:]])
    holding = gravity_torque(vertical.arm.links, np.asarray(vertical.q_start)[None, :], vertical.gravity_m_s2)[0, :2]
    # the torque columns (rows for linear interpolation: at most 1e-6 N m off the torque); at rest at the start
    # the motors hold the arm
    np.testing.assert_allclose(drive[0, 1:3], holding, atol=1e-6)
    assert 0.6 * (1 - 1e-2) < np.abs(drive[:, 1]).max() <= 0.6 + 1e-6


def test_min_time_through_a_via_point_scans_past_times_it_does_not_fit(paper):
    """Issue 19: like a robust order, a via point at 0.3 s stopped the scan at 'tf = 0.012 s', a time of its own."""
    from flatarm.planning.via import Via

    through = replace(paper, via=(Via(0.3, q=(1.5, 0.2)),))
    limits = Limits(torque_nm=(0.7, 0.3))
    result = min_time(through, limits)
    assert result.plan == flatarm.plan(through.with_changes(tf=result.tf))  # passes the via point
    assert 1 - TOUCH_RTOL < (dense_peak(result.plan) / np.asarray(limits.torque_nm)).max() <= 1 + 1e-9
    shorter = flatarm.plan(through.with_changes(tf=result.tf - MIN_TIME_TOL))
    assert (dense_peak(shorter) / np.asarray(limits.torque_nm)).max() > 1.0  # measured tf = 0.5808 s


# ---------------------------------------------------------------------------
# issue 22: DC motor lines |tau| <= T (1 - |omega| / W) at the joint, in the linear programs and the bound

from flatarm.analysis.min_time import line_rest_to_rest_time  # noqa: E402
from flatarm.model.limits import MotorLine  # noqa: E402

#: The paper arm's motors (tests/test_limits.py): T = 0.5 N m, W = 24 rad/s at joint 1; T = 0.15, W = 26.7 at
#: joint 2.  At the minimum time the motors reach 10 and 16 rad/s: the line, not only the stall, binds.
PAPER_LINES = (MotorLine(0.02, 600.0, 25.0), MotorLine(0.005, 800.0, 30.0))
LINE_LIMITS = Limits(motors=PAPER_LINES)
#: The ODE of the bang-bang law is integrated to this relative tolerance; the closed form must agree to a few of it.
ODE_RTOL = 1e-11
#: The bound's piecewise-constant torques (120 intervals, the midpoint rule) against the rigid closed form: the
#: stiff spring's zero-vibration condition and the intervals (h^2) leave about 1.2e-4 (measured).
RIGID_BOUND_RTOL = 1e-3


def line_dense_usage(plan, lines=PAPER_LINES):
    """Dense max of (|tau| + s |omega|) / T over the motors: an independent check of the continuous line."""
    s = np.array([m.slope_nm_s_per_rad for m in lines])
    T = np.array([m.load_stall_torque_nm for m in lines])
    return dense_max(lambda t: (np.abs(plan.torque(t)) + s * np.abs(plan.q(t, 1)[:, :len(lines)])) / T, plan.tf).max()


def bang_bang_ode(inertia, angle, line):
    """Rest to rest under the bang-bang law J omega' = +-T (1 - |omega| / W), switched at half the angle: (tf, end)."""
    from scipy.integrate import solve_ivp

    T, W = line.load_stall_torque_nm, line.load_no_load_speed_rad_s
    law = lambda sign: lambda t, x: [x[1], sign * T * (1 - abs(x[1]) / W) / inertia]
    half = lambda t, x: x[0] - angle / 2
    half.terminal = True
    rest = lambda t, x: x[1]
    rest.terminal, rest.direction = True, -1
    a = solve_ivp(law(1.0), (0, 1e3), [0.0, 0.0], events=half, rtol=ODE_RTOL, atol=1e-14 * angle)
    b = solve_ivp(law(-1.0), (a.t[-1], 1e3), a.y[:, -1], events=rest, rtol=ODE_RTOL, atol=1e-14 * angle)
    return b.t_events[0][0], b.y_events[0][0]


@pytest.mark.parametrize("inertia, angle, line", [
    (9.8e-3, np.pi, PAPER_LINES[0]),  # the paper's I1* over half a turn: the line cuts the torque by half
    (5.3e-4, 1.8, PAPER_LINES[1]),
    (1.0, 1e-3, MotorLine(0.05, 3000.0, 10.0)),  # a short move: the speed stays low, the double integrator's time
    # a long one: it reaches 98.8 % of W.  (Longer moves come within exp(-c) of W, where the braking torque of the
    # line, T (1 - |omega| / W), vanishes and the ODE's switch, not the closed form, loses the digits.)
    (2e-5, 10.0, MotorLine(0.01, 300.0, 5.0)),
])
def test_the_line_closed_form_is_the_ode_of_the_bang_bang_law(inertia, angle, line):
    tf, end = bang_bang_ode(inertia, angle, line)
    assert line_rest_to_rest_time(inertia, angle, line) == pytest.approx(tf, rel=100 * ODE_RTOL)
    assert end[0] == pytest.approx(angle, rel=100 * ODE_RTOL) and abs(end[1]) < 1e-9 * angle / tf
    rigid = 2 * np.sqrt(angle * inertia / line.load_stall_torque_nm)  # without the line: a lower bound of it
    assert tf > rigid


def test_the_line_closed_form_limits():
    line = PAPER_LINES[0]
    T, W = line.load_stall_torque_nm, line.load_no_load_speed_rad_s
    # a short move never nears W: the double integrator's 2 sqrt(angle J / T), to the first correction sqrt(2c) / 6
    angle = 1e-10
    c = angle * T / (2 * W ** 2)
    assert line_rest_to_rest_time(1.0, angle, line) == pytest.approx(2 * np.sqrt(angle / T) * (1 + np.sqrt(2 * c) / 6),
                                                                     rel=1e-12)
    # a long one runs at W but for the two ramps, each of x = 1 + c + W0(-exp(-1-c)) ~ 1 + c time constants J W / T
    assert line_rest_to_rest_time(1e-4, 1e3, line) == pytest.approx(1e3 / W + 2 * 1e-4 * W / T, rel=1e-12)
    assert line_rest_to_rest_time(1.0, 0.0, line) == 0.0
    with pytest.raises(FlatarmError, match=r"inertia = -1\.0 kg m\^2 must be finite and > 0"):
        line_rest_to_rest_time(-1.0, 1.0, line)


def test_the_bound_with_a_line_is_the_closed_form_on_a_nearly_rigid_arm(prototype):
    """A stiff spring makes the prototype one inertia I1*: its bound is the line's bang-bang time, not the stall's."""
    arm = prototype.arm.with_spring(5.0)
    line = MotorLine(0.005, 200.0, 10.0)  # T = 0.05 N m, W = 20 rad/s: the rigid move would reach 17 rad/s
    angle = abs(prototype.q_end[0] - prototype.q_start[0])
    closed = line_rest_to_rest_time(arm.inertias[0], angle, line)
    bound = bang_bang_bound(arm, prototype.q_start, prototype.q_end, motors=(line,), intervals=200,
                            tf_high=1.2 * closed, tol=1e-5)
    assert bound == pytest.approx(closed, rel=RIGID_BOUND_RTOL)  # measured 0.42579 against 0.42574 s
    assert closed > 1.15 * 2 * np.sqrt(angle * arm.inertias[0] / 0.05)  # the line costs 17 % over the stall alone


@pytest.fixture(scope="module")
def line_results():
    from flatarm import load_preset

    paper = load_preset("paper")
    bound = bang_bang_bound(paper.arm, paper.q_start, paper.q_end, motors=PAPER_LINES, tf_high=0.6)
    return paper, bound, {d: min_time(paper, LINE_LIMITS, extra_terms=d) for d in (0, 8)}


def test_min_time_with_motor_lines_meets_the_line_on_the_continuous_motion(line_results):
    paper, _, results = line_results
    for degree, result in results.items():
        assert result.limiting == "motors" and 1 - TOUCH_RTOL < result.usage["motors"] <= 1 + 1e-9
        assert 1 - TOUCH_RTOL < line_dense_usage(result.plan) <= 1 + 1e-9  # independent of the refined extrema
        shorter = (flatarm.plan(paper.with_changes(tf=result.tf - MIN_TIME_TOL)) if degree == 0 else
                   least_usage_plan(paper, result.tf - MIN_TIME_TOL, LINE_LIMITS, degree)[0])
        assert line_dense_usage(shorter) > 1.0 and result.usage_below > 1.0


def test_min_time_with_motor_lines_comes_within_10_percent_of_the_bound_that_honours_them(line_results):
    """Measured on the paper: the line's bound 0.56155 s (the stall's alone, 0.5 and 0.15 N m: 0.51995 s); min-time
    0.67260 s at degree 0 (1.198), 0.59486 s at degree 8 (1.059)."""
    paper, bound, results = line_results
    stall_only = bang_bang_bound(paper.arm, paper.q_start, paper.q_end, (0.5, 0.15), tf_high=0.6)
    assert bound > 1.05 * stall_only  # the line binds, not only the stall
    assert bound < results[8].tf < results[0].tf
    assert results[8].tf / bound < 1.10 < results[0].tf / bound


def test_min_time_command_with_motor_lines_reports_their_bound(tmp_path, capsys):
    from flatarm.files.scenario_file import preset_path

    path = tmp_path / "motors.toml"
    path.write_text(preset_path("paper").read_text() + "\n[limits]\nmotors = [" + ", ".join(
        f"{{stall_torque_nm = {m.stall_torque_nm}, no_load_speed_rad_s = {m.no_load_speed_rad_s}, gear_ratio = "
        f"{m.gear_ratio}}}" for m in PAPER_LINES) + "]\n")
    assert main(["min-time", "--config", str(path), "--degree", "8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["limiting"] == "motors" and out["bound_tf_s"] == pytest.approx(0.56155, abs=2e-4)
    assert out["ratio_to_bound"] < 1.10


@pytest.mark.parametrize("degree", [0, 2])
def test_min_time_with_motor_lines_on_a_vertical_arm_counts_gravity(vertical, degree):
    """The line holds for the torque the motors apply, gravity's included (linearised in the programs, exact in
    the usage); measured tf = 0.5834 s at degree 0, 0.5493 s at degree 2."""
    from flatarm.dynamics.gravity import compensated_torque

    lines = (MotorLine(0.05, 600.0, 25.0), MotorLine(0.01, 800.0, 30.0))  # T = 1.25 and 0.3 N m
    result = min_time(vertical, Limits(motors=lines), extra_terms=degree)
    tau = compensated_torque(result.plan, vertical.arm.links, vertical.gravity_m_s2)
    s = np.array([m.slope_nm_s_per_rad for m in lines])
    T = np.array([m.load_stall_torque_nm for m in lines])
    dense = dense_max(lambda t: (np.abs(tau(t)) + s * np.abs(result.plan.q(t, 1)[:, :2])) / T, result.tf).max()
    assert result.limiting == "motors" and 1 - TOUCH_RTOL < dense <= 1 + 1e-9
    assert result.usage["motors"] == pytest.approx(dense, abs=1e-9) and result.usage_below > 1.0
