"""Bench experiments: synthetic runs recover the truth; bad files are rejected clearly."""

import json
import math

import numpy as np
import pytest

import flatarm
from flatarm import MeasurementError, load_preset
from flatarm.bench import Calibration, load_run, read_markers
from flatarm.bench.comparison import compare_run
from flatarm.bench.identification import identify_run
from flatarm.bench.pose import rigid_fit
from flatarm.bench.synthetic import synthesize
from flatarm.cli import main
from flatarm.files.drive_profile import drive_profile

from ..paper.test_report import paper_quick_run

#: Issue 6: with the paper's noise levels and a 3 % stiffness error, the stiffness is recovered within 1 %.
STIFFNESS_RTOL = 0.01
#: The damping must fall within this many of its stated standard deviations of the truth.
DAMPING_SIGMAS = 3.0


@pytest.fixture(scope="module")
def synth_run(tmp_path_factory):
    return synthesize(tmp_path_factory.mktemp("run"), seed=3)


def test_compare_reports_area_and_deviations(synth_run):
    res = compare_run(load_run(synth_run, interpolate_gaps=True))
    for key in ("area_measured_m2", "area_model_m2", "area_error_pct", "tip_rms_deviation_m", "tip_max_deviation_m"):
        assert math.isfinite(res[key])
    # a 3 % stiff spring moves the tip by millimetres, not centimetres, and the area by well under 1 %
    assert 2e-4 < res["tip_rms_deviation_m"] < 5e-3 and res["tip_max_deviation_m"] < 1e-2
    assert abs(res["area_error_pct"]) < 1.0
    reduction = 100 * (1 - res["area_measured_m2"] / res["equivalent_area_m2"])
    assert res["reduction_measured_pct"] == pytest.approx(reduction)
    assert res["marker_gaps"] and res["dropped_frames"] > 0


@pytest.mark.parametrize("seed", [3, 11])
def test_identification_recovers_truth(tmp_path, seed):
    folder = synthesize(tmp_path / f"s{seed}", seed=seed)
    truth = json.loads((folder / "truth.json").read_text())
    res = identify_run(load_run(folder, interpolate_gaps=True))
    assert truth["k3_nm_per_rad"] == pytest.approx(1.03 * truth["nominal_k3_nm_per_rad"])
    assert res["k3_nm_per_rad"] == pytest.approx(truth["k3_nm_per_rad"], rel=STIFFNESS_RTOL)
    assert abs(res["c3_nm_s_per_rad"] - truth["c3_nm_s_per_rad"]) < DAMPING_SIGMAS * res["c3_std"]
    assert res["camera_offset_s"] == pytest.approx(truth["camera_offset_s"], abs=1e-3)


def test_identification_with_inertia(tmp_path):
    folder = synthesize(tmp_path / "j", seed=5, inertia_error=0.05, damping_error=0.2)
    truth = json.loads((folder / "truth.json").read_text())
    res = identify_run(load_run(folder, interpolate_gaps=True), fit_inertia=True)
    assert res["inertia_kg_m2"] == pytest.approx(truth["inertia_kg_m2"], rel=0.01)
    assert res["k3_nm_per_rad"] == pytest.approx(truth["k3_nm_per_rad"], rel=STIFFNESS_RTOL)
    assert abs(res["c3_nm_s_per_rad"] - truth["c3_nm_s_per_rad"]) < DAMPING_SIGMAS * res["c3_std"]


def test_free_oscillation_identification(tmp_path):
    folder = synthesize(tmp_path / "free", seed=7, free_deflection=0.5, t_after=4.0, damping_error=0.3)
    truth = json.loads((folder / "truth.json").read_text())
    res = identify_run(load_run(folder, interpolate_gaps=True))
    assert res["method"].startswith("free oscillation")
    assert res["k3_nm_per_rad"] == pytest.approx(truth["k3_nm_per_rad"], rel=STIFFNESS_RTOL)
    assert abs(res["c3_nm_s_per_rad"] - truth["c3_nm_s_per_rad"]) < DAMPING_SIGMAS * res["c3_std"]


#: passive_response runs lsim's recurrence by IIR filters: the two round differently over the 2600 steps of a lightly
#: damped mode (measured 2.5e-12 to 7e-12 rad on responses of 3.4 to 5.5 rad).
LSIM_ATOL_RAD = 1e-10


