"""Batch engine: identical results on every executor, failures recorded, kill -9 and resume."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from flatarm import ConfigError, FlatarmError
from flatarm.batch import STATUS_FAILED, STATUS_OK, Study, load_dataset, load_study, run_study

GRID = {"T": (0.5, 0.8, 1.1), "tf": (0.4, 0.6, 0.8)}
OUTPUTS = ("swept_area_m2", "torque_cost", "peak_torque_nm", "final_joint_error_rad")


@pytest.fixture(scope="module")
def serial_result(paper, tmp_path_factory):
    path = tmp_path_factory.mktemp("serial") / "serial.nc"
    study = Study(scenario=paper, parameters=GRID, outputs=OUTPUTS, chunk_size=2)
    run_study(study, path, workers=1)
    return path, study


def test_serial_result_is_complete(serial_result):
    path, study = serial_result
    ds = load_dataset(path)
    assert (ds["status"].values == STATUS_OK).all()
    assert ds["peak_torque_nm"].dims == ("T", "tf", "motor")
    assert ds["k3"].values == pytest.approx([study.scenario.arm.stiffness_for_period(T) for T in GRID["T"]])
    # every point agrees with a direct evaluation
    from flatarm import evaluate

    direct = evaluate(study.scenario.with_changes(period=0.8, tf=0.6)).summary()
    assert float(ds["swept_area_m2"].sel(T=0.8, tf=0.6)) == direct["swept_area_m2"]


@pytest.mark.parametrize("kw", [dict(workers=2), dict(workers=2, scheduler="local")], ids=["processes", "dask"])
def test_executors_give_identical_results(serial_result, tmp_path, kw):
    path, study = serial_result
    other = tmp_path / "other.nc"
    run_study(study, other, **kw)
    assert load_dataset(other).identical(load_dataset(path))


def test_failed_points_are_recorded(paper, tmp_path):
    study = Study(scenario=paper, parameters={"zeta": (0.03, 1.5), "tf": (0.6,)}, outputs=("torque_cost",))
    ds = run_study(study, tmp_path / "f.nc", workers=1)
    assert list(ds["status"].values[:, 0]) == [STATUS_OK, STATUS_FAILED]
    assert "damping_ratio = 1.5 must be in [0, 1)" in ds["message"].values[1, 0]
    assert np.isnan(ds["torque_cost"].values[1, 0])


def test_existing_file_needs_resume(serial_result):
    path, study = serial_result
    with pytest.raises(FlatarmError, match="exists: pass resume=True"):
        run_study(study, path, workers=1)


def test_kill_and_resume(tmp_path, serial_result):
    """SIGKILL a study part-way; resume evaluates only the missing points; the result equals a clean run."""
    _, _ = serial_result
    out = tmp_path / "map.nc"
    grid = ["--tf", "0.35:0.9:6", "--period", "0.5:1.1:5"]
    cmd = [sys.executable, "-m", "flatarm.cli", "map", *grid, "--out", str(out), "--workers", "1", "--quiet",
           "--checkpoint", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    done_before = 0
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        time.sleep(0.2)
        if out.exists():
            try:
                done_before = int((load_dataset(out)["status"].values != 0).sum())
            except FlatarmError:
                continue
            if done_before >= 8:
                break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert 8 <= done_before < 30, "the study was not caught part-way"
    partial = load_dataset(out)
    finished = partial["status"].values != 0
    from flatarm import load_preset

    study = Study(scenario=load_preset("paper"), parameters={
        "T": tuple(np.linspace(0.5, 1.1, 5)), "tf": tuple(np.linspace(0.35, 0.9, 6))},
        outputs=("swept_area_m2", "swept_area_rel_error", "torque_cost", "peak_torque_nm", "max_abs_q3_rad",
                 "final_joint_error_rad"), rtol=1e-4, chunk_size=8, name="map")
    evaluated = []
    resumed = run_study(study, out, workers=1, resume=True, progress=lambda n, total: evaluated.append((n, total)))
    assert evaluated and evaluated[0][1] == int((~finished).sum())  # only the missing points
    assert sum(n for n, _ in evaluated) == int((~finished).sum())
    for name in ("swept_area_m2", "torque_cost"):
        np.testing.assert_array_equal(resumed[name].values[finished], partial[name].values[finished])
    clean = tmp_path / "clean.nc"
    run_study(study, clean, workers=1)
    a, b = load_dataset(clean), load_dataset(out)
    b = b.drop_vars([v for v in b.data_vars if v not in a.data_vars])
    assert a.drop_vars([v for v in a.data_vars if v not in b.data_vars]).identical(b)


def test_study_file(tmp_path, capsys):
    from flatarm.cli import main

    f = tmp_path / "s.toml"
    f.write_text('[study]\nscenario = "paper"\noutputs = ["swept_area_m2", "max_abs_q3_rad"]\n'
                 '[parameters]\nk3 = [2e-3, 4e-3]\nlength_3 = {start = 0.06, stop = 0.1, num = 2}\n'
                 'q_end = [[3.141592653589793, 0.7853981633974483, 0.0], [2.5, 0.5, 0.0]]\n')
    study = load_study(f)
    assert study.shape == (2, 2, 2) and study.size == 8
    out = tmp_path / "s.nc"
    assert main(["study", "run", str(f), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    ds = load_dataset(out)
    assert ds["swept_area_m2"].dims == ("k3", "length_3", "q_end")
    a = ds["swept_area_m2"]
    assert float(a.sel(k3=4e-3, length_3=0.1, q_end=0)) > float(a.sel(k3=4e-3, length_3=0.06, q_end=0))
    assert ds["q_end_rad"].values[1].tolist() == [2.5, 0.5, 0.0]
    assert main(["study", "plot", str(out), "--out", str(tmp_path / "plots")]) == 0
    assert (tmp_path / "plots" / "swept_area_m2.png").exists()
    f.write_text('[study]\nscenaro = "paper"\n[parameters]\nk3 = [1e-3]\n')
    with pytest.raises(ConfigError, match="unknown key 'scenaro'"):
        load_study(f)


def test_dask_scheduler_address(serial_result, tmp_path):
    """A study runs unchanged on an existing Dask cluster given by its scheduler address."""
    from distributed import LocalCluster

    path, study = serial_result
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        out = tmp_path / "remote.nc"
        run_study(study, out, scheduler=cluster.scheduler_address)
    assert load_dataset(out).identical(load_dataset(path))
