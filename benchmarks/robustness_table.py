"""The robustness comparison (issue 12): plain flat, robust flat orders 1 and 2, the band LP, ZV, ZVD and EI shapers.

Run:  python benchmarks/robustness_table.py > ROBUSTNESS.md

Paper arm (k3 = 2.6e-3 N m/rad), at the paper's tf = 0.6 s and at tf equal to two natural periods, servo-driven
and torque-driven. For each command: the 5 % band in relative stiffness error (V = residual / residual of the
rigid straight-line plan on the same perturbed arm and drive) and in frequency ratio sqrt(1 + error), the worst V
over the goal's range, and on the servo-driven nominal arm the peak motor acceleration, the largest passive swing
and the swept area. Then what any plan whatever can do (`flatarm.robust_bounds`): lower bounds over every
trajectory, not only over polynomials.
"""

from __future__ import annotations

import math

import numpy as np

from flatarm import load_preset
from flatarm.errors import FlatarmError
from flatarm.evaluate import motion_swept_area
from flatarm.robust import RobustBand, band_robust_plan, robust_plan
from flatarm.robust_bounds import least_limit, least_worst_v
from flatarm.robustness import band, sensitivity, shaped_motor
from flatarm.servo import ServoMotion

#: Relative stiffness errors, in steps of 1 %: they cover both goals' ranges (frequency ratio 0.70-1.30 is
#: -51 % to +69 % of stiffness).
ERRORS = np.round(np.linspace(-0.55, 0.70, 126), 10)
#: The band LP's polynomial family, and richer ones, to show where it converges.
TERMS = ((10, 4), (14, 5), (18, 6), (22, 8))


def goal(s) -> tuple[float, float]:
    """The issue's goal range in stiffness error: +-30 % at the paper's tf, frequency ratio 0.70-1.30 at 2T."""
    return (-0.3, 0.3) if s.tf < s.arm.natural_period else (0.70 ** 2 - 1, 1.30 ** 2 - 1)


def ei_link_peak(s) -> float:
    """Peak acceleration of the link the passive one hangs from under the EI-shaped command (rad/s²)."""
    ei = shaped_motor(s, "ei")
    return float(np.abs(ei(np.linspace(0.0, s.tf, 20001), 2).sum(axis=1)).max())


def band_lp(s) -> tuple[str, object, RobustBand]:
    """The band LP's plan for this tf: +-7.5 % within the goal's caps at the paper's tf, the goal's range at 2T."""
    if s.tf < s.arm.natural_period:
        spec = RobustBand(-0.075, 0.075)
        return "robust flat, band LP +-7.5 %", band_robust_plan(s, spec)[0], spec
    ei = shaped_motor(s, "ei")
    cap = float(np.abs(ei(np.linspace(0.0, s.tf, 20001), 2)).max())
    spec = RobustBand(*goal(s), swing_factor=10.0, torque_factor=10.0, accel_cap=cap)
    return "robust flat, band LP ratio 0.70-1.30", band_robust_plan(s, spec)[0], spec


def commands(s, lp) -> dict:
    out = {"plain flat": s.plan(), "robust flat, order 1": robust_plan(s, 1), "robust flat, order 2": robust_plan(s, 2),
           lp[0]: lp[1]}
    for name in ("zv", "zvd", "ei"):
        try:
            out[f"{name.upper()} shaper"] = shaped_motor(s, name)
        except FlatarmError as exc:
            out[f"{name.upper()} shaper"] = str(exc)
    return out


def band_text(rows) -> str:
    b = band(rows)
    return "none" if b is None else (f"{b[0] * 100:+.1f} % to {b[1] * 100:+.1f} % "
                                     f"(ratio {math.sqrt(1 + b[0]):.3f}-{math.sqrt(1 + b[1]):.3f})")


def worst_text(rows, lo, hi) -> str:
    return f"{max(r['residual_pct'] for r in rows if lo - 1e-9 <= r['stiffness_error'] <= hi + 1e-9):.1f} %"


def nominal_columns(s, command) -> str:
    """Peak motor acceleration, largest passive swing and swept area of the servo-driven nominal motion."""
    if callable(command):
        motion = ServoMotion(arm=s.arm, motor=command, tf=s.tf, q_start=s.q_start)
        motion.plan = type("Span", (), {"tf": s.tf})  # the swept-area routine reads the motion time from plan.tf
    else:
        motion = ServoMotion(command, t_after=0.0)
    t = np.linspace(0, s.tf, 4001)
    accel = command(t, 2) if callable(command) else command.q(t, 2)[:, :2]
    swing = np.abs(motion.q(t)[:, 2]).max()
    return f"{np.abs(accel).max():.1f} | {swing:.3f} | {motion_swept_area(s.arm, motion).area:.4f}"


