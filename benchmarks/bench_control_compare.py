"""Benchmark: settle time against the spring's error, open-loop plans and shapers against the closed loop (issue 21).

Run:  python benchmarks/bench_control_compare.py [--tf paper|two-periods|both] [--points 13] [--no-friction]
      [--figures docs/images]

The paper preset at its tf = 0.6 s (and at tf = 2T = two natural periods, where the ZVD and EI shapers fit), torques
within 0.7 and 0.3 N m, the controller at 1 kHz with one sample of delay and 16384-count encoders on all three joints
(the defaults of :class:`flatarm.control.ControlSettings`).  For each stiffness error of the real arm (-30 % to
+30 %, 13 points, the damping coefficient kept), the settle time to 1 mrad after tf of every method of
:data:`flatarm.analysis.settle_study.DEFAULT_METHODS` (:func:`flatarm.analysis.settle_study.settle_comparison`); then
what each costs (peak torques, tracking error, swept area over [0, tf + 1 s]); then (unless ``--no-friction``) the
Coulomb friction of 2e-4 N m in the passive joint (:func:`flatarm.analysis.settle_study.friction_result`).  Prints
Markdown (the tables of CONTROL.md) and writes the figures.  Times are wall-clock seconds of this process.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import scipy

import flatarm
from flatarm import load_preset
from flatarm.analysis.settle_study import friction_result, settle_comparison
from flatarm.control import ControlSettings
from flatarm.drawing import save_figure
from flatarm.drawing.results import settle_figure

ROOT = Path(__file__).resolve().parents[1]
#: The issue's torque limits (N m), motor 1 and motor 2.
LIMITS = (0.7, 0.3)
#: The issue's range of stiffness errors.
ERROR_RANGE = (-0.3, 0.3)
#: The issue's goal: settled to 1 mrad within this long after tf (s).
GOAL_S = 0.3
#: Coulomb friction of the passive joint (N m).
FRICTION_NM = 2e-4
#: Figure file stems by motion time.
FIGURES = {"paper": "control_settle_paper_tf", "two-periods": "control_settle_two_periods"}


def machine() -> str:
    """The machine, its load, the interpreter and the numerical libraries, in one line."""
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.system()} "
            f"{platform.release()}; python {platform.python_version()}, numpy {np.__version__}, scipy "
            f"{scipy.__version__}; flatarm {flatarm.__version__} at {commit.stdout.strip() or 'unknown'}; "
            f"uptime: {uptime}")


def settle_text(value: float, span: float) -> str:
    """A settle time for the table: 3 decimals below 10 s, 1 above; not settled within the span."""
    if math.isnan(value):
        return "does not fit"
    if math.isinf(value):
        return f"> {span:g} (not settled)"
    return f"{value:.3f}" if value < 10 else f"{value:.1f}"


def settle_table(comparison) -> None:
    """The table of settle times: one row per stiffness error, one column per method."""
    curves = comparison.curves
    print("| stiffness error | " + " | ".join(c.method.label for c in curves) + " |")
    print("| --- " * (len(curves) + 1) + "|")
    for i, e in enumerate(comparison.stiffness_errors):
        print(f"| {e * 100:+.0f} % | " + " | ".join(settle_text(c.settle_s[i], c.span_s) for c in curves) + " |")
    print("| worst | " + " | ".join(settle_text(c.worst_s, c.span_s) for c in curves) + " |")
    for c in curves:
        if not c.fits:
            print(f"\n{c.method.label}: does not fit: {c.note}.")


def cost_table(comparison) -> None:
    """What each method costs, over the stiffness errors: peak torques, tracking error, swept area."""
    print(f"\n| method | peak torque per motor at 0 % / worst error (N m) | beyond the plan's at 0 % / worst (N m) | "
          f"tracking error at 0 % / worst (rad) | swept area over [0, tf + {comparison.cost_span_s:g} s] at 0 %, "
          "min-max (m²) | run (s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    nominal = int(np.argmin(np.abs(comparison.stiffness_errors)))
    pair = lambda a: f"{', '.join(f'{x:.3f}' for x in a[nominal])} / {', '.join(f'{x:.3f}' for x in a.max(axis=0))}"
    for c in comparison.curves:
        if not c.fits:
            continue
        beyond = "no plan" if np.all(np.isnan(c.feedback_torque_nm)) else pair(c.feedback_torque_nm)
        track = f"{c.tracking_error_rad[nominal]:.4f} / {c.tracking_error_rad.max():.4f}"
        area = f"{c.swept_area_m2[nominal]:.4f}, {c.swept_area_m2.min():.4f}-{c.swept_area_m2.max():.4f}"
        print(f"| {c.method.label} | {pair(c.peak_torque_nm)} | {beyond} | {track} | {area} | {c.seconds:.1f} |")


def friction_section(scenario, settings) -> None:
    """The Coulomb friction case, as bullets."""
    r = friction_result(scenario, FRICTION_NM, control=settings, limits=LIMITS)
    print(f"\n### Coulomb friction {r.friction_nm:g} N m in the passive joint (torque drive)\n")
    for name in ("open loop", "closed loop"):
        tail = ", ".join(f"{x * 1e3:.2f}" for x in r.tail_error_rad[name])
        settle = r.settle_s[name]
        verdict = f"settles in {settle:.3f} s" if math.isfinite(settle) else "not settled"
        print(f"- {name}: {verdict} (followed {r.span_s[name]:g} s after tf); largest |q - q_end| per joint over the "
              f"last 0.5 s: {tail} mrad (run {r.seconds[name]:.1f} s)")
    print(f"- the spring holds a stuck passive joint anywhere within tau_c / k = {r.dead_band_rad * 1e3:.1f} mrad of "
          "its rest")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tf", choices=("paper", "two-periods", "both"), default="both", help="motion times compared")
    p.add_argument("--points", type=int, default=13, help="stiffness errors over -30 %% to +30 %% (default 13)")
    p.add_argument("--no-friction", action="store_true", help="leave out the Coulomb friction case")
    p.add_argument("--figures", type=Path, default=ROOT / "docs" / "images", help="folder of the figures")
    args = p.parse_args(argv)
    command = " ".join(["python", f"benchmarks/{Path(__file__).name}", *(sys.argv[1:] if argv is None else argv)])
    print(f"Made by `{command}`\n\nmachine: {machine()}\n")
    base = load_preset("paper")
    settings = ControlSettings()
    errors = np.round(np.linspace(*ERROR_RANGE, args.points), 10)
    for which in ("paper", "two-periods") if args.tf == "both" else (args.tf,):
        scenario = base if which == "paper" else base.with_changes(tf=2 * base.arm.natural_period)
        comparison = settle_comparison(scenario, errors, control=settings, limits=LIMITS)
        print(f"## tf = {scenario.tf:.4g} s ({scenario.tf / base.arm.natural_period:.2f} natural periods)\n")
        settle_table(comparison)
        cost_table(comparison)
        path = save_figure(settle_figure(comparison, goal_s=GOAL_S), args.figures / FIGURES[which])[0]
        print(f"\n![settle time against the stiffness error at tf = {scenario.tf:.4g} s]"
              f"({path.relative_to(ROOT) if path.is_relative_to(ROOT) else path})\n", flush=True)
    if not args.no_friction:
        friction_section(base, settings)


if __name__ == "__main__":
    main()
