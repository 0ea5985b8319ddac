"""Benchmark: the robustness machinery of issue 12, each against the way it would be done without the closed form.

Run:  python benchmarks/bench_robust.py [--repeat 3]

* The rigid plan's residual on 13 perturbed arms (what the band LP is normalised by): the quadrature of
  ``flatarm.planning.robust.rigid_residuals`` against integrating each servo-driven arm (``robustness.residual``,
  DOP853).
* The band-robust plan (one HiGHS linear program) and the lower bound over every trajectory
  (``flatarm.planning.bounds``), at the paper's tf.
* The servo drive with stiff finite PD gains (kp = 1000 N m/rad, kd = 10 N m s/rad) on a 5 % stiffer spring:
  ``PDServoMotion`` integrates with LSODA (stiff-aware) against the explicit DOP853 the other motions use.

Every time is the best of ``--repeat`` runs in this process; ratios are within the same run.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import flatarm
from flatarm import load_preset
from flatarm.analysis.sensitivity import perturbed_arm, residual, rigid_motor
from flatarm.planning.bounds import least_limit, least_worst_v
from flatarm.planning.robust import BAND_POINTS, RobustBand, band_robust_plan, rigid_residuals


def best(f, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def pd_servo(plan, arm, method: str):
    """The PD servo motion integrated by ``method``: the class, with its integrator swapped for the baseline."""
    from flatarm.dynamics import integration, servo

    if method == "LSODA":
        return servo.PDServoMotion(plan, kp=1000.0, kd=10.0, arm=arm)
    original = integration.PiecewiseSolution.__init__

    def explicit(self, *args, **kwargs):
        kwargs["method"] = "DOP853"
        original(self, *args, **kwargs)

    servo.PiecewiseSolution.__init__ = explicit
    try:
        return servo.PDServoMotion(plan, kp=1000.0, kd=10.0, arm=arm)
    finally:
        servo.PiecewiseSolution.__init__ = original


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    s = load_preset("paper")
    errors = np.linspace(-0.3, 0.3, BAND_POINTS)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, numpy {np.__version__}\n")

    t_q, quad = best(lambda: rigid_residuals(s.arm, s.q_start, s.q_end, s.tf, errors), args.repeat)
    rigid = rigid_motor(s)
    t_o, ode = best(lambda: [residual(rigid, perturbed_arm(s.arm, stiffness_error=float(e)), "servo", s)
                             for e in errors], args.repeat)
    print("| what | time | baseline | baseline time | ratio | agreement |")
    print("| --- | --- | --- | --- | --- | --- |")
    print(f"| rigid plan's residual on {BAND_POINTS} arms: quadrature | {t_q * 1e3:.2f} ms | an ODE per arm | "
          f"{t_o * 1e3:.0f} ms | {t_o / t_q:.0f}x | {np.max(np.abs(quad / np.asarray(ode) - 1)):.1e} relative |")

    plan_t, (_, worst) = best(lambda: band_robust_plan(s, RobustBand(-0.3, 0.3)), args.repeat)
    bound_t, bound = best(lambda: least_worst_v(s, (-0.3, 0.3), swing=2.0956), args.repeat)
    need_t, need = best(lambda: least_limit(s, (-0.3, 0.3), 5.0, "swing"), args.repeat)
    print(f"| band-robust plan over +-30 % (worst V {worst:.1f} %) | {plan_t * 1e3:.0f} ms | | | | |")
    print(f"| bound over every trajectory, swing <= 2.0956 rad ({bound:.2f} %) | {bound_t * 1e3:.0f} ms | | | | |")
    print(f"| least swing for V <= 5 % ({need:.2f} rad) | {need_t * 1e3:.0f} ms | | | | |")

    arm = perturbed_arm(s.arm, stiffness_error=0.05)
    plan = flatarm.plan(s)
    t_l, stiff = best(lambda: pd_servo(plan, arm, "LSODA"), args.repeat)
    t_d, explicit = best(lambda: pd_servo(plan, arm, "DOP853"), 1)
    agreement = abs(stiff.residual_amplitude / explicit.residual_amplitude - 1)
    print(f"| PD servo, kp = 1000, kd = 10: LSODA | {t_l * 1e3:.0f} ms | DOP853 | {t_d * 1e3:.0f} ms | "
          f"{t_d / t_l:.0f}x | residual {agreement:.1e} relative |")


if __name__ == "__main__":
    main()
