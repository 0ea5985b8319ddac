"""The robustness comparison (issue 12): plain flat, robust flat orders 1 and 2, ZV, ZVD and EI shapers.

Run:  python benchmarks/robustness_table.py > ROBUSTNESS.md

Servo-driven paper arm (k3 = 2.6e-3 N m/rad), at the paper's tf = 0.6 s and at tf equal to two natural
periods. For each command: the 5 % band in relative stiffness error (V = residual / residual of the rigid
straight-line plan on the same perturbed arm) and in frequency ratio sqrt(1 + error), the peak motor
acceleration, the largest passive swing on the nominal arm, and the swept area of the nominal motion.
"""

from __future__ import annotations

import math

import numpy as np

from flatarm import load_preset
from flatarm.errors import FlatarmError
from flatarm.evaluate import motion_swept_area
from flatarm.robust import robust_plan
from flatarm.robustness import band_robust_plan
from flatarm.robustness import band, sensitivity, shaped_motor
from flatarm.servo import ServoMotion

ERRORS = np.linspace(-0.45, 0.45, 91)


def commands(s, band_plan):
    out = {"plain flat": s.plan(), "robust flat, order 1": robust_plan(s, 1), "robust flat, order 2": robust_plan(s, 2),
           band_plan[0]: band_plan[1]}
    for name in ("zv", "zvd", "ei"):
        try:
            out[f"{name.upper()} shaper"] = shaped_motor(s, name)
        except FlatarmError as exc:
            out[f"{name.upper()} shaper"] = str(exc)
    return out


def band_plans(s):
    """The band LP's plan for this tf (and a line on what the issue's goal would need), as (name, plan), text."""
    plain = s.plan()
    t = np.linspace(0.0, s.tf, 4001)
    if s.tf < s.arm.natural_period:  # the paper's tf: swing <= plain, torque <= 1.5 plain
        plan, worst = band_robust_plan(s, (-0.075, 0.075))
        _, goal = band_robust_plan(s, (-0.3, 0.3))
        text = (f"The band LP (`flatarm.robustness.band_robust_plan`, swing <= plain, peak torque <= 1.5x plain) over "
                f"-7.5 % to +7.5 %: worst V {worst:.2f} %. Over the goal's -30 % to +30 % its least worst V is "
                f"{goal:.1f} %: no plan of this family meets V <= 5 % there within the swing and torque caps.")
        return ("robust flat, band LP +-7.5 %", plan), text
    ei = shaped_motor(s, "ei")
    cap = float(np.abs(ei(t, 2)).max())
    lo, hi = 0.70 ** 2 - 1, 1.30 ** 2 - 1  # frequency ratio 0.70-1.30 as stiffness errors
    plan, worst = band_robust_plan(s, (lo, hi), swing_factor=10.0, torque_factor=10.0, accel_cap=cap)
    text = (f"The band LP over the goal's frequency ratio 0.70-1.30 (stiffness {lo * 100:+.0f} % to {hi * 100:+.0f} %)"
            f" with the motor acceleration capped at the EI command's peak ({cap:.1f} rad/s²): least worst V "
            f"{worst:.1f} %, with V against the rigid plan of the same tf (the issue's definition). Peak torque "
            f"{np.abs(plan.torque(t)).max() / np.abs(plain.torque(t)).max():.2f}x the plain plan's.")
    return ("robust flat, band LP ratio 0.70-1.30", plan), text


def row(s, name, command, rows):
    if isinstance(command, str):
        return f"| {name} | does not fit: {command} | | | |"
    motion = ServoMotion(command, t_after=0.0) if not callable(command) else ServoMotion(
        arm=s.arm, motor=command, tf=s.tf, q_start=s.q_start)
    t = np.linspace(0, s.tf, 4001)
    accel = (command.q(t, 2)[:, :2] if not callable(command) else command(t, 2))
    swing = np.abs(motion.q(t)[:, 2]).max()
    area = motion_swept_area(s.arm, motion if not callable(command) else _as_plan_motion(motion, s)).area
    b = band(rows)
    text = "none" if b is None else (f"{b[0] * 100:+.1f} % to {b[1] * 100:+.1f} % (ratio {math.sqrt(1 + b[0]):.3f}-"
                                     f"{math.sqrt(1 + b[1]):.3f})")
    return f"| {name} | {text} | {np.abs(accel).max():.1f} | {swing:.3f} | {area:.4f} |"


def _as_plan_motion(motion, s):
    class _Span:  # the swept-area routine reads the motion time from motion.plan.tf
        tf = s.tf
    motion.plan = _Span()
    return motion


def main() -> None:
    base = load_preset("paper")
    print("# Robustness to the spring's error (issue 12)\n")
    print(__doc__.split("\n\n", 2)[2].strip().replace("\n", " ") + "\n")
    print("Made by `python benchmarks/robustness_table.py`; relative errors from -45 % to +45 % in steps of 1 %.\n")
    for tf in (base.tf, 2 * base.arm.natural_period):
        s = base.with_changes(tf=tf)
        band_plan, bound = band_plans(s)
        cmds = commands(s, band_plan)
        plans = {k: v for k, v in cmds.items() if not isinstance(v, str)}
        rows = sensitivity(s, plans, ERRORS, drive="servo")
        print(f"## tf = {tf:.4g} s ({tf / base.arm.natural_period:.2f} natural periods)\n")
        print("| command | 5 % band (stiffness error; frequency ratio) | peak motor acceleration (rad/s²) | "
              "max passive swing (rad) | swept area (m²) |")
        print("| --- | --- | --- | --- | --- |")
        for name, command in cmds.items():
            print(row(s, name, command, rows.get(name, [])))
        print()
        print(bound + "\n")


if __name__ == "__main__":
    main()
