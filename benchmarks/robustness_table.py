"""The robustness comparison (issue 12): plain flat, robust flat orders 1 and 2, the band LP, ZV, ZVD and EI shapers.

Run:  python benchmarks/robustness_table.py > ROBUSTNESS.md

Paper arm (k3 = 2.6e-3 N m/rad), at the paper's tf = 0.6 s and at tf equal to two natural periods, servo-driven
and torque-driven. For each command: the 5 % band in relative stiffness error (V = residual / residual of the
rigid straight-line plan on the same perturbed arm and drive) and in frequency ratio sqrt(1 + error), the worst V
over the goal's range, and on the servo-driven nominal arm the peak motor torque and acceleration, the largest
passive swing and the swept area: what each plan buys (band) and what it costs. Then what any plan whatever can
do (`flatarm.planning.bounds`): lower bounds over every trajectory, not only over polynomials.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import flatarm
from flatarm import load_preset
from flatarm.analysis.evaluate import motion_swept_area
from flatarm.analysis.sensitivity import band, sensitivity, shaped_motor
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.servo import ServoMotion
from flatarm.planning.bounds import least_limit, least_worst_v
from flatarm.planning.robust import RobustBand, band_robust_plan, robust_plan

ROOT = Path(__file__).resolve().parents[1]
#: Relative stiffness errors, in steps of 1 %: they cover both goals' ranges (frequency ratio 0.70-1.30 is
#: -51 % to +69 % of stiffness).
ERRORS = np.round(np.linspace(-0.55, 0.70, 126), 10)


def goal(s) -> tuple[float, float]:
    """The issue's goal range in stiffness error: +-30 % at the paper's tf, frequency ratio 0.70-1.30 at 2T."""
    return (-0.3, 0.3) if s.tf < s.arm.natural_period else (0.70 ** 2 - 1, 1.30 ** 2 - 1)


def ei_link_peak(s) -> float:
    """Peak acceleration of the link the passive one hangs from under the EI-shaped command (rad/s²)."""
    ei = shaped_motor(s, "ei")
    return float(np.abs(ei(np.linspace(0.0, s.tf, 20001), 2).sum(axis=1)).max())


def band_lp(s, drive: str = "servo") -> tuple[str, object, RobustBand]:
    """The band LP's plan for this tf: +-7.5 % within the goal's caps at the paper's tf, the goal's range at 2T."""
    if s.tf < s.arm.natural_period:
        spec = RobustBand(-0.075, 0.075)
        return "robust flat, band LP +-7.5 %", band_robust_plan(s, spec, drive=drive)[0], spec
    ei = shaped_motor(s, "ei")
    cap = float(np.abs(ei(np.linspace(0.0, s.tf, 20001), 2)).max())
    spec = RobustBand(*goal(s), swing_factor=10.0, torque_factor=10.0, accel_cap=cap)
    return "robust flat, band LP ratio 0.70-1.30", band_robust_plan(s, spec, drive=drive)[0], spec


def commands(s, lp, drive: str = "servo") -> dict:
    """Every command compared, the robust plans made for ``drive``."""
    out = {"plain flat": flatarm.plan(s), "robust flat, order 1": robust_plan(s, 1, drive=drive),
           "robust flat, order 2": robust_plan(s, 2, drive=drive), lp[0]: lp[1]}
    for name in ("zv", "zvd", "ei"):
        try:
            out[f"{name.upper()} shaper"] = shaped_motor(s, name)
        except FlatarmError as exc:
            out[f"{name.upper()} shaper"] = too_long(s, name, exc)
    return out


def too_long(s, name: str, exc: FlatarmError) -> str:
    """Why a shaper does not fit in tf, naming the period it is tuned to: the locked-motor one, not eq. (24)'s."""
    from flatarm.planning.shapers import impulses

    length = impulses(name, 2 * math.pi / s.arm.locked_period, s.arm.locked_damping_ratio)[1][-1]
    if length < s.tf:  # it fits: the failure is another one
        raise exc
    return (f"the {name.upper()} shaper lasts {length:.4g} s (tuned to the locked-motor period "
            f"{s.arm.locked_period:.4g} s, motors held): longer than tf = {s.tf:.4g} s")


