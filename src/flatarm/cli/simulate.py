"""``flatarm simulate``, ``export-torques`` and ``area``: one scenario planned, simulated or measured for area."""

from __future__ import annotations

from pathlib import Path

from ..analysis.compare_loops import MAX_AFTER_S, compare_loops
from ..analysis.evaluate import area_summary, evaluate
from ..analysis.frames import default_settle_time, frame_times, motion_frames, simulation_view
from ..analysis.sensitivity import perturbed_arm
from ..base.errors import FlatarmError
from ..base.io import read_joint_trajectory
from ..dynamics.equivalent import EquivalentArmMotion
from ..dynamics.models import DRIVE_MOTIONS, MOTION_MODELS, make_motion
from ..files.drive_profile import write_drive_profile
from ..files.obstacles_file import load_obstacles
from ..files.scenario_file import load_scenario
from ..model.parameters import JOINT_TORQUE_QUANTITIES
from ..planning import plan
from ..planning.robust import DRIVES
from .common import (
    add_quantity_option,
    add_scenario_options,
    print_json,
    print_summary,
    progress_for,
    scenario_from_args,
    servo_gains_from,
)


def cmd_simulate(args) -> int:
    """`flatarm simulate`: evaluate one scenario; print the summary, optionally write files."""
    from ..drawing.outputs import write_simulation_outputs

    scenario = scenario_from_args(args)  # with the joint torques and linear range of the options
    obstacles = load_obstacles(args.obstacles) if args.obstacles else None
    if args.drive == "servo" and args.motion not in (None, "servo"):  # two options that contradict each other
        raise FlatarmError(f"--drive servo is its own motion model; it cannot be combined with --motion {args.motion}")
    model = "servo" if args.drive == "servo" else args.motion
    chosen = {"motion": model} if model else {}  # else the library's choice (the ODE for nonlinear joint torques)
    ev = evaluate(scenario, samples=args.samples, t_after=args.t_after, area=not args.no_area, rtol=args.rtol,
                  obstacles=obstacles, servo_gains=servo_gains_from(args), **chosen)
    if args.out:
        write_simulation_outputs(simulation_view(ev, obstacles), args.out)
    summary = ev.summary()
    if args.json:
        print_json(summary)
    else:
        print_summary(summary)
        if args.out:
            print(f"wrote {args.out}/")
    return 0


def cmd_export_torques(args) -> int:
    """`flatarm export-torques`: the drive profile as CSV."""

    scenario = scenario_from_args(args)
    path, samples = write_drive_profile(args.out, scenario, plan(scenario), args.rate,
                                        torque_constant=args.torque_constant, gear_ratio=args.gear_ratio)
    print(f"wrote {path} ({samples} samples)")
    return 0


def cmd_area(args) -> int:
    """`flatarm area`: swept area of a preset motion or of a joint-trajectory CSV."""

    scenario = scenario_from_args(args)
    trajectory = read_joint_trajectory(args.trajectory, scenario.arm.n_links) if args.trajectory else None
    out = area_summary(scenario, trajectory, refine=args.refine, rtol=args.rtol)
    print_json(out) if args.json else print_summary(out)
    return 0


