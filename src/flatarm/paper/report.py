"""The reproduction report: figures drawn from the saved studies and ``report.html`` from a Jinja2 template.

:func:`write_report` turns :class:`~flatarm.paper.compute.PaperData` into
``tables/*.csv``, ``figures/figureNN.{png,svg}`` and a self-contained
``report.html``.  Nothing here plans, simulates or sweeps: the figures'
geometry is in the data (:mod:`flatarm.paper.compute`).  Every number in
the report's prose is put together here (:func:`report_context`) from the
tables, the data, the model or :data:`~flatarm.paper.reference.PAPER`; the
template types none.
"""

from __future__ import annotations

import base64
import math
import re
from pathlib import Path

import jinja2
import numpy as np
import shapely

from .. import drawing as plotting
from ..base.io import write_text
from ..drawing import paper as figures
from ..geometry.union import geometry_to_rings
from ..model.arm import LinkMass
from .compute import POSE_FIGURES, PaperData, compute_paper
from .reference import PAPER, PAPER_SAMPLES, SAMPLING_COUNTS
from .tables import paper_tables, write_tables


def _rings(wkt: str):


    return geometry_to_rings(shapely.from_wkt(str(wkt)))


def _panels(ds, name: str, label_format: str, poses) -> list:
    """The four panels of Figure 7 or 11 (``name``, see :data:`~flatarm.paper.compute.POSE_FIGURES`): region,
    paths, the saved start and end ``poses``, area, label."""
    dim, keys = POSE_FIGURES[name]
    panels = []
    for key, pose in zip(keys, poses, strict=True):
        r = ds.sel({dim: key}, method="nearest")
        panels.append((_rings(r.region_wkt.values.item()), r.tip.values, r.back_end.values, pose,
                       float(r.swept_area_m2), label_format.format(key)))
    return panels


def _figures(data: PaperData):
    """(name, figure) of every figure of the report, one at a time (each is saved and closed before the next)."""
    model = data.damping_model
    for num, ds, dim, fmt in ((3, data.stiffness, "stiffness", "k3 = {:.2g} N m/rad"),
                              (8, data.motion_time, "tf", "tf = {:.2f} s")):
        yield f"figure{num:02d}", figures.figure_tip_paths(ds, dim, fmt, f"Figure {num}: end-effector paths "
                                                                         f"({model} damping)")
        yield f"figure{num + 1:02d}", figures.figure_joint_variables(ds, dim, fmt, f"Figure {num + 1}: joint variables")
        yield f"figure{num + 2:02d}", figures.figure_motor_torques(ds, dim, fmt, f"Figure {num + 2}: motor torques")
    yield "figure06", figures.figure_sweep_step(*data.figure06)
    for num, ds, fmt in ((7, data.stiffness, "k3 = {:.1e} N m/rad"), (11, data.motion_time, "tf = {:.2f} s")):
        name = f"figure{num:02d}"
        yield name, figures.figure_swept_regions(_panels(ds, name, fmt, data.poses[name]),
                                                 f"Figure {num}: swept areas ({model} damping)")
    yield "figure12", figures.figure_map(data.map)
    measured = {float(r["tf_s"]): r for r in (data.measured or {}).get("runs", [])}
    for num, tf in zip((14, 15, 16), PAPER["table5"]["tf"]):
        r = data.prototype.sel(tf=tf, method="nearest")
        yield f"figure{num:02d}", figures.figure_prototype(_rings(r.region_wkt.values.item()), r.tip.values,
                                                           r.back_end.values, measured.get(float(tf)),
                                                           f"Figure {num}: prototype, tf = {tf} s")


def draw_figures(data: PaperData, fig_dir: Path, formats=("png", "svg")) -> dict[str, Path]:
    """Figures 3-12 and 14-16 saved under ``fig_dir``; returns name -> PNG path."""
    return {name: plotting.save_figure(fig, Path(fig_dir) / name, formats=formats)[0]
            for name, fig in _figures(data)}


def _sampling_context(data: PaperData, tables: dict) -> dict:
    """Why the areas differ: the paper's sampling, against the converged areas."""
    samp, t3 = tables["sampling"], tables["table3"]
    equivalent = samp[samp["arm"].str.startswith("equivalent")].iloc[0]
    above = t3[t3["paper_area_3dof_m2"] > t3["area_3dof_m2"]]
    n_paper, n_coarse = PAPER_SAMPLES, SAMPLING_COUNTS[0]
    return {"rtol": data.stiffness.attrs.get("area_rtol", math.nan), "n_paper": n_paper, "n_coarse": n_coarse,
            "equivalent_paper": equivalent[f"area_N{n_paper}_m2"],
            "equivalent_coarse": equivalent[f"area_N{n_coarse}_m2"],
            "equivalent_converged": equivalent["area_converged_m2"], "paper_area_2dof": PAPER["table3"]["area_2dof"],
            "stiff_above": list(zip(above["stiffness_nm_per_rad"], above["diff_area_3dof_pct"]))}