def band_text(rows) -> str:
    b = band(rows)
    return "none" if b is None else (f"{b[0] * 100:+.1f} % to {b[1] * 100:+.1f} % "
                                     f"(ratio {math.sqrt(1 + b[0]):.3f}-{math.sqrt(1 + b[1]):.3f})")


def worst_text(rows, lo, hi) -> str:
    return f"{max(r['residual_pct'] for r in rows if lo - 1e-9 <= r['stiffness_error'] <= hi + 1e-9):.1f} %"


def nominal_columns(s, command) -> str:
    """Peak motor torque and acceleration, largest passive swing and swept area of the servo-driven nominal motion."""
    if callable(command):
        motion = ServoMotion(arm=s.arm, motor=command, tf=s.tf, q_start=s.q_start)
        motion.plan = type("Span", (), {"tf": s.tf})  # the swept-area routine reads the motion time from plan.tf
    else:
        motion = ServoMotion(command, t_after=0.0)
    t = np.linspace(0, s.tf, 4001)
    accel = command(t, 2) if callable(command) else command.q(t, 2)[:, :2]
    torque = motion.motor_torque(t)  # the servo's inverse dynamics
    swing = np.abs(motion.q(t)[:, 2]).max()
    return (f"{np.abs(torque).max():.3f} | {np.abs(accel).max():.1f} | {swing:.3f} | "
            f"{motion_swept_area(s.arm, motion).area:.4f}")


def table(s, cmds, drive: str, reference: str = "rigid") -> dict:
    """Print the drive's table; return its rows (name -> sensitivity rows)."""
    lo, hi = goal(s)
    plans = {k: v for k, v in cmds.items() if not isinstance(v, str)}
    rows = sensitivity(s, plans, ERRORS, drive=drive, reference=reference)
    servo = drive == "servo" and reference == "rigid"
    print(f"### {drive}-driven" + (" (robust plans made for the torque drive)" if drive == "torque" else "")
          + (", V against the step (the textbooks' convention)" if reference == "step" else "") + "\n")
    print("| command | 5 % band (stiffness error; frequency ratio) | "
          f"worst V over {lo * 100:+.0f} % to {hi * 100:+.0f} % |"
          + (" peak motor torque (N m) | peak motor acceleration (rad/s²) | max passive swing (rad) | "
             "swept area (m²) |" if servo else ""))
    print("| --- | --- | --- |" + (" --- | --- | --- | --- |" if servo else ""))
    for name, command in cmds.items():
        if isinstance(command, str):
            print(f"| {name} | does not fit: {command} | |" + (" | | | |" if servo else ""))
            continue
        cells = [name, band_text(rows[name]), worst_text(rows[name], lo, hi)]
        print("| " + " | ".join(cells) + " |" + (f" {nominal_columns(s, command)} |" if servo else ""))
    print()
    return rows


def figure(s, rows, path: Path) -> None:
    """V against the stiffness error for every command of the servo table, saved as ``path`` (PNG)."""
    from flatarm.drawing import save_figure
    from flatarm.drawing.results import sensitivity_figure

    curves = {name: [r["residual_pct"] for r in r_] for name, r_ in rows.items()}
    fig = sensitivity_figure(ERRORS, curves, title=f"Servo drive, tf = {s.tf:.4g} s "
                                                   f"({s.tf / s.arm.natural_period:.2f} natural periods)")
    save_figure(fig, path.with_suffix(""), formats=("png",))
    print(f"![V against the stiffness error at tf = {s.tf:.4g} s]({path.relative_to(ROOT)})\n")


