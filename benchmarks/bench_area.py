"""Benchmark: converged swept area of one 3-link paper trajectory, against a straightforward implementation.

Run:  python benchmarks/bench_area.py [--repeat 21] [--profile]

* flatarm: ``motion_swept_area`` (samples placed by each link's chord height, turning points in every grid,
  bow-ties split, Clipper2 unions of ribbons, self-check, Richardson over two nested levels), relative
  tolerance 1e-4, the closed-form motion built inside the timed call;
* baseline: the straightforward implementation (a Python loop building one shapely Polygon per
  quadrilateral, ``make_valid``, one ``unary_union`` with ``grid_size``) on uniform samples, at the
  sample count that uniform sampling needs for a 1e-4 relative error (found with flatarm's union,
  doubling the count).  make_valid drops parts of bow-tie quadrilaterals, so it may not reach the
  accuracy at all: its own error is printed;
* reference: the same motion on 20001 and 40001 uniform samples, united by Clipper2, Richardson-extrapolated
  (its own error, the last two samplings' difference over 3, is printed too): every area's error against it.

The two are timed interleaved (baseline, flatarm, baseline, ...) in CPU time of this process (what other
processes on a shared machine change least) and the medians compared, so a load that changes during the run
weighs on both; the load average is printed.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np
import shapely

import flatarm
from flatarm import load_preset
from flatarm.analysis.evaluate import motion_swept_area
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.geometry import swept_area
from flatarm.model.kinematics import link_segments

#: Stiffnesses of the benchmark (N m/rad): the paper's Table 3 range at tf = 0.6 s.
STIFFNESSES = (1.5e-3, 2.6e-3, 5.0e-3)
#: Uniform samplings of the reference (Richardson over the two).
REFERENCE_SAMPLES = (20001, 40001)


def baseline_area(segments: np.ndarray, grid_size: float = 1e-9) -> float:
    """One shapely polygon per quadrilateral, make_valid, one unary_union with grid_size."""
    polys = []
    for i in range(segments.shape[0] - 1):
        for j in range(segments.shape[1]):
            a, b = segments[i, j], segments[i + 1, j]
            quad = shapely.Polygon([a[0], a[1], b[1], b[0]])
            polys.append(shapely.make_valid(quad))
    return shapely.unary_union(polys, grid_size=grid_size).area


def reference_area(arm, motion, tf: float) -> tuple[float, float]:
    """Richardson over dense uniform samplings (Clipper2 unions) and its own relative error estimate."""
    areas = [swept_area(link_segments(arm, motion.q(np.linspace(0, tf, n))), engine="clipper")
             for n in REFERENCE_SAMPLES]
    ref = areas[1] + (areas[1] - areas[0]) / 3
    return ref, abs(areas[1] - areas[0]) / 3 / ref


def uniform_samples_needed(arm, motion, tf: float, converged: float) -> int:
    """Smallest N in 64, 128, ... whose uniform sampling is within 1e-4 of the converged area."""
    n = 64
    while abs(swept_area(link_segments(arm, motion.q(np.linspace(0, tf, n)))) / converged - 1) >= 1e-4:
        n *= 2
    return n


def timed(fn):
    """CPU time of ``fn()`` in this process (s), and its result."""
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def profile_top(fn, entries: int = 12) -> None:
    """cProfile of ``fn`` run 20 times: the top entries by internal time."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.enable()
    for _ in range(20):
        fn()
    prof.disable()
    pstats.Stats(prof).sort_stats("tottime").print_stats(entries)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=21, help="flatarm calls per baseline call (medians)")
    ap.add_argument("--baseline-repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="print the top cProfile entries of flatarm at k3 = 2.6e-3")
    args = ap.parse_args()
    print(f"python {platform.python_version()}, shapely {shapely.__version__} (GEOS {shapely.geos_version_string}), "
          f"{platform.machine()}, load average {os.getloadavg()[0]:.2f}")
    scenario = load_preset("paper")
    print(f"{'k3 (N m/rad)':>12} {'flatarm ms':>10} {'area m^2':>10} {'est. err':>8} {'err vs ref':>10} {'samples':>9} "
          f"{'uniform N':>9} {'baseline ms':>11} {'base err vs ref':>15} {'ref err':>8} {'speed-up':>8}")
    for k in STIFFNESSES:
        s = scenario.with_changes(stiffness=k)
        plan = flatarm.plan(s)
        motion = ClosedFormMotion(plan)
        conv = motion_swept_area(s.arm, motion)
        ref, ref_err = reference_area(s.arm, motion, plan.tf)
        n = uniform_samples_needed(s.arm, motion, plan.tf, conv.area)
        seg = link_segments(s.arm, motion.q(np.linspace(0, plan.tf, n)))
        ours, base, base_area = [], [], None
        for _ in range(args.baseline_repeat):
            dt, base_area = timed(lambda seg=seg: baseline_area(seg))
            base.append(dt)
            for _ in range(args.repeat // args.baseline_repeat + 1):
                ours.append(timed(lambda s=s, plan=plan: motion_swept_area(s.arm, ClosedFormMotion(plan)))[0])
        t_ours, t_base = statistics.median(ours), statistics.median(base)
        levels = "+".join(str(samples) for samples, _ in conv.levels)
        print(f"{k:>12.2e} {t_ours * 1e3:>10.2f} {conv.area:>10.5f} {conv.rel_error:>8.1e} "
              f"{conv.area / ref - 1:>+10.1e} {levels:>9} {n:>9d} {t_base * 1e3:>11.0f} "
              f"{base_area / ref - 1:>+15.1e} {ref_err:>8.0e} {t_base / t_ours:>7.0f}x")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    if args.profile:
        s = scenario.with_changes(stiffness=2.6e-3)
        plan = flatarm.plan(s)
        profile_top(lambda: motion_swept_area(s.arm, ClosedFormMotion(plan)))


if __name__ == "__main__":
    main()
