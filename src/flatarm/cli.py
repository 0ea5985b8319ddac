"""The ``flatarm`` command line: parsing, files and progress; the physics lives in the library."""

from __future__ import annotations

import argparse
import re
import sys
import warnings
from pathlib import Path

import numpy as np

from .errors import FlatarmError


# ---------------------------------------------------------------------------
# shared options


def _add_scenario_options(p: argparse.ArgumentParser, *, grid: bool = False) -> None:
    """Scenario selection and overrides; with ``grid`` the map's --tf/--period ranges replace the single values."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--preset", default=None, help="shipped scenario: paper (default), prototype, paper-table1")
    src.add_argument("--config", type=Path, default=None, help="scenario TOML file (same form as the presets)")
    if not grid:
        p.add_argument("--k3", type=float, default=None, help="passive joint stiffness (N m/rad)")
        p.add_argument("--period", type=float, default=None, help="natural period T (s), sets k3 by eq. (24)")
        p.add_argument("--tf", type=float, default=None, help="motion time (s)")
    p.add_argument("--zeta", type=float, default=None, help="damping ratio of the passive joint, eq. (23)")
    p.add_argument("--c3", type=float, default=None, help="damping coefficient (N m s/rad), instead of --zeta")
    p.add_argument("--damping", choices=("exact", "paper"), default=None,
                   help="damping model: exact flatness (default) or the paper's Taylor expansion")


def scenario_from_args(args):
    """The scenario named by --preset/--config with the overrides applied."""
    from .scenario import load_preset, load_scenario

    scenario = load_scenario(args.config) if args.config else load_preset(args.preset or "paper")
    if args.zeta is not None and args.c3 is not None:
        raise FlatarmError("give --zeta or --c3, not both")
    single = lambda name: getattr(args, name) if isinstance(getattr(args, name, None), float) else None  # noqa: E731
    return scenario.with_changes(stiffness=single("k3"), period=single("period"), tf=single("tf"),
                                 damping_ratio=args.zeta, damping=args.c3, damping_model=args.damping)


def _print_json(obj) -> None:
    from .io import to_json

    print(to_json(obj))


def _print_summary(summary: dict) -> None:
    width = max(len(k) for k in summary)
    for key, val in summary.items():
        if isinstance(val, float):
            val = f"{val:.6g}"
        elif isinstance(val, list):
            val = "[" + ", ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in val) + "]"
        print(f"{key:<{width}}  {val}")


# ---------------------------------------------------------------------------
# simulate


def timeseries_table(evaluation) -> tuple[list[str], np.ndarray]:
    """Columns (with units) and rows of a simulation's time series."""
    r, arm = evaluation.result, evaluation.plan.arm
    n, n_a = arm.n_links, arm.n_motors
    cols = ["t [s]"] + [f"q{i + 1} [rad]" for i in range(n)] + [f"dq{i + 1} [rad/s]" for i in range(n)]
    cols += [f"tau{i + 1} [N m]" for i in range(n_a)]
    cols += ["tip_x [m]", "tip_y [m]", "back_x [m]", "back_y [m]"]
    data = np.column_stack([r.t, r.q, r.dq, r.torque, r.tip, r.back_end])
    return cols, data


def plan_comments(scenario, plan) -> list[str]:
    """Header lines naming a plan's parameters (for CSV files)."""
    arm = plan.arm
    return [
        f"flatarm plan: scenario {scenario.name}, damping model {plan.damping_model}",
        f"tf = {plan.tf:.9g} s, k = {list(arm.stiffness)} N m/rad, c = {list(arm.damping)} N m s/rad",
        f"inertias I* = {list(arm.inertias)} kg m^2, natural period T = {arm.natural_period:.9g} s",
        f"q_start = {plan.q_start.tolist()} rad, q_end = {plan.q_end.tolist()} rad",
    ]


