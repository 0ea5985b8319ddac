"""``flatarm export-plan``: a scenario's plan as a trajectory file (CSV, ROS 2 YAML, MCAP, C header, PLC cam table)."""

from __future__ import annotations

import warnings
from pathlib import Path

from ..base.errors import FlatarmError
from .common import add_scenario_options, scenario_from_args
from ..planning import plan

#: Formats sampled at ``--rate``.
SAMPLED = ("csv", "ros2-yaml", "mcap")
#: Every format, in the order of the help.
FORMATS = (*SAMPLED, "c", "poly5")


def _writer(fmt: str):
    """The library function writing ``fmt``."""
    if fmt == "c":
        from ..files.c_header import write_c

        return write_c
    if fmt == "poly5":
        from ..files.cam_table import write_poly5

        return write_poly5
    from ..files import trajectory

    return {"csv": trajectory.write_csv, "ros2-yaml": trajectory.write_ros2_yaml, "mcap": trajectory.write_mcap}[fmt]


def cmd_export_plan(args) -> int:
    """`flatarm export-plan`: write the plan in one format; print the file's name."""
    from flatarm import __version__  # the package's own (edge layer, as this module)

    from ..files.trajectory import JointFrame, Provenance, check_flatarm_frame

    if args.rate is not None and args.format not in SAMPLED:
        raise FlatarmError(f"--rate applies to the sampled formats {', '.join(SAMPLED)}, not --format {args.format} "
                           "(the C header and the cam table hold the plan at any time)")
    if args.tolerance is not None and args.format != "poly5":
        raise FlatarmError(f"--tolerance applies to --format poly5, not --format {args.format}")
    scenario = scenario_from_args(args)
    if scenario.joint_torques:
        names = ", ".join(name for name, _ in scenario.joint_torques)
        warnings.warn(f"the scenario's joint torques ({names}) are not in the plan: an arm with them will not "
                      "follow the exported motion exactly")
    options = dict(provenance=Provenance(scenario.name, scenario.arm.name, __version__))
    frame = JointFrame.of(scenario.model, scenario.arm.n_links)
    if args.format in SAMPLED:
        options["frame"] = frame
    else:
        check_flatarm_frame(frame, args.format)
    if args.format != "poly5":
        options.update(gravity_m_s2=scenario.gravity_m_s2, links=scenario.arm.links)
    if args.rate is not None:
        options["rate"] = args.rate
    if args.tolerance is not None:
        options["tolerance"] = args.tolerance
    path = _writer(args.format)(args.out, plan(scenario), **options)
    print(f"wrote {path}")
    return 0


def register(sub) -> None:
    """The ``export-plan`` sub-command."""
    p = sub.add_parser("export-plan", help="the plan as a trajectory file: CSV, ROS 2 JointTrajectory (YAML, MCAP), "
                                           "a header-only C99 evaluator, or a PLC cam table of quintic segments")
    add_scenario_options(p)
    p.add_argument("--format", required=True, choices=FORMATS,
                   help="csv: every joint's q, dq, ddq and the motor torques; ros2-yaml, mcap: a "
                        "trajectory_msgs/msg/JointTrajectory of the motor joints; c: a header-only C99 file with "
                        "flatarm_plan_eval(); poly5: quintic cam segments of the motor joints")
    p.add_argument("--out", type=Path, required=True, help="the file to write")
    p.add_argument("--rate", type=float, default=None,
                   help="samples per second of csv, ros2-yaml and mcap (Hz, default 100; the last sample at tf)")
    p.add_argument("--tolerance", type=float, default=None, metavar="RAD",
                   help="poly5: largest position deviation of the segments from the plan (rad, default 1e-6)")
    p.set_defaults(func=cmd_export_plan)