@pytest.mark.parametrize("stiffness, damping, inertia", [(1.0, 1.0, 3e-5), (1.3, 10.0, 3e-5), (0.7, 0.01, 1e-5),
                                                         (1.0, "critical", 3e-5)])
def test_passive_response_is_lsims(synth_run, stiffness, damping, inertia):
    """The passive link's response equals scipy.signal.lsim's (linear interpolation, from rest) to rounding, on a
    run's encoder grid, light, heavy and critical damping included; unequal time steps are refused."""
    from scipy import signal

    from flatarm.bench.identification import _encoder_grid, passive_response

    run = load_run(synth_run, interpolate_gaps=True)
    grid, motor = _encoder_grid(run)
    k = run.scenario.arm.stiffness[0] * stiffness
    c = 2 * math.sqrt(k * inertia) if damping == "critical" else run.scenario.arm.damping[0] * damping
    _, y, _ = signal.lsim(signal.lti([c, k], [inertia, c, k]), motor - motor[0], grid - grid[0])
    expected = np.interp(run.markers.t, grid, y) + motor[0]
    got = passive_response(grid, motor, k, c, inertia, run.markers.t)
    assert np.ptp(got) > 1.0 and np.abs(got - expected).max() <= LSIM_ATOL_RAD
    with pytest.raises(flatarm.FlatarmError, match="theta_prev_t must be equally spaced"):
        passive_response(np.r_[grid[:-1], grid[-1] + 0.5], motor, k, c, inertia, run.markers.t)


def test_rigid_fit_exact():
    rng = np.random.default_rng(0)
    local = np.array([[0.02, 0.006], [0.05, -0.006], [0.075, 0.0]])
    angle = rng.uniform(-3, 3, 20)
    origin = rng.uniform(-0.2, 0.2, (20, 2))
    c, s = np.cos(angle), np.sin(angle)
    xy = origin[:, None] + np.stack([c[:, None] * local[:, 0] - s[:, None] * local[:, 1],
                                     s[:, None] * local[:, 0] + c[:, None] * local[:, 1]], axis=-1)
    xy[4, 1] = np.nan  # a lost marker: the two others still fix the pose
    got, o, res = rigid_fit(xy, local)
    assert np.angle(np.exp(1j * (got - angle))) == pytest.approx(np.zeros(20), abs=1e-12)
    assert o == pytest.approx(origin, abs=1e-12) and res.max() < 1e-12


def test_calibration_roundtrip():
    cal = Calibration(mm_per_px=0.3, origin_px=(1000, 700), rotation_deg=2.0)
    xy = np.array([[0.1, -0.05], [0.0, 0.2]])
    assert cal.to_world_m(cal.to_pixels(xy)) == pytest.approx(xy, abs=1e-15)
    H = ((0.3, 0.0, -300.0), (0.0, -0.3, 210.0), (0.0, 0.0, 1.0))
    hom = Calibration(homography=H)
    assert hom.to_world_m(hom.to_pixels(xy)) == pytest.approx(xy, abs=1e-15)


def test_drive_profile():
    plan = flatarm.plan(load_preset("prototype"))
    t, tau, current = drive_profile(plan, 250.0, torque_constant=0.0525, gear_ratio=4.0)
    assert t[0] == 0 and t[-1] == pytest.approx(0.6) and len(t) == 151
    assert current == pytest.approx(tau / (0.0525 * 4.0))


def _write(tmp_path, text):
    p = tmp_path / "markers.csv"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, match", [
    ("t [s],m1_x [mm]\n0,1\n", r"markers\.csv: missing column\(s\) m1_u"),
    ("t,m1_x,m1_y,m2_x,m2_y,m3_x,m3_y\n0,1,1,2,2,3,3\n0,1,1,2,2,3,3\n",
     r"markers\.csv:3: time is not increasing"),
    ("t,m1_x,m1_y,m2_x,m2_y,m3_x,m3_y\n0,1,1,2,2,3,3\n0.01,1,1,2\n", r"markers\.csv:3: 4 values, the header has 7"),
    ("t,m1_x,m1_y,m2_x,m2_y,m3_x,m3_y\n0,1,1,2,2,3,3\n0.01,a,1,2,2,3,3\n", r"markers\.csv:3: not a number"),
    ("t,m1_x,m1_y,m2_x,m2_y,m3_x,m3_y\n0,1,1,2,2,3,3\n0.01,nan,nan,nan,nan,nan,nan\n0.02,1,1,2,2,3,3\n",
     r"markers\.csv:3 .*every marker lost"),
])
def test_bad_marker_files(tmp_path, text, match):
    with pytest.raises(MeasurementError, match=match):
        read_markers(_write(tmp_path, text), None)