def write_simulation_outputs(evaluation, out: Path, obstacles=None) -> list[Path]:
    """Time series CSV, JSON summary, figures and the swept region exports, into ``out``."""
    from . import plotting
    from .io import write_csv, write_json
    from .kinematics import link_outlines

    out.mkdir(parents=True, exist_ok=True)
    cols, data = timeseries_table(evaluation)
    files = [write_csv(out / "timeseries.csv", cols, data, comments=plan_comments(evaluation.scenario, evaluation.plan))]
    files.append(write_json(out / "summary.json", evaluation.summary()))
    r, arm = evaluation.result, evaluation.plan.arm
    n, n_a = arm.n_links, arm.n_motors
    files += plotting.save_figure(plotting.plot_time_series([("", r.t, r.q)], ylabels=[f"q{i + 1} (deg)" for i in range(n)],
                                                            scale=180 / np.pi, title="Joint variables"), out / "joints")
    files += plotting.save_figure(plotting.plot_time_series([("", r.t, r.torque)],
                                                            ylabels=[f"τ{i + 1} (N m)" for i in range(n_a)],
                                                            title="Motor torques"), out / "torques")
    files += plotting.save_figure(plotting.plot_tip_paths([("tip", r.tip)], back_ends=[r.back_end],
                                                          title="Tip (solid) and back-end (dashed)"), out / "paths")
    if evaluation.area is not None:
        from .geometry.export import write_region

        poses = [link_outlines(arm, q[None, :]) for q in (evaluation.plan.q_start, evaluation.motion.q_end)]
        poses = [[p[0] for p in pose] for pose in poses]
        fig = plotting.plot_swept_region(evaluation.area.region.rings, r.tip, r.back_end, poses,
                                         obstacles=evaluation.scenario.obstacles if obstacles is None else obstacles,
                                         area=evaluation.area.area,
                                         title="Swept region")
        files += plotting.save_figure(fig, out / "swept")
        files += write_region(evaluation.area.region.rings, out / "swept_region")
    return files


def cmd_simulate(args) -> int:
    """`flatarm simulate`: evaluate one scenario; print the summary, optionally write files."""
    from .evaluate import evaluate
    from .geometry.obstacles import load_obstacles

    scenario = scenario_from_args(args)
    if args.linear_range is not None:
        from dataclasses import replace

        from .errors import check_positive

        scenario = replace(scenario, linear_range=check_positive("--linear-range", args.linear_range, unit="rad"))
    obstacles = load_obstacles(args.obstacles) if args.obstacles else None
    torques = {}
    if args.coulomb_friction is not None:
        torques["coulomb_friction"] = {"torque_nm": args.coulomb_friction}
    if args.stiffening is not None:
        torques["stiffening_spring"] = {"beta_per_rad2": args.stiffening}
    motion = args.motion or ("ode" if torques else "closed-form")
    ev = evaluate(scenario, samples=args.samples, t_after=args.t_after, area=not args.no_area, rtol=args.rtol,
                  obstacles=obstacles, motion=motion, joint_torques=torques or None)
    if args.out:
        write_simulation_outputs(ev, args.out, obstacles)
    summary = ev.summary()
    if args.json:
        _print_json(summary)
    else:
        _print_summary(summary)
        if args.out:
            print(f"wrote {args.out}/")
    return 0


def cmd_export_torques(args) -> int:
    """`flatarm export-torques`: the drive profile as CSV."""
    from .bench.drive import drive_profile
    from .io import write_csv

    scenario = scenario_from_args(args)
    plan = scenario.plan()
    t, tau, current = drive_profile(plan, args.rate, torque_constant=args.torque_constant, gear_ratio=args.gear_ratio)
    cols = ["t [s]"] + [f"tau{i + 1} [N m]" for i in range(tau.shape[1])]
    data = [t[:, None], tau]
    comments = plan_comments(scenario, plan) + [f"sample rate {args.rate:g} Hz; torques at the joint (load side)"]
    if current is not None:
        cols += [f"current{i + 1} [A]" for i in range(tau.shape[1])]
        data.append(current)
        comments.append(f"motor current = tau / (kt * N), kt = {args.torque_constant:g} N m/A, "
                        f"gear ratio N = {args.gear_ratio:g}")
    path = write_csv(args.out, cols, np.hstack(data), comments=comments)
    print(f"wrote {path} ({len(t)} samples)")
    return 0


