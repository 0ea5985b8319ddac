"""Reproduction of the paper from one call: compute every study, then write tables, figures, data, report.

:func:`compute_paper` runs the studies (saving each as NetCDF as soon as it
is done); :func:`write_report` turns the saved data into ``tables/*.csv``,
``figures/figure03..16.{png,svg}`` and a self-contained ``report.html``, so
figures can be redrawn from ``data/`` without recomputing
(:func:`load_paper_data`).
"""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import plotting
from .batch import load_dataset, write_dataset
from .io import write_json, write_text
from .planning import rest_to_rest_polynomial
from .scenario import Scenario, load_preset
from .studies import (PAPER, PAPER_SAMPLES, add_valley, motion_time_study, one_dof_area, period_time_map,
                      prototype_study, stiffness_study, table2_rows)

#: Default map of Figure 12: motion time and natural period ranges covering the paper's studies
#: (tf 0.45-0.8 s, T 0.51-0.93 s for k3 = 5.0e-3 .. 1.5e-3) with margin.
MAP_TF = (0.3, 1.0, 60)
MAP_T = (0.4, 1.2, 60)
QUICK_MAP = 8
PAPER_SAMPLES_LABEL = f"paper_algorithm_{PAPER_SAMPLES}_samples"
#: Version of the layout of ``DIR/data``; redrawing refuses data of another version.
DATA_FORMAT = 2
#: Uniform sample counts shown in the sampling-sensitivity table.
SAMPLING_COUNTS = (10, 20, 30, 50, 100, 200)


@dataclass
class PaperData:
    """Everything the report shows, as Datasets (see :mod:`flatarm.studies`)."""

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
    measured: dict | None = None


def _scenarios(damping_model: str) -> tuple[Scenario, Scenario]:
    return (load_preset("paper").with_changes(damping_model=damping_model),
            load_preset("prototype").with_changes(damping_model=damping_model))


def sampling_table(paper: Scenario) -> list[dict]:
    """The paper's algorithm on N uniform samples against the converged area (paper damping model)."""
    from .dynamics import ClosedFormMotion
    from .evaluate import equivalent_swept_area, motion_swept_area
    from .geometry import swept_area
    from .kinematics import fused_chain, link_outlines

    rows = []
    chain = fused_chain(paper.arm)
    fuse = lambda q: np.column_stack([q[:, :1], q[:, 1:].sum(axis=1)])  # noqa: E731
    for k in PAPER["table3"]["k3"]:
        s = paper.with_changes(stiffness=k, damping_model="paper")
        motion = ClosedFormMotion(s.plan())
        row = {"arm": "3-DOF underactuated", "k3_nm_per_rad": k, "tf_s": s.tf}
        for n in SAMPLING_COUNTS:
            t = np.linspace(0, s.tf, n)
            row[f"area_N{n}_m2"] = swept_area(links=link_outlines(s.arm, motion.q(t)))
        row["area_converged_m2"] = motion_swept_area(s.arm, motion).area
        rows.append(row)
    q0, q1 = np.asarray(paper.q_start), np.asarray(paper.q_end)
    eq = {"arm": "equivalent 2-DOF", "k3_nm_per_rad": math.nan, "tf_s": paper.tf}
    for n in SAMPLING_COUNTS:
        # uniform time samples of the common rest-to-rest profile (degree 5), as a simulation would give
        lam = np.polynomial.polynomial.polyval(np.linspace(0, 1, n), rest_to_rest_polynomial(2))[:, None]
        eq[f"area_N{n}_m2"] = swept_area(links=link_outlines(chain, fuse(q0 + lam * (q1 - q0))))
    eq["area_converged_m2"] = equivalent_swept_area(paper.arm, q0, q1).area
    rows.append(eq)
    return rows


