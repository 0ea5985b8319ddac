"""``flatarm paper``, ``map`` and ``study``: the paper's reproduction and resumable parameter studies."""

from __future__ import annotations

import sys
from pathlib import Path

from .. import drawing as plotting
from ..analysis.study import STATUS_FAILED, load_dataset, load_study, run_study
from ..analysis.valley import add_valley_to_file, map_study
from ..base.errors import FlatarmError
from ..model.parameters import parse_range
from .common import (
    Parser,
    add_executor_options,
    add_quantity_option,
    add_scenario_options,
    progress_for,
    scenario_from_args,
)


def _grid(text: str | None, flag: str):
    """(start, stop, num) of a ``START:STOP:N`` option, or None."""
    if text is None:
        return None
    values = parse_range(text, flag)
    return values[0], values[-1], len(values)


#: Longest checkpoint interval (s): a day; beyond it an interruption may lose a day of points, which no user
#: asking for checkpoints means.
MAX_CHECKPOINT_S = 86400.0


def _checkpoint(args) -> float:
    """``--checkpoint`` (s), refused unless a finite interval in [0, MAX_CHECKPOINT_S]: a NaN or infinite one
    would never write a finished point before the end, and a negative one means nothing."""

    value = args.checkpoint
    if not 0 <= value <= MAX_CHECKPOINT_S:  # False for NaN too
        raise FlatarmError(f"--checkpoint = {value!r} must be seconds in [0, {MAX_CHECKPOINT_S:g}] between rewrites "
                           "of the result file (0: after every chunk)")
    return value


def cmd_paper(args) -> int:
    """`flatarm paper`: the reproduction of the paper (or `--redraw` from saved data)."""
    from ..paper import load_paper_data, reproduce_paper, write_report

    if args.redraw:
        path = write_report(load_paper_data(args.out), args.out)
    else:
        write_every = _checkpoint(args)
        progress = progress_for(args, "map")
        path = reproduce_paper(args.out, damping_model=args.damping_model, quick=args.quick,
                               map_tf=_grid(args.map_tf, "map-tf"), map_period=_grid(args.map_period, "map-period"),
                               workers=args.workers, scheduler=args.scheduler, resume=args.resume, progress=progress,
                               measured=args.measured, write_every=write_every)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


def _run_study(study, args) -> int:

    write_every = _checkpoint(args)
    progress = progress_for(args, study.name)
    try:
        ds = run_study(study, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                       progress=progress, write_every=write_every)
    finally:
        if progress is not None:
            progress.close()
    failed = ds["status"].values == STATUS_FAILED
    if not args.quiet:
        print(f"wrote {args.out}: {study.size} points, {int(failed.sum())} failed")
    if failed.all():
        first = str(ds["message"].values.reshape(-1)[0])
        print(f"flatarm: error: every one of the {study.size} points failed; the first: {first}", file=sys.stderr)
        return 1
    return 0


def cmd_map(args) -> int:
    """`flatarm map`: the (natural period, tf) map as a resumable study, with its valley of minima."""

    study = map_study(scenario_from_args(args), parse_range(args.period_range, "natural-period"),
                      parse_range(args.tf_range, "tf"), rtol=args.rtol)
    status = _run_study(study, args)
    add_valley_to_file(args.out)
    return status


def cmd_study_run(args) -> int:
    """`flatarm study run`: evaluate a study file."""

    return _run_study(load_study(args.file), args)


def cmd_study_plot(args) -> int:
    """`flatarm study plot`: contour maps (2-D) or line plots (1-D) of every output."""
    from ..drawing.results import study_figures

    out = args.out or args.result.with_suffix("")
    out.mkdir(parents=True, exist_ok=True)
    written = [f for name, fig in study_figures(load_dataset(args.result))
               for f in plotting.save_figure(fig, out / name)]
    print(f"wrote {len(written)} figures to {out}/")
    return 0


def register(sub) -> None:
    """The ``paper``, ``map`` and ``study`` sub-commands."""
    from ..paper.reference import MAP_PERIOD, MAP_TF

    p = sub.add_parser("paper", help="reproduce every table and figure of the paper (the main job)")
    p.add_argument("--out", type=Path, default=Path("paper-results"), help="output folder (default paper-results)")
    add_quantity_option(p, "damping_model", default="exact",
                        help="damping model of the main results: exact flatness (default) or the paper's")
    p.add_argument("--quick", action="store_true", help="coarse map and fewer samples (for CI); every file is written")
    p.add_argument("--map-tf", default=None,
                   help="Figure 12 motion times START:STOP:N (default {}:{}:{})".format(*MAP_TF))
    p.add_argument("--map-period", default=None,
                   help="Figure 12 natural periods START:STOP:N (default {}:{}:{})".format(*MAP_PERIOD))
    p.add_argument("--measured", type=Path, default=None,
                   help="folder of measured prototype runs (Table 5, Fig. 14-16)")
    p.add_argument("--redraw", action="store_true", help="redraw tables, figures and report from OUT/data only")
    add_executor_options(p)
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("map", help="the Figure 12 map over motion time and natural period, as NetCDF")
    add_scenario_options(p, grid=True)
    add_quantity_option(p, "tf", dest="tf_range", default="0.3:1.0:30", type=str, help="motion times START:STOP:N (s)")
    add_quantity_option(p, "natural_period", dest="period_range", default="0.4:1.2:30", type=str,
                        help="natural periods START:STOP:N (s)")
    p.add_argument("--rtol", type=float, default=1e-4, help="relative tolerance of swept areas (default 1e-4)")
    p.add_argument("--out", type=Path, required=True, help="NetCDF result file")
    add_executor_options(p)
    p.set_defaults(func=cmd_map)

    p = sub.add_parser("study", help="large parameter studies from a TOML description")
    ssub = p.add_subparsers(dest="study_command", required=True, parser_class=Parser)
    r = ssub.add_parser("run", help="evaluate a study and write its NetCDF result (resumable)")
    r.add_argument("file", type=Path)
    r.add_argument("--out", type=Path, required=True, help="NetCDF result file")
    add_executor_options(r)
    r.set_defaults(func=cmd_study_run)
    q = ssub.add_parser("plot", help="contour maps and line plots of a study result")
    q.add_argument("result", type=Path)
    q.add_argument("--out", type=Path, default=None, help="folder of the figures (default: the result's name)")
    q.set_defaults(func=cmd_study_plot)