def test_lost_marker_gap_reported_and_interpolated(tmp_path):
    text = "t,m1_x,m1_y,m2_x,m2_y,m3_x,m3_y\n0,1,1,2,2,3,3\n0.01,1,1,nan,nan,3,3\n0.02,1,1,4,4,3,3\n"
    track = read_markers(_write(tmp_path, text), None)
    assert track.gaps == [(2, 0.01, 0.01, 1)] and np.isnan(track.xy[1, 1, 0])
    track = read_markers(_write(tmp_path, text), None, interpolate_gaps=True)
    assert track.xy[1, 1] == pytest.approx([3e-3, 3e-3])


def test_cli_experiment(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["experiment", "synth", "--out", str(run), "--seed", "2"]) == 0
    capsys.readouterr()
    assert main(["experiment", "identify", str(run), "--json", "--interpolate-gaps"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"k3_nm_per_rad", "k3_std", "c3_nm_s_per_rad", "c3_std"} <= set(out)
    argv = ["experiment", "compare", str(run), "--json", "--interpolate-gaps", "--out", str(tmp_path / "cmp")]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    keys = {"area_measured_m2", "area_model_m2", "area_error_pct", "tip_rms_deviation_m", "tip_max_deviation_m"}
    assert keys <= set(out)
    assert (tmp_path / "cmp" / "compare.json").exists()
    # a broken file: one line naming the file and the line, exit status 2
    enc = run / "encoder.csv"
    lines = enc.read_text().splitlines()
    lines[10] = lines[10].split(",")[0] + ",x"
    enc.write_text("\n".join(lines) + "\n")
    assert main(["experiment", "compare", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "encoder.csv:11: not a number" in err[0]


def test_paper_with_measured_runs(tmp_path_factory):
    """``flatarm paper --measured``: Table 5 compares the three synthetic runs and Figure 14 draws the measured tip
    (the run tests/paper/test_report.py checks too, made once a session)."""
    out = paper_quick_run(tmp_path_factory)
    assert sorted(p.name for p in (out.parent / "measured").iterdir()) == ["tf0.55", "tf0.6", "tf0.7"]
    import csv

    with open(out / "tables" / "table5.csv") as table:
        rows = list(csv.DictReader(table))
    assert all(math.isfinite(float(r["area_measured_m2"])) for r in rows)
    assert all(abs(float(r["area_error_pct"])) < 2 for r in rows)
    assert "measured tip" in (out / "figures" / "figure14.svg").read_text()


def test_identify_then_replan_brings_the_residual_to_the_noise(tmp_path, capsys):
    """Synthetic bench: a 5 % spring error; identify, write the scenario, re-plan: the real arm barely swings."""
    import json

    from flatarm import load_scenario
    from flatarm.cli import main
    from flatarm.dynamics.simulation import ClosedFormMotion

    run = tmp_path / "run"
    assert main(["experiment", "synth", "--out", str(run), "--stiffness-error", "0.05", "--seed", "3"]) == 0
    assert main(["experiment", "identify", str(run), "--interpolate-gaps", "--json",
                 "--write-scenario", str(tmp_path / "identified.toml")]) == 0
    fit = json.loads(capsys.readouterr().out.split("\n", 1)[1])
    truth = json.loads((run / "truth.json").read_text())
    nominal, identified = load_scenario(run / "arm.toml"), load_scenario(tmp_path / "identified.toml")
    assert identified.arm.stiffness[0] == pytest.approx(fit["stiffness_nm_per_rad"], rel=1e-12)
    real = nominal.arm.with_spring(truth["stiffness_nm_per_rad"], damping=truth["damping_nm_s_per_rad"])
    before = ClosedFormMotion(flatarm.plan(nominal), arm=real).residual_amplitude
    after = ClosedFormMotion(flatarm.plan(identified), arm=real).residual_amplitude
    assert before > 0.1 and after < 0.02 * before and after < 3 * fit["expected_noise_rad"]
