"""Tables 2-6 and the sampling check as pandas DataFrames with named columns: ours beside the paper's.

Every number comes from the saved studies (:class:`~flatarm.paper.compute.PaperData`)
or from :data:`~flatarm.paper.reference.PAPER`; cells are read by column name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.io import write_text
from .compute import PaperData
from .reference import PAPER, PAPER_SAMPLES

#: Column of the paper's algorithm on uniform samples in Tables 3-4.
PAPER_SAMPLING_COLUMN = f"area_3dof_paper_algorithm_{PAPER_SAMPLES}_samples_m2"


def _at(ds, dim, value):
    return ds.sel({dim: value}, method="nearest")


def table2(data: PaperData):
    """Table 2: inertias and natural frequency, from Table 2 (the preset) and from Table 1."""
    import pandas as pd

    return pd.DataFrame(data.table2)


def area_table(data: PaperData, name: str):
    """Table 3 (``name='table3'``, over the stiffness) or Table 4 (``'table4'``, over tf)."""
    import pandas as pd

    ref = PAPER[name]
    dim = "stiffness" if name == "table3" else "tf"
    ds, ds_o = (data.stiffness, data.stiffness_other) if dim == "stiffness" else (data.motion_time,
                                                                                   data.motion_time_other)
    rows = []
    for i, key in enumerate(ref[dim]):
        r, ro = _at(ds, dim, key), _at(ds_o, dim, key)
        a3 = float(r.swept_area_m2)
        rows.append({
            "stiffness_nm_per_rad": key if dim == "stiffness" else ref["stiffness"],
            "tf_s": key if dim == "tf" else ref["tf"],
            "area_2dof_m2": float(r.equivalent_area_m2), "area_3dof_m2": a3,
            "reduction_pct": float(r.area_reduction_pct), "paper_area_2dof_m2": ref["area_2dof"],
            "paper_area_3dof_m2": ref["area_3dof"][i], "paper_reduction_pct": ref["reduction_pct"][i],
            "diff_area_3dof_pct": 100 * (a3 / ref["area_3dof"][i] - 1),
            f"area_3dof_{data.other_model}_model_m2": float(ro.swept_area_m2),
            PAPER_SAMPLING_COLUMN: float(r.swept_area_paper_sampling_m2),
            "area_rel_error": float(r.swept_area_rel_error),
        })
    return pd.DataFrame(rows)


def _measured(data: PaperData) -> dict:
    return {float(m["tf_s"]): m for m in (data.measured or {}).get("runs", [])}


def table5(data: PaperData):
    """Table 5: the prototype's model and measured areas against the paper's numerical and experimental ones."""
    import pandas as pd

    ref, meas = PAPER["table5"], _measured(data)
    rows = []
    for i, tf in enumerate(ref["tf"]):
        a = float(_at(data.prototype, "tf", tf).swept_area_m2)
        m = meas.get(float(tf), {})
        rows.append({"tf_s": tf, "area_model_m2": a, "paper_area_numerical_m2": ref["area_numerical"][i],
                     "diff_pct": 100 * (a / ref["area_numerical"][i] - 1),
                     "area_measured_m2": m.get("area_measured_m2", np.nan),
                     "area_error_pct": m.get("area_error_pct", np.nan),
                     "paper_area_experimental_m2": ref["area_experimental"][i], "paper_error_pct": ref["error_pct"][i]})
    return pd.DataFrame(rows)


def table6(data: PaperData):
    """Table 6: the prototype against its fully actuated 1-DOF equivalent."""
    import pandas as pd

    ref, meas = PAPER["table6"], _measured(data)
    one = data.one_dof_area
    rows = []
    for i, tf in enumerate(ref["tf"]):
        a = float(_at(data.prototype, "tf", tf).swept_area_m2)
        am = meas.get(float(tf), {}).get("area_measured_m2", np.nan)
        rows.append({"tf_s": tf, "area_1dof_m2": one, "area_2dof_model_m2": a,
                     "reduction_model_pct": 100 * (1 - a / one), "area_2dof_measured_m2": am,
                     "reduction_measured_pct": 100 * (1 - am / one),
                     "paper_area_1dof_m2": ref["area_1dof"], "paper_area_2dof_m2": ref["area_2dof"][i],
                     "paper_reduction_pct": ref["reduction_pct"][i]})
    return pd.DataFrame(rows)


def paper_tables(data: PaperData) -> dict:
    """Tables 2-6 and the sampling check, name -> DataFrame."""
    import pandas as pd

    return {"table2": table2(data), "table3": area_table(data, "table3"), "table4": area_table(data, "table4"),
            "table5": table5(data), "table6": table6(data), "sampling": pd.DataFrame(data.sampling)}


def write_tables(tables: dict, folder: str | Path) -> list[Path]:
    """Each table as ``folder/<name>.csv`` (6 significant digits, ``nan`` for none), atomically."""
    return [write_text(Path(folder) / f"{name}.csv", df.to_csv(index=False, float_format="%.6g", na_rep="nan"))
            for name, df in tables.items()]
