"""Command line: JSON keys, files written, clear errors with exit status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

import flatarm
from flatarm.cli import main

SIMULATE_KEYS = {"natural_frequency_hz", "natural_period_s", "damping_c3", "final_joint_error_rad",
                 "final_tip_error_m", "residual_amplitude_rad", "torque_cost", "peak_torque_nm", "max_abs_q3_rad",
                 "swept_area_m2", "swept_area_rel_error", "equivalent_area_m2", "area_reduction_pct"}


def run(capsys, *argv):
    status = main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


def test_simulate_json(capsys):
    status, out, _ = run(capsys, "simulate", "--json", "--k3", "1.5e-3")
    assert status == 0
    summary = json.loads(out)
    assert set(summary) >= SIMULATE_KEYS
    assert round(summary["natural_frequency_hz"], 1) == 1.1
    assert max(map(abs, summary["final_joint_error_rad"])) < 1e-8
    assert len(summary["peak_torque_nm"]) == 2


def test_simulate_out_dir(tmp_path, capsys):
    status, _, _ = run(capsys, "simulate", "--preset", "prototype", "--damping", "paper", "--out", str(tmp_path))
    assert status == 0
    for name in ("timeseries.csv", "summary.json", "joints.png", "torques.png", "paths.png", "swept.png",
                 "swept_region.geojson", "swept_region.svg", "swept_region.dxf"):
        assert (tmp_path / name).stat().st_size > 0, name
    header = next(line for line in (tmp_path / "timeseries.csv").read_text().splitlines() if not line.startswith("#"))
    assert header.startswith("t [s],q1 [rad],q2 [rad],dq1 [rad/s]")
    data = np.loadtxt(tmp_path / "timeseries.csv", delimiter=",", comments="#", skiprows=5)
    assert data.shape == (1000, 10)


@pytest.mark.parametrize("argv, match", [
    (["simulate", "--k3", "-1"], "stiffness[0] = -1.0 must be finite and > 0"),
    (["simulate", "--tf", "0"], "tf = 0.0 must be finite and > 0"),
    (["simulate", "--zeta", "nan"], "damping_ratio"),
    (["simulate", "--preset", "nope"], "preset = 'nope' must be one of"),
    (["simulate", "--config", "/nonexistent.toml"], "cannot read"),
])
def test_bad_input_one_line_exit_2(capsys, argv, match):
    status, _out, err = run(capsys, *argv)
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flatarm: error: ") and match in lines[0]
    assert "Traceback" not in err


def test_console_script_exit_status():
    proc = subprocess.run([sys.executable, "-m", "flatarm.cli", "simulate", "--tf", "-2", "--no-area"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "tf = -2.0" in proc.stderr


def test_export_torques(tmp_path, capsys):
    out = tmp_path / "drive.csv"
    status, _, _ = run(capsys, "export-torques", "--rate", "500", "--torque-constant", "0.05", "--gear-ratio", "10",
                       "--out", str(out))
    assert status == 0
    text = out.read_text()
    assert "tf = 0.6 s" in text and "kt = 0.05" in text
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    assert lines[0].split(",")[:5] == ["t [s]", "tau1 [N m]", "tau2 [N m]", "current1 [A]", "current2 [A]"]
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert data.shape == (301, 9)  # t, torques, currents, position and velocity set-points
    assert data[:, 3] == pytest.approx(data[:, 1] / 0.5)
    from flatarm import load_preset

    plan = flatarm.plan(load_preset("paper"))
    from flatarm.files.drive_profile import interpolation_correction

    rows = plan.torque(data[:, 0]) + interpolation_correction(plan.torque, data[:, 0], plan.tf)  # rows for a drive
    assert data[:, 1:3] == pytest.approx(rows, abs=1e-12)  # that interpolates linearly, within 1e-4 N m of the torque
    assert data[:, 1:3] == pytest.approx(plan.torque(data[:, 0]), abs=1e-4)
    assert data[:, 5:7] == pytest.approx(plan.q(data[:, 0])[:, :2], abs=1e-10)
    assert data[:, 7:9] == pytest.approx(plan.q(data[:, 0], 1)[:, :2], abs=1e-9)


def test_area_of_trajectory_csv(tmp_path, capsys):
    from flatarm import load_preset, simulate

    plan = flatarm.plan(load_preset("prototype"))
    res = simulate(plan, samples=400)
    path = tmp_path / "traj.csv"
    path.write_text("t [s],q1 [rad],q2 [rad]\n" + "\n".join(f"{a},{b},{c}" for a, b, c in zip(res.t, *res.q.T)))
    status, out, _ = run(capsys, "area", "--preset", "prototype", "--trajectory", str(path), "--refine", "--json")
    assert status == 0
    got = json.loads(out)
    status, out, _ = run(capsys, "area", "--preset", "prototype", "--json")
    ref = json.loads(out)
    assert got["swept_area_m2"] == pytest.approx(ref["swept_area_m2"], rel=3e-4)
    assert got["swept_area_samples_m2"] < got["swept_area_m2"]
