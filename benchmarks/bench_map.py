"""Benchmark: the Figure 12 map (60 x 60, converged areas, rtol 1e-4) on 2 cores, against a per-point loop.

Run:  python benchmarks/bench_map.py [--n 60] [--workers 2] [--baseline-points 6]

* flatarm: ``run_study`` over (T, tf) with local processes: closed-form simulation, per-link rotation-capped
  sampling, Clipper2 unions, Richardson convergence to 1e-4;
* baseline: a straightforward per-point loop on a random sample of the same points, in the same run:
  ``solve_ivp`` (DOP853, rtol 1e-10) of eq. (1) under the planned torques at N uniform samples, then one
  shapely polygon per quadrilateral, ``make_valid`` and one ``unary_union`` with ``grid_size``.  N is the
  smallest of 256, 512, ... 8192 at which uniform sampling is within 1e-4 of the converged area (found with
  flatarm's union, not timed), so both sides deliver the same accuracy; its time is extrapolated to the map.
  Half the baseline points are timed before the map, half after, so a load that changes weighs on both;
* reference: each baseline point's motion on 20001 and 40001 uniform samples, united by Clipper2,
  Richardson-extrapolated: flatarm's and the baseline's areas are compared with it.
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

import flatarm
from flatarm import load_preset
from flatarm.analysis.study import MAP_OUTPUTS, Study, run_study
from flatarm.model.kinematics import link_segments


def uniform_samples_needed(scenario, converged: float) -> int:
    """Smallest N in 256, 512, ... 8192 whose uniform sampling is within 1e-4 of the converged area."""
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.geometry import swept_area

    motion = ClosedFormMotion(flatarm.plan(scenario))
    n = 256
    while n < 8192:
        seg = link_segments(scenario.arm, motion.q(np.linspace(0, scenario.tf, n)))
        if abs(swept_area(seg, engine="clipper") / converged - 1) < 1e-4:
            break
        n *= 2
    return n


def reference_area(scenario) -> float:
    """Richardson over dense uniform samplings (Clipper2 unions) of the closed-form motion."""
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.geometry import swept_area

    motion = ClosedFormMotion(flatarm.plan(scenario))
    a = [swept_area(link_segments(scenario.arm, motion.q(np.linspace(0, scenario.tf, n))), engine="clipper")
         for n in (20001, 40001)]
    return a[1] + (a[1] - a[0]) / 3


def baseline_point(scenario, n_samples=512):
    plan = flatarm.plan(scenario)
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
    ap.add_argument("--serial-points", type=int, default=24, help="points timed one by one, CPU time, interleaved")
    args = ap.parse_args()
    paper = load_preset("paper")
    tf = tuple(np.linspace(0.3, 1.0, args.n))
    T = tuple(np.linspace(0.4, 1.2, args.n))
    study = Study(scenario=paper, parameters={"natural_period": T, "tf": tf}, outputs=MAP_OUTPUTS, rtol=1e-4,
                  chunk_size=8, name="map")
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, {platform.machine()}; "
          f"map {args.n} x {args.n} = {study.size} points, {args.workers} workers")
    from flatarm.analysis.study import scenario_at

    rng = np.random.default_rng(0)
    picks = [int(i) for i in rng.choice(study.size, args.baseline_points, replace=False)]
    print(f"load average {os.getloadavg()[0]:.2f} before")
    times = {}

    def time_baseline(indices, converged):
        for i in indices:
            s = scenario_at(paper, study.point(i))
            n = uniform_samples_needed(s, converged(i))
            t0 = time.perf_counter()
            area = baseline_point(s, n)
            times[i] = (time.perf_counter() - t0, area, n)

    first, second = picks[: len(picks) // 2], picks[len(picks) // 2:]
    from flatarm.analysis.evaluate import evaluate

    time_baseline(first, lambda i: evaluate(scenario_at(paper, study.point(i)), equivalent=False).area.area)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        ds = run_study(study, Path(tmp) / "map.nc", workers=args.workers)
        wall = time.perf_counter() - t0
    load = os.getloadavg()[0]
    ours_area = ds["swept_area_m2"].values.reshape(-1)
    ours_err = ds["swept_area_rel_error"].values.reshape(-1)
    time_baseline(second, lambda i: float(ours_area[i]))
    ok = int((ds["status"].values == 1).sum())
    print(f"flatarm: {wall:.1f} s wall for {study.size} points ({ok} ok), "
          f"{wall / study.size * args.workers * 1e3:.1f} ms per point per core; largest estimated area error "
          f"{np.nanmax(ours_err):.1e}; load average {load:.2f} after the map")
    print(f"{'point':>6} {'T s':>5} {'tf s':>5} {'flatarm err vs ref':>18} {'est. err':>8} {'uniform N':>9} "
          f"{'baseline ms':>11} {'base err vs ref':>15}")
    for i in picks:
        s = scenario_at(paper, study.point(i))
        ref = reference_area(s)
        dt, area, n = times[i]
        print(f"{i:>6} {s.arm.natural_period:>5.2f} {s.tf:>5.2f} {ours_area[i] / ref - 1:>+18.1e} {ours_err[i]:>8.1e} "
              f"{n:>9d} {dt * 1e3:>11.0f} {area / ref - 1:>+15.1e}")
    per_point = float(np.mean([times[i][0] for i in picks]))
    ours_per_point = wall / study.size * args.workers
    print(f"baseline: {per_point * 1e3:.0f} ms per point (mean of {len(picks)}); extrapolated map on "
          f"{args.workers} cores: {per_point * study.size / args.workers:.0f} s")
    print(f"speed-up per point (same core count): {per_point / ours_per_point:.0f}x; load average "
          f"{os.getloadavg()[0]:.2f} at the end")
    if args.serial_points:
        serial_per_point(paper, study, args.serial_points)


def serial_per_point(paper, study, count: int) -> None:
    """flatarm's study point (batch.evaluate_point) and the baseline's, one after the other on the same points, in
    CPU time of this process: a per-point ratio a machine's other load hardly changes (the map's wall does)."""
    from flatarm.analysis.evaluate import evaluate
    from flatarm.analysis.study import evaluate_point, scenario_at

    picks = [int(i) for i in np.random.default_rng(1).choice(study.size, count, replace=False)]
    ours, base = [], []
    for i in picks:
        s = scenario_at(paper, study.point(i))
        n = uniform_samples_needed(s, evaluate(s, equivalent=False).area.area)
        t0 = time.process_time()
        _, status, message = evaluate_point(study, i)
        ours.append(time.process_time() - t0)
        assert status == 1, message
        t0 = time.process_time()
        baseline_point(s, n)
        base.append(time.process_time() - t0)
    print(f"serial, CPU time, {count} points: flatarm {np.mean(ours) * 1e3:.1f} ms per point, baseline "
          f"{np.mean(base) * 1e3:.0f} ms per point: {np.mean(base) / np.mean(ours):.0f}x; load average "
          f"{os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
