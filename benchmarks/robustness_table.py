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
from flatarm.robustness import band, sensitivity, shaped_motor
from flatarm.servo import ServoMotion

ERRORS = np.linspace(-0.45, 0.45, 91)


def commands(s):
    out = {"plain flat": s.plan(), "robust flat, order 1": robust_plan(s, 1), "robust flat, order 2": robust_plan(s, 2)}
    for name in ("zv", "zvd", "ei"):
        try:
            out[f"{name.upper()} shaper"] = shaped_motor(s, name)
        except FlatarmError as exc:
            out[f"{name.upper()} shaper"] = str(exc)
    return out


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
        cmds = commands(s)
        plans = {k: v for k, v in cmds.items() if not isinstance(v, str)}
        rows = sensitivity(s, plans, ERRORS, drive="servo")
        print(f"## tf = {tf:.4g} s ({tf / base.arm.natural_period:.2f} natural periods)\n")
        print("| command | 5 % band (stiffness error; frequency ratio) | peak motor acceleration (rad/s²) | "
              "max passive swing (rad) | swept area (m²) |")
        print("| --- | --- | --- | --- | --- |")
        for name, command in cmds.items():
            print(row(s, name, command, rows.get(name, [])))
        print()


if __name__ == "__main__":
    main()
