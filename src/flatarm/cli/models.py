"""``flatarm export-model`` and ``flatarm replay``: the arm as a model file, and the motion replayed in MuJoCo."""

from __future__ import annotations

from pathlib import Path

from ..base.errors import FlatarmError
from ..files.model_export import MODEL_FORMATS, write_scenario_model
from .common import add_scenario_options, print_json, scenario_from_args

#: Engines ``flatarm replay`` drives.
ENGINES = ("mujoco",)


def cmd_export_model(args) -> int:
    """`flatarm export-model`: the scenario's arm as an MJCF (URDF, SDF) file."""

    path = write_scenario_model(args.out, args.format, scenario_from_args(args))
    print(f"wrote {path}")
    return 0


def _print_replay(summary: dict) -> None:
    """The replay as a short table: what was compared, the difference, the end state and the wall times."""
    def vec(values):
        return ", ".join(f"{v:.3g}" for v in values)

    print(f"{summary['scenario']}: flatarm {summary['reference']} against MuJoCo {summary['mujoco_integrator']} "
          f"({summary['mujoco_steps']} steps of {summary['mujoco_timestep_s']:.3g} s), {summary['samples']} samples "
          f"over 0-{summary['t_end_s']:.4g} s")
    print(f"max joint difference: {summary['max_joint_difference_rad']:.3g} rad")
    rows = [("", "flatarm", "mujoco"),
            ("final passive q (rad)", vec(summary["final_passive_q_flatarm_rad"]),
             vec(summary["final_passive_q_mujoco_rad"])),
            ("final passive dq (rad/s)", vec(summary["final_passive_dq_flatarm_rad_s"]),
             vec(summary["final_passive_dq_mujoco_rad_s"])),
            ("wall time (s)", f"{summary['flatarm_wall_s']:.3g}", f"{summary['mujoco_wall_s']:.3g}")]
    if "rest_difference_share_of_dead_band" in summary:
        rows.append(("rest angle off, share of dead band", "0", vec(summary["rest_difference_share_of_dead_band"])))
    width = max(len(r[0]) for r in rows)
    for name, flat, other in rows:
        print(f"{name:<{width}}  {flat:<12}  {other}")


def cmd_replay(args) -> int:
    """`flatarm replay`: the scenario's motion replayed in an independent engine, against flatarm's."""
    from ..analysis.mujoco_replay import replay

    if args.t_after is not None and not 0 <= args.t_after < float("inf"):
        raise FlatarmError(f"--t-after = {args.t_after!r} s must be a finite time >= 0 (replayed past tf)")
    if args.samples < 2:
        raise FlatarmError(f"--samples = {args.samples} must be an integer >= 2")
    result = replay(scenario_from_args(args), t_after=args.t_after, samples=args.samples, timestep=args.timestep)
    summary = result.summary()
    print_json(summary) if args.json else _print_replay(summary)
    return 0


def register(sub) -> None:
    """The ``export-model`` and ``replay`` sub-commands."""
    from ..analysis.mujoco_replay import DEFAULT_SAMPLES

    p = sub.add_parser("export-model", help="the scenario's arm as a model file (MJCF for MuJoCo): bodies, springs, "
                                            "dampers, friction, motors with their torque limits")
    add_scenario_options(p)
    p.add_argument("--format", choices=MODEL_FORMATS, required=True, help="model format")
    p.add_argument("--out", type=Path, required=True, help="file to write")
    p.set_defaults(func=cmd_export_model)

    p = sub.add_parser("replay", help="replay the motion in an independent engine (MuJoCo, driven by flatarm's "
                                      "torques at every RK4 stage) and compare it with flatarm's")
    p.add_argument("--engine", choices=ENGINES, required=True, help="the engine")
    add_scenario_options(p)
    p.add_argument("--t-after", type=float, default=None,
                   help="also replay this long past tf (s); default 3 natural periods, at most 4 tf")
    p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES,
                   help=f"comparison times, each on a MuJoCo step (default {DEFAULT_SAMPLES})")
    p.add_argument("--timestep", type=float, default=None,
                   help="MuJoCo's RK4 timestep, at most (s); default: the step that keeps the replay within 1e-10 rad")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=cmd_replay)
