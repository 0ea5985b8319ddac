"""The paper's studies as data: stiffness and motion-time sweeps, the (tf, T) map, the prototype, tables.

Every function returns an xarray Dataset with named dimensions and units in
attributes; nothing here draws.  Swept regions are kept as WKT strings so
figures can be redrawn from the saved NetCDF files.
"""

from __future__ import annotations

import numpy as np
import shapely

from ..analysis.evaluate import equivalent_swept_area, evaluate, motion_swept_area
from ..analysis.study import run_study
from ..analysis.valley import add_valley, map_study
from ..base.errors import FlatarmError
from ..dynamics.simulation import ClosedFormMotion
from ..files.scenario_file import Scenario
from ..geometry.convergence import AREA_RTOL
from ..geometry.swept import _as_edges, sweep_pieces, swept_area
from ..geometry.union import union_rings
from ..model.arm import Arm, LinkMass, required_counterbalance_masses
from ..model.kinematics import fused_angles, fused_chain, link_outlines
from ..planning import plan
from ..planning.plans import rest_to_rest_polynomial
from .reference import FIGURE3_STIFFNESS, FIGURE8_TF, PAPER, PAPER_SAMPLES, SAMPLING_COUNTS


def trajectory_study(scenario: Scenario, dim: str, values, *, samples: int = 400, rtol: float = AREA_RTOL,
                     paper_samples: int = PAPER_SAMPLES):
    """Evaluate the scenario for each value of ``dim`` ('stiffness' or 'tf'); trajectories and areas.

    Returns
    -------
    xarray.Dataset
        dims (``dim``, time, joint, motor, xy): ``t``, ``q``, ``torque``,
        ``tip``, ``back_end``; per value the summary outputs, the swept region
        as WKT (``region_wkt``), and ``swept_area_paper_sampling_m2``: the
        paper's algorithm on ``paper_samples`` uniform samples.
    """
    import xarray as xr

    if dim not in ("stiffness", "tf"):
        raise FlatarmError(f"dim = {dim!r} must be 'stiffness' or 'tf'")
    values = tuple(float(v) for v in values)
    rows = []
    for v in values:
        s = scenario.with_changes(stiffness=v) if dim == "stiffness" else scenario.with_changes(tf=v)
        ev = evaluate(s, samples=samples, rtol=rtol)
        t_coarse = np.linspace(0, s.tf, paper_samples)
        coarse = swept_area(links=link_outlines(s.arm, ev.motion.q(t_coarse)))
        rows.append((ev, coarse))
    n, n_a = scenario.arm.n_links, scenario.arm.n_motors
    stack = lambda f: np.stack([f(ev) for ev, _ in rows])
    summ = [ev.summary() for ev, _ in rows]
    ds = xr.Dataset(
        {
            "t": ((dim, "time"), stack(lambda e: e.result.t), {"units": "s"}),
            "q": ((dim, "time", "joint"), stack(lambda e: e.result.q), {"units": "rad"}),
            "dq": ((dim, "time", "joint"), stack(lambda e: e.result.dq), {"units": "rad/s"}),
            "torque": ((dim, "time", "motor"), stack(lambda e: e.result.torque), {"units": "N m"}),
            "tip": ((dim, "time", "xy"), stack(lambda e: e.result.tip), {"units": "m"}),
            "back_end": ((dim, "time", "xy"), stack(lambda e: e.result.back_end), {"units": "m"}),
            "swept_area_m2": ((dim,), [x["swept_area_m2"] for x in summ], {"units": "m^2"}),
            "swept_area_rel_error": ((dim,), [x["swept_area_rel_error"] for x in summ]),
            "equivalent_area_m2": ((dim,), [x["equivalent_area_m2"] for x in summ], {"units": "m^2"}),
            "area_reduction_pct": ((dim,), [x["area_reduction_pct"] for x in summ], {"units": "%"}),
            "swept_area_paper_sampling_m2": ((dim,), [c for _, c in rows],
                                             {"units": "m^2", "samples": paper_samples}),
            "natural_frequency_hz": ((dim,), [x["natural_frequency_hz"] for x in summ], {"units": "Hz"}),
            "natural_period_s": ((dim,), [x["natural_period_s"] for x in summ], {"units": "s"}),
            "damping_nm_s_per_rad": ((dim,), [x["damping_nm_s_per_rad"] for x in summ], {"units": "N m s/rad"}),
            "torque_cost": ((dim,), [x["torque_cost"] for x in summ], {"units": "N^2 m^2 s"}),
            "peak_torque_nm": ((dim, "motor"), [x["peak_torque_nm"] for x in summ], {"units": "N m"}),
            "max_abs_passive_rad": ((dim,), [x["max_abs_passive_rad"] for x in summ], {"units": "rad"}),
            "final_joint_error_rad": ((dim, "joint"), [x["final_joint_error_rad"] for x in summ], {"units": "rad"}),
            "final_tip_error_m": ((dim,), [x["final_tip_error_m"] for x in summ], {"units": "m"}),
            "residual_amplitude_rad": ((dim,), [x["residual_amplitude_rad"] for x in summ], {"units": "rad"}),
            "region_wkt": ((dim,), np.array([shapely.to_wkt(ev.area.region.geometry, rounding_precision=7)
                                             for ev, _ in rows], dtype=object)),
        },
        coords={dim: list(values), "joint": np.arange(1, n + 1), "motor": np.arange(1, n_a + 1), "xy": ["x", "y"]},
    )
    ds[dim].attrs["units"] = "N m/rad" if dim == "stiffness" else "s"
    ds.attrs.update(scenario=scenario.name, damping_model=scenario.damping_model,
                    tf_s=scenario.tf, stiffness_nm_per_rad=scenario.arm.stiffness[0], area_rtol=rtol)
    return ds


