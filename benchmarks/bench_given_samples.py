"""Benchmark: the paper's algorithm on given samples (``swept_area``), against a straightforward shapely loop.

Run:  python benchmarks/bench_given_samples.py [--samples 1201]

Both unite the quadrilaterals of a 3-link paper motion sampled uniformly (the same samples); the
baseline is the straightforward implementation (one shapely Polygon per quadrilateral, ``make_valid``,
one ``unary_union`` with a 1 nm grid), flatarm's default ``engine='auto'`` is Clipper2 on ribbon paths
with the union checked for filled holes (GEOS fallback), and ``engine='geos'`` the robust snap-rounding
union.  Medians of 5 runs, measured in the same process.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
import shapely
from bench_area import baseline_area

from flatarm import load_preset, plan
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.geometry import swept_region
from flatarm.model.kinematics import link_segments


def median_time(fn, repeat: int) -> tuple[float, object]:
    """Median wall time of ``repeat`` calls of ``fn()`` (s), and the last call's result."""
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs), out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1201)
    args = ap.parse_args()
    print(f"python {platform.python_version()}, shapely {shapely.__version__} (GEOS {shapely.geos_version_string}), "
          f"{platform.machine()}; {args.samples} samples of a 3-link paper motion")
    print(f"{'k3 (N m/rad)':>12} {'loop ms':>8} {'auto ms':>8} {'geos ms':>8} {'auto engine':>12} "
          f"{'auto vs loop':>12} {'geos vs loop':>12} {'|auto - geos| / area':>21}")
    for k in (1.5e-3, 2.6e-3, 5.0e-3):
        s = load_preset("paper").with_changes(stiffness=k)
        motion = ClosedFormMotion(plan(s))
        seg = link_segments(s.arm, motion.q(np.linspace(0, s.tf, args.samples)))
        t_loop, _a_loop = median_time(lambda seg=seg: baseline_area(seg), 5)
        t_auto, r_auto = median_time(lambda seg=seg: swept_region(seg), 5)
        t_geos, r_geos = median_time(lambda seg=seg: swept_region(seg, engine="geos"), 5)
        print(f"{k:>12.1e} {t_loop * 1e3:>8.1f} {t_auto * 1e3:>8.1f} {t_geos * 1e3:>8.1f} {r_auto.engine:>12} "
              f"{t_loop / t_auto:>11.1f}x {t_loop / t_geos:>11.1f}x "
              f"{abs(r_auto.area - r_geos.area) / r_geos.area:>21.1e}")


if __name__ == "__main__":
    main()