def bounds(s, plain, lp) -> None:
    """What any servo-driven plan can do over the goal's range, next to what the band LP's polynomials reach."""
    lo, hi = goal(s)
    t = np.linspace(0.0, s.tf, 20001)
    print("### What any plan can do (`flatarm.planning.bounds`; servo drive unless said)\n")
    if s.tf < s.arm.natural_period:
        swing = float(np.abs(plain.q(t)[:, 2]).max())
        reached = band_robust_plan(s, RobustBand(lo, hi))[1]
        need = least_limit(s, (lo, hi), 5.0, "swing")
        print(f"- Within the goal's caps (swing <= the plain plan's {swing:.3f} rad, peak torque <= 1.5x the plain "
              f"plan's) the band LP's least worst V over {lo:+.0%} to {hi:+.0%} is {reached:.1f} %. Richer "
              "polynomials (more free terms) lose the precision to end at rest within 1e-9 rad before they gain much.")
        print(f"- **No plan whatever** (any trajectory, any torque) whose passive swing stays within "
              f"{swing:.3f} rad has a worst V below {least_worst_v(s, (lo, hi), swing=swing):.1f} % there. "
              f"V <= 5 % over {lo:+.0%} to {hi:+.0%} needs a swing of at least {need:.1f} rad "
              f"({need / swing:.1f}x the plain plan's) and a drive acceleration of at least "
              f"{least_limit(s, (lo, hi), 5.0, 'accel'):.0f} rad/s² (the plain plan's peak: "
              f"{np.abs(plain.q(t, 2)[:, :2].sum(axis=1)).max():.0f}).")
        print(f"- On the torque drive the bound is {least_worst_v(s, (lo, hi), swing=swing, drive='torque'):.1f} % "
              f"within the plain plan's swing, and V <= 5 % needs "
              f"{least_limit(s, (lo, hi), 5.0, 'swing', drive='torque'):.1f} rad of swing.")
        print(f"- In the input-shaping textbooks' convention (V against the step, not the rigid plan) the bound is "
              f"{least_worst_v(s, (lo, hi), swing=swing, reference='step'):.1f} %, and V <= 5 % needs a swing of "
              f"{least_limit(s, (lo, hi), 5.0, 'swing', reference='step'):.2f} rad.")
        print(f"- So the goal (V <= 5 % over {lo:+.0%} to {hi:+.0%} with swing <= plain) cannot be met by any plan, in "
              f"either convention. What it can be met with is above; `[motion] robustness = {{band = [{lo}, {hi}], "
              "swing_factor = ...}` plans it within caps of your choosing.\n")
        return
    peak = ei_link_peak(s)
    need = least_limit(s, (lo, hi), 5.0, "accel")
    print(f"- The band LP over frequency ratio 0.70-1.30 (stiffness {lo:+.0%} to {hi:+.0%}) with each motor's "
          f"acceleration capped at the EI command's peak ({lp[2].accel_cap:.1f} rad/s²): least worst V "
          f"{band_robust_plan(s, lp[2])[1]:.1f} %.")
    print(f"- **No plan whatever** whose drive acceleration (of the link the passive one hangs from) stays within "
          f"the EI command's {peak:.1f} rad/s² has a worst V below {least_worst_v(s, (lo, hi), accel=peak):.1f} % "
          f"there; V <= 5 % needs at least {need:.0f} rad/s² ({need / peak:.0f}x EI's).")
    step, step_need = (least_worst_v(s, (lo, hi), accel=peak, reference="step"),
                       least_limit(s, (lo, hi), 5.0, "accel", reference="step"))
    print("- V here is against the rigid plan of the same tf, the issue's definition. The shapers' textbook bands "
          "(EI about 0.78-1.25, ZVD 0.83-1.20) are against the step; against the rigid plan of the same tf the "
          "shapers narrow too (above).")
    print("- In the textbook convention (V against the step) the bound within EI's drive acceleration is "
          f"{step:.1f} %: V <= 5 % over 0.70-1.30 needs at least {step_need:.1f} rad/s² "
          f"({step_need / peak:.2f}x EI's). So the goal cannot be met by any plan in either convention; "
          "in the textbook one it is narrowly out of reach.\n")


