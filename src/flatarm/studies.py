"""The paper's studies as data: stiffness and motion-time sweeps, the (tf, T) map, the prototype.

Every function returns an xarray Dataset with named dimensions and units in
attributes; nothing here draws.  Swept regions are kept as WKT strings so
figures can be redrawn from the saved NetCDF files.
"""

from __future__ import annotations

import numpy as np

from .batch import Study, run_study
from .errors import FlatarmError
from .evaluate import evaluate, equivalent_swept_area
from .geometry.convergence import AREA_RTOL
from .geometry.swept import swept_area
from .kinematics import link_outlines
from .model import LinkMass
from .scenario import Scenario

#: The paper's values, with where they come from.
PAPER = {
    "table2": {"k3": (1.5e-3, 5.0e-3), "I1": 9.8e-3, "I2": 5.3e-4, "I3": 3.5e-5, "fn3_hz": (1.1, 2.0)},
    "table3": {"k3": (1.5e-3, 2.5e-3, 4.0e-3, 5.0e-3), "tf": 0.6, "area_2dof": 0.2065,
               "area_3dof": (0.1320, 0.1468, 0.1884, 0.1989), "reduction_pct": (36.08, 28.91, 8.77, 3.68)},
    "table4": {"tf": (0.45, 0.55, 0.7, 0.8), "k3": 2.6e-3, "area_2dof": 0.2065,
               "area_3dof": (0.1329, 0.1379, 0.1801, 0.1958), "reduction_pct": (35.64, 33.22, 12.78, 5.18)},
    "table5": {"tf": (0.55, 0.6, 0.7), "area_numerical": (0.0537, 0.0564, 0.0605),
               "area_experimental": (0.0544, 0.0558, 0.0611), "error_pct": (1.28, 1.07, 0.95)},
    "table6": {"tf": (0.55, 0.6, 0.7), "area_1dof": 0.0693, "area_2dof": (0.0544, 0.0558, 0.0611),
               "reduction_pct": (21.50, 19.48, 11.83)},
    # Table 1 as printed (m, m_c, I_G, a, a_G, a_c)
    "table1": ((2.55e-2, 0.0, 4.5e-5, 0.13, 7.1e-2, 0.0), (2.55e-2, 1.8e-1, 4.5e-5, 0.13, 7.1e-2, 1e-2),
               (8.7e-3, 8.7e-3, 3.5e-5, 0.08, 0.0, 0.08)),
}
#: Stiffness values of Figures 3-5 (N m/rad): the paper's range 1.5e-3 .. 5.0e-3.
FIGURE3_K = tuple(np.round(np.linspace(1.5e-3, 5.0e-3, 8), 7))
#: Motion times of Figures 8-10 (s): eight values from 0.45 to 0.8.
FIGURE8_TF = (0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8)
#: Samples the paper's algorithm is applied to when imitating the paper's sampling (the
#: paper's 2-DOF area 0.2065 m^2 is what about 20 uniform samples give).
PAPER_SAMPLES = 20