def compute_paper(out: str | Path, *, damping_model: str = "exact", quick: bool = False,
                  map_tf=None, map_T=None, workers: int | None = None, scheduler: str | None = None,
                  resume: bool = False, progress=None, measured: str | Path | None = None) -> PaperData:
    """Run every study of the paper and save the data under ``out/data``.

    Parameters
    ----------
    damping_model : {'exact', 'paper'}
        Model of the main results; the other model is computed too for
        Tables 3 and 4, to show where they differ.
    quick : bool
        Coarse map (8 x 8) and fewer trajectory samples, for CI.
    map_tf, map_T : (start, stop, num), optional
        Grid of the Figure 12 map (default :data:`MAP_TF`, :data:`MAP_T`).
    workers, scheduler, resume, progress
        Passed to the map's batch run (see :func:`flatarm.batch.run_study`).
    measured : path, optional
        Folder of measured prototype runs (see :mod:`flatarm.bench.runs`).
    """
    out = Path(out)
    data_dir = out / "data"
    data_dir.mkdir(parents=True, exist_ok=True)
    other = "paper" if damping_model == "exact" else "exact"
    paper, proto = _scenarios(damping_model)
    paper_o, _ = _scenarios(other)
    samples = 200 if quick else 400
    step = lambda name: progress and progress(name)  # noqa: E731
    step("stiffness study (section 3)")
    stiff = stiffness_study(paper, samples=samples)
    write_dataset(stiff, data_dir / "stiffness.nc")
    stiff_o = stiffness_study(paper_o, PAPER["table3"]["k3"], samples=samples)
    write_dataset(stiff_o, data_dir / f"stiffness_{other}.nc")
    step("motion-time study (section 4)")
    mt = motion_time_study(paper.with_changes(stiffness=2.6e-3), samples=samples)
    write_dataset(mt, data_dir / "motion_time.nc")
    mt_o = motion_time_study(paper_o.with_changes(stiffness=2.6e-3), PAPER["table4"]["tf"], samples=samples)
    write_dataset(mt_o, data_dir / f"motion_time_{other}.nc")
    step("prototype (section 6)")
    pr = prototype_study(proto, samples=samples)
    write_dataset(pr, data_dir / "prototype.nc")
    step("map over motion time and natural period (section 5)")
    ftf = map_tf or ((MAP_TF[0], MAP_TF[1], QUICK_MAP) if quick else MAP_TF)
    fT = map_T or ((MAP_T[0], MAP_T[1], QUICK_MAP) if quick else MAP_T)
    tf_values = np.linspace(*ftf[:2], int(ftf[2]))
    T_values = np.linspace(*fT[:2], int(fT[2]))
    map_path = data_dir / "map.nc"
    if map_path.exists() and not resume:
        map_path.unlink()
    map_ds = period_time_map(paper, tf_values, T_values, out=map_path, workers=workers, scheduler=scheduler,
                             resume=resume, progress=progress and (lambda n, total: progress(("map", n, total))))
    write_dataset(map_ds, map_path)
    step("tables 2, 6 and the sampling check")
    sampling = sampling_table(paper)
    extra = {"format": DATA_FORMAT, "table2": table2_rows(paper), "one_dof_area_m2": one_dof_area(proto),
             "sampling": sampling, "damping_model": damping_model}
    write_json(data_dir / "tables.json", extra)
    meas = None
    if measured is not None:
        from .bench.comparison import compare_folder_runs

        meas = compare_folder_runs(measured)
        write_json(data_dir / "measured.json", meas)
    return PaperData(damping_model, stiff, mt, stiff_o, mt_o, map_ds, pr, extra["table2"], extra["one_dof_area_m2"],
                     sampling, meas)


