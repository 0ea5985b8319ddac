"""Benchmark: converged swept area of one 3-link paper trajectory, against a straightforward implementation.

Run:  python benchmarks/bench_area.py

* flatarm: ``motion_swept_area`` (rotation-capped sampling of the closed-form motion, bow-ties split,
  Clipper2 cascade union, self-check, Richardson), relative tolerance 1e-4;
* baseline: the straightforward implementation (a Python loop building one shapely Polygon per
  quadrilateral, ``make_valid``, one ``unary_union`` with ``grid_size``) on uniform samples, at the
  sample count that uniform sampling needs for a 1e-4 relative error (found with flatarm's union,
  doubling the count).  The baseline's own error at that count is printed: make_valid drops parts of
  bow-tie quadrilaterals, so it may not reach the accuracy at all.
"""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np
import shapely

from flatarm import load_preset
from flatarm.dynamics import ClosedFormMotion
from flatarm.evaluate import motion_swept_area
from flatarm.geometry import swept_area
from flatarm.kinematics import link_segments


def baseline_area(segments: np.ndarray, grid_size: float = 1e-9) -> float:
    """One shapely polygon per quadrilateral, make_valid, one unary_union with grid_size."""
    polys = []
    for i in range(segments.shape[0] - 1):
        for j in range(segments.shape[1]):
            a, b = segments[i, j], segments[i + 1, j]
            quad = shapely.Polygon([a[0], a[1], b[1], b[0]])
            polys.append(shapely.make_valid(quad))
    return shapely.unary_union(polys, grid_size=grid_size).area


def median_time(fn, repeat):
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs), out


def main() -> None:
    print(f"python {platform.python_version()}, shapely {shapely.__version__} (GEOS {shapely.geos_version_string}), "
          f"{platform.machine()}")
    scenario = load_preset("paper")
    print(f"{'k3 (N m/rad)':>12} {'flatarm ms':>11} {'area m^2':>10} {'est. rel err':>12} {'uniform N':>9} "
          f"{'baseline ms':>11} {'baseline rel err':>16} {'speed-up':>8}")
    for k in (1.5e-3, 2.6e-3, 5.0e-3):
        s = scenario.with_changes(stiffness=k)
        plan = s.plan()

        def ours():
            return motion_swept_area(s.arm, ClosedFormMotion(plan))

        t_ours, conv = median_time(ours, 5)
        motion = ClosedFormMotion(plan)
        n = 64
        while True:
            seg = link_segments(s.arm, motion.q(np.linspace(0, plan.tf, n)))
            if abs(swept_area(seg) / conv.area - 1) < 1e-4:
                break
            n *= 2
        t_base, base = median_time(lambda: baseline_area(seg), 1)
        print(f"{k:>12.2e} {t_ours * 1e3:>11.1f} {conv.area:>10.5f} {conv.rel_error:>12.1e} {n:>9d} "
              f"{t_base * 1e3:>11.0f} {base / conv.area - 1:>16.2e} {t_base / t_ours:>7.0f}x")


if __name__ == "__main__":
    main()
