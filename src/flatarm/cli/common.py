"""What every command shares: scenario options spelled from the parameter registry, printing, progress."""

from __future__ import annotations

import argparse
import math
import re
import sys
import warnings
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from ..base.errors import FlatarmError, check_positive
from ..base.io import to_json
from ..files.model_import import READERS, read_model_file
from ..files.scenario_file import PRESETS, load_preset, load_scenario, scenario_from_dict
from ..model.parameters import JOINT_TORQUE_QUANTITIES, QUANTITIES, joint_torques_from, parse_range
from ..planning.robust import RobustBand

#: Scenario quantities every scenario command takes as options (see :mod:`flatarm.model.parameters`).
SCENARIO_QUANTITIES = ("stiffness", "natural_period", "tf", "damping_ratio", "damping", "damping_model")
#: Those a grid command (``flatarm map``) takes as ranges instead.
GRID_QUANTITIES = ("stiffness", "natural_period", "tf")


#: A number as Python's float() reads it (no sign).
_NUMBER = r"(?:(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|inf(?:inity)?|nan)"
#: A value that starts with a minus sign and is no option: ``-1e-3``, ``-0.3:0.3:7``, ``-0.3:-0.1``, ``-1,2``.
NEGATIVE_VALUE = re.compile(rf"^-{_NUMBER}(?:[:,][-+]?{_NUMBER})*$", re.I)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (exit status 2), and which reads a value that starts with a
    minus sign (``-1e-3``, a range ``-0.3:0.3:7``, ``-0.3:0.3``, a list ``-1,2``) as a value, not an option."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes anything that starts with '-' for an option unless this matcher says it is a number;
        # every sub-parser is a Parser (parser_class=Parser), so every command reads ranges as typed
        self._negative_number_matcher = NEGATIVE_VALUE

    def error(self, message):
        self.exit(2, f"flatarm: error: {self.prog}: {message} (see {self.prog} --help)\n")


class DeprecatedOption(DeprecationWarning):
    """An option spelled as an earlier release meant it: still accepted, and said on standard error (the library's
    DeprecationWarnings, for programs, are not)."""


class _NumberOrLegacyChoice(argparse.Action):
    """A number option that still takes, under a flag an earlier release gave another quantity, that quantity's named
    values, with a :class:`DeprecatedOption` warning: ``--damping 1e-5`` is the damping coefficient, ``--damping
    paper`` the damping model (``--damping-model paper``) as it was."""

    def __init__(self, *args, legacy: dict, **kwargs):
        super().__init__(*args, **kwargs)
        self.legacy = legacy

    def __call__(self, parser, namespace, value, option_string=None):
        other = self.legacy.get(option_string)
        if other is not None and value in other.choices:
            _warn_legacy(option_string, value, other)
            setattr(namespace, other.name, value)
            return
        try:
            setattr(namespace, self.dest, float(value))
        except ValueError:
            raise argparse.ArgumentError(self, f"invalid float value: {value!r}") from None


class _LegacyChoice(argparse.Action):
    """A flag an earlier release gave this quantity, where no other quantity took it over: its value stored, with a
    :class:`DeprecatedOption` warning."""

    def __call__(self, parser, namespace, value, option_string=None):
        _warn_legacy(option_string, value, QUANTITIES[self.dest])
        setattr(namespace, self.dest, value)


def _warn_legacy(flag: str, value: str, quantity) -> None:
    owner = next((q for q in QUANTITIES.values() if flag in q.cli_flags), None)  # whose option the flag is now
    now = f"{flag} means {owner.cli_flags[0]} now; " if owner else ""
    warnings.warn(f"{flag} {value}: {now}the {quantity.name.replace('_', ' ')} is {quantity.cli_flags[0]} {value} "
                  f"({flag} {value} is read so for one more release)", DeprecatedOption, stacklevel=2)