def load_paper_data(out: str | Path) -> PaperData:
    """Reload the data a previous :func:`compute_paper` saved under ``out/data``."""
    import json

    from .errors import FlatarmError

    d = Path(out) / "data"
    try:
        extra = json.loads((d / "tables.json").read_text())
    except (OSError, ValueError):
        raise FlatarmError(f"{d}: no saved paper data (run flatarm paper --out {out} first)") from None
    if extra.get("format") != DATA_FORMAT:
        raise FlatarmError(f"{d}: data of format {extra.get('format', 1)} written by another flatarm version; this one "
                           f"reads format {DATA_FORMAT}: run flatarm paper --out {out} again")
    model = extra["damping_model"]
    other = "paper" if model == "exact" else "exact"
    meas = json.loads((d / "measured.json").read_text()) if (d / "measured.json").exists() else None
    return PaperData(model, load_dataset(d / "stiffness.nc"), load_dataset(d / "motion_time.nc"),
                     load_dataset(d / f"stiffness_{other}.nc"), load_dataset(d / f"motion_time_{other}.nc"),
                     add_valley(load_dataset(d / "map.nc")), load_dataset(d / "prototype.nc"), extra["table2"],
                     extra["one_dof_area_m2"], extra["sampling"], meas)


# ---------------------------------------------------------------------------
# tables


def _sel(ds, dim, value):
    return ds.sel({dim: value}, method="nearest")


def paper_tables(data: PaperData) -> dict[str, tuple[list[str], list[list]]]:
    """Tables 2-6: columns and rows, ours beside the paper's."""
    tables = {}
    cols = ["source", "k3_nm_per_rad", "I1_kg_m2", "I2_kg_m2", "I3_kg_m2", "fn3_hz", "paper_fn3_hz", "diff_hz"]
    tables["table2"] = (cols, [[r[c] for c in cols] for r in data.table2])
    other = "paper" if data.damping_model == "exact" else "exact"
    for name, dim, ds, ds_o in (("table3", "k3", data.stiffness, data.stiffness_other),
                                ("table4", "tf", data.motion_time, data.motion_time_other)):
        ref = PAPER[name]
        cols = ["k3_nm_per_rad", "tf_s", "area_2dof_m2", "area_3dof_m2", "reduction_pct", "paper_area_2dof_m2",
                "paper_area_3dof_m2", "paper_reduction_pct", "diff_area_3dof_pct", f"area_3dof_{other}_model_m2",
                f"area_3dof_{PAPER_SAMPLES_LABEL}_m2", "area_rel_error"]
        rows = []
        keys = ref[dim]
        for i, key in enumerate(keys):
            r = _sel(ds, dim, key)
            ro = _sel(ds_o, dim, key)
            k3 = key if dim == "k3" else ref["k3"]
            tf = key if dim == "tf" else ref["tf"]
            a3 = float(r.swept_area_m2)
            rows.append([k3, tf, float(r.equivalent_area_m2), a3, float(r.area_reduction_pct), ref["area_2dof"],
                         ref["area_3dof"][i], ref["reduction_pct"][i], 100 * (a3 / ref["area_3dof"][i] - 1),
                         float(ro.swept_area_m2), float(r.swept_area_paper_sampling_m2),
                         float(r.swept_area_rel_error)])
        tables[name] = (cols, rows)
    ref5, ref6 = PAPER["table5"], PAPER["table6"]
    meas = {float(m["tf_s"]): m for m in (data.measured or {}).get("runs", [])}
    cols = ["tf_s", "area_model_m2", "paper_area_numerical_m2", "diff_pct", "area_measured_m2",
            "area_error_pct", "paper_area_experimental_m2", "paper_error_pct"]
    rows = []
    for i, tf in enumerate(ref5["tf"]):
        a = float(_sel(data.prototype, "tf", tf).swept_area_m2)
        m = meas.get(float(tf))
        rows.append([tf, a, ref5["area_numerical"][i], 100 * (a / ref5["area_numerical"][i] - 1),
                     m["area_measured_m2"] if m else math.nan, m["area_error_pct"] if m else math.nan,
                     ref5["area_experimental"][i], ref5["error_pct"][i]])
    tables["table5"] = (cols, rows)
    cols = ["tf_s", "area_1dof_m2", "area_2dof_model_m2", "reduction_model_pct", "area_2dof_measured_m2",
            "reduction_measured_pct", "paper_area_1dof_m2", "paper_area_2dof_m2", "paper_reduction_pct"]
    rows = []
    for i, tf in enumerate(ref6["tf"]):
        a = float(_sel(data.prototype, "tf", tf).swept_area_m2)
        m = meas.get(float(tf))
        am = m["area_measured_m2"] if m else math.nan
        rows.append([tf, data.one_dof_area, a, 100 * (1 - a / data.one_dof_area), am,
                     100 * (1 - am / data.one_dof_area), ref6["area_1dof"], ref6["area_2dof"][i],
                     ref6["reduction_pct"][i]])
    tables["table6"] = (cols, rows)
    cols = list(data.sampling[0].keys())
    tables["sampling"] = (cols, [[r.get(c, "") for c in cols] for r in data.sampling])
    return tables


