"""The drive profile file (``export-torques``, ``drive.csv``): its columns, units and comments, and its values against
the plan they sample."""

import re

import numpy as np
import pytest

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.files.drive_profile import (
    DRIVE_FILE_RATE_HZ,
    DRIVE_SAMPLES,
    drive_profile,
    plan_comments,
    write_drive_profile,
)

#: The CSV keeps 12 significant digits (relative).
CSV_RTOL = 5e-12
#: ... and set-points near zero are absolute (rad).
CSV_ATOL = 1e-12


def _read(path):
    text = path.read_text()
    comments = [line[2:] for line in text.splitlines() if line.startswith("# ")]
    header = next(line for line in text.splitlines() if not line.startswith("#")).split(",")
    return comments, header, np.loadtxt(path, delimiter=",", comments="#", skiprows=len(comments) + 1)


def test_columns_units_and_comments_of_a_drive_with_currents(paper, tmp_path):
    plan = flatarm.plan(paper)
    path, samples = write_drive_profile(tmp_path / "d.csv", paper, plan, 500.0, torque_constant=0.05, gear_ratio=10.0)
    comments, header, data = _read(path)
    assert header == ["t [s]", "tau1 [N m]", "tau2 [N m]", "current1 [A]", "current2 [A]", "q1 [rad]", "q2 [rad]",
                      "dq1 [rad/s]", "dq2 [rad/s]"]
    assert comments[:4] == plan_comments(paper, plan) and "sample rate 500 Hz" in comments[4]
    assert "kt = 0.05 N m/A, gear ratio N = 10" in comments[5] and "gravity" not in " ".join(comments)
    # tf = 0.6 s at 500 Hz: samples k / 500 up to tf exactly
    assert samples == len(data) == 301 and np.allclose(data[:, 0], np.arange(301) / 500.0, rtol=0, atol=1e-15)
    t, tau, _ = drive_profile(plan, 500.0, torque_constant=0.05, gear_ratio=10.0)
    assert data[:, 1:3] == pytest.approx(tau, rel=CSV_RTOL, abs=CSV_ATOL)
    assert data[:, 3:5] == pytest.approx(data[:, 1:3] / (0.05 * 10.0), rel=CSV_RTOL, abs=CSV_ATOL)
    # the set-points are the plan's motor joints, an independent evaluation of the polynomials
    assert data[:, 5:7] == pytest.approx(plan.q(t)[:, :2], rel=CSV_RTOL, abs=CSV_ATOL)
    assert data[:, 7:9] == pytest.approx(plan.q(t, 1)[:, :2], rel=CSV_RTOL, abs=CSV_ATOL)
    assert data[-1, 5:7] == pytest.approx(paper.q_end[:2], abs=CSV_ATOL)


def test_without_a_torque_constant_there_are_no_currents_and_gravity_is_said(vertical_paper, tmp_path):
    plan = flatarm.plan(vertical_paper)
    path, _ = write_drive_profile(tmp_path / "d.csv", vertical_paper, plan, 1000.0)
    comments, header, data = _read(path)
    assert not any(c.startswith("current") for c in header) and len(header) == 1 + 3 * 2
    assert f"gravity {vertical_paper.gravity_m_s2:g} m/s^2 included (vertical plane)" in comments[4]
    assert abs(data[0, 1]) > 0.1  # the first motor holds the arm against gravity at rest


def test_the_default_rate_is_the_design_files(paper, tmp_path):
    _, samples = write_drive_profile(tmp_path / "d.csv", paper, flatarm.plan(paper))
    assert samples == round(paper.tf * DRIVE_FILE_RATE_HZ) + 1


def test_the_old_module_still_serves_the_names_with_a_warning():
    import flatarm.bench.drive as old

    with pytest.warns(DeprecationWarning, match="flatarm.bench.drive.drive_profile moved to flatarm.files"):
        assert old.drive_profile is drive_profile


def test_the_rate_range_is_the_sample_range_over_tf(paper):
    """The drive rate's range is DRIVE_SAMPLES over tf: its lowest rate gives the fewest samples, and a rate a hair
    past either edge is refused naming the range (the hostile test leaves out the costly rates near the top)."""
    plan = flatarm.plan(paper)
    lo, hi = DRIVE_SAMPLES[0] / plan.tf, DRIVE_SAMPLES[1] / plan.tf
    t, _tau, _current = drive_profile(plan, lo)
    assert len(t) == DRIVE_SAMPLES[0] + 1 and t[-1] == pytest.approx(plan.tf, rel=1e-12)
    for rate in (lo * (1 - 1e-9), hi * (1 + 1e-9)):
        with pytest.raises(FlatarmError, match=re.escape(f"Hz must be in [{lo:.6g}, {hi:.6g}] Hz: 10 to 10000000")):
            drive_profile(plan, rate)
