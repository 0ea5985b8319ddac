"""``flatarm min-time`` and ``flatarm design``: the shortest motion within the limits; a design among obstacles."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..analysis.design import OBJECTIVES, design_search
from ..analysis.evaluate import evaluate
from ..analysis.frames import design_view
from ..analysis.min_time import MAX_EXTRA_TERMS, bang_bang_bound, min_time, min_time_over_stiffness
from ..base.errors import FlatarmError
from ..files.design_file import write_min_time_files
from ..files.obstacles_file import load_obstacles
from ..model.parameters import QUANTITIES, STUDY_ALIASES
from .common import (
    add_quantity_option,
    add_range_option,
    add_scenario_options,
    option_numbers,
    print_json,
    print_summary,
    range_from,
    scenario_from_args,
)

#: What ``flatarm design --free`` may name, by the registry's names (the spring always; ``k3``, its earlier name, too).
FREE = ("stiffness", "tf", "via")


def cmd_min_time(args) -> int:
    """`flatarm min-time`: the shortest feasible tf, for the scenario's spring or with the spring free."""

    scenario = scenario_from_args(args)
    limits = scenario.limits
    torque_limit = option_numbers(args, "torque_limit")
    if torque_limit is not None:
        limits = replace(limits, torque_nm=torque_limit)  # validated by Limits.__post_init__
    if not 0 <= args.degree <= MAX_EXTRA_TERMS:
        raise FlatarmError(f"--degree = {args.degree} must be an integer in [0, {MAX_EXTRA_TERMS}] (free coefficients "
                           "per flat output; more cannot be verified in double precision)")
    if args.stiffness_range:
        stiffness_range = range_from(args, "stiffness", "1e-3:1e-2")
        result = min_time_over_stiffness(scenario, stiffness_range, limits, extra_terms=args.degree)
    else:
        result = min_time(scenario, limits, extra_terms=args.degree)
    bound = None
    limited = limits.torque_nm is not None or limits.motors is not None
    if limited and not scenario.gravity_m_s2:  # the bound is the horizontal arm's
        arm = scenario.with_changes(stiffness=result.stiffness).arm
        bound = bang_bang_bound(arm, scenario.q_start, scenario.q_end, limits.torque_nm, motors=limits.motors,
                                tf_high=result.tf)
    summary = result.summary(bound)
    summary["degree"] = args.degree
    if args.out:
        summary = write_min_time_files(args.out, scenario, result, summary, extra_terms=args.degree)
    print_json(summary) if args.json else print_summary(summary)
    return 0


def _free(args) -> set[str]:
    """What ``--free`` frees, by the registry's names, refusing every option it would make the search ignore
    (``--free`` is authoritative)."""
    free = {STUDY_ALIASES.get(name, name) for name in args.free.split(",")}  # k3 -> stiffness
    if not free <= set(FREE):
        raise FlatarmError(f"--free = {args.free!r} must name some of stiffness (the spring; k3 is its earlier name), "
                           "tf and via")
    if "stiffness" not in free:
        raise FlatarmError(f"--free = {args.free!r}: the search always frees the spring (stiffness); add it")
    for name in ("stiffness", "natural_period"):  # the search sets the spring from tf / T: these would be ignored
        if getattr(args, name, None) is not None:
            raise FlatarmError(f"{QUANTITIES[name].cli_flags[0]} = {getattr(args, name):g}: flatarm design chooses the "
                               "spring (stiffness is always in --free) and would ignore it; drop it (several passive "
                               "joints: the scenario's stiffness ratios are kept, their common scale is searched)")
    if "via" in free and args.via_count < 1:
        raise FlatarmError("--free via needs --via-count N (1 to 4): how many via points to search")
    if args.via_count and "via" not in free:
        raise FlatarmError(f"--via-count = {args.via_count} needs via in --free (e.g. --free stiffness,tf,via): "
                           "without it no via point is searched")
    if args.tf_range and "tf" not in free:
        raise FlatarmError(f"--tf-range = {args.tf_range!r} needs tf in --free: without it the motion time is the "
                           "scenario's (--tf)")
    if args.tf_range and args.tf is not None:
        raise FlatarmError(f"--tf = {args.tf:g} with --tf-range = {args.tf_range!r}: give one (--tf sets the cycle "
                           "time, the range's top, when --tf-range is not given)")
    return free


def cmd_design(args) -> int:
    """`flatarm design`: a spring and motion time that pass the obstacles within the limits."""
    from ..drawing.outputs import write_design_outputs

    scenario = scenario_from_args(args)
    if args.obstacles:
        scenario = replace(scenario, obstacles=load_obstacles(args.obstacles))
    if not scenario.obstacles:
        raise FlatarmError("flatarm design needs obstacles: a scenario with [[obstacles]] or --obstacles FILE")
    free = _free(args)
    via_count = args.via_count if "via" in free else 0
    tf_range = range_from(args, "tf", "0.3:0.6") if args.tf_range else None
    if "tf" not in free:
        tf_range = (scenario.tf, scenario.tf)
    result = design_search(scenario, objective=args.objective, tf_range=tf_range, workers=args.workers,
                           scheduler=args.scheduler, out=args.out, via_count=via_count)
    if args.out:
        write_design_outputs(design_view(result, evaluate(scenario, equivalent=False)), args.out)
    print_json(result.summary) if args.json else print_summary(result.summary)
    return 0


def register(sub) -> None:
    """The ``min-time`` and ``design`` sub-commands."""
    p = sub.add_parser("design", help="a spring and motion time that pass the obstacles within the limits")
    add_scenario_options(p)
    p.add_argument("--obstacles", type=Path, default=None, help="obstacles (TOML or DXF) instead of the scenario's")
    p.add_argument("--objective", choices=OBJECTIVES, default="torque_cost", help="what the design minimises")
    p.add_argument("--free", default=",".join(FREE[:2]),
                   help="what the search may change: stiffness (the spring, always; k3 is its earlier name; not with "
                        "--stiffness or --natural-period), tf (with --tf-range), via (with --via-count) (default "
                        f"{','.join(FREE[:2])})")
    p.add_argument("--via-count", type=int, default=0, help="via points to search with --free ...,via (1 to 4)")
    add_range_option(p, "tf", help="motion times allowed (s); default from half the scenario's tf to it (its cycle "
                                   "time)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes of the scan (1: serial)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, or 'local'")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", type=Path, default=None,
                   help="write design.toml, design.json, design.png, front.csv, front.png (and the resumable scan)")
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("min-time", help="the shortest motion time within the torque (speed, spring range) limits")
    add_scenario_options(p)
    add_quantity_option(p, "torque_limit")
    add_range_option(p, "stiffness", help="let the stiffness be free in this range (N m/rad) and find the shortest "
                                          "time over it")
    p.add_argument("--degree", type=int, default=0,
                   help="free coefficients per flat output (0: the scenario's own polynomial; more: the "
                        "least-torque plan of that degree, by linear programming)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write drive.csv, min_time.json and (degree 0) design.toml")
    p.set_defaults(func=cmd_min_time)
