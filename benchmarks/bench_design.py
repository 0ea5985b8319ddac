"""Benchmark: the design search of the shipped work cell (``flatarm design --preset paper-cell``).

Run:  python benchmarks/bench_design.py [--workers 2]

The baseline is the same search done without the physics' scaling: a 2-D grid over (natural period,
tf) of the same resolution in tf / T and in tf (48 x 24 points evaluated by the study engine), then the
best feasible grid point; flatarm scans tf / T alone (48 points), refines it and verifies the winner.
Both run in this process on the same machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from flatarm import load_preset
from flatarm.analysis.design import RATIO_RANGE, SCAN_POINTS, design_search
from flatarm.analysis.study import Study, run_study


def baseline(cell, workers: int) -> tuple[float, int]:
    """A 2-D (T, tf) grid of the cell: the best feasible torque cost and the points evaluated."""
    tfs = np.linspace(cell.tf / 2, cell.tf, 24)
    ratios = np.geomspace(*RATIO_RANGE, SCAN_POINTS)
    periods = tuple(np.unique(np.round(np.outer(1 / ratios, tfs).ravel(), 6))[:: 24])
    study = Study(scenario=cell, parameters={"natural_period": periods, "tf": tuple(tfs)},
                  outputs=("collision", "min_clearance_m", "peak_torque_nm", "torque_cost"), chunk_size=8)
    with tempfile.TemporaryDirectory() as tmp:
        ds = run_study(study, Path(tmp) / "grid.nc", workers=workers)
    ok = (ds.min_clearance_m >= cell.limits.clearance_m) & (ds.peak_torque_nm <= np.asarray(cell.limits.torque_nm)).all(
        "motor")
    return float(ds.torque_cost.where(ok).min()), study.size


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, {platform.machine()}; workers {args.workers}")
    cell = load_preset("paper-cell")
    t0 = time.perf_counter()
    found = design_search(cell, workers=args.workers)
    ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    cost, points = baseline(cell, args.workers)
    theirs = time.perf_counter() - t0
    s = found.summary
    print(f"flatarm design: {ours:.1f} s, {s['evaluations']} evaluations: "
          f"k3 = {s['stiffness_nm_per_rad']:.4g} N m/rad, tf = {s['tf_s']:.4g} s, "
          f"clearance {s['min_clearance_m'] * 1e3:.2f} mm (dense check "
          f"{s['dense_clearance_m'] * 1e3:.2f} mm), torque cost {s['torque_cost']:.4g}")
    print(f"2-D grid baseline: {theirs:.1f} s, {points} evaluations: best feasible torque cost {cost:.4g}")
    print(f"speed-up {theirs / ours:.1f}x; flatarm's objective {s['torque_cost'] / cost:.3f} of the grid's best")


if __name__ == "__main__":
    main()
