"""Plausibility checks of a run's files: an encoder column in the wrong unit is refused with what it looks like."""

import math
import re
import shutil

import numpy as np
import pytest

from flatarm.base.errors import MeasurementError
from flatarm.bench import load_run
from flatarm.bench.checks import MOVE_RATIO_LIMIT
from flatarm.cli import main

#: The synthetic encoder's resolution (flatarm.bench.synthetic's default) and the prototype's motor move (rad).
COUNTS_PER_REV = 5000
PLANNED_MOVE_RAD = math.pi


def _rewrite_encoder(run, header, value):
    """The encoder's column under ``header``, its counts turned into ``value(counts)``."""
    path = run / "encoder.csv"
    out = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            out.append(line)
        elif line.startswith("t"):
            out.append(header)
        else:
            t, counts = line.split(",")
            out.append(f"{t},{value(float(counts))!r}")
    path.write_text("\n".join(out) + "\n")


@pytest.fixture
def run_copy(synthetic_run, tmp_path):
    return shutil.copytree(synthetic_run, tmp_path / "run")


def test_counts_under_an_angle_in_degrees_are_refused(run_copy, capsys):
    """Issue 19: counts read as degrees gave a 43.7 rad move against the plan's 3.14 and a 131 % area error."""
    _rewrite_encoder(run_copy, "t [s],angle [deg]", lambda counts: counts)
    assert main(["experiment", "compare", str(run_copy)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert f"{run_copy / 'encoder.csv'}: column 'angle' [deg]: the motor moves 43.7 rad (2504 deg as written), " \
           "13.9 times the plan's 3.142 rad: they look like encoder counts (whole numbers spanning 2504; at " \
           "counts_per_rev = 5000 they give 3.147 rad): name the column 'counts'" in err[0]
    # the same record with its true header is accepted
    _rewrite_encoder(run_copy, "t [s],counts", lambda counts: int(counts))
    assert np.ptp(load_run(run_copy).motor_angle) == pytest.approx(PLANNED_MOVE_RAD, rel=0.01)


@pytest.mark.parametrize("header, value, looks", [
    ("t [s],angle [rad]", lambda c: c / COUNTS_PER_REV * 360.0, "they look like degrees: write the column as [deg]"),
    ("t [s],angle [deg]", lambda c: c / COUNTS_PER_REV * 2 * math.pi, "they look like radians: write the column as "
                                                                       "[rad]"),
    ("t [s],angle [rad]", lambda c: c / COUNTS_PER_REV, "they fit no angle unit (0.159 times too small)"),
])
def test_an_angle_in_another_unit_is_named(run_copy, header, value, looks):
    _rewrite_encoder(run_copy, header, value)
    with pytest.raises(MeasurementError, match=f"encoder.csv: column 'angle' .*: {re.escape(looks)}"):
        load_run(run_copy)


def test_a_wrong_counts_per_rev_is_named_with_the_one_that_fits(run_copy):
    toml = run_copy / "run.toml"
    toml.write_text(toml.read_text().replace(f"counts_per_rev = {COUNTS_PER_REV}", "counts_per_rev = 500"))
    with pytest.raises(MeasurementError, match=r"10 times the plan's .* counts_per_rev = 500 in run.toml looks "
                                               r"wrong: about 5008 would give the plan's move"):
        load_run(run_copy)


def test_a_move_within_the_limit_of_the_plan_is_accepted(run_copy):
    """An encoder reading 1.9x the plan (inside MOVE_RATIO_LIMIT = 2) is no unit error: loaded, not refused."""
    assert MOVE_RATIO_LIMIT == 2.0
    _rewrite_encoder(run_copy, "t [s],angle [rad]", lambda c: 1.9 * c / COUNTS_PER_REV * 2 * math.pi)
    run = load_run(run_copy)
    assert np.ptp(run.motor_angle) == pytest.approx(1.9 * PLANNED_MOVE_RAD, rel=0.01)
