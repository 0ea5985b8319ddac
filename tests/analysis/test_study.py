"""Batch engine: identical results on every executor, failures recorded, kill -9 and resume."""

import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

from flatarm import ConfigError, FlatarmError
from flatarm.analysis.executors import OutputLock
from flatarm.analysis.study import STATUS_FAILED, STATUS_OK, Study, load_dataset, load_study, run_study

GRID = {"T": (0.5, 0.8, 1.1), "tf": (0.4, 0.6, 0.8)}
OUTPUTS = ("swept_area_m2", "torque_cost", "peak_torque_nm", "final_joint_error_rad")


def in_background(func, *args, **kwargs) -> Future:
    """``func(*args, **kwargs)`` on a thread of its own: an uninterrupted reference run computed while the test waits
    for the study it kills to start (its imports, its workers' imports: a core or more left idle); ``.result()``."""
    future: Future = Future()

    def run():
        try:
            future.set_result(func(*args, **kwargs))
        except BaseException as exc:  # handed to .result()
            future.set_exception(exc)

    threading.Thread(target=run, daemon=True).start()
    return future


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
    assert ds["peak_torque_nm"].dims == ("natural_period", "tf", "motor")  # "T" is the alias
    assert ds["stiffness"].values == pytest.approx([study.scenario.arm.stiffness_for_period(T) for T in GRID["T"]])
    # every point agrees with a direct evaluation
    from flatarm import evaluate

    direct = evaluate(study.scenario.with_changes(period=0.8, tf=0.6)).summary()
    assert float(ds["swept_area_m2"].sel(natural_period=0.8, tf=0.6)) == direct["swept_area_m2"]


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
    # 60 points (chunks of 8, about 10 ms a point): the kill comes within a poll (50 ms) of the first chunk written,
    # with some 50 points still to go; the 120 of a poll every 0.2 s that read the whole result each time cost a
    # second of points more, twice (the resume and the clean run)
    grid = ["--tf", "0.35:0.9:6", "--period", "0.5:1.1:10"]
    cmd = [sys.executable, "-m", "flatarm.cli", "map", *grid, "--out", str(out), "--workers", "1", "--quiet",
           "--checkpoint", "0"]
    from flatarm import load_preset

    study = Study(scenario=load_preset("paper"), parameters={
        "T": tuple(np.linspace(0.5, 1.1, 10)), "tf": tuple(np.linspace(0.35, 0.9, 6))},
        outputs=("swept_area_m2", "swept_area_rel_error", "torque_cost", "peak_torque_nm", "max_abs_q3_rad",
                 "final_joint_error_rad"), rtol=1e-4, chunk_size=8, name="map")
    clean = tmp_path / "clean.nc"
    clean_run = in_background(run_study, study, clean, workers=1)
    done_before, _ = _kill_part_way(cmd, out, at_least=8)
    assert 8 <= done_before < 60, "the study was not caught part-way"
    partial = load_dataset(out)
    finished = partial["status"].values != 0
    evaluated = []
    resumed = run_study(study, out, workers=1, resume=True, progress=lambda n, total: evaluated.append((n, total)))
    assert evaluated and evaluated[0][1] == int((~finished).sum())  # only the missing points
    assert sum(n for n, _ in evaluated) == int((~finished).sum())
    for name in ("swept_area_m2", "torque_cost"):
        np.testing.assert_array_equal(resumed[name].values[finished], partial[name].values[finished])
    clean_run.result()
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
    assert ds["swept_area_m2"].dims == ("stiffness", "length_3", "q_end")  # k3: the alias
    a = ds["swept_area_m2"]
    assert float(a.sel(stiffness=4e-3, length_3=0.1, q_end=0)) > float(a.sel(stiffness=4e-3, length_3=0.06, q_end=0))
    assert ds["q_end_rad"].values[1].tolist() == [2.5, 0.5, 0.0]
    assert main(["study", "plot", str(out), "--out", str(tmp_path / "plots")]) == 0
    assert (tmp_path / "plots" / "swept_area_m2.png").exists()
    f.write_text('[study]\nscenaro = "paper"\n[parameters]\nk3 = [1e-3]\n')
    with pytest.raises(ConfigError, match="unknown key 'scenaro'"):
        load_study(f)