def cmd_area(args) -> int:
    """`flatarm area`: swept area of a preset motion or of a joint-trajectory CSV."""
    from .dynamics import ClosedFormMotion
    from .evaluate import area_reduction_pct, equivalent_swept_area, motion_swept_area, sampled_motion_swept_area
    from .geometry.swept import swept_region
    from .io import read_joint_trajectory
    from .kinematics import link_outlines

    scenario = scenario_from_args(args)
    arm = scenario.arm
    if args.trajectory:
        t, q = read_joint_trajectory(args.trajectory, arm.n_links)
        on_samples = swept_region(links=link_outlines(arm, q)).area
        out = {"samples": int(t.size), "swept_area_samples_m2": on_samples}
        if args.refine:
            conv = sampled_motion_swept_area(arm, t, q, rtol=args.rtol)
            out.update(swept_area_m2=conv.area, swept_area_rel_error=conv.rel_error)
        eq = equivalent_swept_area(arm, q[0], q[-1], rtol=args.rtol)
    else:
        plan = scenario.plan()
        conv = motion_swept_area(arm, ClosedFormMotion(plan), rtol=args.rtol)
        out = {"swept_area_m2": conv.area, "swept_area_rel_error": conv.rel_error, "samples": conv.samples}
        eq = equivalent_swept_area(arm, plan.q_start, plan.q_end, rtol=args.rtol)
    out["equivalent_area_m2"] = eq.area
    ref = out.get("swept_area_m2", out.get("swept_area_samples_m2"))
    out["area_reduction_pct"] = area_reduction_pct(ref, eq.area)
    _print_json(out) if args.json else _print_summary(out)
    return 0


# ---------------------------------------------------------------------------
# parser and entry point


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (exit status 2), and which reads ``-1e-3`` as a number."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.I)

    def error(self, message):
        self.exit(2, f"flatarm: error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    from . import __version__

    parser = _Parser(prog="flatarm", description="Differentially flat underactuated planar arms "
                                     "with elastic passive joints: plan, simulate, swept areas, the paper's studies.")
    parser.add_argument("--version", action="version", version=f"flatarm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("simulate", help="plan and simulate one motion; summary, time series, figures")
    _add_scenario_options(p)
    p.add_argument("--samples", type=int, default=1000, help="samples of the output time series (default 1000)")
    p.add_argument("--t-after", type=float, default=0.0, help="simulate this long past tf with zero torque (s)")
    p.add_argument("--rtol", type=float, default=1e-4, help="relative tolerance of swept areas (default 1e-4)")
    p.add_argument("--no-area", action="store_true", help="skip the swept areas")
    p.add_argument("--obstacles", type=Path, default=None, help="obstacles: TOML with [[obstacles]] or a DXF file")
    p.add_argument("--linear-range", type=float, default=None,
                   help="the spring's linear range (rad): warn when the passive joint goes beyond it")
    p.add_argument("--motion", choices=("closed-form", "ode"), default=None,
                   help="motion model: the exact linear closed form (default) or the ODE")
    p.add_argument("--coulomb-friction", type=float, default=None, metavar="N_M",
                   help="Coulomb friction torque in the passive joints (N m); implies --motion ode")
    p.add_argument("--stiffening", type=float, default=None, metavar="PER_RAD2",
                   help="stiffening spring k (1 + beta q^2): beta (1/rad^2); implies --motion ode")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write CSV, JSON, figures and region exports here")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("export-torques", help="torque profile (and motor current) at a drive's sample rate, as CSV")
    _add_scenario_options(p)
    p.add_argument("--rate", type=float, default=1000.0, help="sample rate (Hz), default 1000")
    p.add_argument("--torque-constant", type=float, default=None, help="motor torque constant kt (N m/A)")
    p.add_argument("--gear-ratio", type=float, default=1.0, help="gear ratio N (motor turns per joint turn)")
    p.add_argument("--out", type=Path, required=True, help="CSV file to write")
    p.set_defaults(func=cmd_export_torques)

    p = sub.add_parser("area", help="swept area of a preset's motion or of a joint-trajectory CSV")
    _add_scenario_options(p)
    p.add_argument("--trajectory", type=Path, default=None,
                   help="CSV with columns t, q1..qn (rad); header row; '#' comments")
    p.add_argument("--refine", action="store_true", help="also converge the area on a cubic spline of the samples")
    p.add_argument("--rtol", type=float, default=1e-4)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_area)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


def _progress_bar(quiet: bool):
    """A progress callback for studies: tqdm bar for batch points, one line per step."""
    if quiet:
        return None
    from tqdm import tqdm

    state = {"bar": None}

    def report(event):
        if isinstance(event, tuple):
            _, n, total = event
            if state["bar"] is None:
                state["bar"] = tqdm(total=total, unit="pt", desc="map", file=sys.stderr, smoothing=0.1)
            state["bar"].update(n)
            if state["bar"].n >= total:
                state["bar"].close()
                state["bar"] = None
        else:
            print(f"flatarm: {event}", file=sys.stderr)

    return report


def _add_executor_options(p) -> None:
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores; 1: serial)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, or 'local' to start a LocalCluster")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run, keeping finished points")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--checkpoint", type=float, default=1.0,
                   help="rewrite the result file at most every this many seconds (default 1; 0: every chunk)")