def _write_table(path: Path, cols, rows) -> Path:
    lines = [",".join(cols)]
    for row in rows:
        lines.append(",".join(v if isinstance(v, str) else "nan" if v is None else f"{v:.6g}" for v in row))
    return write_text(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------
# figures


def _rings(wkt: str):
    import shapely

    from .geometry.union import geometry_to_rings

    return geometry_to_rings(shapely.from_wkt(str(wkt)))


def _poses(ds, dim, key, scenario):
    from .kinematics import link_outlines

    r = _sel(ds, dim, key)
    q = r.q.values
    return [[p[0] for p in link_outlines(scenario.arm, q[i][None, :])] for i in (0, -1)]


def figure06_data(paper: Scenario):
    """Pieces of one sampling step (for Figure 6): per link, and their union."""
    from .dynamics import ClosedFormMotion
    from .geometry.swept import _as_edges, sweep_pieces
    from .geometry.union import union_rings
    from .kinematics import link_outlines

    motion = ClosedFormMotion(paper.plan())
    t = np.array([0.08, 0.12]) * paper.tf
    outl = link_outlines(paper.arm, motion.q(t))
    per_link = [sweep_pieces(_as_edges([o])[0]) for o in outl]
    union = union_rings(np.concatenate(per_link))
    return outl, per_link, union


def draw_figures(data: PaperData, fig_dir: Path, formats=("png", "svg")) -> dict[str, Path]:
    """Figures 3-12 and 14-16; returns name -> PNG path."""
    plt = plotting._plt()
    paper, proto = _scenarios(data.damping_model)
    out = {}

    def save(fig, name):
        files = plotting.save_figure(fig, fig_dir / name, formats=formats)
        out[name] = files[0]

    for num, ds, dim, fmt in ((3, data.stiffness, "k3", "k3 = {:.2g} N m/rad"),
                              (8, data.motion_time, "tf", "tf = {:.2f} s")):
        curves = [(fmt.format(v), ds.tip.sel({dim: v}).values) for v in ds[dim].values]
        fig = plotting.plot_tip_paths(curves, title=f"Figure {num}: end-effector paths ({data.damping_model} damping)")
        save(fig, f"figure{num:02d}")
        tc = [(fmt.format(v), ds.t.sel({dim: v}).values, ds.q.sel({dim: v}).values) for v in ds[dim].values]
        save(plotting.plot_time_series(tc, ylabels=["q1 (deg)", "q2 (deg)", "q3 (deg)"], scale=180 / np.pi,
                                       title=f"Figure {num + 1}: joint variables"), f"figure{num + 1:02d}")
        tc = [(fmt.format(v), ds.t.sel({dim: v}).values, ds.torque.sel({dim: v}).values) for v in ds[dim].values]
        save(plotting.plot_time_series(tc, ylabels=["τ1 (N m)", "τ2 (N m)"], title=f"Figure {num + 2}: motor torques"),
             f"figure{num + 2:02d}")

    # Figure 6: the algorithm on one step
    outl, per_link, union = figure06_data(paper)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), sharex=True, sharey=True)
    colors = ["#1f77b4", "#2ca02c", "#d62728"]
    for i, (pieces, c) in enumerate(zip(per_link, colors)):
        for j, pc in enumerate(pieces):
            p = np.vstack([pc, pc[:1]]) * 1e3
            axes[0].fill(p[:, 0], p[:, 1], color=c, alpha=0.35, lw=0.8, ec=c, label=f"link {i + 1}" if j == 0 else None)
    axes[0].legend(fontsize=8, loc="lower left")
    plotting.draw_region(axes[1], union)
    for ax, title in zip(axes, ("(a) quadrilaterals of each link (bow-ties split)", "(b) their union")):
        for o in outl:
            for i in (0, 1):
                ax.plot(o[i, :, 0] * 1e3, o[i, :, 1] * 1e3, "k-", lw=1.5)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("x (mm)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y (mm)")
    fig.suptitle("Figure 6: area swept between two configurations")
    save(fig, "figure06")

    for num, ds, dim, keys, fmt in ((7, data.stiffness, "k3", PAPER["table3"]["k3"], "k3 = {:.1e} N m/rad"),
                                    (11, data.motion_time, "tf", (0.45, 0.55, 0.70, 0.80), "tf = {:.2f} s")):
        fig, axes = plt.subplots(2, 2, figsize=(10, 9))
        for ax, key, letter in zip(axes.ravel(), keys, "abcd"):
            r = _sel(ds, dim, key)
            plotting.plot_swept_region(_rings(r.region_wkt.values.item()), r.tip.values, r.back_end.values,
                                       _poses(ds, dim, key, paper), ax=ax, area=float(r.swept_area_m2),
                                       title=f"({letter}) " + fmt.format(key))
        fig.suptitle(f"Figure {num}: swept areas ({data.damping_model} damping)")
        fig.tight_layout()
        save(fig, f"figure{num:02d}")

    m = data.map
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    plotting.plot_contour_map(m.tf.values, m.T.values, m.torque_cost.transpose("T", "tf").values,
                              xlabel="motion time tf (s)", ylabel="natural period T (s)",
                              zlabel="Σ ∫τ² dt (N² m² s), log scale", title="(a) torque cost", ax=axes[0], log=True)
    valley = [(m.tf_at_min.values, m.T.values, "min over tf, per T")]
    valley.append((m.tf.values, m.T_at_min.values, "min over T, per tf"))
    plotting.plot_contour_map(m.tf.values, m.T.values, m.swept_area_m2.transpose("T", "tf").values,
                              xlabel="motion time tf (s)", ylabel="natural period T (s)", zlabel="swept area (m²)",
                              title="(b) swept area, valley of minima", valley=valley, ax=axes[1])
    fig.suptitle("Figure 12")
    fig.tight_layout()
    save(fig, "figure12")

    meas = {float(r["tf_s"]): r for r in (data.measured or {}).get("runs", [])}
    for num, tf in zip((14, 15, 16), PAPER["table5"]["tf"]):
        r = _sel(data.prototype, "tf", tf)
        fig, ax = plt.subplots(figsize=(6, 5))
        plotting.draw_region(ax, _rings(r.region_wkt.values.item()), color="#deebf7", edge="#9ecae1")
        ax.plot(r.tip.values[:, 0] * 1e3, r.tip.values[:, 1] * 1e3, color="#1f77b4", label="model tip")
        ax.plot(r.back_end.values[:, 0] * 1e3, r.back_end.values[:, 1] * 1e3, "--", color="#1f77b4",
                label="model back-end")
        mm = meas.get(float(tf))
        if mm:
            tip, back = np.asarray(mm["tip_m"]), np.asarray(mm["back_end_m"])
            ax.plot(tip[:, 0] * 1e3, tip[:, 1] * 1e3, color="#ff7f0e", label="measured tip")
            ax.plot(back[:, 0] * 1e3, back[:, 1] * 1e3, "--", color="#ff7f0e", label="measured back-end")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.legend(fontsize=8)
        ax.set_title(f"Figure {num}: prototype, tf = {tf} s" + ("" if mm else " (model only: no measured data given)"),
                     fontsize=10)
        save(fig, f"figure{num:02d}")
    return out


