"""Benchmark: studies at scale on a Dask LocalCluster (issue 23): per-point overhead, client memory, kill -9 + resume.

Run:  python benchmarks/bench_scale.py [--cheap 10000 100000] [--area 10000] [--workers 2] [--kill-resume 10000]
      [--json results.json]

Every configuration runs in its own client process (so each peak RSS is its own), which

* times the serial per-point cost of the very function the workers run (``batch.evaluate_point`` on a fixed random
  sample of the grid's points, in the client process, before and after the cluster run: the mean of the two);
* runs ``run_study(study, out, workers=2, scheduler="local")``: a loopback ``LocalCluster`` of 2 single-threaded
  worker processes, the result written to NetCDF as chunks finish;
* samples, every 20 ms, the client's RSS (psutil; the LocalCluster's scheduler runs in the client process, so its
  memory is counted), and at the first and the last chunk's arrival the CPU time of the client and of every
  descendant process (the nannies and workers);
* checks every sampled point of the cluster's result against its serial evaluation (the error column: it must be 0,
  bit for bit, for a point is a pure function of its parameters).

The per-point overhead is (wall per point on the cluster x cores) / (serial per-point cost) - 1, where the wall per
point is taken between the first and the last chunk's arrival (the cluster's start and close, a fixed cost of a few
seconds, are reported apart), and also in CPU time, (workers' + client's CPU) / (points x serial CPU per point) - 1,
over the same window, which other processes on a shared machine inflate less.

``--kill-resume N`` runs the cheap study of N points through the command line (``flatarm study run FILE.toml --out
RESULT.nc --scheduler local --checkpoint 1``), sends it SIGKILL once about 40 % of the points are in the result,
checks that no worker outlived it, counts the points kept, resumes with ``--resume`` and compares the result with an
uninterrupted run of the same study (they must be equal).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # as Dask's nannies set for workers
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import psutil  # noqa: E402

CHEAP = ("torque_cost", "peak_torque_nm")
AREA = ("swept_area_m2", "swept_area_rel_error", "torque_cost", "peak_torque_nm")
#: Stiffness values of every grid (N m/rad); the motion times make up the rest of the points.
N_STIFFNESS = 100
SAMPLE_S = 0.02


def grid(points: int) -> dict:
    """A (stiffness, tf) grid of ``points`` points (a multiple of 100) around the paper arm's."""
    return {"stiffness": tuple(np.linspace(1.5e-3, 5e-3, N_STIFFNESS)),
            "tf": tuple(np.linspace(0.4, 0.9, points // N_STIFFNESS))}


def study_toml(points: int, outputs, chunk_size: int, name: str) -> str:
    """The study as a TOML file for ``flatarm study run`` (the same fingerprint as :func:`make_study`)."""
    g = grid(points)
    rows = "\n".join(f"{k} = [{', '.join(repr(float(v)) for v in vals)}]" for k, vals in g.items())
    return (f'[study]\nname = "{name}"\nscenario = "paper"\noutputs = {json.dumps(list(outputs))}\n'
            f"chunk_size = {chunk_size}\n[parameters]\n{rows}\n")


def make_study(points: int, outputs, chunk_size: int, name: str):
    from flatarm import load_preset
    from flatarm.analysis.study import Study

    return Study(load_preset("paper"), grid(points), outputs=tuple(outputs), chunk_size=chunk_size, name=name)


class Sampler:
    """A thread sampling the client's RSS every :data:`SAMPLE_S` seconds; its own CPU time is taken off the client's."""

    def __init__(self):
        self.proc = psutil.Process()
        self.peak_rss = self.proc.memory_info().rss
        self.thread_id = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        self.thread_id = threading.get_native_id()
        while not self._stop.is_set():
            self.peak_rss = max(self.peak_rss, self.proc.memory_info().rss)
            time.sleep(SAMPLE_S)

    def own_cpu(self) -> float:
        """CPU seconds of the sampling thread itself."""
        return sum(t.user_time + t.system_time for t in self.proc.threads() if t.id == self.thread_id)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


class SteadyWindow:
    """The progress callback of a run: time, points, client CPU and every descendant thread's CPU at the first and
    the last chunk's arrival."""

    def __init__(self, sampler: Sampler):
        self.sampler, self.done, self.ends = sampler, 0, []

    def progress(self, n: int, todo: int) -> None:
        self.done += n
        if not self.ends or self.done == todo:
            proc = self.sampler.proc
            threads = {}
            for child in proc.children(recursive=True):
                with contextlib.suppress(psutil.Error):
                    threads.update({(child.pid, t.id): t.user_time + t.system_time for t in child.threads()})
            client = sum(proc.cpu_times()[:2]) - self.sampler.own_cpu()
            self.ends.append((time.perf_counter(), self.done, client, threads))

    def summary(self) -> dict:
        """Seconds a point, over the window: wall, client CPU, workers' CPU (all threads, and the busiest thread of
        each process: the one evaluating chunks)."""
        (t0, n0, client0, threads0), (t1, n1, client1, threads1) = self.ends[0], self.ends[-1]
        points = n1 - n0  # the points arriving after the first chunk, over the time they took
        spent = {key: cpu - threads0.get(key, 0.0) for key, cpu in threads1.items()}
        busiest = {}
        for (pid, _), cpu in spent.items():
            busiest[pid] = max(busiest.get(pid, 0.0), cpu)
        return dict(wall=(t1 - t0) / points, client=(client1 - client0) / points, workers=sum(spent.values()) / points,
                    compute=sum(busiest.values()) / points)


def serial_cost(study, sample) -> tuple[float, float, list]:
    """Serial wall and CPU seconds per point of ``evaluate_point`` over ``sample``, and the points' outputs."""
    from flatarm.analysis.study import evaluate_point

    t0, c0 = time.perf_counter(), time.process_time()
    results = [evaluate_point(study, int(i)) for i in sample]
    return (time.perf_counter() - t0) / len(sample), (time.process_time() - c0) / len(sample), results


def max_difference(ds, study, sample, serial) -> float:
    """Largest absolute difference between the cluster's result and the serial evaluation at ``sample``."""
    worst = 0.0
    for i, (outputs, status, _) in zip(sample, serial):
        idx = np.unravel_index(int(i), study.shape)
        if int(ds["status"].values[idx]) != status:
            return float("inf")
        for name, value in outputs.items():
            got = np.asarray(ds[name].values[idx], dtype=float)
            worst = max(worst, float(np.max(np.abs(got - np.asarray(value, dtype=float)))))
    return worst


def run_child(points: int, kind: str, workers: int, chunk_size: int, n_sample: int, out: Path,
              scheduler: str | None) -> dict:
    """One configuration in this (fresh) client process; returns its measurements."""
    from flatarm.analysis.study import run_study

    outputs = CHEAP if kind == "cheap" else AREA
    study = make_study(points, outputs, chunk_size, f"{kind}-{points}")
    sample = np.random.default_rng(0).choice(study.size, min(n_sample, study.size), replace=False)
    serial_cost(study, sample[:5])  # imports and caches warm
    before = serial_cost(study, sample)
    sampler = Sampler()
    window = SteadyWindow(sampler)
    t0 = time.perf_counter()
    ds = run_study(study, out, workers=workers, scheduler=scheduler, progress=window.progress)
    wall = time.perf_counter() - t0
    sampler.stop()
    after = serial_cost(study, sample)
    serial_wall = (before[0] + after[0]) / 2
    serial_cpu = (before[1] + after[1]) / 2
    steady = window.summary()
    return dict(
        kind=kind, points=points, workers=workers, scheduler=scheduler or "processes", chunk_size=chunk_size,
        sample=n_sample,
        ok=int((ds["status"].values == 1).sum()),
        serial_ms=serial_wall * 1e3, serial_ms_before=before[0] * 1e3, serial_ms_after=after[0] * 1e3,
        serial_cpu_ms=serial_cpu * 1e3,
        wall_s=wall, fixed_s=wall - steady["wall"] * points,
        cluster_ms_x_cores=steady["wall"] * workers * 1e3,
        overhead_wall=steady["wall"] * workers / serial_wall - 1,
        overhead_cpu=(steady["workers"] + steady["client"]) / serial_cpu - 1,
        client_cpu_us_per_point=steady["client"] * 1e6, workers_cpu_ms_per_point=steady["workers"] * 1e3,
        workers_compute_ms_per_point=steady["compute"] * 1e3,
        workers_other_us_per_point=(steady["workers"] - steady["compute"]) * 1e6,
        points_per_s_per_core=1 / (steady["wall"] * workers),
        peak_rss_mib=sampler.peak_rss / 2**20,
        max_abs_difference=max_difference(ds, study, sample, after[2]),
        load_before=os.getloadavg(),
    )


def kill_and_resume(points: int, workers: int, chunk_size: int, folder: Path, reference: Path | None) -> dict:
    """SIGKILL a command-line study part-way; resume it; compare with an uninterrupted run."""
    from flatarm.analysis.study import load_dataset, run_study

    study_file = folder / "kill.toml"
    study_file.write_text(study_toml(points, CHEAP, chunk_size, f"cheap-{points}"))
    out = folder / "kill.nc"
    cli = [sys.executable, "-m", "flatarm.cli", "study", "run", str(study_file), "--out", str(out), "--quiet",
           "--scheduler", "local", "--workers", str(workers), "--checkpoint", "1"]
    proc = subprocess.Popen(cli, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    done, children = 0, []
    while proc.poll() is None:
        time.sleep(0.1)
        try:
            children = psutil.Process(proc.pid).children(recursive=True) or children
            done = int((load_dataset(out)["status"].values != 0).sum()) if out.exists() else 0
        except Exception:
            continue
        if done >= 0.4 * points:
            break
    t_kill = time.perf_counter()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(5)
    orphans = [c.pid for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    kept = int((load_dataset(out)["status"].values != 0).sum())
    t0 = time.perf_counter()
    resumed = subprocess.run(cli + ["--resume"], capture_output=True, text=True)
    resume_wall = time.perf_counter() - t0
    if reference is None:
        reference = folder / "reference.nc"
        from flatarm.analysis.study import load_study

        run_study(load_study(study_file), reference, workers=workers, scheduler="local")
    equal = resumed.returncode == 0 and load_dataset(out).equals(load_dataset(reference))
    return dict(points=points, seen_before_kill=done, kept_after_kill=kept, orphans=orphans, resume_s=resume_wall,
                resume_rc=resumed.returncode, equal_to_uninterrupted=bool(equal), kill_time=t_kill)


def memory_child(points: int, kind: str) -> dict:
    """The client's memory holding a result of ``points`` points (no point evaluated: the values are filled in)
    and writing its snapshot, with Dask imported as in a study's client; peak RSS from the kernel (ru_maxrss)."""
    import resource

    import distributed  # noqa: F401 - the client's baseline imports

    from flatarm.analysis.study import DEFAULT_OUTPUTS, empty_dataset, fingerprint, write_dataset

    outputs = CHEAP if kind == "cheap" else DEFAULT_OUTPUTS
    base = psutil.Process().memory_info().rss / 2**20
    study = make_study(points, outputs, 16, f"memory-{points}")
    ds = empty_dataset(study)
    for name in study.outputs:
        ds[name].values[...] = 0.5  # values as a study leaves them: any floats
    ds["status"].values[...] = 1
    ds.attrs["study_fingerprint"] = fingerprint(study)
    held = psutil.Process().memory_info().rss / 2**20
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        write_dataset(ds, Path(tmp) / "m.nc")
        seconds = time.perf_counter() - t0
        size = (Path(tmp) / "m.nc").stat().st_size
    return dict(kind=f"memory-{kind}", points=points, outputs=len(outputs), baseline_mib=base, held_mib=held,
                peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, snapshot_s=seconds,
                file_bytes_per_point=size / points)


def row(r: dict) -> str:
    return (f"| {r['kind']} | {r['scheduler']} | {r['points']:.0e} | {r['serial_ms']:.2f} ({r['serial_cpu_ms']:.2f}) "
            f"| {r['cluster_ms_x_cores']:.2f} | {r['overhead_wall']:+.1%} | {r['overhead_cpu']:+.1%} "
            f"| {r['workers_compute_ms_per_point']:.2f} + {r['workers_other_us_per_point']:.0f} us "
            f"| {r['client_cpu_us_per_point']:.0f} | {r['points_per_s_per_core']:.1f} "
            f"| {r['wall_s']:.0f} ({r['fixed_s']:.1f}) "
            f"| {r['peak_rss_mib']:.0f} | {r['max_abs_difference']:.0e} | {r['load_before'][0]:.2f} |")


HEADER = ("| output | executor | points | serial ms/pt (CPU) | cluster ms/pt x cores | overhead (wall) "
          "| overhead (CPU) "
          "| workers CPU/pt: compute + other | client CPU us/pt | pts/s/core | wall s (fixed) | client peak RSS MiB "
          "| max abs diff | load |\n" + "| --- " * 14 + "|")


def child_main(args) -> None:
    if args.kind.startswith("memory-"):
        print(json.dumps(memory_child(args.points, args.kind[len("memory-"):])))
        return
    with tempfile.TemporaryDirectory() as tmp:
        result = run_child(args.points, args.kind, args.workers, args.chunk_size, args.sample, Path(tmp) / "r.nc",
                           None if args.processes else "local")
        if args.keep:
            import shutil

            shutil.copy(Path(tmp) / "r.nc", args.keep)
    print(json.dumps(result))


def parse_args() -> argparse.Namespace:
    """The command line (the hidden options are the child's)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cheap", type=int, nargs="*", default=[10_000, 100_000], help="sizes of the cheap study")
    ap.add_argument("--area", type=int, nargs="*", default=[10_000], help="sizes of the study with areas")
    ap.add_argument("--processes-baseline", type=int, nargs="*", default=[10_000],
                    help="sizes of the cheap study run on 2 plain local processes too (no Dask)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=None, help="points per task (default: the study's, 16)")
    ap.add_argument("--kill-resume", type=int, default=10_000, help="points of the kill -9 + resume run (0: none)")
    ap.add_argument("--memory-at", type=int, nargs="*", default=[1_000_000, 10_000_000],
                    help="sizes at which to measure the client's memory holding and writing a result (none evaluated)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--kind", default="cheap", help=argparse.SUPPRESS)
    ap.add_argument("--points", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--sample", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--keep", type=Path, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--processes", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.chunk_size is None:
        from flatarm.analysis.study import Study

        args.chunk_size = Study.__dataclass_fields__["chunk_size"].default
    return args


def run_json_child(cmd: list[str]) -> dict:
    """Run a child of this script; its last line of output as JSON (its stderr and exit status if it failed)."""
    child = subprocess.run(cmd, capture_output=True, text=True)
    if child.returncode:
        print(child.stderr[-3000:])
        raise SystemExit(child.returncode)
    return json.loads(child.stdout.strip().splitlines()[-1])


def run_studies(args, folder: Path, results: list[dict]) -> Path | None:
    """Each configured study in a child, its row printed; the kept result of the kill-resume size (or None)."""
    configs = [("cheap", n, "local") for n in args.cheap] + [("cheap", n, "processes") for n in args.processes_baseline]
    configs += [("area", n, "local") for n in args.area]
    reference = None
    for kind, points, executor in configs:
        keep = folder / f"{kind}-{points}-{executor}.nc"
        cmd = [sys.executable, __file__, "--child", "--kind", kind, "--points", str(points), "--workers",
               str(args.workers), "--chunk-size", str(args.chunk_size), "--sample", "300" if kind == "cheap" else "60",
               "--keep", str(keep)] + (["--processes"] if executor == "processes" else [])
        results.append(run_json_child(cmd))
        print(row(results[-1]), flush=True)
        if kind == "cheap" and points == args.kill_resume and executor == "local":
            reference = keep
    return reference


def measure_memory(args, results: list[dict]) -> None:
    """The client's memory at each ``--memory-at`` size, for the cheap and the default outputs, printed."""
    for points in args.memory_at:
        for kind in ("cheap", "default"):
            m = run_json_child([sys.executable, __file__, "--child", "--kind", f"memory-{kind}", "--points",
                                str(points)])
            results.append(m)
            print(f"client memory, {m['points']:.0e} points of {m['outputs']} outputs ({kind}), none evaluated: "
                  f"{m['baseline_mib']:.0f} MiB with the imports, {m['held_mib']:.0f} MiB holding the result, peak "
                  f"{m['peak_mib']:.0f} MiB writing its snapshot ({m['snapshot_s']:.1f} s, "
                  f"{m['file_bytes_per_point']:.0f} B a point)", flush=True)


def main() -> None:
    args = parse_args()
    if args.child:
        return child_main(args)
    import flatarm

    print(f"python {platform.python_version()}, {os.cpu_count()} cores, {platform.machine()}, flatarm at "
          f"{Path(flatarm.__file__).parent}; uptime: {os.getloadavg()}")
    print(HEADER)
    results = []
    folder = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    reference = run_studies(args, folder, results)
    measure_memory(args, results)
    if args.kill_resume:
        kr = kill_and_resume(args.kill_resume, args.workers, args.chunk_size, folder, reference)
        results.append(dict(kind="kill-resume", **kr))
        print(f"kill -9 + resume, {kr['points']} points: {kr['seen_before_kill']} seen in the result before the "
              f"kill, {kr['kept_after_kill']} kept after it, orphans {kr['orphans']}, resume {kr['resume_s']:.1f} s "
              f"(exit {kr['resume_rc']}), equal to the uninterrupted run: {kr['equal_to_uninterrupted']}")
    print(f"uptime after: {os.getloadavg()}")
    import shutil

    shutil.rmtree(folder, ignore_errors=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