def add_quantity_option(p: argparse.ArgumentParser, name: str, **overrides) -> None:
    """``--<name>`` (and its aliases) for a registered quantity, with its unit and range in the help.

    A quantity of several numbers (:attr:`~flatarm.model.parameters.Quantity.count` other than 1) is read as text
    and by :func:`option_numbers`; a flag an earlier release gave another quantity still sets that one, with a
    :class:`DeprecatedOption` warning (``--damping paper``).
    """
    q = QUANTITIES[name]
    kwargs = dict(dest=name, default=None, help=q.help())
    if q.metavar:
        kwargs["metavar"] = q.metavar
    legacy = {f: other for other in QUANTITIES.values() for f in other.deprecated_flags if f in q.cli_flags}
    if q.choices:
        kwargs["choices"] = q.choices
    elif legacy:
        kwargs.update(action=_NumberOrLegacyChoice, legacy=legacy)
        kwargs["help"] += "".join(f" ({f} {'|'.join(o.choices)} is still read as {o.cli_flags[0]}, as earlier "
                                  "releases meant it)" for f, o in legacy.items())
    else:
        kwargs["type"] = float if q.count == 1 else str
    kwargs.update(overrides)
    p.add_argument(*q.cli_flags, **kwargs)
    taken = {f for action in p._actions for f in action.option_strings}
    for flag in (f for f in q.deprecated_flags if f not in taken):  # no other quantity here took the flag over
        p.add_argument(flag, dest=name, choices=q.choices, action=_LegacyChoice, help=argparse.SUPPRESS)


def add_range_option(p: argparse.ArgumentParser, name: str, *, help: str) -> None:
    """``--<flag>-range LOW:HIGH`` for each option of a registered quantity (``--stiffness-range``, ``--k3-range``),
    read by :func:`range_from`."""
    flags = tuple(f"{flag}-range" for flag in QUANTITIES[name].cli_flags)
    p.add_argument(*flags, dest=f"{name}_range", default=None, metavar="LOW:HIGH", help=help)


def range_from(args, name: str, example: str) -> tuple[float, float]:
    """``(low, high)`` of :func:`add_range_option`'s option, in the quantity's unit (the library checks the range)."""
    q = QUANTITIES[name]
    return parse_range(getattr(args, f"{name}_range"), f"{q.cli_flags[0]}-range", q.unit, example, count=False)


def option_numbers(args, name: str) -> tuple[float, ...] | None:
    """The numbers of a several-number quantity's option (``--torque-limit 0.3,0.1``), or None when not given."""
    text = getattr(args, name, None)
    return None if text is None else QUANTITIES[name].parse(text)


def add_scenario_options(p: argparse.ArgumentParser, *, grid: bool = False) -> None:
    """Scenario selection and overrides; with ``grid`` the grid quantities are left to the command."""
    src = p.add_mutually_exclusive_group()

    src.add_argument("--preset", default=None, help=f"shipped scenario: {', '.join(PRESETS)} (default paper)")
    src.add_argument("--config", type=Path, default=None,
                     help="scenario TOML file (same form as the presets), or a model file (.urdf, .xml for MJCF, "
                          ".sdf): its arm moves from rest at zero (the chain straight) to --end-rad in --tf "
                          "(default: one natural period)")
    for name in SCENARIO_QUANTITIES:
        if not (grid and name in GRID_QUANTITIES):
            add_quantity_option(p, name)
    p.add_argument("--end-rad", default=None, metavar="Q1,Q2,...",
                   help="joint angles at the end of the motion, one per joint, comma-separated (rad): replace the "
                        "scenario's end (a model file's motion ends at zero without it)")
    robust = p.add_mutually_exclusive_group()
    robust.add_argument("--robust", type=int, default=None, metavar="ORDER",
                        help="plan robust to the passive spring's error to this order (1-3, for the command's "
                             "--drive, else the scenario's; 0: plain)")
    robust.add_argument("--robust-band", default=None, metavar="LOW:HIGH",
                        help="plan with the least worst residual over these relative stiffness errors (say -0.3:0.3; "
                             "swing <= plain, torque <= 1.5x plain unless the scenario's [motion] robustness says)")


def scenario_from_args(args):
    """The scenario named by --preset/--config with the overrides applied."""

    if args.config and args.config.suffix.lower() in READERS:
        scenario = model_file_scenario(args.config)
    else:
        scenario = load_scenario(args.config) if args.config else load_preset(args.preset or "paper")
    values = {name: getattr(args, name, None) for name in SCENARIO_QUANTITIES}
    scenario = scenario.with_changes(**values)
    torques = {name: getattr(args, name, None) for name in JOINT_TORQUE_QUANTITIES}  # options of simulate
    if any(v is not None for v in torques.values()):  # as a file's [spring] keys: the library picks the ODE for them
        scenario = replace(scenario, joint_torques=joint_torques_from(torques, scenario.joint_torques))
    if getattr(args, "linear_range", None) is not None:
        flag = QUANTITIES["linear_range"].cli_flags[0]
        scenario = replace(scenario, linear_range=check_positive(flag, args.linear_range, unit="rad"))
    if getattr(args, "end_rad", None) is not None:
        scenario = replace(scenario, q_end=_angles(args.end_rad, "--end-rad", scenario.arm.n_links))
    drive = getattr(args, "drive", None)  # a robust plan asked for here is for the drive the command simulates
    if getattr(args, "robust", None) is not None:
        if not 0 <= args.robust <= 3:
            raise FlatarmError(f"--robust = {args.robust} must be an order in [0, 3] (0: the plain flat plan)")
        scenario = scenario.with_robustness(args.robust, drive=drive)
    if getattr(args, "robust_band", None) is not None:
        band = _robust_band(args.robust_band, scenario.robust_band)
        if getattr(args, "reference", None):  # the band plan minimises the V the command reports
            band = replace(band, reference=args.reference)
        scenario = scenario.with_robustness(band=band, drive=drive)
    return scenario


