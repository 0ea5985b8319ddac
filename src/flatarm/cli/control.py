"""``flatarm control``: feedback around the flat plan, the closed loop beside the open loop on arms whose spring is
off, and the files a real-time controller loads."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..analysis.closed_loop_study import MAX_ERRORS, closed_loop_study
from ..base.errors import FlatarmError
from ..control.closed_loop import DEFAULT_T_AFTER
from ..control.linearised import DRIVES
from ..files.control_files import CONTROL_FILES, write_control_files
from ..model.control_settings import ControlSettingsError
from ..model.parameters import QUANTITIES, parse_range
from .common import (
    add_quantity_option,
    add_scenario_options,
    option_numbers,
    print_json,
    refuse_nonempty,
    scenario_from_args,
)

#: The stiffness errors of the real arm when no error is asked for (the issue's goal: -30..+30 %).
DEFAULT_STIFFNESS_ERRORS = "-0.3:0.3:7"
#: The controller's options: quantity -> the field of ``[control]`` it sets.
CONTROL_OPTIONS = {"control_rate": "rate_hz", "delay_samples": "delay_samples", "encoder_counts": "encoder_counts"}
#: How the table names the error a row varies: the stiffness k, the damping c.
SYMBOLS = {"stiffness": "k", "damping": "c"}
#: The figures ``--out`` writes beside the files, by stem.
FIGURES = ("settle_time", "settling")


def _counts(text: str) -> int | tuple[int, ...]:
    """``--encoder-counts N`` or ``N1,N2,...`` as integers (the library checks their range)."""
    values = QUANTITIES["encoder_counts"].parse(text)
    if not all(v == int(v) for v in values):
        raise FlatarmError(f"--encoder-counts = {text!r} must be {QUANTITIES['encoder_counts'].valid}")
    counts = tuple(int(v) for v in values)
    return counts[0] if len(counts) == 1 else counts


def _scenario(args):
    """The scenario with the controller's options and ``--torque-limit`` applied; a bad value named by its option."""
    scenario = scenario_from_args(args)
    given = {"control_rate": args.control_rate, "delay_samples": args.delay_samples,
             "encoder_counts": None if args.encoder_counts is None else _counts(args.encoder_counts)}
    changes = {CONTROL_OPTIONS[name]: value for name, value in given.items() if value is not None}
    try:  # the ranges, then the rate against the arm's frequencies (as a scenario file's [control] is checked)
        control = replace(scenario.control, **changes)
        control.check(scenario.arm.n_links, scenario.arm.n_motors, float(max(scenario.arm.natural_frequencies)))
    except ControlSettingsError as exc:  # control.<key> = ...: named as the option the user typed
        text = str(exc)
        for name, key in CONTROL_OPTIONS.items():
            text = text.replace(f"control.{key} =", f"{QUANTITIES[name].cli_flags[0]} =")
        raise ControlSettingsError(text) from None
    torque_limit = option_numbers(args, "torque_limit")
    limits = scenario.limits if torque_limit is None else replace(scenario.limits, torque_nm=torque_limit)
    return replace(scenario, control=control, limits=limits)


