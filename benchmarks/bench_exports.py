"""Benchmark: what leaves flatarm for a drive, and the figures of merit of a drive's own torques.

Run:  python benchmarks/bench_exports.py

Cases, on the paper arm balanced for a vertical plane (Table 1's links with the counterbalances the mass
conditions need), each the best of several runs in this process:

  * the drive profile at 10 kHz (6001 rows): the torque samples alone (``interpolation="none"``), then the rows
    for linear interpolation (three more torque evaluations per row for the h^2/12 correction), and the end
    error of an RK4 replay of each on an independent model of the arm (tests/drawing/test_outputs.py's), the last row
    held for 0.5 s after the file ends;
  * the figures of merit: the plan's polynomials (exact roots and integrals, the horizontal arm) against the
    vertical arm's torques (quadrature and refined extrema of ``VerticalMotion.motor_torque``).
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' independent replay

import flatarm
from flatarm.dynamics.gravity import VerticalMotion, drive_torque
from flatarm.dynamics.merit import figures_of_merit
from flatarm.dynamics.simulation import ClosedFormMotion, simulate
from flatarm.files.drive_profile import drive_profile


def best(f, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def balanced_plan():
    from flatarm.model.arm import Arm
    from tests.conftest import balanced_table1_links

    links = balanced_table1_links()
    paper = flatarm.load_preset("paper")
    arm = Arm.from_links(links, 2.6e-3, damping_ratio=0.03)
    return links, flatarm.plan_motion(arm, paper.q_start, paper.q_end, paper.tf)


def main() -> None:
    from tests.drawing.test_outputs import _replay

    links, plan = balanced_plan()
    g = 9.80665
    torque = drive_torque(plan, g=g, links=links)
    print(f"flatarm {flatarm.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}")
    print(f"{'case':<72}{'time':>12}  {'replay end error (rad)':>22}")
    for mode in ("none", "linear"):
        t, tau, _ = drive_profile(plan, 1e4, torque=torque, interpolation=mode)
        seconds = best(lambda mode=mode: drive_profile(plan, 1e4, torque=torque, interpolation=mode))
        error = np.abs(_replay(links, plan.arm, g, plan.q_start, t, tau) - plan.q_end).max()
        print(f"{'drive profile 10 kHz, interpolation=' + mode:<72}{seconds * 1e3:>9.2f} ms  {error:>22.2e}")
    flat = ClosedFormMotion(plan)
    flat_result = simulate(plan, samples=1000, motion=flat)
    vertical = VerticalMotion(plan, links, g=g)
    vertical_result = simulate(plan, samples=1000, motion=vertical)
    t_flat = best(lambda: figures_of_merit(plan, flat_result, flat))
    t_vertical = best(lambda: figures_of_merit(plan, vertical_result, vertical))
    print(f"{'figures of merit, horizontal (the plan polynomials: roots, integrals)':<72}{t_flat * 1e3:>9.2f} ms")
    print(f"{'figures of merit, vertical (quadrature, refined extrema of motor_torque)':<72}"
          f"{t_vertical * 1e3:>9.2f} ms")
    print(f"ratio vertical / horizontal figures of merit: {t_vertical / t_flat:.0f}x")


if __name__ == "__main__":
    main()
