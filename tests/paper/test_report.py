"""`flatarm paper --quick` end to end: every file, and values checked against the paper."""

import csv
import itertools
import math

import numpy as np
import pytest

from flatarm.analysis.study import load_dataset
from flatarm.bench.synthetic import synthesize
from flatarm.cli import main

#: Our converged areas may differ from the paper's by up to this (%), see the report's explanations:
#: the paper under-samples its swept areas and its arm differs slightly from what Tables 1-2 print.
PAPER_AREA_TOLERANCE_PCT = 7.0
#: Motion times (s) of the synthetic measured runs of the prototype the shared run compares (seeds 0, 1, 2).
MEASURED_TF = (0.55, 0.6, 0.7)
_RUN: dict = {}


def paper_quick_run(tmp_path_factory):
    """The folder of one ``flatarm paper --quick --measured`` run, made once a session (once a process).

    Every check of that one run shares it: this module's (every file, the tables, the data, the redraw) and
    ``tests/bench/test_runs.py``'s of the measured runs (Table 5, Figures 14-16); each is drawn with every figure
    (13 PNGs, 13 SVGs), which is most of a run's time.  The run without measured runs is the damping model's below.
    """
    if "out" not in _RUN:
        root = tmp_path_factory.mktemp("paper")
        for i, tf in enumerate(MEASURED_TF):
            synthesize(root / "measured" / f"tf{tf}", seed=i, tf=tf, lost_marker_frames=0)
        out = root / "out"
        assert main(["paper", "--quick", "--out", str(out), "--quiet", "--workers", "2",
                     "--measured", str(root / "measured")]) == 0
        _RUN["out"] = out
    return _RUN["out"]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    return paper_quick_run(tmp_path_factory)


