"""The poly5 cam table: quintic segments continuous to the acceleration, within their stated tolerance of the plan."""

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.base.extrema import max_abs
from flatarm.files import cam_table as cam
from flatarm.files.trajectory import Provenance

from .plan_scenarios import SCENARIOS, scenario_named

PROVENANCE = Provenance("a scenario", "an arm", "9.9.9")
#: Knot values and coefficients combine numbers of order one: relative rounding of a few sums.
RTOL = 1e-12
#: Dense samples per segment of the independent deviation check (the error has one hump per segment).
DENSE_PER_SEGMENT = 200
#: The header's deviations have 3 significant digits; the dense sampling finds each hump's top within
#: (pi / DENSE_PER_SEGMENT)^2 / 2 of it, relative.
HEADER_RTOL = 6e-3


def _read(path):
    """Knots (K + 1,) and coefficients (K, J, 6) from the CSV, and its comment lines."""
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[len(comments) + 1:]])
    knots = np.append(rows[:, 1], rows[-1, 2])
    return knots, rows[:, 3:].reshape(len(rows), -1, 6), comments


def _evaluate(knots, coef, t, order=0):
    """Independently of the module: numpy's polyval of each segment's (derived) coefficients, per joint."""
    k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    out = np.empty((t.size, coef.shape[1]))
    for j in range(coef.shape[1]):
        for seg in np.unique(k):
            mine = k == seg
            out[mine, j] = P.polyval(t[mine] - knots[seg], P.polyder(coef[seg, j], order))
    return out


def test_quintic_coefficients_reproduce_a_quintic():
    rng = np.random.default_rng(5)
    c = rng.normal(size=6)
    h = 0.37
    ends = [P.polyval(x, P.polyder(c, o)) for x in (0.0, h) for o in range(3)]
    np.testing.assert_allclose(cam.quintic_coefficients(h, *ends), c, rtol=RTOL, atol=RTOL)


@pytest.mark.parametrize("name", SCENARIOS)
def test_segments_are_within_the_tolerance_and_continuous(name, request, tmp_path):
    scenario = scenario_named(name, request)
    plan = flatarm.plan(scenario)
    tolerance = 1e-7
    path = cam.write_poly5(tmp_path / "cam.csv", plan, provenance=PROVENANCE, tolerance=tolerance)
    knots, coef, comments = _read(path)
    n_a = plan.arm.n_motors
    assert coef.shape[1] == n_a and knots[0] == 0.0 and knots[-1] == plan.tf
    for order in range(3):  # position, velocity, acceleration continuous at the inner knots
        left = np.array([P.polyval(knots[k + 1] - knots[k], P.polyder(coef[k, j], order))
                         for k in range(len(coef) - 1) for j in range(n_a)])
        right = np.array([P.polyval(0.0, P.polyder(coef[k + 1, j], order))
                          for k in range(len(coef) - 1) for j in range(n_a)])
        scale = np.abs(plan.q(np.linspace(0, plan.tf, 101), order)[:, :n_a]).max()
        assert np.abs(left - right).max() <= RTOL * scale, order
    t = np.linspace(0.0, plan.tf, DENSE_PER_SEGMENT * len(coef) + 1)
    deviation = np.abs(_evaluate(knots, coef, t) - plan.q(t)[:, :n_a]).max(axis=0)
    assert np.all(deviation <= tolerance)
    stated = [float(x) for x in comments[-1].split("position [")[1].split("]")[0].split(",")]
    np.testing.assert_allclose(stated, deviation, rtol=HEADER_RTOL, atol=1e-14)  # the header says what it is
    # the knots come from the Hermite bound: one segment fewer would break it
    sixth = max_abs(lambda tt: plan.q(tt, 6)[:, :n_a], 0.0, plan.tf).max()
    h = knots[1] - knots[0]
    assert sixth * h ** 6 / cam.HERMITE_DIVISOR <= tolerance < sixth * (plan.tf / (len(coef) - 1)) ** 6 / 46080
    assert np.all(deviation <= sixth * h ** 6 / cam.HERMITE_DIVISOR * (1 + 1e-9))


def test_the_table_evaluates_its_derivatives_as_numpy(paper):
    plan = flatarm.plan(paper)
    table = cam.cam_table(plan, 1e-6)
    t = np.linspace(-0.1, plan.tf + 0.1, 777)
    inside = np.clip(t, 0.0, plan.tf)
    for order in range(3):
        want = _evaluate(table.knots, table.coefficients, inside, order)
        np.testing.assert_allclose(table.evaluate(t, order), want, rtol=RTOL, atol=RTOL * np.abs(want).max())


def test_the_header_names_the_vendor_formats_and_provenance(paper, tmp_path):
    text = cam.write_poly5(tmp_path / "cam.csv", flatarm.plan(paper), provenance=PROVENANCE).read_text()
    assert text.startswith("# flatarm 9.9.9; scenario a scenario; model an arm; PLC cam table")
    assert "SMC_CAM_TYPE.XYVA" in text and "MOTIONFUNCTYPE_POLYNOM5_MM" in text
    assert "30 segments of 0.02 s from tolerance 1e-06 rad" in text  # 6.04e8 rad/s^6 on q2: h = 0.0206 s


@pytest.mark.parametrize("tolerance", [0.0, -1e-6, 1e-13, 0.1, float("nan"), True])
def test_bad_tolerances_are_refused(paper, tolerance):
    with pytest.raises(FlatarmError, match=r"tolerance = .* rad must be in \[1e-12, 0.01\] rad"):
        cam.cam_table(flatarm.plan(paper), tolerance)


def test_too_many_segments_are_refused(paper, monkeypatch):
    monkeypatch.setattr(cam, "MAX_SEGMENTS", 20)
    with pytest.raises(FlatarmError, match="needs more than 20 segments"):
        cam.cam_table(flatarm.plan(paper), 1e-6)


def test_the_paper_damping_model_is_refused(paper, tmp_path):
    with pytest.raises(FlatarmError, match="damping_model = 'paper'"):
        cam.write_poly5(tmp_path / "c.csv", flatarm.plan(paper.with_changes(damping_model="paper")),
                        provenance=PROVENANCE)