def _errors(args) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The stiffness and damping errors asked for (the stiffness's by default when neither is)."""
    read = lambda text, flag: parse_range(text, flag, "relative errors of the real arm", "-0.3:0.3:7",
                                          max_points=MAX_ERRORS, why="the most errors of one study")
    stiffness = args.stiffness_error
    if stiffness is None and args.damping_error is None:
        stiffness = DEFAULT_STIFFNESS_ERRORS
    return (read(stiffness, "--stiffness-error") if stiffness is not None else (),
            read(args.damping_error, "--damping-error") if args.damping_error is not None else ())


def _print_table(summary: dict) -> None:
    """One line per real arm: the closed loop's figures, then the open loop's."""
    print(f"{summary['scenario']}: {summary['plan']}, {summary['drive']} drive, controller at "
          f"{summary['controller']['rate_hz']:g} Hz, delay {summary['controller']['delay_samples']}, torque limit "
          f"{summary['torque_limit_nm']} N m; settle to {summary['settle_tolerance_rad']:g} rad")
    print(f"{'real arm':>12} | {'settle s':>8} {'peak torque N m':>17} {'track rad':>9} {'area m2':>8} | open loop: "
          f"{'settle s':>8} {'peak torque N m':>17} {'track rad':>9} {'area m2':>8}")
    fmt = lambda v, width: f"{'none':>{width}}" if v is None else f"{v:{width}.4g}"
    peaks = lambda p: f"{' '.join(f'{x:.4g}' for x in p):>17}"
    for i, varied in enumerate(summary["varied"]):
        error = summary[f"{varied}_error"][i]
        row = [" ".join([fmt(summary[f"{p}settle_time_s"][i], 8), peaks(summary[f"{p}peak_torque_nm"][i]),
                         fmt(summary[f"{p}tracking_error_rad"][i], 9), fmt(summary[f"{p}swept_area_m2"][i], 8)])
               for p in ("", "open_loop_")]
        print(f"{SYMBOLS[varied]} {error:+10.1%} | {row[0]} | {' ' * 10} {row[1]}")
    print(f"worst settle time: closed loop {fmt(summary['worst_settle_time_s'], 0)} s, open loop "
          f"{fmt(summary['open_loop_worst_settle_time_s'], 0)} s; within the torque limit: "
          f"{summary['within_torque_limit']}")


def cmd_control(args) -> int:
    """`flatarm control`: the closed loop and the open loop on each real arm; files a real controller loads."""
    scenario = _scenario(args)
    stiffness, damping = _errors(args)
    gains = option_numbers(args, "servo_gains")
    if args.drive == "servo" and gains is None:
        raise FlatarmError("--drive servo needs --servo-gains KP,KD: the PD loops on the motors whose set-points the "
                           "controller corrects (N m/rad, N m s/rad)")
    if gains is not None and args.drive != "servo":
        raise FlatarmError(f"{QUANTITIES['servo_gains'].cli_flags[0]} needs --drive servo")
    if args.out:
        refuse_nonempty(args.out, args.overwrite)
    study = closed_loop_study(scenario, stiffness_errors=stiffness, damping_errors=damping, drive=args.drive,
                              servo_gains=gains, t_after=args.t_after, area=not args.no_area)
    summary = study.summary()
    if args.out:
        from ..drawing import save_figure
        from ..drawing.closed_loop import settle_time_figure, settling_figure

        write_control_files(args.out, study.controller, summary)
        save_figure(settle_time_figure(summary), args.out / FIGURES[0])
        save_figure(settling_figure(summary, *study.settling_curves()), args.out / FIGURES[1])
    if args.json:
        print_json(summary)
    else:
        _print_table(summary)
        if args.out:
            print(f"wrote {args.out}/ ({', '.join(CONTROL_FILES.values())}, "
                  f"{', '.join(f + '.png' for f in FIGURES)})")
    return 0


def register(sub) -> None:
    """The ``control`` sub-command."""
    p = sub.add_parser("control", help="feedback around the flat plan: the closed loop against the open loop on "
                                       "arms whose spring is off; gains, drive and observer files for a controller")
    add_scenario_options(p)
    for name in CONTROL_OPTIONS:
        add_quantity_option(p, name, **({"type": int} if name == "delay_samples" else {}))
    add_quantity_option(p, "torque_limit")
    p.add_argument("--stiffness-error", default=None, metavar="A:B:N",
                   help="relative stiffness errors of the real arm against the controller's model, START:STOP:N "
                        f"(default {DEFAULT_STIFFNESS_ERRORS} unless --damping-error is given)")
    p.add_argument("--damping-error", default=None, metavar="A:B:N",
                   help="relative damping errors of the real arm, START:STOP:N (say -0.5:1.0:4)")
    p.add_argument("--drive", choices=DRIVES, default="torque",
                   help="torque: the controller corrects the planned torques (default); servo: it corrects the "
                        "set-points of PD loops on the motors (give --servo-gains)")
    add_quantity_option(p, "servo_gains")
    p.add_argument("--t-after", type=float, default=DEFAULT_T_AFTER,
                   help=f"run the closed loop this long past tf (s; default {DEFAULT_T_AFTER:g}): its settle time is "
                        "looked for up to there")
    p.add_argument("--no-area", action="store_true", help="skip the swept areas")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", type=Path, default=None,
                   help="write gains.csv, drive.csv, observer.csv (the contract: docs/control.rst), summary.json and "
                        "the figures here")
    p.add_argument("--overwrite", action="store_true", help="write into a non-empty --out folder")
    p.set_defaults(func=cmd_control)