def read(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_every_file(paper_run):
    for n in range(2, 7):
        assert (paper_run / "tables" / f"table{n}.csv").stat().st_size > 0
    for n in list(range(3, 13)) + [14, 15, 16]:
        for ext in ("png", "svg"):
            assert (paper_run / "figures" / f"figure{n:02d}.{ext}").stat().st_size > 1000
    for name in ("stiffness", "motion_time", "map", "prototype", "stiffness_paper", "motion_time_paper"):
        assert (paper_run / "data" / f"{name}.nc").exists()
    html = (paper_run / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 13
    assert "Table 1 does not reproduce Table 2" in html and "Damping model" in html


def test_table3_and_4_values(paper_run):
    for name, key in (("table3", "stiffness_nm_per_rad"), ("table4", "tf_s")):
        rows = read(paper_run / "tables" / f"{name}.csv")
        assert {"stiffness_nm_per_rad", "tf_s", "area_2dof_m2", "area_3dof_m2", "reduction_pct", "paper_area_3dof_m2",
                "paper_reduction_pct"} <= set(rows[0])
        varied = [float(r[key]) for r in rows]
        a3 = [float(r["area_3dof_m2"]) for r in rows]
        # the trend of Tables 3 and 4: more stiffness (Table 3's rows) or more time (Table 4's), more area
        assert all(x < y for x, y in itertools.pairwise(varied))
        assert all(x < y for x, y in itertools.pairwise(a3))
        for r in rows:
            assert abs(float(r["diff_area_3dof_pct"])) < PAPER_AREA_TOLERANCE_PCT
            assert float(r["area_rel_error"]) <= 1e-4
            assert float(r["reduction_pct"]) == pytest.approx(
                100 * (1 - float(r["area_3dof_m2"]) / float(r["area_2dof_m2"])), rel=1e-4)
        # the equivalent 2-DOF arm: converged, about 1.6 % above the paper's under-sampled 0.2065
        assert float(rows[0]["area_2dof_m2"]) == pytest.approx(0.2098, abs=5e-4)


def test_table2_and_prototype(paper_run):
    t2 = read(paper_run / "tables" / "table2.csv")
    preset = [r for r in t2 if r["source"].startswith("Table 2")]
    assert [round(float(r["fn3_hz"]), 1) for r in preset] == [1.1, 2.0]
    t5 = read(paper_run / "tables" / "table5.csv")
    # the prototype model reproduces the paper's numerical column within 3 %
    assert all(abs(float(r["diff_pct"])) < 3 for r in t5)
    t6 = read(paper_run / "tables" / "table6.csv")
    # 1-DOF arm: a 0.21 m link with a 10 mm counterweight turning by pi: (0.21^2 + 0.01^2) pi / 2
    assert float(t6[0]["area_1dof_m2"]) == pytest.approx((0.21 ** 2 + 0.01 ** 2) * math.pi / 2, rel=1e-4)


def test_datasets_have_named_dimensions_and_units(paper_run):
    st = load_dataset(paper_run / "data" / "stiffness.nc")
    assert st["q"].dims == ("stiffness", "time", "joint") and st["torque"].dims == ("stiffness", "time", "motor")
    assert st["stiffness"].attrs["units"] == "N m/rad" and st["swept_area_m2"].attrs["units"] == "m^2"
    mt = load_dataset(paper_run / "data" / "motion_time.nc")
    assert mt["t"].dims == ("tf", "time")
    assert float(mt["t"].sel(tf=0.8).max()) == pytest.approx(0.8)


def test_map_valley(paper_run):
    m = load_dataset(paper_run / "data" / "map.nc")
    assert set(m["swept_area_m2"].dims) == {"natural_period", "tf"}
    assert (m["status"].values == 1).all()
    valley = m["tf_at_min"].values
    inner = valley[np.isfinite(valley)]
    assert inner.size >= 4
    # longer natural periods need longer motion times for the minimum (Figure 12b's valley runs diagonally)
    assert np.all(np.diff(inner) > 0)


@pytest.fixture(scope="module")
def redrawn(paper_run):
    """One ``flatarm paper --redraw`` of the run (both tests below check it), with everything that computes refused
    while it runs; the run's PNGs before it (name -> bytes) and its exit status.

    Issue 20: Figure 6 was planned and swept while drawing (so ``--redraw`` recomputed it), Figures 7 and 11 ran
    the kinematics for their poses and the Table 1 note the mass conditions; now all of it is saved data."""
    import sys

    import pyclipr
    import shapely

    import flatarm.model.arm
    import flatarm.model.kinematics
    from flatarm.planning.planner import FlatPlanner

    def computed(what):
        def refuse(*args, **kwargs):
            raise AssertionError(f"flatarm paper --redraw ran {what}")
        return refuse

    with pytest.MonkeyPatch.context() as monkeypatch:
        monkeypatch.setattr(FlatPlanner, "solve", computed("the planner"))
        monkeypatch.setattr(shapely, "union_all", computed("a GEOS union (a sweep)"))
        monkeypatch.setattr(pyclipr, "Clipper", computed("a Clipper2 union (a sweep)"))
        for function in (flatarm.model.kinematics.link_outlines, flatarm.model.arm.required_counterbalance_masses):
            for module in [m for name, m in sys.modules.items() if name.startswith("flatarm")]:
                for attr in [a for a, value in vars(module).items() if value is function]:  # wherever it was imported
                    monkeypatch.setattr(module, attr, computed(function.__name__))
        drawn = {path.name: path.read_bytes() for path in (paper_run / "figures").glob("*.png")}
        (paper_run / "report.html").unlink()
        status = main(["paper", "--redraw", "--out", str(paper_run), "--quiet"])
    return drawn, status


def test_redraw_from_data(paper_run, redrawn):
    _, status = redrawn
    assert status == 0
    assert (paper_run / "report.html").exists()


def test_redraw_computes_nothing_and_draws_the_same_figures(paper_run, redrawn):
    """The redraw ran with the planner, both union engines, the kinematics and the mass conditions refused (see
    ``redrawn``), and drew the very PNGs the run drew."""
    drawn, status = redrawn
    assert status == 0
    assert {path.name: path.read_bytes() for path in (paper_run / "figures").glob("*.png")} == drawn
    assert len(drawn) == 13


def test_paper_damping_model_run(tmp_path):
    """`--damping paper` runs the Taylor model for the main results and says so in the report."""
    out = tmp_path / "p"
    assert main(["paper", "--quick", "--damping", "paper", "--out", str(out), "--quiet", "--workers", "1",
                 "--map-tf", "0.4:0.8:3", "--map-period", "0.5:0.9:3"]) == 0
    html = (out / "report.html").read_text()
    assert "Main results use the <b>paper</b> damping model" in html
    rows = read(out / "tables" / "table3.csv")
    assert "area_3dof_exact_model_m2" in rows[0]
