"""Every study of the paper computed and saved under ``OUT/data``, or reloaded from there.

Everything the report draws or prints is computed here, figures' geometry included (Figure 6's sweep step, the
start and end poses of Figures 7 and 11, Table 1's counterbalance): redrawing (``flatarm paper --redraw``)
reloads it and computes nothing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.study import load_dataset, write_dataset
from ..analysis.valley import add_valley, check_map_grid
from ..base.errors import FlatarmError
from ..base.io import write_json
from ..bench.comparison import compare_folder_runs
from ..files.scenario_file import Scenario, load_preset
from .reference import FIGURE11_TF, MAP_PERIOD, MAP_TF, PAPER, QUICK_MAP
from .studies import (
    end_poses,
    figure06_data,
    motion_time_study,
    one_dof_area,
    period_time_map,
    prototype_study,
    sampling_table,
    stiffness_study,
    table1_counterbalance,
    table2_rows,
)

#: Version of the layout of ``DIR/data``; redrawing refuses data of another version.  4: ``figures.json`` (Figure
#: 6's sweep step, the poses of Figures 7 and 11); Table 1's counterbalance and the arms' lengths in ``tables.json``.
DATA_FORMAT = 4
#: The figures of swept regions with start and end poses: the study and the values of its four panels.
POSE_FIGURES = {"figure07": ("stiffness", PAPER["table3"]["stiffness"]), "figure11": ("tf", FIGURE11_TF)}


@dataclass
class PaperData:
    """Everything the report shows, as Datasets (see :mod:`flatarm.paper.studies`), rows and figure geometry.

    Attributes
    ----------
    figure06 : tuple
        ``(outlines, per_link, union)`` of :func:`~flatarm.paper.studies.figure06_data` (m).
    poses : dict
        Per figure of :data:`POSE_FIGURES`, per panel ``[start, end]`` link outlines (k_l, 2) (m).
    table1_counterbalance_kg : list of float
        :func:`~flatarm.paper.studies.table1_counterbalance` (NaN where none can balance the link).
    arms : dict
        ``{"paper": ..., "prototype": ...}``, each ``lengths_m`` and ``outline_back_m`` per link (m): the arms the
        data were computed with, for the report's prose.
    """

    damping_model: str
    stiffness: object
    motion_time: object
    stiffness_other: object
    motion_time_other: object
    map: object
    prototype: object
    table2: list
    one_dof_area: float
    sampling: list
    figure06: tuple
    poses: dict
    table1_counterbalance_kg: list
    arms: dict
    measured: dict | None = None

    @property
    def other_model(self) -> str:
        """The damping model the main results do not use."""
        return other_model(self.damping_model)


def other_model(damping_model: str) -> str:
    """'paper' for 'exact' and 'exact' for 'paper'."""
    return "paper" if damping_model == "exact" else "exact"


def paper_scenarios(damping_model: str) -> tuple[Scenario, Scenario]:
    """The paper's arm and the prototype, with the given damping model."""
    return (load_preset("paper").with_changes(damping_model=damping_model),
            load_preset("prototype").with_changes(damping_model=damping_model))


def _grid(given, default, quick: bool) -> np.ndarray:
    start, stop, num = given or ((default[0], default[1], QUICK_MAP) if quick else default)
    return np.linspace(start, stop, int(num))


