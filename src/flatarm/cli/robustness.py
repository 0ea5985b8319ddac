"""``flatarm robustness``: the residual swing on arms whose spring is off, against the rigid plan and shapers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .common import (add_scenario_options, add_servo_gains_option, print_json, print_summary, scenario_from_args,
                     servo_gains_from)
from .. import planning


def _commands(scenario, args) -> tuple[str, dict]:
    """The plan examined (plain or robust) first, then what it is compared with."""
    from ..analysis.sensitivity import shaped_motor

    commands = {"plain": planning.plan(scenario.with_robustness())}
    main = "plain"
    if scenario.robust_order or scenario.robust_band:
        main = scenario.plan_label
        commands[main] = planning.plan(scenario)
    if args.shaper:
        commands[args.shaper.upper()] = shaped_motor(scenario, args.shaper)
    return main, commands


def _errors(text: str, option: str, seconds_left: float, each: float) -> tuple[float, ...]:
    """The values of ``START:STOP:N``, refused (before any is made) beyond what ``seconds_left`` allows at ``each``."""
    from ..analysis.study import parse_range
    from ..base.errors import FlatarmError
    from ..analysis.sensitivity import STUDY_BUDGET_S

    limit = max(int(seconds_left // each), 0)
    try:
        count = int(text.split(":")[2]) if text.count(":") == 2 else None
    except ValueError:  # parse_range says what is wrong
        count = None
    if count is not None and count > limit:
        budget = f"a {STUDY_BUDGET_S:g} s budget" + ("" if seconds_left >= STUDY_BUDGET_S else
                                                     f", {seconds_left:.0f} s of it left by --stiffness-error")
        valid = f"must be in [1, {limit}]" if limit else "leaves no time for one: give --stiffness-error fewer errors"
        raise FlatarmError(f"--{option} = {text!r}: N = {count} {valid}: each error takes about {each:.2g} s here "
                           f"(every command's residual and the reference's), within {budget}")
    return parse_range(text, option)


def _ranges(args, scenario, main: str, commands: dict, gains) -> tuple[tuple, dict, float]:
    """The stiffness errors and the other parameters' errors asked for, each checked against what the study's budget
    leaves before any is run; and the seconds left after them."""
    from ..analysis.sensitivity import STUDY_BUDGET_S, error_budget

    budget = dict(drive=args.drive, servo_gains=gains, reference=args.reference)
    each = error_budget(scenario, commands, **budget)[1]
    errors = _errors(args.stiffness_error, "stiffness-error", STUDY_BUDGET_S, each)
    left, others = STUDY_BUDGET_S - len(errors) * each, {}
    one = error_budget(scenario, {main: commands[main]}, **budget)[1]
    for parameter in ("damping", "inertia"):
        text = getattr(args, f"{parameter}_error")
        if text is not None:
            others[parameter] = _errors(text, f"{parameter}-error", left, one)
            left -= len(others[parameter]) * one
    return errors, others, max(left, 0.0)


def cmd_robustness(args) -> int:
    """`flatarm robustness`: residual, V and the 5 % band over a range of stiffness errors."""
    from ..base.extrema import max_abs
    from ..analysis.sensitivity import band, check_samples, monte_carlo, sensitivity

    scenario = scenario_from_args(args)
    main, commands = _commands(scenario, args)
    gains = servo_gains_from(args)
    errors, others, left = _ranges(args, scenario, main, commands, gains)
    uncertainty = _uncertainty(args)
    if uncertainty is not None:
        check_samples(args.monte_carlo, drive=args.drive, budget_s=left)  # before any work
    rows = sensitivity(scenario, commands, errors, drive=args.drive, servo_gains=gains, reference=args.reference)
    plan = commands[main]
    summary = {"plan": main, "drive": args.drive, "servo_gains": gains, "reference": args.reference,
               "stiffness_error": list(errors),
               "residual_amplitude_rad": [r["residual_amplitude_rad"] for r in rows[main]],
               "residual_pct": [r["residual_pct"] for r in rows[main]], "band_5pct": band(rows[main]),
               "peak_torque_nm": max_abs(plan.torque, 0.0, plan.tf).tolist(),
               "max_passive_rad": float(max_abs(lambda t: plan.q(t)[:, plan.arm.n_motors:], 0.0, plan.tf).max()),
               "compared": {name: {"band_5pct": band(r), "residual_pct": [x["residual_pct"] for x in r]}
                            for name, r in rows.items() if name != main}}
    for parameter, values in others.items():
        r = sensitivity(scenario, {main: plan}, values, drive=args.drive, parameter=parameter,
                        servo_gains=gains, reference=args.reference)[main]
        summary[parameter] = {f"{parameter}_error": list(values),
                              "residual_amplitude_rad": [x["residual_amplitude_rad"] for x in r],
                              "residual_pct": [x["residual_pct"] for x in r], "band_5pct": band(r)}
    if uncertainty is not None:
        result = monte_carlo(scenario, plan, uncertainty, args.monte_carlo, drive=args.drive, budget_s=left)
        summary["monte_carlo"] = result if args.json else {k: v for k, v in result.items() if k != "residual_rad"}
    if args.out:
        _write(args.out, rows, errors)
    print_json(summary) if args.json else print_summary({k: v for k, v in summary.items() if k != "compared"})
    return 0


def _uncertainty(args):
    """The ``[uncertainty]`` table of ``--uncertainty`` when ``--monte-carlo`` asks for arms, else None."""
    from ..base.errors import FlatarmError
    from ..base.io import read_toml
    from ..files.schema import UncertaintyFile, validated

    if not args.monte_carlo:
        return None
    if args.uncertainty is None:
        raise FlatarmError("--monte-carlo needs --uncertainty FILE ([uncertainty] stiffness_rel = 0.05, ...)")
    return validated(UncertaintyFile, read_toml(args.uncertainty), where=str(args.uncertainty)).uncertainty


def _write(out: Path, rows: dict, errors) -> None:
    from .. import drawing as plotting
    from ..base.io import write_csv
    from ..drawing.results import sensitivity_figure

    out.mkdir(parents=True, exist_ok=True)
    names = list(rows)
    data = np.column_stack([errors] + [[r["residual_pct"] for r in rows[n]] for n in names])
    write_csv(out / "robustness.csv", ["stiffness_error"] + [f"V_{n.replace(' ', '_')} [%]" for n in names], data)
    plotting.save_figure(sensitivity_figure(errors, {n: [r["residual_pct"] for r in rows[n]] for n in names}),
                         out / "robustness")


def register(sub) -> None:
    """The ``robustness`` sub-command."""
    p = sub.add_parser("robustness", help="residual swing when the real spring is off, against the rigid plan")
    add_scenario_options(p)
    p.add_argument("--drive", choices=("torque", "servo"), default="servo",
                   help="how the motors are driven: the planned torques open loop, or position control (default)")
    add_servo_gains_option(p)
    p.add_argument("--reference", choices=("rigid", "step"), default="rigid",
                   help="V against the rigid straight-line plan of the same tf (default) or against the step, the "
                        "input-shaping textbooks' convention")
    p.add_argument("--stiffness-error", default="-0.3:0.3:25", metavar="A:B:N",
                   help="relative stiffness errors of the real arm, START:STOP:N (default -0.3:0.3:25)")
    for parameter, what in (("damping", "damping coefficient"), ("inertia", "last link's inertia")):
        p.add_argument(f"--{parameter}-error", default=None, metavar="A:B:N",
                       help=f"also the residual over relative errors of the {what}, START:STOP:N (say -0.3:0.3:7)")
    p.add_argument("--shaper", choices=("zv", "zvd", "ei"), default=None,
                   help="compare with the rigid command shaped by this input shaper (servo drive)")
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N",
                   help="also draw N arms from --uncertainty and give the residual, final error and area percentiles")
    p.add_argument("--uncertainty", type=Path, default=None, metavar="FILE",
                   help="TOML: [uncertainty] stiffness_rel, damping_rel, inertia_rel (standard deviations), "
                        "distribution = 'normal' | 'uniform', seed")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write robustness.csv and robustness.png here")
    p.set_defaults(func=cmd_robustness)
