"""``flatarm export-plan``: a scenario's plan as a trajectory file (CSV, ROS 2 YAML, MCAP, C header, PLC cam table)."""

from __future__ import annotations

from pathlib import Path

from flatarm import __version__

from ..base.errors import FlatarmError
from ..files.plan_formats import PLAN_FORMATS, SAMPLED_FORMATS, TOLERANCE_FORMATS, write_plan
from ..planning import plan
from .common import add_scenario_options, scenario_from_args


def cmd_export_plan(args) -> int:
    """`flatarm export-plan`: write the plan in one format; print the file's name."""

    if args.rate is not None and args.format not in SAMPLED_FORMATS:
        raise FlatarmError(f"--rate applies to the sampled formats {', '.join(SAMPLED_FORMATS)}, not --format "
                           f"{args.format} (the C header and the cam table hold the plan at any time)")
    if args.tolerance is not None and args.format not in TOLERANCE_FORMATS:
        raise FlatarmError(f"--tolerance applies to --format {', '.join(TOLERANCE_FORMATS)}, not --format "
                           f"{args.format}")
    scenario = scenario_from_args(args)
    path = write_plan(args.out, args.format, scenario, plan(scenario), version=__version__, rate=args.rate,
                      tolerance=args.tolerance)
    print(f"wrote {path}")
    return 0


def register(sub) -> None:
    """The ``export-plan`` sub-command."""
    p = sub.add_parser("export-plan", help="the plan as a trajectory file: CSV, ROS 2 JointTrajectory (YAML, MCAP), "
                                           "a header-only C99 evaluator, or a PLC cam table of quintic segments")
    add_scenario_options(p)
    p.add_argument("--format", required=True, choices=PLAN_FORMATS,
                   help="csv: every joint's q, dq, ddq and the motor torques; ros2-yaml, mcap: a "
                        "trajectory_msgs/msg/JointTrajectory of the motor joints; c: a header-only C99 file with "
                        "flatarm_plan_eval(); poly5: quintic cam segments of the motor joints")
    p.add_argument("--out", type=Path, required=True, help="the file to write")
    p.add_argument("--rate", type=float, default=None,
                   help="samples per second of csv, ros2-yaml and mcap (Hz, default 100; the last sample at tf)")
    p.add_argument("--tolerance", type=float, default=None, metavar="RAD",
                   help="poly5: largest position deviation of the segments from the plan (rad, default 1e-6)")
    p.set_defaults(func=cmd_export_plan)