def _damping_context(data: PaperData, tables: dict) -> dict:
    """The paper's Taylor damping model against exact flatness: end errors and area differences."""
    errors = {data.damping_model: np.abs(data.stiffness.final_joint_error_rad.values).max(),
              data.other_model: np.abs(data.stiffness_other.final_joint_error_rad.values).max()}
    column = f"area_3dof_{data.other_model}_model_m2"
    both = [tables[name] for name in ("table3", "table4")]
    diff = max(float(np.max(np.abs(t["area_3dof_m2"] / t[column] - 1))) for t in both)
    return {"paper_end_error": errors["paper"], "exact_end_error": errors["exact"],
            "max_model_area_diff_pct": 100 * diff, "other_column": column}


def _table1_context(data: PaperData) -> dict:
    """Table 1 against Table 2: inertias, frequency and the mass conditions it violates."""
    row = next(r for r in data.table2 if r["source"].startswith("Table 1"))
    links = [LinkMass(*link) for link in PAPER["table1"]]
    need = data.table1_counterbalance_kg
    return {"inertias": [row[f"I{i}_kg_m2"] for i in (1, 2, 3)],
            "paper_inertias": [PAPER["table2"][f"I{i}"] for i in (1, 2, 3)],
            "fn3": row["fn3_hz"], "stiffness": row["stiffness_nm_per_rad"], "paper_fn3": PAPER["table2"]["fn3_hz"][0],
            "a_g3": links[2].cog_distance, "need_mc2": need[1],
            "mc2_distance_mm": 1e3 * links[1].counterbalance_distance, "printed_mc2": links[1].counterbalance_mass}


def _map_context(m) -> dict:
    """The (tf, T) map: grid, failures, the valley of minima and its tf/T ratio."""
    inner = np.isfinite(m.tf_at_min.values)
    periods, tfs = m.natural_period.values[inner], m.tf_at_min.values[inner]
    areas = m.area_min_per_period.values[inner]
    ratio = tfs / periods
    points = list(zip(periods, tfs, areas))[:: max(1, len(periods) // 8)]
    return {"n_tf": m.sizes["tf"], "n_period": m.sizes["natural_period"], "tf": (m.tf.values[0], m.tf.values[-1]),
            "period": (m.natural_period.values[0], m.natural_period.values[-1]),
            "failed": int((m.status.values == 2).sum()), "valley": points,
            "area_range": (float(areas.min()), float(areas.max())) if areas.size else None,
            "ratio": (float(np.median(ratio)), float(ratio.min()), float(ratio.max())) if ratio.size else None}


def report_context(data: PaperData, tables: dict) -> dict:
    """Every number the report's prose shows, computed from the data, the tables, the model and the paper."""
    paper, proto = data.arms["paper"], data.arms["prototype"]
    t3 = tables["table3"]
    fused = paper["lengths_m"][1] + paper["lengths_m"][2]
    radius = sum(proto["lengths_m"])
    return {
        "model": data.damping_model, "other": data.other_model, "tables": tables, "measured": bool(data.measured),
        "sampling": _sampling_context(data, tables), "damping": _damping_context(data, tables),
        "table1": _table1_context(data), "map": _map_context(data.map),
        "fused_length": fused, "fused_back_mm": 1e3 * paper["outline_back_m"][1],
        "equivalent_area": float(data.stiffness.equivalent_area_m2.values[0]),
        "stiffness_range": (t3.iloc[-1], t3.iloc[0]), "diffs3": list(t3["diff_area_3dof_pct"]),
        "diffs4": list(tables["table4"]["diff_area_3dof_pct"]), "diffs5": list(tables["table5"]["diff_pct"]),
        "figure3_range": (float(data.stiffness.stiffness.min()), float(data.stiffness.stiffness.max()),
                          float(data.stiffness.attrs["tf_s"])),
        "figure8_range": (float(data.motion_time.tf.min()), float(data.motion_time.tf.max()),
                          float(data.motion_time.attrs["stiffness_nm_per_rad"])),
        "one_dof_area": data.one_dof_area, "paper_one_dof": PAPER["table6"]["area_1dof"],
        "one_dof_radius": radius, "half_disk": math.pi * radius ** 2 / 2,
        "proto_back_mm": 1e3 * proto["outline_back_m"][0], "prototype_tf": PAPER["table5"]["tf"],
    }


def _number(value, spec: str = ".4g") -> str:
    """A table cell or a number in prose: an en dash for none or NaN."""
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "\u2013"  # an en dash (what the report shows for no value)
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + m.group(1).replace("+", "") + m.group(2), format(value, spec))


def report_html(data: PaperData, tables: dict, figure_files: dict) -> str:
    """The self-contained reproduction report (``report.html``), rendered from ``templates/report.html.j2``."""

    env = jinja2.Environment(loader=jinja2.PackageLoader("flatarm.paper", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)
    env.filters["num"] = _number
    images = {name: base64.b64encode(Path(path).read_bytes()).decode() for name, path in figure_files.items()}
    return env.get_template("report.html.j2").render(images=images, **report_context(data, tables))


def write_report(data: PaperData, out: str | Path, *, formats=("png", "svg")) -> Path:
    """Tables, figures and ``report.html`` under ``out``; returns the report's path."""
    out = Path(out)
    tables = paper_tables(data)
    write_tables(tables, out / "tables")
    figure_files = draw_figures(data, out / "figures", formats=formats)
    return write_text(out / "report.html", report_html(data, tables, figure_files))


def reproduce_paper(out: str | Path, **kw) -> Path:
    """Compute everything and write the report (``flatarm paper``); ``kw`` as :func:`compute_paper`."""
    return write_report(compute_paper(out, **kw), out)