def model_file_scenario(path: Path):
    """The scenario of a model file given as ``--config``: its arm (passive joints as the file names them), at
    rest at zero, to zero in one natural period; the options then change it."""

    arm = read_model_file(path).arm
    zeros = [0.0] * arm.n_links
    doc = {"name": path.stem, "description": f"the arm of {path}", "arm": {"model_file": str(Path(path).resolve())},
           "motion": {"tf_s": arm.natural_period, "start_rad": zeros, "end_rad": zeros}}
    return scenario_from_dict(doc, where=str(path), base_dir=Path(path).parent)


def _angles(text: str, flag: str, count: int) -> tuple[float, ...]:
    """``count`` finite angles of a comma-separated option (rad)."""
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise FlatarmError(f"{flag} = {text!r} must be {count} finite joint angles (rad), comma-separated, one per "
                           "joint")
    return values


def servo_gains_from(args):
    """``(kp, kd)`` of ``--servo-gains``, or None; it needs ``--drive servo``."""
    gains = option_numbers(args, "servo_gains")
    if gains is not None and getattr(args, "drive", None) != "servo":
        raise FlatarmError(f"{QUANTITIES['servo_gains'].cli_flags[0]} needs --drive servo")
    return gains


def _robust_band(text: str, given):
    """``--robust-band LOW:HIGH`` as a RobustBand (with the scenario's caps, if it has a band already)."""

    low, high = parse_range(text, "--robust-band", "relative stiffness errors, -0.9 < LOW < 0 < HIGH < 10",
                            "-0.3:0.3", count=False)
    return replace(given, low=low, high=high) if given else RobustBand(low, high)


def print_json(obj) -> None:
    """``obj`` as strict JSON on standard output."""

    print(to_json(obj))


def print_summary(summary: dict) -> None:
    """A summary as aligned ``key  value`` lines (6 significant digits)."""
    width = max(len(k) for k in summary)
    for key, val in summary.items():
        if isinstance(val, float):
            val = f"{val:.6g}"
        elif isinstance(val, list):
            val = "[" + ", ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in val) + "]"
        print(f"{key:<{width}}  {val}")


class Progress:
    """The one progress reporter of long commands: ``progress("step")`` prints a line, ``progress(n, total)``
    advances a tqdm bar of points (on standard error)."""

    def __init__(self, label: str):
        self.label, self.bar = label, None

    def __call__(self, event, total: int | None = None) -> None:
        if total is None:
            print(f"flatarm: {event}", file=sys.stderr)
            return
        if self.bar is None:

            self.bar = tqdm(total=total, unit="pt", desc=self.label, file=sys.stderr, smoothing=0.1)
        self.bar.update(event)
        if self.bar.n >= total:
            self.close()

    def close(self) -> None:
        """Close the bar, if one is open."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def progress_for(args, label: str) -> Progress | None:
    """A :class:`Progress` unless ``--quiet``."""
    return None if args.quiet else Progress(label)


def add_executor_options(p) -> None:
    """Workers, a Dask scheduler, resuming, quiet and the checkpoint interval of study commands."""
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores; 1: serial)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, or 'local' to start a LocalCluster")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run, keeping finished points")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--checkpoint", type=float, default=1.0,
                   help="write finished points (the result's journal) at most every this many seconds "
                        "(default 1; 0: every chunk)")


def refuse_nonempty(path: Path, overwrite: bool) -> None:
    """Refuse to write into a folder that exists and is not empty, unless ``overwrite``."""
    if path.exists() and (not path.is_dir() or any(path.iterdir())) and not overwrite:
        raise FlatarmError(f"--out {path} exists and is not empty: choose another folder or pass --overwrite")
