"""``robustness.csv``: V of every command against the relative error."""

import numpy as np
import pytest

from flatarm.base.errors import FlatarmError
from flatarm.files.sensitivity_files import SENSITIVITY_TABLE, sensitivity_columns, write_sensitivity_table

ROWS = {"plain": [{"stiffness_error": -0.1, "residual_amplitude_rad": 1e-3, "residual_pct": 12.5},
                  {"stiffness_error": 0.0, "residual_amplitude_rad": 0.0, "residual_pct": 0.0},
                  {"stiffness_error": 0.1, "residual_amplitude_rad": 1e-3, "residual_pct": 11.25}],
        "robust 2": [{"stiffness_error": -0.1, "residual_amplitude_rad": 1e-5, "residual_pct": 0.125},
                     {"stiffness_error": 0.0, "residual_amplitude_rad": 0.0, "residual_pct": 0.0},
                     {"stiffness_error": 0.1, "residual_amplitude_rad": 1e-5, "residual_pct": 0.25}]}


def test_one_column_per_command_with_its_unit(tmp_path):
    path = write_sensitivity_table(tmp_path / SENSITIVITY_TABLE, ROWS)
    lines = path.read_text().splitlines()
    assert lines[0] == "stiffness_error,V_plain [%],V_robust_2 [%]"
    np.testing.assert_array_equal(np.loadtxt(path, delimiter=",", skiprows=1),
                                  [[-0.1, 12.5, 0.125], [0.0, 0.0, 0.0], [0.1, 11.25, 0.25]])


def test_any_parameter_names_its_error_column():
    rows = {"plain": [{"damping_error": 0.5, "residual_amplitude_rad": 0.0, "residual_pct": 1.0}]}
    assert sensitivity_columns(rows)[0] == ["damping_error", "V_plain [%]"]


def test_commands_over_different_errors_are_refused():
    rows = {"plain": ROWS["plain"], "robust 2": ROWS["robust 2"][:2]}
    with pytest.raises(FlatarmError, match=r"the commands \['plain', 'robust 2'\] were not run over the same"):
        sensitivity_columns(rows)