@pytest.fixture(scope="module")
def dask_cluster():
    """The scheduler address of a Dask cluster running already (two worker processes, started as a LocalCluster
    of a study is: idle, its workers take little of a core): the cluster of test_dask_scheduler_address, and the one
    the Dask studies killed below are resumed on (each run that is killed starts a LocalCluster of its own)."""
    import dask
    from distributed import LocalCluster

    from flatarm.analysis.executors import LOCAL_DASK_CONFIG

    with dask.config.set(LOCAL_DASK_CONFIG), LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                                          host="127.0.0.1", dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_dask_scheduler_address(serial_result, tmp_path, dask_cluster):
    """A study runs unchanged on an existing Dask cluster given by its scheduler address."""
    path, study = serial_result
    out = tmp_path / "remote.nc"
    run_study(study, out, scheduler=dask_cluster)
    assert load_dataset(out).identical(load_dataset(path))


# ---------------------------------------------------------------------------
# issue 9: nothing lost on resume, nothing mixed, no second writer, no orphans

MIXED_STUDY = ('[study]\nscenario = "paper"\noutputs = ["swept_area_m2", "torque_cost"]\nchunk_size = 2\n'
               '[parameters]\nk3 = [1.5e-3, 2.6e-3, 5e-3, 0.0]\ntf = {start = 0.4, stop = 0.9, num = 25}\n')


def _cli(*args):
    return [sys.executable, "-m", "flatarm.cli", *args]


def _finished(out: Path, last: list) -> int:
    """Points finished in the result ``out`` (its file and journal), read again only once one of them changed.

    ``last``: ``[what the files looked like, points]`` of the previous read, updated.  A read is some 25 ms of CPU;
    read every 50 ms, it took a third of a core from the study being watched on a 2-core machine.
    """
    from flatarm.analysis.executors import journal_files

    if not out.exists():
        return 0
    stat = out.stat()
    looks = (stat.st_ino, stat.st_mtime_ns, stat.st_size, tuple(p.name for p in journal_files(out)))
    if last and last[0] == looks:
        return last[1]
    done = int((load_dataset(out)["status"].values != 0).sum())
    last[:] = [looks, done]
    return done


def _kill_part_way(cmd, out: Path, at_least: int):
    """Start ``cmd``, SIGKILL it once ``out`` holds ``at_least`` finished points; return its descendants."""
    import psutil

    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, done, children, last = time.monotonic() + 120, 0, [], []
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        try:
            children = psutil.Process(proc.pid).children(recursive=True) or children
            done = _finished(out, last)
        except (FlatarmError, psutil.Error):
            continue
        if done >= at_least:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return done, children