def cmd_paper(args) -> int:
    """`flatarm paper`: the reproduction of the paper (or `--redraw` from saved data)."""
    from .report import load_paper_data, reproduce_paper, write_report

    if args.redraw:
        path = write_report(load_paper_data(args.out), args.out)
    else:
        from .batch import parse_range

        map_tf = _range_tuple(parse_range(args.map_tf, "map-tf")) if args.map_tf else None
        map_T = _range_tuple(parse_range(args.map_period, "map-period")) if args.map_period else None
        path = reproduce_paper(args.out, damping_model=args.damping, quick=args.quick, map_tf=map_tf, map_T=map_T,
                               workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                               progress=_progress_bar(args.quiet), measured=args.measured)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


def _range_tuple(values):
    return (values[0], values[-1], len(values))


def _study_progress(quiet: bool, label: str):
    if quiet:
        return None
    from tqdm import tqdm

    state = {"bar": None}

    def report(n, total):
        if state["bar"] is None:
            state["bar"] = tqdm(total=total, unit="pt", desc=label, file=sys.stderr, smoothing=0.1)
        state["bar"].update(n)

    report.state = state
    return report


def _run_study(study, args) -> int:
    from .batch import run_study

    progress = _study_progress(args.quiet, study.name)
    ds = run_study(study, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                   progress=progress, write_every=args.checkpoint)
    if progress is not None and progress.state["bar"] is not None:
        progress.state["bar"].close()
    failed = ds["status"].values == 2
    if not args.quiet:
        print(f"wrote {args.out}: {study.size} points, {int(failed.sum())} failed")
    if failed.all():
        first = str(ds["message"].values.reshape(-1)[0])
        print(f"flatarm: error: every one of the {study.size} points failed; the first: {first}", file=sys.stderr)
        return 1
    return 0


def cmd_map(args) -> int:
    """`flatarm map`: the (T, tf) map as a resumable study, with its valley of minima."""
    from .batch import Study, parse_range

    scenario = scenario_from_args(args)
    study = Study(scenario=scenario, parameters={"T": parse_range(args.period_range, "period"),
                                                 "tf": parse_range(args.tf_range, "tf")},
                  outputs=("swept_area_m2", "swept_area_rel_error", "torque_cost", "peak_torque_nm",
                           "max_abs_q3_rad", "final_joint_error_rad"), rtol=args.rtol, chunk_size=8, name="map")
    status = _run_study(study, args)
    from .batch import load_dataset, write_dataset
    from .executors import OutputLock
    from .studies import add_valley

    with OutputLock(args.out):
        write_dataset(add_valley(load_dataset(args.out)), args.out)
    return status


def cmd_study_run(args) -> int:
    """`flatarm study run`: evaluate a study file."""
    from .batch import load_study

    return _run_study(load_study(args.file), args)


def cmd_study_plot(args) -> int:
    """`flatarm study plot`: contour maps (2-D) or line plots (1-D) of every output."""
    from . import plotting
    from .batch import load_dataset

    ds = load_dataset(args.result)
    out = args.out or args.result.with_suffix("")
    out.mkdir(parents=True, exist_ok=True)
    dims = [d for d in ds["status"].dims]
    names = [v for v in ds.data_vars if v not in ("status", "message") and ds[v].dims[: len(dims)] == tuple(dims)]
    written = []
    for name in names:
        da = ds[name]
        extra = [d for d in da.dims if d not in dims]
        if extra:
            da = da.isel({d: 0 for d in extra})
        if len(dims) >= 2:
            da2 = da.isel({d: 0 for d in dims[2:]}) if len(dims) > 2 else da
            a, b = dims[0], dims[1]
            fig = plotting.plot_contour_map(ds[b].values, ds[a].values, da2.transpose(a, b).values,
                                            xlabel=b, ylabel=a, zlabel=f"{name} ({da.attrs.get('units', '')})",
                                            title=name)
        else:
            fig = plotting.plot_time_series([("", ds[dims[0]].values, da.values[:, None])], ylabels=[name],
                                            title=name)
            fig.axes[-1].set_xlabel(dims[0])
        written += plotting.save_figure(fig, out / name)
    print(f"wrote {len(written)} figures to {out}/")
    return 0


