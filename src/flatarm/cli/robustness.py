"""``flatarm robustness``: the residual swing on arms whose spring is off, against the rigid plan and shapers."""

from __future__ import annotations

from pathlib import Path

from .. import planning
from ..analysis.sensitivity import (
    PARAMETERS,
    STUDY_BUDGET_S,
    check_samples,
    error_budget,
    monte_carlo,
    residual_curves,
    sensitivity,
    sensitivity_summary,
    shaped_motor,
)
from ..base.errors import FlatarmError
from ..base.io import read_toml
from ..files.schema import UncertaintyFile, validated
from ..files.sensitivity_files import SENSITIVITY_STEM, SENSITIVITY_TABLE, write_sensitivity_table
from ..model.parameters import parse_range
from ..planning.robust import DRIVES, REFERENCES
from ..planning.shapers import SHAPERS
from .common import (
    add_quantity_option,
    add_scenario_options,
    print_json,
    print_summary,
    scenario_from_args,
    servo_gains_from,
)


def _commands(scenario, args) -> tuple[str, dict]:
    """The plan examined (plain or robust) first, then what it is compared with."""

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

    budget = f"a {STUDY_BUDGET_S:g} s budget" + ("" if seconds_left >= STUDY_BUDGET_S else
                                                 f", {seconds_left:.0f} s of it left by --stiffness-error")
    why = (f"each error takes about {each:.2g} s here (every command's residual and the reference's), within {budget}"
           + ("" if seconds_left >= each else ": give --stiffness-error fewer errors"))
    return parse_range(text, f"--{option}", example="-0.3:0.3:7", max_points=max(int(seconds_left // each), 0),
                       why=why)


def _ranges(args, scenario, main: str, commands: dict, gains) -> tuple[tuple, dict, float]:
    """The stiffness errors and the other parameters' errors asked for, each checked against what the study's budget
    leaves before any is run; and the seconds left after them."""

    budget = dict(drive=args.drive, servo_gains=gains, reference=args.reference)
    each = error_budget(scenario, commands, **budget)[1]
    errors = _errors(args.stiffness_error, "stiffness-error", STUDY_BUDGET_S, each)
    left, others = STUDY_BUDGET_S - len(errors) * each, {}
    one = error_budget(scenario, {main: commands[main]}, **budget)[1]
    for parameter in (p for p in PARAMETERS if p != "stiffness"):  # the stiffness errors are the study's own
        text = getattr(args, f"{parameter}_error")
        if text is not None:
            others[parameter] = _errors(text, f"{parameter}-error", left, one)
            left -= len(others[parameter]) * one
    return errors, others, max(left, 0.0)


def cmd_robustness(args) -> int:
    """`flatarm robustness`: residual, V and the 5 % band over a range of stiffness errors."""
    from ..drawing import save_figure
    from ..drawing.results import sensitivity_figure

    scenario = scenario_from_args(args)
    main, commands = _commands(scenario, args)
    gains = servo_gains_from(args)
    errors, others, left = _ranges(args, scenario, main, commands, gains)
    uncertainty = _uncertainty(args)
    if uncertainty is not None:
        check_samples(args.monte_carlo, drive=args.drive, budget_s=left)  # before any work
    options = dict(drive=args.drive, servo_gains=gains, reference=args.reference)
    rows = sensitivity(scenario, commands, errors, **options)
    plan = commands[main]
    others = {parameter: sensitivity(scenario, {main: plan}, values, parameter=parameter, **options)[main]
              for parameter, values in others.items()}
    summary = sensitivity_summary(rows, main, plan, others=others, **options)
    if uncertainty is not None:
        result = monte_carlo(scenario, plan, uncertainty, args.monte_carlo, drive=args.drive, budget_s=left)
        summary["monte_carlo"] = result if args.json else {k: v for k, v in result.items() if k != "residual_rad"}
    if args.out:
        write_sensitivity_table(args.out / SENSITIVITY_TABLE, rows)
        save_figure(sensitivity_figure(errors, residual_curves(rows)), args.out / SENSITIVITY_STEM)
    print_json(summary) if args.json else print_summary({k: v for k, v in summary.items() if k != "compared"})
    return 0


def _uncertainty(args):
    """The ``[uncertainty]`` table of ``--uncertainty`` when ``--monte-carlo`` asks for arms, else None."""

    if not args.monte_carlo:
        return None
    if args.uncertainty is None:
        raise FlatarmError("--monte-carlo needs --uncertainty FILE ([uncertainty] stiffness_rel = 0.05, ...)")
    return validated(UncertaintyFile, read_toml(args.uncertainty), where=str(args.uncertainty)).uncertainty


def register(sub) -> None:
    """The ``robustness`` sub-command."""
    p = sub.add_parser("robustness", help="residual swing when the real spring is off, against the rigid plan")
    add_scenario_options(p)
    p.add_argument("--drive", choices=DRIVES, default="servo",
                   help="how the motors are driven: the planned torques open loop, or position control (default)")
    add_quantity_option(p, "servo_gains")
    p.add_argument("--reference", choices=REFERENCES, default="rigid",
                   help="V against the rigid straight-line plan of the same tf (default) or against the step, the "
                        "input-shaping textbooks' convention")
    p.add_argument("--stiffness-error", default="-0.3:0.3:25", metavar="A:B:N",
                   help="relative stiffness errors of the real arm, START:STOP:N (default -0.3:0.3:25)")
    for parameter, what in (("damping", "damping coefficient"), ("inertia", "last link's inertia")):
        p.add_argument(f"--{parameter}-error", default=None, metavar="A:B:N",
                       help=f"also the residual over relative errors of the {what}, START:STOP:N (say -0.3:0.3:7)")
    p.add_argument("--shaper", choices=SHAPERS, default=None,
                   help="compare with the rigid command shaped by this input shaper (servo drive)")
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N",
                   help="also draw N arms from --uncertainty and give the residual, final error and area percentiles")
    p.add_argument("--uncertainty", type=Path, default=None, metavar="FILE",
                   help="TOML: [uncertainty] stiffness_rel, damping_rel, inertia_rel (standard deviations), "
                        "distribution = 'normal' | 'uniform', seed")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write robustness.csv and robustness.png here")
    p.set_defaults(func=cmd_robustness)