def register(sub) -> None:
    """The ``simulate``, ``export-torques`` and ``area`` sub-commands."""
    p = sub.add_parser("simulate", help="plan and simulate one motion; summary, time series, figures")
    add_scenario_options(p)
    p.add_argument("--samples", type=int, default=1000, help="samples of the output time series (default 1000)")
    p.add_argument("--t-after", type=float, default=0.0, help="simulate this long past tf with zero torque (s)")
    p.add_argument("--rtol", type=float, default=1e-4, help="relative tolerance of swept areas (default 1e-4)")
    p.add_argument("--no-area", action="store_true", help="skip the swept areas")
    p.add_argument("--obstacles", type=Path, default=None, help="obstacles: TOML with [[obstacles]] or a DXF file")
    add_quantity_option(p, "linear_range")
    p.add_argument("--motion", choices=MOTION_MODELS, default=None,
                   help="motion model: the exact linear closed form (default), the ODE, or the servo-driven arm")
    p.add_argument("--drive", choices=DRIVES, default="torque",
                   help="torque: the planned torques applied open loop (default); servo: the motors' joints follow "
                        "the plan (position control)")
    add_quantity_option(p, "servo_gains")
    for name in JOINT_TORQUE_QUANTITIES:
        add_quantity_option(p, name)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write CSV, JSON, figures and region exports here")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("export-torques", help="drive profile at a drive's sample rate, as CSV: torque feed-forward "
                                              "(and current), position and velocity set-points")
    add_scenario_options(p)
    p.add_argument("--rate", type=float, default=1000.0, help="sample rate (Hz), default 1000")
    p.add_argument("--torque-constant", type=float, default=None, help="motor torque constant kt (N m/A)")
    p.add_argument("--gear-ratio", type=float, default=1.0, help="gear ratio N (motor turns per joint turn)")
    p.add_argument("--out", type=Path, required=True, help="CSV file to write")
    p.set_defaults(func=cmd_export_torques)

    p = sub.add_parser("area", help="swept area of a preset's motion or of a joint-trajectory CSV")
    add_scenario_options(p)
    p.add_argument("--trajectory", type=Path, default=None,
                   help="CSV with columns t, q1..qn (rad); header row; '#' comments")
    p.add_argument("--refine", action="store_true", help="also converge the area on a cubic spline of the samples")
    p.add_argument("--rtol", type=float, default=1e-4, help="relative tolerance of swept areas (default 1e-4)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=cmd_area)
    register_animate(sub)
    register_explore(sub)


def _compared_scenario(args, scenario):
    """The scenario ``--compare`` names (None for the equivalent arm) and its label."""

    what = args.compare
    if what == "equivalent":
        return None, "equivalent fully actuated arm"
    if what in ("plain", "robust1", "robust2", "robust3"):
        order = 0 if what == "plain" else int(what[-1])
        other = scenario.with_robustness(order, drive=args.drive)
        return other, "plain flat plan" if order == 0 else other.plan_label
    path = Path(what)
    if path.suffix != ".toml" or not path.is_file():
        raise FlatarmError(f"--compare = {what!r} must be equivalent, plain, robust1, robust2, robust3, closed-loop "
                           "or an existing scenario file (.toml)")
    return load_scenario(path), path.stem


def _animated_motions(args, scenario):
    """The motions ``flatarm animate`` draws (the scenario's, and the one ``--compare`` names), their labels and the
    last time shown (s)."""
    compared, label = _compared_scenario(args, scenario) if args.compare else (None, None)
    tf = max(scenario.tf, compared.tf if compared is not None else 0.0)
    t_after = default_settle_time(scenario.arm, tf) if args.t_after is None else args.t_after
    if not (t_after >= 0 and t_after < float("inf")):
        raise FlatarmError(f"--t-after = {t_after!r} s must be >= 0 (the time shown after tf)")
    t_end = tf + t_after
    model = DRIVE_MOTIONS[args.drive]
    real = lambda s: perturbed_arm(s.arm, stiffness_error=args.stiffness_error) if args.stiffness_error else None
    # every motion is simulated to the same last time, so none is drawn past the end of its solution
    motion_of = lambda s: make_motion(plan(s), model, t_after=t_end - s.tf, arm=real(s),
                                      gravity_m_s2=s.gravity_m_s2)
    motions = [motion_of(scenario)]
    labels = None
    if args.compare:
        motions.append(motion_of(compared) if compared is not None else
                       EquivalentArmMotion.of(scenario.arm, scenario.q_start, scenario.q_end, scenario.tf))
        labels = [scenario.plan_label, label]
    return motions, labels, t_end


def cmd_animate(args) -> int:
    """`flatarm animate`: the arm moving and settling after tf, as GIF or MP4 (beside a second motion with
    ``--compare``)."""
    from ..drawing.animation import DEFAULT_SPEED, animate, check_animation

    scenario = scenario_from_args(args)
    if args.compare == "closed-loop":  # open and closed loop on the real arm, until both have settled
        loops = compare_loops(scenario, stiffness_error=args.stiffness_error, drive=args.drive, t_after=args.t_after)
        motions, labels, t_end = list(loops.motions), list(loops.labels), scenario.tf + loops.t_after
    else:
        motions, labels, t_end = _animated_motions(args, scenario)
    speed = DEFAULT_SPEED if args.speed is None and args.duration is None else args.speed
    times = frame_times(t_end, fps=args.fps, duration=args.duration, speed=speed)
    check_animation(args.out, size=(args.width, args.height), panels=len(motions), frames=len(times), fps=args.fps)
    frames = motion_frames(motions, times, fps=args.fps, labels=labels)
    progress = progress_for(args, "frames")
    try:
        result = animate(frames, args.out, obstacles=scenario.obstacles, size=(args.width, args.height),
                         progress=progress)
    finally:
        if progress is not None:
            progress.close()
    if not args.quiet:
        print(f"wrote {result.path} ({len(result.frame_times)} frames, 0 to {t_end:.3g} s of motion)")
        if args.compare == "closed-loop":
            print("; ".join(labels) + (f"; cut at {MAX_AFTER_S:g} s after tf" if loops.capped else ""))
    return 0


def register_animate(sub) -> None:
    """The ``animate`` sub-command."""
    from ..drawing.animation import DEFAULT_SPEED, SETTLE_MAX_TF, SETTLE_PERIODS

    p = sub.add_parser("animate", help="the arm moving and settling, its swept region growing, as GIF or MP4")
    add_scenario_options(p)
    p.add_argument("--drive", choices=DRIVES, default="torque", help="how the motors are driven")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--speed", type=float, default=None,
                       help=f"playback speed: seconds of motion per second of video (default {DEFAULT_SPEED:g}; "
                            "0.25: slow motion, 1: real time)")
    speed.add_argument("--duration", type=float, default=None, help="playback length (s), instead of --speed")
    p.add_argument("--t-after", type=float, default=None,
                   help=f"also show this long past tf (s); default {SETTLE_PERIODS:g} natural periods (at most "
                        f"{SETTLE_MAX_TF:g} tf): the settling")
    p.add_argument("--width", type=int, default=720, help="width of a panel (px)")
    p.add_argument("--height", type=int, default=560, help="height (px)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--compare", default=None, metavar="WHAT",
                   help="draw a second motion side by side: equivalent (the equivalent fully actuated arm), plain, "
                        "robust1, robust2, robust3 (the same move planned so), closed-loop (the plan tracked by the "
                        "controller: 1 kHz, one sample of delay, 16384-count encoders; past tf until both have "
                        f"settled, at most {MAX_AFTER_S:g} s unless --t-after), or a scenario FILE.toml")
    p.add_argument("--stiffness-error", type=float, default=0.0, metavar="E",
                   help="the real spring is (1 + E) times the plan's, in every motion drawn (say -0.3; default 0)")
    p.add_argument("--out", type=Path, required=True, help="FILE.gif, or FILE.mp4 (needs ffmpeg)")
    p.set_defaults(func=cmd_animate)


def cmd_explore(args) -> int:
    """`flatarm explore`: the interactive page, on loopback."""
    from ..explorer import serve

    scenario = scenario_from_args(args)
    if args.screenshot is not None:
        from ..explorer import screenshot

        print(f"wrote {screenshot(scenario, args.screenshot)}")
        return 0
    print(f"flatarm explorer on http://127.0.0.1:{args.port}/ (Ctrl-C to stop)", flush=True)
    serve(scenario, port=args.port, open_browser=not args.no_browser)
    return 0


def register_explore(sub) -> None:
    """The ``explore`` sub-command."""
    p = sub.add_parser("explore", help="an interactive page in the browser: change the spring, see the region")
    add_scenario_options(p)
    p.add_argument("--port", type=int, default=5006, help="loopback port (default 5006)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument("--screenshot", type=Path, default=None, metavar="FILE.png",
                   help="serve the page on a free loopback port, save a screenshot from headless chromium, and exit")
    p.set_defaults(func=cmd_explore)