def periods_note(arm) -> str:
    """Which period is which: eq. (24)'s counts the motion times, the locked-motor one tunes the shapers."""
    return (f"Two periods, not to be confused: the natural period T = {arm.natural_period:.4g} s of eq. (24) (motors "
            f"free), which the tf's below count; and the locked-motor period {arm.locked_period:.4g} s (motors held: "
            "the servo-driven arm's passive mode, 2 pi sqrt(J3 / k3)), which the shapers are tuned to.")


def main() -> None:
    base = load_preset("paper")
    print("# Robustness to the spring's error (issue 12)\n")
    print(__doc__.split("\n\n", 2)[2].strip().replace("\n", " ") + "\n")
    print(periods_note(base.arm) + "\n")
    print(f"Made by `python benchmarks/robustness_table.py`; relative stiffness errors from {ERRORS[0]:+.0%} to "
          f"{ERRORS[-1]:+.0%} in steps of 1 %.\n")
    for tf in (base.tf, 2 * base.arm.natural_period):
        s = base.with_changes(tf=tf)
        print(f"## tf = {tf:.4g} s ({tf / base.arm.natural_period:.2f} natural periods)\n")
        for drive in ("servo", "torque"):
            lp = band_lp(s, drive)
            rows = table(s, commands(s, lp, drive), drive)
            if drive == "servo":
                name = "robustness_paper_tf" if tf < base.arm.natural_period else "robustness_two_periods"
                figure(s, rows, ROOT / "docs" / "images" / f"{name}.png")
        lp = band_lp(s)
        bounds(s, flatarm.plan(s), lp)
        if tf > base.arm.natural_period:
            textbook(s)


def textbook(s) -> None:
    """At 2T in the textbooks' convention: the shapers' own bands, and a band plan that meets V <= 5 % over the goal."""
    lo, hi = goal(s)
    ei = shaped_motor(s, "ei")
    ei_peak = float(np.abs(ei(np.linspace(0.0, s.tf, 20001), 2)).max())

    def meets(factor):
        spec = RobustBand(lo, hi, swing_factor=10.0, torque_factor=10.0, accel_cap=factor * ei_peak, reference="step")
        return band_robust_plan(s, spec)

    # the least acceleration (in EI's) at which the program's worst V is 4.9 %, by bisection: the polygon bounds the
    # envelope within 1 %, so the arm's V then stays within 5 %
    low, high = 1.0, 3.0
    for _ in range(12):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if meets(mid)[1] > 4.9 else (low, mid)
    plan, worst = meets(high)
    cmds = {"plain flat": flatarm.plan(s),
            f"robust flat, band LP (V vs step), motor acceleration <= {high:.2f}x EI's": plan}
    for name in ("zv", "zvd", "ei"):
        cmds[f"{name.upper()} shaper"] = shaped_motor(s, name)
    rows = table(s, cmds, "servo", reference="step")
    v = max(r["residual_pct"] for r in rows[list(cmds)[1]] if lo - 1e-9 <= r["stiffness_error"] <= hi + 1e-9)
    print(f"In this convention the shapers' bands are close to the textbooks' (wider at the high end: each shaped "
          f"command is a smooth profile, not an impulse). A band-robust flat plan "
          f"(`[motion] robustness = {{band = [{lo:.4f}, {hi:.4f}], reference = \"step\", accel_cap_rad_s2 = "
          f"{high * ei_peak:.1f}, swing_factor = 10, torque_factor = 10}}`) keeps V <= 5 % over the goal's whole "
          f"frequency ratio 0.70-1.30: worst V {v:.2f} % on the ODE of each arm ({worst:.2f} % in the program), with "
          f"{high:.2f}x the EI command's peak motor acceleration ({high * ei_peak:.1f} rad/s²). That is the goal met "
          "in the textbook convention, at a higher acceleration than the goal allows.\n")


if __name__ == "__main__":
    main()