def _no_process_left(children, timeout: float = 15.0) -> list[int]:
    import psutil

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = [c.pid for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
        if not alive:
            return []
        time.sleep(0.05)  # they go within a poll of their watch (PARENT_POLL_S = 0.25 s), Dask's at once
    return alive


@pytest.fixture(scope="module")
def mixed_clean(tmp_path_factory):
    """MIXED_STUDY run uninterrupted, serially: the reference of every executor's kill and resume (one run, while the
    first of them waits for the study it kills); ``.result()`` is its file."""
    folder = tmp_path_factory.mktemp("mixed")
    study_file = folder / "s.toml"
    study_file.write_text(MIXED_STUDY)
    def clean():
        run_study(load_study(study_file), folder / "clean.nc", workers=1)
        return folder / "clean.nc"

    future = in_background(clean)
    yield future
    future.result()  # finished, whatever the tests did


@pytest.mark.slow
@pytest.mark.parametrize("flags", [["--workers", "1"], ["--workers", "2"], ["--workers", "2", "--scheduler", "local"]],
                         ids=["serial", "processes", "dask"])
def test_kill_resume_equals_uninterrupted_with_messages(tmp_path, flags, mixed_clean, capsys, request):
    """kill -9 part-way, --resume: the file equals an uninterrupted run, failure messages whole; no orphans."""
    from flatarm.cli import main

    study_file = tmp_path / "s.toml"
    study_file.write_text(MIXED_STUDY)
    out = tmp_path / "r.nc"
    done, children = _kill_part_way(_cli("study", "run", str(study_file), "--out", str(out), "--quiet",
                                         "--checkpoint", "0", *flags), out, at_least=6)
    assert 0 < done < 100, "the study was not caught part-way"
    assert _no_process_left(children) == [], "worker processes outlived the killed study"
    # the resume in this process (what is killed is the process above), on the same executor; Dask's on the module's
    # cluster, by its address (the killed run started a LocalCluster of its own)
    again = [request.getfixturevalue("dask_cluster") if flag == "local" else flag for flag in flags]
    assert main(["study", "run", str(study_file), "--out", str(out), "--quiet", "--resume", *again]) == 0, (
        capsys.readouterr().err)
    resumed, reference = load_dataset(out), load_dataset(mixed_clean.result())
    assert resumed.equals(reference)
    failed = resumed["message"].values[3]  # k3 = 0: every point fails with the whole reason
    assert all(m == "FlatarmError: stiffness[0] = 0.0 must be finite and > 0 N m/rad" for m in failed)


def test_fingerprint_covers_smoothness_and_obstacles_by_content(paper, tmp_path):
    from dataclasses import replace

    from flatarm.analysis.study import fingerprint
    from flatarm.geometry.obstacles import Obstacle

    base = Study(scenario=paper, parameters={"tf": (0.6,)}, outputs=("torque_cost",))
    box = Obstacle(((0.2, 0.2), (0.3, 0.2), (0.3, 0.3)))
    other_box = Obstacle(((0.2, 0.2), (0.3, 0.2), (0.3, 0.31)))
    variants = [replace(base, scenario=replace(paper, smoothness=(6, 2))),
                replace(base, scenario=replace(paper, obstacles=(box,))),
                replace(base, obstacles=(box,)), replace(base, obstacles=(other_box,))]
    prints = {fingerprint(s) for s in [base] + variants}
    assert len(prints) == 1 + len(variants)
    out = tmp_path / "a.nc"
    run_study(base, out, workers=1)
    with pytest.raises(FlatarmError, match="holds a different study"):
        run_study(variants[0], out, workers=1, resume=True)


def test_second_writer_is_refused(paper, tmp_path):
    from flatarm.analysis.executors import OutputLock

    out = tmp_path / "a.nc"
    study = Study(scenario=paper, parameters={"tf": (0.6,)}, outputs=("torque_cost",))
    with (OutputLock(out),  # another process writing the same file
          pytest.raises(FlatarmError, match="is being written by another flatarm process")):
        run_study(study, out, workers=1)
    run_study(study, out, workers=1)  # the lock is released with its holder
    assert not (tmp_path / "a.nc.lock").exists()


def test_second_writer_process_is_refused(tmp_path, capsys):
    """A writer holds the result's lock (here this test's process, so no race with a study that ends first): a
    second `flatarm study run` on the same result is refused in one line, exit 2, and the lock still works after."""
    study_file = tmp_path / "s.toml"
    study_file.write_text(JOURNAL_STUDY)  # what it computes is not looked at: the cheapest study of the module's
    out = tmp_path / "r.nc"
    with OutputLock(out):
        second = subprocess.run(_cli("study", "run", str(study_file), "--out", str(out), "--quiet", "--workers",
                                     "1", "--resume"), capture_output=True, text=True)
    assert second.returncode == 2
    assert "is being written by another flatarm process" in second.stderr and second.stderr.count("\n") == 1
    from flatarm.cli import main

    # the lock released by its holder (this process) and the refused process: a run takes it (here: no process of
    # its own needed)
    assert main(["study", "run", str(study_file), "--out", str(out), "--quiet", "--workers", "1"]) == 0, (
        capsys.readouterr().err)


def test_degenerate_point_does_not_stop_the_study(paper, tmp_path):
    """q_end = q_start raised ZeroDivisionError and crashed every run and resume."""
    study = Study(scenario=paper, parameters={"q_end": (paper.q_start, paper.q_end), "tf": (0.6,)},
                  outputs=("swept_area_m2", "area_reduction_pct"))
    ds = run_study(study, tmp_path / "d.nc", workers=1)
    assert (ds["status"].values == STATUS_OK).all()
    assert ds["swept_area_m2"].values[0, 0] == 0.0 and np.isnan(ds["area_reduction_pct"].values[0, 0])
    assert ds["swept_area_m2"].values[1, 0] > 0.1


def test_every_exception_becomes_the_points_status(paper, monkeypatch):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(sys.modules["flatarm.analysis.study"], "evaluate", broken)  # the name study calls
    from flatarm.analysis.study import evaluate_point

    outputs, status, message = evaluate_point(Study(scenario=paper, parameters={"tf": (0.6,)}), 0)
    assert (outputs, status, message) == ({}, STATUS_FAILED, "ZeroDivisionError: float division by zero")


def test_study_where_every_point_failed_exits_nonzero(tmp_path, capsys):
    from flatarm.cli import main

    f = tmp_path / "s.toml"
    f.write_text('[study]\noutputs = ["torque_cost"]\n[parameters]\nk3 = [0.0, -1.0]\n')
    assert main(["study", "run", str(f), "--out", str(tmp_path / "s.nc"), "--workers", "1", "--quiet"]) == 1
    assert "every one of the 2 points failed" in capsys.readouterr().err
    assert main(["map", "--tf", "0.5:0.6:2", "--period", "0.7:0.8:2", "--rtol", "0", "--out",
                 str(tmp_path / "m.nc")]) == 2
    assert "rtol = 0.0 must be a number in [1e-12, 0.1]" in capsys.readouterr().err


def test_underflow_is_not_a_failure(paper):
    """tf = 200 s failed in a study (np.errstate(all='raise') turned underflow into an error) and worked alone."""
    from flatarm.analysis.study import evaluate_point

    outputs, status, message = evaluate_point(Study(scenario=paper, parameters={"tf": (200.0,)},
                                                    outputs=("torque_cost", "swept_area_m2")), 0)
    assert status == STATUS_OK, message
    assert outputs["swept_area_m2"] > 0.19


# ---------------------------------------------------------------------------
# issue 19: a damaged result is named and never overwritten; a dead worker is one line with the resume command

#: 120 quick points and 8 outputs: a result of about 38 kB, so that offset 30000 (the issue's) lies inside it.
DAMAGE_STUDY = ('[study]\nscenario = "paper"\noutputs = ["torque_cost", "peak_torque_nm", "rms_torque_nm", "energy_j", '
                '"peak_speed_rad_s", "final_joint_error_rad", "max_abs_passive_rad", "natural_period_s"]\n'
                'chunk_size = 8\n[parameters]\nk3 = [1.5e-3, 2.6e-3, 5e-3, 0.0]\n'
                'tf = {start = 0.4, stop = 0.9, num = 30}\n')


@pytest.fixture(scope="module")
def damage_result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("damage")
    study_file = folder / "s.toml"
    study_file.write_text(DAMAGE_STUDY)
    run_study(load_study(study_file), folder / "s.nc", workers=1)
    return study_file, folder / "s.nc"


def _damaged(clean: Path, damage: str) -> bytes:
    """The bytes of ``clean`` with one kind of damage."""
    import h5py

    data = bytearray(clean.read_bytes())
    with h5py.File(clean, "r") as f:
        raw, header = f["torque_cost"].id.get_offset(), h5py.h5o.get_info(f["torque_cost"].id).addr
    at = {"zeros at 30000": 30000, "zeros in raw values": raw, "zeros in an object header": header + 16}.get(damage)
    if at is None:
        return bytes(data[:len(data) // 2])  # truncated
    assert len(data) > at + 4 and data[at:at + 4] != bytes(4), "the damage would change nothing"
    data[at:at + 4] = bytes(4)
    return bytes(data)


@pytest.mark.parametrize("damage", ["zeros at 30000", "zeros in raw values", "zeros in an object header", "truncated"])
def test_a_damaged_result_is_named_and_never_overwritten(damage_result, tmp_path, capsys, damage):
    """Resume gave 'RuntimeError: Link iteration failed', or read damaged values and wrote them back over the file."""
    from flatarm.cli import main

    study_file, clean = damage_result
    out = tmp_path / "s.nc"
    damaged = _damaged(clean, damage)
    out.write_bytes(damaged)
    for argv in (["study", "run", str(study_file), "--out", str(out), "--workers", "1", "--quiet", "--resume"],
                 ["study", "plot", str(out), "--out", str(tmp_path / "plots")]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert err.startswith(f"flatarm: error: {out} is damaged or not a flatarm result (")
        assert f"it was left untouched: move it away (mv {out} {out}.damaged) or write to another file (--out)" in err
        assert out.read_bytes() == damaged  # hours of work, maybe: never overwritten
    assert load_dataset(clean)["torque_cost"].notnull().sum() == 90  # the undamaged file reads (k3 = 0 fails)


#: A study slow enough (areas to 1e-6: 0.03-0.09 s a point since issue 23, 3 s of CPU for the 60 of them; k3 = 0 fails
#: at once) that the pool is still busy when the first points are written (a worker killed once the pool has finished
#: every chunk loses nothing).
WORKER_STUDY = ('[study]\nscenario = "paper"\noutputs = ["swept_area_m2", "torque_cost"]\nchunk_size = 2\nrtol = 1e-6\n'
                '[parameters]\nk3 = [1.5e-3, 2.6e-3, 5e-3, 0.0]\ntf = {start = 0.4, stop = 0.9, num = 20}\n')


@pytest.mark.slow
def test_a_killed_worker_is_one_line_with_the_resume_command(tmp_path, capsys):
    """kill -9 of one pool worker gave a BrokenProcessPool traceback; the finished chunks are kept, resume finishes."""
    import psutil

    study_file = tmp_path / "s.toml"
    study_file.write_text(WORKER_STUDY)
    out = tmp_path / "r.nc"
    argv = ["study", "run", str(study_file), "--out", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(_cli(*argv), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline, workers, last = time.monotonic() + 120, [], []
    while time.monotonic() < deadline and proc.poll() is None and not workers:
        time.sleep(0.05)
        try:
            if _finished(out, last) >= 2:
                workers = [p for p in psutil.Process(proc.pid).children(recursive=True)
                           if any("spawn_main" in part for part in p.cmdline())]  # not the resource tracker
        except (FlatarmError, psutil.Error):
            continue
    assert workers, "the study was not caught part-way"
    workers[0].send_signal(signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    partial = load_dataset(out)
    finished = partial["status"].values != 0
    assert proc.returncode == 2 and "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith("flatarm: error: a worker process died (killed, or out of memory); the "
                          f"{int(finished.sum())} of 80 points finished are kept in {out}; resume the study to "
                          f"evaluate the rest: flatarm {' '.join(argv)} --resume\n"), err
    assert 2 <= finished.sum() < 80
    from flatarm.cli import main

    assert main([*argv, "--resume"]) == 0, capsys.readouterr().err  # the command the message gives, in this process
    ds = load_dataset(out)
    assert (ds["status"].values != 0).all() and (ds["status"].values[:3] == STATUS_OK).all()
    np.testing.assert_array_equal(ds["swept_area_m2"].values[finished], partial["swept_area_m2"].values[finished])


def test_a_study_grid_is_bounded_by_memory(paper, tmp_path):
    """num = 10**12 in a study file, or --tf 0.3:1:1000000000000, raised numpy's MemoryError from linspace."""
    from flatarm.analysis.study import parse_range

    path = tmp_path / "s.toml"
    path.write_text("[parameters]\ntf = {start = 0.4, stop = 0.8, num = 1000000000000}\n")
    with pytest.raises(ConfigError, match=rf"^{path} \[parameters\]: tf: num = 1000000000000 must be <= 10000000$"):
        load_study(path)
    with pytest.raises(FlatarmError, match=r"^the grid 10000 x 1001 = 10010000 points must be at most 10000000"):
        Study(paper, {"tf": tuple(np.linspace(0.4, 0.8, 10_000)), "damping_ratio": tuple(np.linspace(0, 0.1, 1001))})
    edge = Study(paper, {"tf": tuple(np.linspace(0.4, 0.8, 10_000)), "damping_ratio": tuple(np.linspace(0, 0.1, 1000))})
    from flatarm.model.parameters import MAX_STUDY_POINTS

    assert edge.size == MAX_STUDY_POINTS  # built, not run
    with pytest.raises(FlatarmError, match=r"^--tf = .*: N = 1000000000000 must be in \[1, 10000000\] \(the most"):
        parse_range("0.3:1:1000000000000", "tf")
    assert len(parse_range("0.3:1:3", "tf")) == 3


# ---------------------------------------------------------------------------
# issue 23: a checkpoint writes the points it adds (the journal), not the whole result; kill -9 keeps the journal

#: 60 cheap points in chunks of 4 (a serial run keeps the chunk size: 15 chunks).
JOURNAL_STUDY = ('[study]\nscenario = "paper"\noutputs = ["torque_cost", "peak_torque_nm"]\nchunk_size = 4\n'
                 '[parameters]\nk3 = [2e-3, 2.6e-3, 5e-3]\ntf = {start = 0.4, stop = 0.9, num = 20}\n')
#: A study run in a process that dies as by kill -9 (``os._exit``: no cleanup, no last snapshot) once
#: ``sys.argv[3]`` points are done, with no snapshot but the first: every point it keeps is in the journal.
DIE_PART_WAY = """
import os, sys
import flatarm.analysis.executors as executors
from flatarm.analysis.study import load_study, run_study
executors.SNAPSHOT_COST_RATIO = float("inf")
done = 0
def progress(n, total):
    global done
    done += n
    if done >= int(sys.argv[3]):
        os._exit(9)
run_study(load_study(sys.argv[1]), sys.argv[2], workers=1, write_every=0.0, progress=progress)
"""


@pytest.fixture(scope="module")
def journal_study(tmp_path_factory):
    """JOURNAL_STUDY's file and its uninterrupted result (read only by the tests)."""
    folder = tmp_path_factory.mktemp("journal")
    study_file = folder / "j.toml"
    study_file.write_text(JOURNAL_STUDY)
    clean = folder / "clean.nc"
    run_study(load_study(study_file), clean, workers=1)
    return study_file, clean


def _die_part_way(study_file: Path, out: Path, points: int) -> None:
    proc = subprocess.run([sys.executable, "-c", DIE_PART_WAY, str(study_file), str(out), str(points)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 9, proc.stderr[-2000:]


def test_a_checkpoint_writes_the_points_it_adds_not_the_whole_result(journal_study, tmp_path, monkeypatch):
    """Every checkpoint rewrote the whole NetCDF: O(points) each, 0.7 s at a million points, every second."""
    import flatarm.analysis.executors as executors
    import flatarm.analysis.study as batch

    study_file, clean = journal_study
    rewrites, journaled = [], []
    write_dataset, write_journal = batch.write_dataset, executors.write_journal
    monkeypatch.setattr(batch, "write_dataset", lambda ds, path: rewrites.append(path) or write_dataset(ds, path))
    monkeypatch.setattr(executors, "write_journal", lambda out, seq, fp, columns: journaled.append(
        columns["index"].copy()) or write_journal(out, seq, fp, columns))
    monkeypatch.setattr(executors, "SNAPSHOT_COST_RATIO", float("inf"))  # the snapshots a slow machine may add
    out = tmp_path / "j.nc"
    run_study(load_study(study_file), out, workers=1, write_every=0.0)
    assert len(rewrites) == 2  # the start and the end
    assert [len(i) for i in journaled] == [4] * 15  # every chunk, as it finished
    assert sorted(np.concatenate(journaled)) == list(range(60))  # each point once
    assert not executors.journal_folder(out).exists()  # the end's snapshot holds the journal's points
    assert load_dataset(out).identical(load_dataset(clean))


def test_the_journal_is_bounded_in_files(journal_study, tmp_path, monkeypatch):
    """However cheap snapshots are made to look, one comes once the journal holds JOURNAL_FILES_MAX files."""
    import flatarm.analysis.executors as executors
    import flatarm.analysis.study as batch

    study_file, clean = journal_study
    rewrites, most = [], []
    write_dataset = batch.write_dataset

    def counted(ds, path):
        most.append(len(executors.journal_files(path)))
        rewrites.append(path)
        return write_dataset(ds, path)

    monkeypatch.setattr(batch, "write_dataset", counted)
    monkeypatch.setattr(executors, "SNAPSHOT_COST_RATIO", float("inf"))
    monkeypatch.setattr(executors, "JOURNAL_FILES_MAX", 4)
    out = tmp_path / "j.nc"
    run_study(load_study(study_file), out, workers=1, write_every=0.0)
    assert len(rewrites) == 2 + 15 // 5  # the start, the end, and one after every 4 journal files (the 5th chunk)
    assert max(most) == 4
    assert load_dataset(out).identical(load_dataset(clean))


def test_kill_9_keeps_the_journal_and_resume_evaluates_only_the_rest(journal_study, tmp_path):
    from flatarm.analysis.executors import journal_files
    from flatarm.base.io import read_netcdf

    study_file, clean = journal_study
    out = tmp_path / "j.nc"
    _die_part_way(study_file, out, 24)
    assert (read_netcdf(out)["status"].values == 0).all()  # the snapshot: the study's start
    assert len(journal_files(out)) == 6  # 6 chunks of 4
    partial = load_dataset(out)
    finished = partial["status"].values != 0
    assert finished.sum() == 24
    reference = load_dataset(clean)
    for name in ("torque_cost", "peak_torque_nm", "status"):
        np.testing.assert_array_equal(partial[name].values[finished], reference[name].values[finished])
    evaluated = []
    resumed = run_study(load_study(study_file), out, workers=1, resume=True, progress=lambda n, _: evaluated.append(n))
    assert sum(evaluated) == 36
    assert resumed.identical(reference) and load_dataset(out).identical(reference)
    assert journal_files(out) == []


def test_a_damaged_journal_file_is_named_and_never_overwritten(journal_study, tmp_path, capsys):
    from flatarm.analysis.executors import journal_files
    from flatarm.cli import main

    study_file, _ = journal_study
    out = tmp_path / "j.nc"
    _die_part_way(study_file, out, 12)
    damaged = journal_files(out)[1]
    data = damaged.read_bytes()
    damaged.write_bytes(data[:len(data) // 2])
    before = {p: p.read_bytes() for p in [out, *journal_files(out)]}
    for argv in (["study", "run", str(study_file), "--out", str(out), "--workers", "1", "--quiet", "--resume"],
                 ["study", "plot", str(out), "--out", str(tmp_path / "plots")]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert err.startswith(f"flatarm: error: {damaged} is damaged or not a journal of {out} ("), err
        assert f"move it away (mv {damaged} {damaged}.damaged) and resume the study" in err
    assert {p: p.read_bytes() for p in [out, *journal_files(out)]} == before
    damaged.rename(damaged.with_name(damaged.name + ".damaged"))  # as the message says: its 4 points again
    evaluated = []
    run_study(load_study(study_file), out, workers=1, resume=True, progress=lambda n, _: evaluated.append(n))
    assert sum(evaluated) == 60 - 8


class _Stop(Exception):
    """Raised by a progress callback: the study in this process stops part-way."""


def _first_journal_file(study_file: Path, out: Path, monkeypatch) -> bytes:
    """The first journal file (its first chunk) of the study ``study_file`` writing ``out``: the same file as a
    :data:`DIE_PART_WAY` process leaves, written by a run in this process stopped after that chunk."""
    import flatarm.analysis.executors as executors

    monkeypatch.setattr(executors, "SNAPSHOT_COST_RATIO", float("inf"))  # as DIE_PART_WAY: no snapshot but the first
    first = []

    def progress(n, total):  # called once the chunk is stored and journaled
        first.append(executors.journal_files(out)[0].read_bytes())
        raise _Stop

    with pytest.raises(_Stop):
        run_study(load_study(study_file), out, workers=1, write_every=0.0, progress=progress)
    return first[0]


def test_a_journal_of_another_study_is_refused(journal_study, tmp_path, monkeypatch):
    from flatarm.analysis.executors import journal_folder
    from flatarm.base.errors import ResultFileError

    study_file, _ = journal_study
    out, other = tmp_path / "j.nc", tmp_path / "other.nc"
    _die_part_way(study_file, out, 8)
    other_file = tmp_path / "other.toml"
    other_file.write_text(JOURNAL_STUDY.replace("num = 20", "num = 21"))
    stray = journal_folder(out) / "000000099.npz"
    stray.write_bytes(_first_journal_file(other_file, other, monkeypatch))  # 4 points of another study
    with pytest.raises(ResultFileError, match=rf"^{stray} is damaged or not a journal of {out} \(its points are "
                                              r"of another study than the result's\)"):
        load_dataset(out)
    out.unlink()
    with pytest.raises(FlatarmError, match=rf"^{out} is gone but its journal {journal_folder(out)} is not"):
        run_study(load_study(study_file), out, workers=1, resume=True)
    with pytest.raises(FlatarmError, match=rf"^{out} exists: pass resume=True"):
        run_study(load_study(study_file), out, workers=1)


@pytest.mark.slow
def test_kill_9_of_a_dask_study_keeps_every_point_it_showed(tmp_path, capsys, dask_cluster):
    """kill -9 of a LocalCluster study at its default checkpoint (1 s): every point seen in the result before the
    kill is kept (file and journal), no worker outlives it, and --resume finishes it equal to an uninterrupted run."""
    study_file = tmp_path / "s.toml"
    study_file.write_text(JOURNAL_STUDY.replace("num = 20", "num = 150"))  # 450 points
    out, clean = tmp_path / "r.nc", tmp_path / "clean.nc"
    argv = ["study", "run", str(study_file), "--out", str(out), "--quiet", "--scheduler", "local", "--workers", "2"]
    clean_run = in_background(run_study, load_study(study_file), clean, workers=1)
    seen, children = _kill_part_way(_cli(*argv), out, at_least=100)
    assert 100 <= seen < 450, "the study was not caught part-way"
    assert _no_process_left(children) == [], "worker processes outlived the killed study"
    kept = int((load_dataset(out)["status"].values != 0).sum())
    assert seen <= kept < 450
    from flatarm.cli import main

    # resumed in this process (the kill was of the one above), on the module's Dask cluster, by its address
    again = [dask_cluster if arg == "local" else arg for arg in argv]
    assert main([*again, "--resume"]) == 0, capsys.readouterr().err
    clean_run.result()
    assert load_dataset(out).identical(load_dataset(clean))


def test_a_study_of_the_closed_loop_is_its_evaluation_at_each_point(paper):
    """Issue 21: ``Study(motion='closed-loop')`` runs the scenario's controller at every point."""
    from dataclasses import replace

    from flatarm import evaluate
    from flatarm.analysis.study import evaluate_point
    from flatarm.control import ControlSettings
    from flatarm.model.limits import Limits

    scenario = replace(paper, limits=Limits(torque_nm=(0.7, 0.3)), control=ControlSettings(rate_hz=500.0))
    study = Study(scenario=scenario, parameters={"stiffness": (2.0e-3, 3.0e-3)}, outputs=("peak_torque_nm",
                  "final_joint_error_rad"), motion="closed-loop")
    for index, stiffness in enumerate((2.0e-3, 3.0e-3)):
        outputs, status, message = evaluate_point(study, index)
        assert status == STATUS_OK, message
        direct = evaluate(scenario.with_changes(stiffness=stiffness), samples=2, area=False,
                          motion="closed-loop").summary()
        assert outputs["peak_torque_nm"] == direct["peak_torque_nm"] and outputs["peak_torque_nm"][1] <= 0.3 + 1e-9