def compute_paper(out: str | Path, *, damping_model: str = "exact", quick: bool = False,
                  map_tf=None, map_period=None, workers: int | None = None, scheduler: str | None = None,
                  resume: bool = False, progress=None, measured: str | Path | None = None,
                  write_every: float = 1.0) -> PaperData:
    """Run every study of the paper and save the data under ``out/data``.

    Parameters
    ----------
    damping_model : {'exact', 'paper'}
        Model of the main results; the other model is computed too for
        Tables 3 and 4, to show where they differ.
    quick : bool
        Coarse map (8 x 8) and fewer trajectory samples, for CI.
    map_tf, map_period : (start, stop, num), optional
        Grid of the Figure 12 map (default :data:`~flatarm.paper.reference.MAP_TF`,
        :data:`~flatarm.paper.reference.MAP_PERIOD`).
    workers, scheduler, resume
        Passed to the map's batch run (see :func:`flatarm.analysis.study.run_study`).
    progress : callable, optional
        ``progress(step_name)`` before each step and ``progress(n_done, n_total)`` as map points finish
        (e.g. :class:`flatarm.cli.common.Progress`).
    measured : path, optional
        Folder of measured prototype runs (see :mod:`flatarm.bench.runs`).
    write_every : float
        The map's result file is rewritten at most every this many seconds (s; see
        :func:`flatarm.analysis.study.run_study`).
    """
    map_tf, map_period = _grid(map_tf, MAP_TF, quick), _grid(map_period, MAP_PERIOD, quick)
    check_map_grid(len(map_period), len(map_tf))  # before the other studies: refuse now, not after minutes
    data_dir = Path(out) / "data"
    data_dir.mkdir(parents=True, exist_ok=True)
    other = other_model(damping_model)
    paper, proto = paper_scenarios(damping_model)
    paper_o, _ = paper_scenarios(other)
    samples = 200 if quick else 400
    step = progress or (lambda name: None)

    def saved(ds, name):
        write_dataset(ds, data_dir / f"{name}.nc")
        return ds

    step("stiffness study (section 3)")
    stiff = saved(stiffness_study(paper, samples=samples), "stiffness")
    stiff_o = saved(stiffness_study(paper_o, PAPER["table3"]["stiffness"], samples=samples), f"stiffness_{other}")
    step("motion-time study (section 4)")
    at_table4 = dict(stiffness=PAPER["table4"]["stiffness"])
    mt = saved(motion_time_study(paper.with_changes(**at_table4), samples=samples), "motion_time")
    mt_o = saved(motion_time_study(paper_o.with_changes(**at_table4), PAPER["table4"]["tf"], samples=samples),
                 f"motion_time_{other}")
    step("prototype (section 6)")
    pr = saved(prototype_study(proto, samples=samples), "prototype")
    step("map over motion time and natural period (section 5)")
    map_path = data_dir / "map.nc"
    if map_path.exists() and not resume:
        map_path.unlink()
    map_ds = saved(period_time_map(paper, map_tf, map_period, out=map_path, workers=workers, scheduler=scheduler,
                                   resume=resume, write_every=write_every, progress=progress), "map")
    step("tables 2, 6 and the sampling check")
    extra = {"format": DATA_FORMAT, "table2": table2_rows(paper), "one_dof_area_m2": one_dof_area(proto),
             "sampling": sampling_table(paper), "damping_model": damping_model,
             "table1_counterbalance_kg": table1_counterbalance(),
             "arms": {name: {"lengths_m": list(s.arm.lengths), "outline_back_m": [o.back for o in s.arm.outlines]}
                      for name, s in (("paper", paper), ("prototype", proto))}}
    write_json(data_dir / "tables.json", extra)
    step("the figures' geometry (Figure 6's step, the poses of Figures 7 and 11)")
    studies = {"stiffness": stiff, "tf": mt}
    geometry = {"figure06": figure06_data(paper),
                "poses": {name: end_poses(studies[dim], dim, keys, paper.arm) for name, (dim, keys) in
                          POSE_FIGURES.items()}}
    write_json(data_dir / "figures.json", geometry)
    meas = None
    if measured is not None:

        meas = compare_folder_runs(measured)
        write_json(data_dir / "measured.json", meas)
    return _paper_data(damping_model, (stiff, mt, stiff_o, mt_o, map_ds, pr), extra, geometry, meas)


def _paper_data(model: str, datasets: tuple, extra: dict, geometry: dict, measured) -> PaperData:
    """:class:`PaperData` of the six Datasets (stiffness, motion time, both in the other model, map, prototype), the
    contents of ``tables.json`` and of ``figures.json`` (as saved: lists) and the measured runs."""
    as_arrays = lambda rows: [np.asarray(r, dtype=float) for r in rows]
    outlines, per_link, union = geometry["figure06"]
    poses = {name: [[as_arrays(pose) for pose in panel] for panel in panels]
             for name, panels in geometry["poses"].items()}
    need = [np.nan if m is None else float(m) for m in extra["table1_counterbalance_kg"]]  # JSON has no NaN
    return PaperData(model, *datasets, extra["table2"], extra["one_dof_area_m2"], extra["sampling"],
                     (as_arrays(outlines), as_arrays(per_link), as_arrays(union)), poses, need, extra["arms"],
                     measured)


def load_paper_data(out: str | Path) -> PaperData:
    """Reload the data a previous :func:`compute_paper` saved under ``out/data``."""
    d = Path(out) / "data"
    try:
        extra = json.loads((d / "tables.json").read_text())
    except (OSError, ValueError):
        raise FlatarmError(f"{d}: no saved paper data (run flatarm paper --out {out} first)") from None
    if extra.get("format") != DATA_FORMAT:
        raise FlatarmError(f"{d}: data of format {extra.get('format', 1)} written by another flatarm version; this one "
                           f"reads format {DATA_FORMAT}: run flatarm paper --out {out} again")
    model = extra["damping_model"]
    other = other_model(model)
    meas = _json_file(d / "measured.json", out, "--measured FOLDER ") if (d / "measured.json").exists() else None
    datasets = (load_dataset(d / "stiffness.nc"), load_dataset(d / "motion_time.nc"),
                load_dataset(d / f"stiffness_{other}.nc"), load_dataset(d / f"motion_time_{other}.nc"),
                add_valley(load_dataset(d / "map.nc")), load_dataset(d / "prototype.nc"))
    geometry = _json_file(d / "figures.json", out)
    return _paper_data(model, datasets, extra, geometry, meas)


def _json_file(path: Path, out, flags: str = ""):
    """The contents of a saved JSON file, refused by name (and left untouched) when damaged or missing."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise FlatarmError(f"{path} is damaged ({exc}); it was left untouched: move it away, or run "
                           f"flatarm paper --out {out} {flags}again") from None
