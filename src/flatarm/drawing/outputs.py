"""One evaluation written out: its time series (CSV), summary (JSON), figures and swept-region exports."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.io import write_csv, write_json
from ..files.drive_profile import DRIVE_FILE_RATE_HZ, plan_comments, write_drive_profile  # noqa: F401
from ..model.kinematics import link_outlines


def timeseries_table(evaluation) -> tuple[list[str], np.ndarray]:
    """Columns (with units) and rows (N, columns) of a simulation's time series."""
    r, arm = evaluation.result, evaluation.plan.arm
    n, n_a = arm.n_links, arm.n_motors
    cols = ["t [s]"] + [f"q{i + 1} [rad]" for i in range(n)] + [f"dq{i + 1} [rad/s]" for i in range(n)]
    cols += [f"tau{i + 1} [N m]" for i in range(n_a)]
    cols += ["tip_x [m]", "tip_y [m]", "back_x [m]", "back_y [m]"]
    return cols, np.column_stack([r.t, r.q, r.dq, r.torque, r.tip, r.back_end])


def write_simulation_outputs(evaluation, out: str | Path, obstacles=None) -> list[Path]:
    """``timeseries.csv``, ``summary.json``, figures (PNG) and the swept region (DXF, GeoJSON) into ``out``."""
    from .. import drawing as plotting
    from ..geometry.export import write_region
    from .results import simulation_figures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols, data = timeseries_table(evaluation)
    files = [write_csv(out / "timeseries.csv", cols, data, comments=plan_comments(evaluation.scenario, evaluation.plan)),
             write_json(out / "summary.json", evaluation.summary())]
    arm = evaluation.plan.arm
    poses = [[p[0] for p in link_outlines(arm, q[None, :])] for q in (evaluation.plan.q_start, evaluation.motion.q_end)]
    obstacles = evaluation.scenario.obstacles if obstacles is None else obstacles
    for name, fig in simulation_figures(evaluation, poses, obstacles):
        files += plotting.save_figure(fig, out / name)
    if evaluation.area is not None:
        files += write_region(evaluation.area.region.rings, out / "swept_region")
    return files


def write_design_outputs(design, default_evaluation, out: str | Path) -> list[Path]:
    """``design.toml``, ``design.json``, ``design.png`` (region among the obstacles), ``front.csv`` and ``front.png``."""
    from .. import drawing as plotting
    from ..analysis.design import clearance_segment
    from ..base.io import write_text
    from .results import design_figure, front_figure
    from ..files.scenario_file import scenario_to_toml

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    design_file = write_text(out / "design.toml", scenario_to_toml(design.scenario))
    design.summary["design_file"] = str(design_file)
    drive_file, _ = write_drive_profile(out / "drive.csv", design.scenario, design.evaluation.plan)
    design.summary["drive_file"] = str(drive_file)
    files = [design_file, drive_file, write_json(out / "design.json", design.summary)]
    ev, obstacles = design.evaluation, design.scenario.obstacles
    default_rings = default_evaluation.area.region.rings if default_evaluation.area is not None else []
    fig = design_figure(ev.area.region.rings, default_rings, obstacles, ev.result.tip, clearance_segment(ev, obstacles),
                        title=f"design: k3 = {design.scenario.arm.stiffness[0]:.4g} N m/rad, tf = {design.scenario.tf:.4g} s")
    files += plotting.save_figure(fig, out / "design")
    columns = list(design.front[0])
    files.append(write_csv(out / "front.csv", columns, np.array([[float(row[c]) for c in columns] for row in design.front]),
                           comments=["trade-off of the design search over r = tf / T (feasible: 1)"]))
    fig = front_figure(design.front, design.scenario.limits.clearance_m or 0.0, design.summary["ratio_tf_over_period"])
    files += plotting.save_figure(fig, out / "front")
    return files