def trajectory_study(scenario: Scenario, dim: str, values, *, samples: int = 400, rtol: float = AREA_RTOL,
                     paper_samples: int = PAPER_SAMPLES):
    """Evaluate the scenario for each value of ``dim`` ('k3' or 'tf'); trajectories and areas.

    Returns
    -------
    xarray.Dataset
        dims (``dim``, time, joint, motor, xy): ``t``, ``q``, ``torque``,
        ``tip``, ``back_end``; per value the summary outputs, the swept region
        as WKT (``region_wkt``), and ``swept_area_paper_sampling_m2``: the
        paper's algorithm on ``paper_samples`` uniform samples.
    """
    import shapely
    import xarray as xr

    if dim not in ("k3", "tf"):
        raise FlatarmError(f"dim = {dim!r} must be 'k3' or 'tf'")
    values = tuple(float(v) for v in values)
    rows = []
    for v in values:
        s = scenario.with_changes(stiffness=v) if dim == "k3" else scenario.with_changes(tf=v)
        ev = evaluate(s, samples=samples, rtol=rtol)
        t_coarse = np.linspace(0, s.tf, paper_samples)
        coarse = swept_area(links=link_outlines(s.arm, ev.motion.q(t_coarse)))
        rows.append((ev, coarse))
    n, n_a = scenario.arm.n_links, scenario.arm.n_motors
    stack = lambda f: np.stack([f(ev) for ev, _ in rows])  # noqa: E731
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
            "damping_c3": ((dim,), [x["damping_c3"] for x in summ], {"units": "N m s/rad"}),
            "torque_cost": ((dim,), [x["torque_cost"] for x in summ], {"units": "N^2 m^2 s"}),
            "peak_torque_nm": ((dim, "motor"), [x["peak_torque_nm"] for x in summ], {"units": "N m"}),
            "max_abs_q3_rad": ((dim,), [x["max_abs_q3_rad"] for x in summ], {"units": "rad"}),
            "final_joint_error_rad": ((dim, "joint"), [x["final_joint_error_rad"] for x in summ], {"units": "rad"}),
            "final_tip_error_m": ((dim,), [x["final_tip_error_m"] for x in summ], {"units": "m"}),
            "residual_amplitude_rad": ((dim,), [x["residual_amplitude_rad"] for x in summ], {"units": "rad"}),
            "region_wkt": ((dim,), np.array([shapely.to_wkt(ev.area.region.geometry, rounding_precision=7)
                                             for ev, _ in rows], dtype=object)),
        },
        coords={dim: list(values), "joint": np.arange(1, n + 1), "motor": np.arange(1, n_a + 1), "xy": ["x", "y"]},
    )
    ds[dim].attrs["units"] = "N m/rad" if dim == "k3" else "s"
    ds.attrs.update(scenario=scenario.name, damping_model=scenario.damping_model,
                    tf_s=scenario.tf, k3_nm_per_rad=scenario.arm.stiffness[0], area_rtol=rtol)
    return ds


def stiffness_study(scenario: Scenario, k_values=FIGURE3_K, **kw):
    """Section 3: k3 swept at the scenario's tf (Figures 3-5, 7; Table 3)."""
    return trajectory_study(scenario, "k3", k_values, **kw)


def motion_time_study(scenario: Scenario, tf_values=FIGURE8_TF, **kw):
    """Section 4: tf swept at the scenario's k3 (Figures 8-11; Table 4)."""
    return trajectory_study(scenario, "tf", tf_values, **kw)


def period_time_map(scenario: Scenario, tf_values, period_values, *, out, rtol: float = AREA_RTOL,
                    workers: int | None = None, scheduler: str | None = None, resume: bool = False,
                    progress=None, chunk_size: int = 8):
    """Section 5: torque cost and swept area over (tf, T) (Figure 12), with the valley of minima.

    The valley: for every T the tf minimising the area (``tf_at_min``) and
    for every tf the T (``T_at_min``), refined by a parabola through the
    three grid values around the minimum.
    """
    study = Study(scenario=scenario, parameters={"T": tuple(period_values), "tf": tuple(tf_values)},
                  outputs=("swept_area_m2", "swept_area_rel_error", "torque_cost", "peak_torque_nm",
                           "max_abs_q3_rad", "final_joint_error_rad"),
                  rtol=rtol, chunk_size=chunk_size, name="period-time-map")
    ds = run_study(study, out, workers=workers, scheduler=scheduler, resume=resume, progress=progress)
    return add_valley(ds)


