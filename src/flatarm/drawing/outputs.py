"""One evaluation written out: its time series (CSV), summary (JSON), figures and swept-region exports."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import drawing as plotting
from ..analysis.frames import DesignView, SimulationView
from ..base.errors import FlatarmError
from ..base.io import write_csv, write_json, write_text
from ..files.drive_profile import plan_comments, write_drive_profile
from ..files.scenario_file import scenario_to_toml
from ..geometry.export import write_region


def timeseries_table(evaluation) -> tuple[list[str], np.ndarray]:
    """Columns (with units) and rows (N, columns) of a simulation's time series."""
    r, arm = evaluation.result, evaluation.plan.arm
    n, n_a = arm.n_links, arm.n_motors
    cols = ["t [s]"] + [f"q{i + 1} [rad]" for i in range(n)] + [f"dq{i + 1} [rad/s]" for i in range(n)]
    cols += [f"tau{i + 1} [N m]" for i in range(n_a)]
    cols += ["tip_x [m]", "tip_y [m]", "back_x [m]", "back_y [m]"]
    return cols, np.column_stack([r.t, r.q, r.dq, r.torque, r.tip, r.back_end])


def write_simulation_outputs(view, out: str | Path) -> list[Path]:
    """``timeseries.csv``, ``summary.json``, figures (PNG) and the swept region (DXF, GeoJSON) into ``out``.

    ``view``: a :class:`~flatarm.analysis.frames.SimulationView` (:func:`flatarm.analysis.frames.simulation_view`
    of an evaluation): its evaluation, start and end poses and obstacles.
    """
    from .results import simulation_figures

    evaluation = _view(view, SimulationView, "simulation_view(evaluation)").evaluation
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols, data = timeseries_table(evaluation)
    comments = plan_comments(evaluation.scenario, evaluation.plan)
    files = [write_csv(out / "timeseries.csv", cols, data, comments=comments),
             write_json(out / "summary.json", evaluation.summary())]
    for name, fig in simulation_figures(evaluation, view.poses, view.obstacles):
        files += plotting.save_figure(fig, out / name)
    if evaluation.area is not None:
        files += write_region(evaluation.area.region.rings, out / "swept_region")
    return files


def _view(view, kind, maker: str):
    """``view`` if it is a ``kind`` record, else a one-line refusal naming the function that makes one."""
    if not isinstance(view, kind):
        raise FlatarmError(f"the outputs are written from a {kind.__name__} record, not {type(view).__name__}: "
                           f"make it with flatarm.analysis.frames.{maker}")
    return view


def write_design_outputs(view, out: str | Path) -> list[Path]:
    """``design.toml``, ``drive.csv``, ``design.json``, ``design.png`` (region among the obstacles), ``front.csv`` and
    ``front.png``.

    ``view``: a :class:`~flatarm.analysis.frames.DesignView` (:func:`flatarm.analysis.frames.design_view` of a
    design and the scenario's own evaluation).  ``design.json`` is the design's summary with the two files it
    names (``design_file``, ``drive_file``).
    """
    from .results import design_figure, front_figure

    design = _view(view, DesignView, "design_view(design, default_evaluation)").design
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    design_file = write_text(out / "design.toml", scenario_to_toml(design.scenario))
    drive_file, _ = write_drive_profile(out / "drive.csv", design.scenario, design.evaluation.plan)
    summary = {**design.summary, "design_file": str(design_file), "drive_file": str(drive_file)}
    files = [design_file, drive_file, write_json(out / "design.json", summary)]
    ev, obstacles = design.evaluation, design.scenario.obstacles
    fig = design_figure(ev.area.region.rings, view.default_rings, obstacles, ev.result.tip, view.clearance_segment,
                        title=f"design: stiffness = {design.scenario.arm.stiffness[0]:.4g} N m/rad, "
                              f"tf = {design.scenario.tf:.4g} s")
    files += plotting.save_figure(fig, out / "design")
    columns = list(design.front[0])
    front = np.array([[float(row[c]) for c in columns] for row in design.front])
    files.append(write_csv(out / "front.csv", columns, front,
                           comments=["trade-off of the design search over r = tf / T (feasible: 1)"]))
    fig = front_figure(design.front, design.scenario.limits.clearance_m or 0.0, design.summary["ratio_tf_over_period"])
    files += plotting.save_figure(fig, out / "front")
    return files
