"""Accuracy survey: the closed form against the exact plan over the valid range of tf/T and damping ratio.

Run:  python benchmarks/closed_form_accuracy.py [--points N] [--seed S]

With the exact damping model the planned joint trajectory solves eq. (1)
exactly, so the closed form's end state must equal the plan's target.  This
samples random natural periods (1e-4 to 1e4 s), motion times (1e-3 to 1e5
periods) and damping ratios (0, and 1e-6 to 1e3), and prints, per decade of
tf/T and of zeta, how many points were refused (NumericalError or a range
error) and the worst end-state error relative to the passive swing.
"""

from __future__ import annotations

import argparse
import itertools
from dataclasses import replace

import numpy as np

import flatarm
from flatarm import FlatarmError, load_preset
from flatarm.dynamics.simulation import ClosedFormMotion


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=2)
    args = parser.parse_args()
    paper = load_preset("paper")
    J = paper.arm.link_inertias
    j_eff = J[-1] * J[-2] / (J[-1] + J[-2])
    rng = np.random.default_rng(args.seed)
    rows = []
    for _ in range(args.points):
        ratio, period = 10 ** rng.uniform(-3, 5), 10 ** rng.uniform(-4, 4)
        zeta = 10 ** rng.uniform(-6, 3) if rng.random() < 0.9 else 0.0
        k = paper.arm.stiffness_for_period(period)
        arm = replace(paper.arm, stiffness=(k,), damping=(2 * zeta * np.sqrt(k * j_eff),))
        scenario = replace(paper, arm=arm, tf=ratio * period, damping_ratio=None)
        try:
            plan = flatarm.plan(scenario)
            motion = ClosedFormMotion(plan)
            swing = max(1.0, float(np.abs(plan.q(np.linspace(0, plan.tf, 201))).max()))
            rows.append((ratio, zeta, float(np.abs(motion.q_end - plan.q_end).max()) / swing, 0))
        except FlatarmError:
            rows.append((ratio, zeta, np.nan, 1))
    a = np.array(rows)
    print(f"{args.points} points; end-state error relative to the passive swing (exact model)")
    for name, col, edges in (("tf/T", 0, 10.0 ** np.arange(-3, 6)), ("zeta", 1, [0, 1e-3, 1, 10, 100, 1e3])):
        for lo, hi in itertools.pairwise(edges):
            sel = (a[:, col] >= lo) & (a[:, col] < hi)
            ok = sel & (a[:, 3] == 0)
            worst = np.nanmax(a[ok, 2]) if ok.any() else float("nan")
            print(f"{name} in [{lo:g}, {hi:g}): {int(sel.sum())} points, {int(a[sel, 3].sum())} refused, "
                  f"worst {worst:.2e}")


if __name__ == "__main__":
    main()