def _register_studies(sub) -> None:
    p = sub.add_parser("paper", help="reproduce every table and figure of the paper (the main job)")
    p.add_argument("--out", type=Path, default=Path("paper-results"), help="output folder (default paper-results)")
    p.add_argument("--damping", choices=("exact", "paper"), default="exact", help="damping model of the main results")
    p.add_argument("--quick", action="store_true", help="coarse map and fewer samples (for CI); every file is written")
    p.add_argument("--map-tf", default=None, help="Figure 12 motion times START:STOP:N (default 0.3:1.0:60)")
    p.add_argument("--map-period", default=None, help="Figure 12 natural periods START:STOP:N (default 0.4:1.2:60)")
    p.add_argument("--measured", type=Path, default=None, help="folder of measured prototype runs (Table 5, Fig. 14-16)")
    p.add_argument("--redraw", action="store_true", help="redraw tables, figures and report from OUT/data only")
    _add_executor_options(p)
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("map", help="the Figure 12 map over motion time and natural period, as NetCDF")
    _add_scenario_options(p, grid=True)
    p.add_argument("--tf", dest="tf_range", default="0.3:1.0:30", help="motion times START:STOP:N")
    p.add_argument("--period", dest="period_range", default="0.4:1.2:30", help="natural periods START:STOP:N")
    p.add_argument("--rtol", type=float, default=1e-4)
    p.add_argument("--out", type=Path, required=True)
    _add_executor_options(p)
    p.set_defaults(func=cmd_map)

    p = sub.add_parser("study", help="large parameter studies from a TOML description")
    ssub = p.add_subparsers(dest="study_command", required=True, parser_class=_Parser)
    r = ssub.add_parser("run", help="evaluate a study and write its NetCDF result (resumable)")
    r.add_argument("file", type=Path)
    r.add_argument("--out", type=Path, required=True)
    _add_executor_options(r)
    r.set_defaults(func=cmd_study_run)
    q = ssub.add_parser("plot", help="contour maps and line plots of a study result")
    q.add_argument("result", type=Path)
    q.add_argument("--out", type=Path, default=None)
    q.set_defaults(func=cmd_study_plot)


def cmd_experiment_synth(args) -> int:
    """`flatarm experiment synth`: write a synthetic measured run."""
    from .bench.synthetic import synthesize

    if args.out.exists() and (not args.out.is_dir() or any(args.out.iterdir())) and not args.overwrite:
        raise FlatarmError(f"--out {args.out} exists and is not empty: choose another folder or pass --overwrite")
    path = synthesize(args.out, seed=args.seed, tf=args.tf, stiffness_error=args.stiffness_error,
                      damping_error=args.damping_error, inertia_error=args.inertia_error, fps=args.fps,
                      pixel_noise=args.pixel_noise, drop_rate=args.drop_rate, t_after=args.t_after,
                      free_deflection=args.free)
    print(f"wrote {path}/ (run.toml, arm.toml, encoder.csv, markers.csv, calibration.toml, truth.json)")
    return 0


def _runs(args):
    from .bench.runs import find_runs, load_run

    return [load_run(r, arm_file=args.arm, interpolate_gaps=args.interpolate_gaps) for r in find_runs(args.dir)]


