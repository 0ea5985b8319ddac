"""``flatarm experiment``: synthetic runs, measured against modelled motion, identification of the spring."""

from __future__ import annotations

import sys
from pathlib import Path

from ..base.errors import FlatarmError
from ..bench.closed_loop import CONTROL_FILE, ClosedLoopSetup
from ..bench.comparison import compare_run
from ..bench.identification import identify_run
from ..bench.runs import find_runs, load_run
from ..bench.synthetic import synthesize
from ..control import ControlSettings
from ..files.bench_files import COMPARISON_FILE, comparison_figure_stem, write_comparisons
from ..files.design_file import write_identified_scenario
from .common import Parser, add_quantity_option, option_numbers, print_json, print_summary, refuse_nonempty


def cmd_experiment_synth(args) -> int:
    """`flatarm experiment synth`: write a synthetic measured run."""

    refuse_nonempty(args.out, args.overwrite)
    closed_loop = _closed_loop_from(args)
    path = synthesize(args.out, seed=args.seed, tf=args.tf, stiffness_error=args.stiffness_error,
                      damping_error=args.damping_error, inertia_error=args.inertia_error, fps=args.fps,
                      pixel_noise=args.pixel_noise, drop_rate=args.drop_rate, t_after=args.t_after,
                      free_deflection=args.free, closed_loop=closed_loop)
    control = f", {CONTROL_FILE}" if closed_loop else ""
    print(f"wrote {path}/ (run.toml, arm.toml, encoder.csv, markers.csv, calibration.toml{control}, truth.json)")
    return 0


def _closed_loop_from(args) -> ClosedLoopSetup | None:
    """The controller of ``--closed-loop`` with ``--rate``, ``--delay-samples``, ``--encoder-counts`` and
    ``--torque-limit`` (each refused without it)."""
    options = {"rate_hz": ("--rate", args.rate), "delay_samples": ("--delay-samples", args.delay_samples),
               "encoder_counts": ("--encoder-counts", args.encoder_counts)}
    limit = option_numbers(args, "torque_limit")
    given = [flag for flag, value in options.values() if value is not None] + (["--torque-limit"] if limit else [])
    if not args.closed_loop:
        if given:
            raise FlatarmError(f"{given[0]} sets the controller of a closed-loop run: it needs --closed-loop")
        return None
    settings = ControlSettings(**{key: value for key, (_, value) in options.items() if value is not None})
    return ClosedLoopSetup(settings, limit)


def _runs(args):

    return [load_run(r, arm_file=args.arm, interpolate_gaps=args.interpolate_gaps) for r in find_runs(args.dir)]


def _print_results(results: list[dict], as_json: bool) -> None:
    """One summary, or a list of them, as JSON or aligned lines."""
    if as_json:
        print_json(results[0] if len(results) == 1 else results)
    else:
        for result in results:
            print_summary(result)


def cmd_experiment_compare(args) -> int:
    """`flatarm experiment compare`: measured against modelled paths and areas."""
    from ..drawing import save_figure
    from ..drawing.results import comparison_figure

    results = [compare_run(run) for run in _runs(args)]
    if args.out:
        write_comparisons(args.out / COMPARISON_FILE, results)
        for r in results:
            save_figure(comparison_figure(r), args.out / comparison_figure_stem(r))
    _print_results([r.scalars() for r in results], args.json)
    return 0


def cmd_experiment_identify(args) -> int:
    """`flatarm experiment identify`: fit the spring and damper to measured runs."""

    runs = _runs(args)
    results = [identify_run(run, fit_inertia=args.fit_inertia) for run in runs]
    if args.write_scenario:
        if len(runs) != 1:
            raise FlatarmError(f"--write-scenario needs one run folder; {len(runs)} were given")
        write_identified_scenario(args.write_scenario, runs[0].scenario, results[0], runs[0].folder)
    _print_results([r.summary() for r in results], args.json)
    warned = [w for r in results for w in r.warnings]
    for w in warned:
        print(f"flatarm: warning: {w}", file=sys.stderr)
    return 1 if warned and args.strict else 0


def _register_synth(esub) -> None:
    s = esub.add_parser("synth", help="write a synthetic measured run (with truth.json)")
    s.add_argument("--out", type=Path, required=True, help="run folder to write")
    s.add_argument("--seed", type=int, default=0, help="random seed of the noise (default 0)")
    s.add_argument("--overwrite", action="store_true", help="replace the files of an existing run folder")
    add_quantity_option(s, "tf", help="motion time (s), default the prototype's")
    s.add_argument("--stiffness-error", type=float, default=0.03, help="relative error of the real spring (0.03)")
    s.add_argument("--damping-error", type=float, default=0.0, help="relative error of the real damper (0)")
    s.add_argument("--inertia-error", type=float, default=0.0, help="relative error of the passive link's inertia (0)")
    s.add_argument("--fps", type=float, default=100.0, help="camera frame rate (Hz)")
    s.add_argument("--pixel-noise", type=float, default=0.5, help="marker noise (px, at 0.30 mm/px)")
    s.add_argument("--drop-rate", type=float, default=0.02, help="fraction of camera frames dropped")
    s.add_argument("--t-after", type=float, default=2.0, help="recording after tf (s): the residual vibration")
    s.add_argument("--free", type=float, default=None, metavar="RAD",
                   help="a free-oscillation run instead: the passive link released from this deflection")
    s.add_argument("--closed-loop", action="store_true",
                   help=f"the controller in the loop (quantised encoders on every joint); its settings go to "
                        f"{CONTROL_FILE}, and experiment compare then compares with the model's closed loop")
    s.add_argument("--rate", type=float, default=None, help="with --closed-loop: the controller's rate (Hz, 1000)")
    s.add_argument("--delay-samples", type=int, default=None, help="with --closed-loop: computation delay (1)")
    s.add_argument("--encoder-counts", type=int, default=None,
                   help="with --closed-loop: counts per revolution of the controller's encoders (16384)")
    add_quantity_option(s, "torque_limit", help="with --closed-loop: where the motor torque saturates (N m)")
    s.set_defaults(func=cmd_experiment_synth)


def register(sub) -> None:
    """The ``experiment`` sub-commands."""
    p = sub.add_parser("experiment", help="bench runs of the prototype: synthetic data, comparison, identification")
    esub = p.add_subparsers(dest="experiment_command", required=True, parser_class=Parser)
    _register_synth(esub)
    for name, func, helptext in (("compare", cmd_experiment_compare, "measured against modelled paths and areas"),
                                 ("identify", cmd_experiment_identify, "fit stiffness and damping to measured motion")):
        c = esub.add_parser(name, help=helptext)
        c.add_argument("dir", type=Path, help="a run folder (with run.toml), or a folder of run folders")
        c.add_argument("--arm", type=Path, default=None, help="scenario file instead of the run's own")
        c.add_argument("--interpolate-gaps", action="store_true", help="bridge frames where a marker was lost")
        c.add_argument("--json", action="store_true", help="print the results as JSON")
        if name == "compare":
            c.add_argument("--out", type=Path, default=None, help="write compare.json and path figures here")
        else:
            c.add_argument("--fit-inertia", action="store_true", help="also fit the passive link's inertia")
            c.add_argument("--strict", action="store_true",
                           help="exit with status 1 when the fit leaves a warning (a residual far above the noise)")
            c.add_argument("--write-scenario", type=Path, default=None, metavar="FILE",
                           help="write the run's scenario with the identified spring and damper (to re-plan with)")
        c.set_defaults(func=func)
