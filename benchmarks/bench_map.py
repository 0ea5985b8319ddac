"""Benchmark: the Figure 12 map (60 x 60, converged areas, rtol 1e-4) on 2 cores, against a per-point loop.

Run:  python benchmarks/bench_map.py [--n 60] [--workers 2] [--baseline-points 6]

* flatarm: ``run_study`` over (T, tf) with local processes: closed-form simulation, per-link rotation-capped
  sampling, Clipper2 unions, Richardson convergence to 1e-4;
* baseline: a straightforward per-point loop on a random sample of the same points, in the same run:
  ``solve_ivp`` (DOP853, rtol 1e-10) of eq. (1) under the planned torques at N uniform samples, then one
  shapely polygon per quadrilateral, ``make_valid`` and one ``unary_union`` with ``grid_size``.  N is the
  smallest of 256, 512, ... 8192 at which uniform sampling is within 1e-4 of the converged area (found with
  flatarm's union, not timed), so both sides deliver the same accuracy; its time is extrapolated to the map.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely
from scipy import integrate

from flatarm import load_preset
from flatarm.batch import MAP_OUTPUTS, Study, run_study
from flatarm.kinematics import link_segments


def uniform_samples_needed(scenario, converged: float) -> int:
    """Smallest N in 256, 512, ... 8192 whose uniform sampling is within 1e-4 of the converged area."""
    from flatarm.dynamics import ClosedFormMotion
    from flatarm.geometry import swept_area

    motion = ClosedFormMotion(scenario.plan())
    n = 256
    while n < 8192:
        seg = link_segments(scenario.arm, motion.q(np.linspace(0, scenario.tf, n)))
        if abs(swept_area(seg, engine="clipper") / converged - 1) < 1e-4:
            break
        n *= 2
    return n


def baseline_point(scenario, n_samples=512):
    plan = scenario.plan()
    arm = plan.arm
    n = arm.n_links
    M_inv = np.linalg.inv(arm.mass_matrix)
    K, C = arm.stiffness_matrix, arm.damping_matrix

    def rhs(t, x):
        force = -C @ x[n:] - K @ x[:n]
        force[: arm.n_motors] += plan.torque([t])[0]
        return np.concatenate([x[n:], M_inv @ force])

    t = np.linspace(0, plan.tf, n_samples)
    sol = integrate.solve_ivp(rhs, (0, plan.tf), np.concatenate([plan.q_start, np.zeros(n)]), t_eval=t,
                              method="DOP853", rtol=1e-10, atol=1e-12)
    seg = link_segments(arm, sol.y[:n].T)
    polys = []
    for i in range(seg.shape[0] - 1):
        for j in range(seg.shape[1]):
            a, b = seg[i, j], seg[i + 1, j]
            polys.append(shapely.make_valid(shapely.Polygon([a[0], a[1], b[1], b[0]])))
    return shapely.unary_union(polys, grid_size=1e-9).area


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline-points", type=int, default=8)
    args = ap.parse_args()
    paper = load_preset("paper")
    tf = tuple(np.linspace(0.3, 1.0, args.n))
    T = tuple(np.linspace(0.4, 1.2, args.n))
    study = Study(scenario=paper, parameters={"natural_period": T, "tf": tf}, outputs=MAP_OUTPUTS, rtol=1e-4,
                  chunk_size=8, name="map")
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, {platform.machine()}; "
          f"map {args.n} x {args.n} = {study.size} points, {args.workers} workers")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        ds = run_study(study, Path(tmp) / "map.nc", workers=args.workers)
        wall = time.perf_counter() - t0
    ok = int((ds["status"].values == 1).sum())
    err = np.nanmax(ds["swept_area_rel_error"].values)
    print(f"flatarm: {wall:.1f} s wall for {study.size} points ({ok} ok), "
          f"{wall / study.size * args.workers * 1e3:.1f} ms per point per core; largest estimated area error {err:.1e}")
    rng = np.random.default_rng(0)
    picks = rng.choice(study.size, args.baseline_points, replace=False)
    times, rel, counts = [], [], []
    from flatarm.batch import scenario_at

    for i in picks:
        s = scenario_at(paper, study.point(int(i)))
        ours = float(ds["swept_area_m2"].values.reshape(-1)[i])
        n = uniform_samples_needed(s, ours)
        t0 = time.perf_counter()
        area = baseline_point(s, n)
        times.append(time.perf_counter() - t0)
        rel.append(area / ours - 1)
        counts.append(n)
    per_point = float(np.mean(times))
    ours_per_point = wall / study.size * args.workers
    print(f"baseline: uniform samples {counts}")
    print(f"baseline: {per_point * 1e3:.0f} ms per point (mean of {len(picks)}), relative area vs flatarm "
          f"{np.min(rel):+.1e} .. {np.max(rel):+.1e}; extrapolated map on {args.workers} cores: "
          f"{per_point * study.size / args.workers:.0f} s")
    print(f"speed-up per point (same core count): {per_point / ours_per_point:.0f}x")


if __name__ == "__main__":
    main()
