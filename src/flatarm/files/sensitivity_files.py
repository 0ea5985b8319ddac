"""What ``flatarm robustness --out`` writes as data: V of every command over the stiffness errors, as CSV.

The figure beside it is drawn by :func:`flatarm.drawing.results.sensitivity_figure`; the rows come from
:func:`flatarm.analysis.sensitivity.sensitivity`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError
from ..base.io import write_csv

#: Name of the files of ``flatarm robustness --out``: the V table (``.csv``) and its figure beside it.
SENSITIVITY_STEM = "robustness"
#: The V table's file name.
SENSITIVITY_TABLE = f"{SENSITIVITY_STEM}.csv"


def sensitivity_columns(rows: dict) -> tuple[list[str], np.ndarray]:
    """Columns (with units) and data (N, 1 + commands) of :func:`write_sensitivity_table`.

    Parameters
    ----------
    rows : dict
        Command name -> one row per error, as :func:`flatarm.analysis.sensitivity.sensitivity` gives them (every
        command over the same errors of one parameter).

    Returns
    -------
    columns : list of str
        ``<parameter>_error`` (relative, no unit), then ``V_<name> [%]`` per command (spaces as ``_``).
    data : ndarray, shape (N, 1 + len(rows))
    """
    names = list(rows)
    if not names or not rows[names[0]]:
        raise FlatarmError("a sensitivity table needs one command and one error at least")
    key = next(k for k in rows[names[0]][0] if k.endswith("_error"))
    errors = [r[key] for r in rows[names[0]]]
    if any([r[key] for r in rows[n]] != errors for n in names):
        raise FlatarmError(f"the commands {names} were not run over the same {key} values")
    data = np.column_stack([errors] + [[r["residual_pct"] for r in rows[n]] for n in names])
    return [key] + [f"V_{n.replace(' ', '_')} [%]" for n in names], data


def write_sensitivity_table(path: str | Path, rows: dict) -> Path:
    """V (%) of every command against the relative error, one row per error, as CSV (atomically).

    Returns
    -------
    Path
        The file: a header ``stiffness_error,V_plain [%],...`` and the rows (see :func:`sensitivity_columns`).
    """
    columns, data = sensitivity_columns(rows)
    return write_csv(path, columns, data)


__all__ = ["SENSITIVITY_STEM", "SENSITIVITY_TABLE", "sensitivity_columns", "write_sensitivity_table"]