def stiffness_study(scenario: Scenario, k_values=FIGURE3_STIFFNESS, **kw):
    """Section 3: the stiffness swept at the scenario's tf (Figures 3-5, 7; Table 3)."""
    return trajectory_study(scenario, "stiffness", k_values, **kw)


def motion_time_study(scenario: Scenario, tf_values=FIGURE8_TF, **kw):
    """Section 4: tf swept at the scenario's stiffness (Figures 8-11; Table 4)."""
    return trajectory_study(scenario, "tf", tf_values, **kw)


def period_time_map(scenario: Scenario, tf_values, period_values, *, out, rtol: float = AREA_RTOL,
                    workers: int | None = None, scheduler: str | None = None, resume: bool = False,
                    progress=None, chunk_size: int = 8, write_every: float = 1.0):
    """Section 5: torque cost and swept area over (tf, T) (Figure 12), with the valley of minima.

    ``out`` is rewritten at most every ``write_every`` seconds (see :func:`flatarm.analysis.study.run_study`).

    The valley: for every T the tf minimising the area (``tf_at_min``) and
    for every tf the T (``natural_period_at_min``), refined by a parabola through the
    three grid values around the minimum.
    """
    study = map_study(scenario, period_values, tf_values, rtol=rtol, chunk_size=chunk_size, name="period-time-map")
    ds = run_study(study, out, workers=workers, scheduler=scheduler, resume=resume, progress=progress,
                   write_every=write_every)
    return add_valley(ds)


def prototype_study(prototype: Scenario, tf_values=PAPER["table5"]["tf"], **kw):
    """Section 6: the single-motor arm at tf = 0.55, 0.6, 0.7 s (Table 5 numerical, Table 6)."""
    return trajectory_study(prototype, "tf", tf_values, **kw)


def table2_rows(scenario: Scenario) -> list[dict]:
    """Table 2: inertias and natural frequency at the paper's two stiffnesses, from Table 2 and from Table 1."""
    rows = []
    table1 = [LinkMass(*row) for row in PAPER["table1"]]
    arm1 = Arm.from_links(table1, 1.5e-3, enforce_mass_conditions=False)
    for k, paper_f in zip(PAPER["table2"]["stiffness"], PAPER["table2"]["fn3_hz"]):
        for source, arm in (("Table 2 inertias (preset)", scenario.arm), ("Table 1 link data", arm1)):
            a = arm.with_spring(k)
            rows.append({"source": source, "stiffness_nm_per_rad": k, "I1_kg_m2": a.inertias[0],
                         "I2_kg_m2": a.inertias[1], "I3_kg_m2": a.inertias[2],
                         "fn3_hz": float(a.natural_frequencies[0]), "paper_fn3_hz": paper_f,
                         "diff_hz": float(a.natural_frequencies[0]) - paper_f})
    return rows