def cmd_experiment_compare(args) -> int:
    """`flatarm experiment compare`: measured against modelled paths and areas."""
    from .bench.comparison import compare_run
    from .io import write_json

    results = [compare_run(run) for run in _runs(args)]
    scalars = [{k: v for k, v in r.items() if not isinstance(v, list) or k == "marker_gaps"} for r in results]
    if args.out:
        from . import plotting

        args.out.mkdir(parents=True, exist_ok=True)
        write_json(args.out / "compare.json", results)
        for r in results:
            curves = [("model tip", np.asarray(r["model_tip_m"])), ("measured tip", np.asarray(r["tip_m"]))]
            fig = plotting.plot_tip_paths(curves, back_ends=[np.asarray(r["model_back_end_m"]), np.asarray(r["back_end_m"])],
                                          title=f"tf = {r['tf_s']} s: tip (solid), back-end (dashed)")
            plotting.save_figure(fig, args.out / f"paths_tf{r['tf_s']:.2f}")
    out = scalars[0] if len(scalars) == 1 else scalars
    _print_json(out) if args.json else [_print_summary(x) for x in (scalars if len(scalars) > 1 else [out])]
    return 0


def cmd_experiment_identify(args) -> int:
    """`flatarm experiment identify`: fit the spring and damper to measured runs."""
    from .bench.identification import identify_run

    results = [identify_run(run, fit_inertia=args.fit_inertia) for run in _runs(args)]
    out = results[0] if len(results) == 1 else results
    _print_json(out) if args.json else [_print_summary(x) for x in results]
    warned = [w for r in results for w in r["warnings"]]
    for w in warned:
        print(f"flatarm: warning: {w}", file=sys.stderr)
    return 1 if warned and args.strict else 0


def _register_experiment(sub) -> None:
    p = sub.add_parser("experiment", help="bench runs of the prototype: synthetic data, comparison, identification")
    esub = p.add_subparsers(dest="experiment_command", required=True, parser_class=_Parser)
    s = esub.add_parser("synth", help="write a synthetic measured run (with truth.json)")
    s.add_argument("--out", type=Path, required=True)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--overwrite", action="store_true", help="replace the files of an existing run folder")
    s.add_argument("--tf", type=float, default=None, help="motion time (s), default the prototype's 0.6")
    s.add_argument("--stiffness-error", type=float, default=0.03, help="relative error of the real spring (0.03)")
    s.add_argument("--damping-error", type=float, default=0.0)
    s.add_argument("--inertia-error", type=float, default=0.0)
    s.add_argument("--fps", type=float, default=100.0, help="camera frame rate (Hz)")
    s.add_argument("--pixel-noise", type=float, default=0.5, help="marker noise (px, at 0.30 mm/px)")
    s.add_argument("--drop-rate", type=float, default=0.02, help="fraction of camera frames dropped")
    s.add_argument("--t-after", type=float, default=2.0, help="recording after tf (s): the residual vibration")
    s.add_argument("--free", type=float, default=None, metavar="RAD",
                   help="a free-oscillation run instead: the passive link released from this deflection")
    s.set_defaults(func=cmd_experiment_synth)
    for name, func, helptext in (("compare", cmd_experiment_compare, "measured against modelled paths and areas"),
                                 ("identify", cmd_experiment_identify, "fit stiffness and damping to measured motion")):
        c = esub.add_parser(name, help=helptext)
        c.add_argument("dir", type=Path, help="a run folder (with run.toml), or a folder of run folders")
        c.add_argument("--arm", type=Path, default=None, help="scenario file instead of the run's own")
        c.add_argument("--interpolate-gaps", action="store_true", help="bridge frames where a marker was lost")
        c.add_argument("--json", action="store_true")
        if name == "compare":
            c.add_argument("--out", type=Path, default=None, help="write compare.json and path figures here")
        else:
            c.add_argument("--fit-inertia", action="store_true", help="also fit the passive link's inertia")
            c.add_argument("--strict", action="store_true",
                           help="exit with status 1 when the fit leaves a warning (a residual far above the noise)")
        c.set_defaults(func=func)


_EXTRA_COMMANDS: list = [_register_studies, _register_experiment]


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``flatarm`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed as one line
        return int(exc.code or 0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            status = args.func(args)
        except FlatarmError as exc:
            print(f"flatarm: error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:  # a path the user gave cannot be written or read
            where = exc.filename or "a file"
            print(f"flatarm: error: {where}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("flatarm: interrupted", file=sys.stderr)
            return 130
        finally:
            for w in caught:
                if not issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning)):
                    print(f"flatarm: warning: {w.message}", file=sys.stderr)
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