def table(s, cmds, drive: str) -> None:
    lo, hi = goal(s)
    plans = {k: v for k, v in cmds.items() if not isinstance(v, str)}
    rows = sensitivity(s, plans, ERRORS, drive=drive)
    servo = drive == "servo"
    print(f"### {drive}-driven\n")
    print(f"| command | 5 % band (stiffness error; frequency ratio) | worst V over {lo * 100:+.0f} % to {hi * 100:+.0f} % |"
          + (" peak motor acceleration (rad/s²) | max passive swing (rad) | swept area (m²) |" if servo else ""))
    print("| --- | --- | --- |" + (" --- | --- | --- |" if servo else ""))
    for name, command in cmds.items():
        if isinstance(command, str):
            print(f"| {name} | does not fit: {command} | |" + (" | | |" if servo else ""))
            continue
        cells = [name, band_text(rows[name]), worst_text(rows[name], lo, hi)]
        print("| " + " | ".join(cells) + " |" + (f" {nominal_columns(s, command)} |" if servo else ""))
    print()


def bounds(s, plain, lp) -> None:
    """What any servo-driven plan can do over the goal's range, next to what the band LP's polynomials reach."""
    lo, hi = goal(s)
    t = np.linspace(0.0, s.tf, 20001)
    print("### What any plan can do (servo drive; `flatarm.robust_bounds`)\n")
    if s.tf < s.arm.natural_period:
        swing = float(np.abs(plain.q(t)[:, 2]).max())
        reached = [band_robust_plan(s, RobustBand(lo, hi), terms=terms)[1] for terms in TERMS]
        need = least_limit(s, (lo, hi), 5.0, "swing")
        print(f"- Within the goal's caps (swing <= the plain plan's {swing:.3f} rad, peak torque <= 1.5x the plain "
              f"plan's) the band LP's least worst V over {lo:+.0%} to {hi:+.0%} is "
              + ", ".join(f"{v:.1f} %" for v in reached)
              + f" with {', '.join(f'{a}+{b}' for a, b in TERMS)} free terms: richer polynomials gain little.")
        print(f"- **No plan whatever** (any trajectory, any torque) whose passive swing stays within "
              f"{swing:.3f} rad has a worst V below {least_worst_v(s, (lo, hi), swing=swing):.1f} % there. "
              f"V <= 5 % over {lo:+.0%} to {hi:+.0%} needs a swing of at least {need:.1f} rad "
              f"({need / swing:.1f}x the plain plan's) and a drive acceleration of at least "
              f"{least_limit(s, (lo, hi), 5.0, 'accel'):.0f} rad/s² (the plain plan's peak: "
              f"{np.abs(plain.q(t, 2)[:, :2].sum(axis=1)).max():.0f}).")
        print(f"- So the goal (V <= 5 % over {lo:+.0%} to {hi:+.0%} with swing <= plain) cannot be met by any plan. "
              f"What it can be met with is above; `[motion] robustness = {{band = [{lo}, {hi}], swing_factor = ...}}` "
              "plans it within caps of your choosing.\n")
        return
    peak = ei_link_peak(s)
    need = least_limit(s, (lo, hi), 5.0, "accel")
    print(f"- The band LP over frequency ratio 0.70-1.30 (stiffness {lo:+.0%} to {hi:+.0%}) with each motor's "
          f"acceleration capped at the EI command's peak ({lp[2].accel_cap:.1f} rad/s²): least worst V "
          f"{band_robust_plan(s, lp[2])[1]:.1f} %.")
    print(f"- **No plan whatever** whose drive acceleration (of the link the passive one hangs from) stays within "
          f"the EI command's {peak:.1f} rad/s² has a worst V below {least_worst_v(s, (lo, hi), accel=peak):.1f} % "
          f"there; V <= 5 % needs at least {need:.0f} rad/s² ({need / peak:.0f}x EI's).")
    print("- V here is against the rigid plan of the same tf, the issue's definition. The shapers' textbook bands "
          "(EI about 0.78-1.25, ZVD 0.83-1.20) are against the unshaped impulse; against the rigid plan of the same "
          "tf the shapers narrow too (above). The goal as written mixes the two conventions and cannot be met.\n")


def main() -> None:
    base = load_preset("paper")
    print("# Robustness to the spring's error (issue 12)\n")
    print(__doc__.split("\n\n", 2)[2].strip().replace("\n", " ") + "\n")
    print(f"Made by `python benchmarks/robustness_table.py`; relative stiffness errors from {ERRORS[0]:+.0%} to "
          f"{ERRORS[-1]:+.0%} in steps of 1 %.\n")
    for tf in (base.tf, 2 * base.arm.natural_period):
        s = base.with_changes(tf=tf)
        lp = band_lp(s)
        cmds = commands(s, lp)
        print(f"## tf = {tf:.4g} s ({tf / base.arm.natural_period:.2f} natural periods)\n")
        for drive in ("servo", "torque"):
            table(s, cmds, drive)
        bounds(s, cmds["plain flat"], lp)


if __name__ == "__main__":
    main()