def one_dof_area(prototype: Scenario, rtol: float = AREA_RTOL) -> float:
    """Swept area of the prototype's fully actuated 1-DOF equivalent (Table 6), m^2."""
    return equivalent_swept_area(prototype.arm, prototype.q_start, prototype.q_end, rtol=rtol).area



def sampling_table(paper: Scenario) -> list[dict]:
    """The paper's algorithm on N uniform samples against the converged area (paper damping model).

    One row per stiffness of Table 3 (the 3-DOF arm) and one for the
    equivalent 2-DOF arm, with ``area_N{n}_m2`` for every n of
    :data:`~flatarm.paper.reference.SAMPLING_COUNTS` and ``area_converged_m2``.
    """
    rows = []
    chain = fused_chain(paper.arm)
    for k in PAPER["table3"]["stiffness"]:
        s = paper.with_changes(stiffness=k, damping_model="paper")
        motion = ClosedFormMotion(plan(s))
        row = {"arm": "3-DOF underactuated", "stiffness_nm_per_rad": k, "tf_s": s.tf}
        for n in SAMPLING_COUNTS:
            row[f"area_N{n}_m2"] = swept_area(links=link_outlines(s.arm, motion.q(np.linspace(0, s.tf, n))))
        row["area_converged_m2"] = motion_swept_area(s.arm, motion).area
        rows.append(row)
    q0, q1 = np.asarray(paper.q_start), np.asarray(paper.q_end)
    eq = {"arm": "equivalent 2-DOF", "stiffness_nm_per_rad": np.nan, "tf_s": paper.tf}
    for n in SAMPLING_COUNTS:
        # uniform time samples of the common rest-to-rest profile (degree 5), as a simulation would give
        lam = np.polynomial.polynomial.polyval(np.linspace(0, 1, n), rest_to_rest_polynomial(2))[:, None]
        eq[f"area_N{n}_m2"] = swept_area(links=link_outlines(chain, fused_angles(paper.arm.n_motors, q0 + lam * (q1 - q0))))
    eq["area_converged_m2"] = equivalent_swept_area(paper.arm, q0, q1).area
    rows.append(eq)
    return rows


def figure06_data(paper: Scenario, between=(0.08, 0.12)):
    """Pieces of one sampling step (Figure 6), between the fractions ``between`` of tf.

    Returns
    -------
    outlines : list of ndarray (2, k, 2)
        Each link's outline at the two times (m).
    per_link : list of ndarray
        Each link's quadrilaterals (bow-ties split).
    union : list of ndarray
        Rings of their union (m).
    """
    motion = ClosedFormMotion(plan(paper))
    outlines = link_outlines(paper.arm, motion.q(np.asarray(between) * paper.tf))
    per_link = [sweep_pieces(_as_edges([o])[0]) for o in outlines]
    return outlines, per_link, union_rings(np.concatenate(per_link))


def end_poses(ds, dim: str, keys, arm) -> list[list[list[np.ndarray]]]:
    """The start and end poses of a trajectory study at each of ``keys`` (nearest value of ``dim``; Figures 7, 11).

    Returns
    -------
    list
        Per key ``[start, end]``, each every link's outline (k_l, 2) at the first and last time sample (m).
    """
    poses = []
    for key in keys:
        q = ds.sel({dim: key}, method="nearest").q.values
        poses.append([[p[0] for p in link_outlines(arm, q[i][None, :])] for i in (0, -1)])
    return poses


def table1_counterbalance() -> list[float]:
    """The counterbalance masses (kg) Table 1's links need to meet the mass conditions (the report's Table 1 note)."""
    return [float(m) for m in required_counterbalance_masses([LinkMass(*link) for link in PAPER["table1"]])]


__all__ = [
    "add_valley",
    "end_poses",
    "figure06_data",
    "motion_time_study",
    "one_dof_area",
    "period_time_map",
    "prototype_study",
    "sampling_table",
    "stiffness_study",
    "table1_counterbalance",
    "table2_rows",
    "trajectory_study",
]