def valley_of_minima(area, *, along: str, other: str):
    """For every value of ``other``, the ``along`` value minimising ``area`` (parabolic refinement).

    Parameters
    ----------
    area : xarray.DataArray
        2-D, dims (``other``, ``along``) in any order.

    Returns
    -------
    xarray.Dataset
        ``{along}_at_min`` and ``area_min`` over ``other``; NaN where the
        minimum sits on the grid edge (no interior valley there).
    """
    import xarray as xr

    a = area.transpose(other, along)
    x = a[along].values
    best_x = np.full(a.shape[0], np.nan)
    best_a = np.full(a.shape[0], np.nan)
    for i, row in enumerate(a.values):
        if not np.any(np.isfinite(row)):
            continue
        j = int(np.nanargmin(row))
        if 0 < j < len(row) - 1 and np.all(np.isfinite(row[j - 1:j + 2])):
            y0, y1, y2 = row[j - 1:j + 2]
            denom = y0 - 2 * y1 + y2
            shift = 0.5 * (y0 - y2) / denom if denom > 0 else 0.0
            shift = float(np.clip(shift, -1, 1))
            h = x[j + 1] - x[j] if shift > 0 else x[j] - x[j - 1]
            best_x[i] = x[j] + shift * h
            best_a[i] = y1 - 0.25 * (y0 - y2) * shift
    return xr.Dataset({f"{along}_at_min": ((other,), best_x), "area_min": ((other,), best_a)},
                      coords={other: a[other].values})


def add_valley(ds):
    """Add the valley of minimum swept area to a (T, tf) map Dataset."""
    by_T = valley_of_minima(ds["swept_area_m2"], along="tf", other="T")
    by_tf = valley_of_minima(ds["swept_area_m2"], along="T", other="tf")
    return ds.assign(
        tf_at_min=("T", by_T["tf_at_min"].values, {"units": "s", "long_name": "tf minimising the area, per T"}),
        area_min_per_T=("T", by_T["area_min"].values, {"units": "m^2"}),
        T_at_min=("tf", by_tf["T_at_min"].values, {"units": "s", "long_name": "T minimising the area, per tf"}),
        area_min_per_tf=("tf", by_tf["area_min"].values, {"units": "m^2"}),
    )


def prototype_study(prototype: Scenario, tf_values=PAPER["table5"]["tf"], **kw):
    """Section 6: the single-motor arm at tf = 0.55, 0.6, 0.7 s (Table 5 numerical, Table 6)."""
    return trajectory_study(prototype, "tf", tf_values, **kw)


def table2_rows(scenario: Scenario) -> list[dict]:
    """Table 2: inertias and natural frequency at k3 = 1.5e-3 and 5.0e-3, from Table 2 and from Table 1."""
    from .model import Arm

    rows = []
    table1 = [LinkMass(*row) for row in PAPER["table1"]]
    arm1 = Arm.from_links(table1, 1.5e-3, enforce_mass_conditions=False)
    for k, paper_f in zip(PAPER["table2"]["k3"], PAPER["table2"]["fn3_hz"]):
        for source, arm in (("Table 2 inertias (preset)", scenario.arm), ("Table 1 link data", arm1)):
            a = arm.with_spring(k)
            rows.append({"source": source, "k3_nm_per_rad": k, "I1_kg_m2": a.inertias[0], "I2_kg_m2": a.inertias[1],
                         "I3_kg_m2": a.inertias[2], "fn3_hz": float(a.natural_frequencies[0]),
                         "paper_fn3_hz": paper_f, "diff_hz": float(a.natural_frequencies[0]) - paper_f})
    return rows


def one_dof_area(prototype: Scenario, rtol: float = AREA_RTOL) -> float:
    """Swept area of the prototype's fully actuated 1-DOF equivalent (Table 6), m^2."""
    return equivalent_swept_area(prototype.arm, prototype.q_start, prototype.q_end, rtol=rtol).area


__all__ = ["PAPER", "FIGURE3_K", "FIGURE8_TF", "trajectory_study", "stiffness_study", "motion_time_study",
           "period_time_map", "add_valley", "prototype_study", "table2_rows", "one_dof_area"]