# ---------------------------------------------------------------------------
# HTML report


def _html_table(cols, rows) -> str:
    def fmt(v):
        if isinstance(v, str):
            return html.escape(v)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return "–"
        return f"{v:.4g}"

    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join("<tr>" + "".join(f"<td>{fmt(v)}</td>" for v in row) + "</tr>" for row in rows)
    return f'<div class="tbl"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


def _img(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def report_html(data: PaperData, tables, figures) -> str:
    """The self-contained reproduction report."""
    t3, t4, t5, t6 = (tables[k][1] for k in ("table3", "table4", "table5", "table6"))
    stiff = data.stiffness
    fe = np.abs(stiff.final_joint_error_rad.values).max()
    fe_o = np.abs(data.stiffness_other.final_joint_error_rad.values).max()
    model, other = data.damping_model, ("paper" if data.damping_model == "exact" else "exact")
    exact_err, paper_err = (fe, fe_o) if model == "exact" else (fe_o, fe)
    samp = data.sampling
    eq_row = samp[-1]
    t1 = [r for r in data.table2 if r["source"].startswith("Table 1")][0]
    m = data.map
    valley_T = m.T.values[np.isfinite(m.tf_at_min.values)]
    valley_tf = m.tf_at_min.values[np.isfinite(m.tf_at_min.values)]
    valley_area = m.area_min_per_T.values[np.isfinite(m.tf_at_min.values)]
    failed = int((m.status.values == 2).sum())
    diffs3 = [r[8] for r in t3]
    diffs4 = [r[8] for r in t4]
    sections = []
    sections.append(f"""
<h2>How to read this report</h2>
<p>Every table and figure of the paper (tables 2-6, figures 3-12 and 14-16) is recomputed by
<code>flatarm paper</code>. Our values stand beside the paper's; every difference is explained below with numbers.
Main results use the <b>{model}</b> damping model; the <b>{other}</b> model is computed too for Tables 3 and 4.
Swept areas are <b>converged</b>: each link's rotation per sample is capped and halved until the Richardson error
estimate is below 1e-4 of the area (the estimate is in the tables as <code>area_rel_error</code>).</p>
<h3>Why our numbers differ from the paper's</h3>
<ol>
<li><b>Sampling of the swept area.</b> The paper unites quadrilaterals between consecutive samples. A chord
under-estimates what a rotating link sweeps by about Δθ²/6 of each step, so coarse sampling gives smaller areas.
For the equivalent 2-DOF arm the paper's algorithm gives {eq_row['area_N20_m2']:.4f} m² with 20 samples
and {eq_row['area_N10_m2']:.4f} m² with 10, against {eq_row['area_converged_m2']:.4f} m² converged; the
paper prints 0.2065 m², which 20 uniform samples nearly reproduce. The sampling table below shows the same for the
3-DOF arm: the paper's 3-DOF areas fall between our 20-sample and converged values for soft springs, but above the
converged ones for stiff springs (k3 = 4.0e-3, 5.0e-3: {diffs3[2]:+.1f} %, {diffs3[3]:+.1f} %), which no sampling
explains: there the paper's geometry or trajectory must differ from what it prints (the paper does not give its
sample count or its link outlines beyond Table 1).</li>
<li><b>Damping model.</b> The paper keeps the damper by a first-order Taylor expansion of 1/(k3 + c3 s),
eq. (14)-(17): its planned motion does not end where it should. Simulated with the paper's torques the arm ends
{paper_err:.2e} rad from the target (largest joint error over Table 3); with the exact flat model (y1 = k3 z + c3 z')
the error is {exact_err:.1e} rad. The areas of the two models differ by less than
{max(abs(r[3] / r[9] - 1) for r in t3 + t4) * 100:.2f} % (Tables 3-4, column <code>area_3dof_{other}_model_m2</code>).</li>
<li><b>Table 1 does not reproduce Table 2.</b> From the link data of Table 1 the inertias are
I1* = {t1['I1_kg_m2']:.3e}, I2* = {t1['I2_kg_m2']:.3e}, I3* = {t1['I3_kg_m2']:.3e} kg m² (Table 2: 9.8e-3, 5.3e-4,
3.5e-5), giving f_n3 = {t1['fn3_hz']:.2f} Hz at k3 = 1.5e-3 instead of 1.1 Hz. Table 1 also violates the flatness mass
conditions: link 3's centre of mass is on its joint before its counterweight (a_G3 = 0), and link 2 would need a
counterbalance of 0.294 kg at 10 mm (Table 1: 0.18 kg). The presets therefore use Table 2's inertias with Table 1's
lengths; <code>paper-table1</code> keeps Table 1 as printed.</li>
<li><b>Equivalent fully actuated arm.</b> Links 2 and 3 fused into one of length a2 + a3 = 0.21 m (with link 2's
10 mm counterweight behind its joint), every joint following the same rest-to-rest profile: a straight line in joint
space. Its area depends only on the path: {data.stiffness.equivalent_area_m2.values[0]:.4f} m² for all k3 and tf.</li>
</ol>""")
    sections.append("<h2>Table 2 — natural frequency and inertias</h2>" + _html_table(*tables["table2"]))
    sections.append(f"""<h2>Section 3 — stiffness</h2>
<p>Falling stiffness shrinks the swept area (Table 3: from {t3[3][3]:.4f} m² at 5.0e-3 to {t3[0][3]:.4f} m² at 1.5e-3
N m/rad) and turns the tip's path from an arc into a path with a protuberance and loops, as the paper describes. Our
converged 3-DOF areas differ from the paper's by {', '.join(f'{d:+.1f} %' for d in diffs3)}.</p>"""
                    + _html_table(*tables["table3"])
                    + "".join(_img(figures[f"figure{n:02d}"], c) for n, c in (
                        (3, "Figure 3: end-effector paths for k3 from 1.5e-3 to 5.0e-3 N m/rad, tf = 0.6 s"),
                        (4, "Figure 4: joint variables"), (5, "Figure 5: motor torques"),
                        (6, "Figure 6: the swept-area algorithm on one step"),
                        (7, "Figure 7: swept regions (tip red, back-end blue, start and end poses black)"))))
    sections.append(f"""<h2>Section 4 — motion time</h2>
<p>Shorter motion times shrink the swept area too (Table 4: differences to the paper
{', '.join(f'{d:+.1f} %' for d in diffs4)}).</p>""" + _html_table(*tables["table4"])
                    + "".join(_img(figures[f"figure{n:02d}"], c) for n, c in (
                        (8, "Figure 8: end-effector paths for tf from 0.45 to 0.8 s, k3 = 2.6e-3 N m/rad"),
                        (9, "Figure 9: joint variables"), (10, "Figure 10: motor torques"),
                        (11, "Figure 11: swept regions"))))
    vt = "; ".join(f"T = {a:.2f} s → tf = {b:.3f} s ({c:.4f} m²)" for a, b, c in
                   list(zip(valley_T, valley_tf, valley_area))[:: max(1, len(valley_T) // 8)])
    ratio = valley_tf / valley_T
    ratio_text = (f"{np.median(ratio):.3f} (from {ratio.min():.3f} to {ratio.max():.3f} over the valley)"
                  if ratio.size else "–")
    sections.append(f"""<h2>Section 5 — map over motion time and natural period</h2>
<p>{m.sizes['tf']} × {m.sizes['T']} grid, tf {m.tf.values[0]:.2f}-{m.tf.values[-1]:.2f} s, T
{m.T.values[0]:.2f}-{m.T.values[-1]:.2f} s ({failed} points failed). The torque cost has no minimum or valley and grows
as T grows and tf falls, as in the paper. The swept area has a valley of minima between the short-T/long-tf corner
(nearly rigid, an arc) and the long-T/short-tf corner (large q3, the back-end sweeps far): red dots, the tf minimising
the area for each T; orange squares, the T for each tf. Along the valley: {vt}. The area stays nearly constant along
the valley ({np.nanmin(valley_area) if valley_area.size else math.nan:.4f}-{np.nanmax(valley_area) if valley_area.size else math.nan:.4f} m²),
as the paper observes. <b>Why:</b> in normalised time u = t/tf the planned motion and the passive joint's response
depend on tf and T only through ω·tf = 2π tf/T and the damping ratio (q3 = −(I3*/k3) z″ ∝ (T/tf)², and c3/k3 = ζT/π),
so the swept path, and its area, is a function of tf/T alone: the valley is the straight line tf = {ratio_text} × T,
and every point on it is the same motion, slowed or sped up. The torque cost is not scale-free (it grows as tf⁻³). The
valley's points are stored in <code>data/map.nc</code> (<code>tf_at_min</code>, <code>T_at_min</code>).</p>""" + _img(figures["figure12"], "Figure 12: (a) torque cost, (b) swept area with the valley of minima"))
    meas_note = ("" if data.measured else "<p>No measured data was given (<code>flatarm paper --measured DIR</code>): "
                 "the experimental columns are empty and Figures 14-16 show the model only.</p>")
    sections.append(f"""<h2>Section 6 — the single-motor prototype</h2>
<p>The prototype is the last two links on a fixed base. Our model areas differ from the paper's numerical column by
{', '.join(f'{r[3]:+.1f} %' for r in t5)}; the 1-DOF arm of length a2 + a3 sweeps {data.one_dof_area:.4f} m²
(paper: 0.0693 m², the half disk of radius 0.21 m is 0.0693 m², our value includes link 2's 10 mm
counterweight).</p>{meas_note}""" + _html_table(*tables["table5"]) + _html_table(*tables["table6"])
                    + "".join(_img(figures[f"figure{n:02d}"], f"Figure {n}: prototype paths, tf = {tf} s")
                              for n, tf in zip((14, 15, 16), PAPER["table5"]["tf"])))
    sections.append("<h2>Sampling check — the paper's algorithm on N uniform samples (paper damping)</h2>"
                    + _html_table(*tables["sampling"]))
    css = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;font-size:.85em;margin:1em 0}th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}.tbl{overflow-x:auto}
figure{margin:1.5em 0}img{max-width:100%;border:1px solid #eee}figcaption{font-size:.9em;color:#555}code{background:#f5f5f5;padding:0 .2em}"""
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>flatarm: reproduction of the paper</title>"
            f"<style>{css}</style></head><body><h1>Reproduction of “Underactuated planar arms with elastic passive joints” "
            f"— flatarm</h1>" + "".join(sections) + "</body></html>\n")


def write_report(data: PaperData, out: str | Path, *, formats=("png", "svg")) -> Path:
    """Tables, figures and ``report.html`` under ``out``; returns the report's path."""
    out = Path(out)
    tables = paper_tables(data)
    for name, (cols, rows) in tables.items():
        _write_table(out / "tables" / f"{name}.csv", cols, rows)
    figures = draw_figures(data, out / "figures", formats=formats)
    return write_text(out / "report.html", report_html(data, tables, figures))


def reproduce_paper(out: str | Path, **kw) -> Path:
    """Compute everything and write the report (``flatarm paper``)."""
    data = compute_paper(out, **kw)
    return write_report(data, out)

