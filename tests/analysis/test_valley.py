"""The (natural period, tf) map as a study: its grid is bounded, a larger one is sent to `flatarm study run`."""

import time

import numpy as np
import pytest

from flatarm.base.errors import FlatarmError

#: A map point costs about 0.07 s (the paper's arm, areas to rtol 1e-4, one core; measured with
#: batch.evaluate_chunk over a 6 x 6 map): MAX_MAP_POINTS of them must stay within a quarter of an hour.
MAP_POINT_S = 0.07
MAP_BUDGET_S = 15 * 60


def test_duration_the_map_grid_is_bounded_by_its_run_time(paper):
    from flatarm.analysis.valley import MAX_MAP_POINTS, map_study

    assert MAX_MAP_POINTS * MAP_POINT_S <= MAP_BUDGET_S
    edge = map_study(paper, np.linspace(0.4, 1.2, 100), np.linspace(0.3, 1.0, 100))  # the largest: built, not run
    assert edge.size == MAX_MAP_POINTS == 10_000 and list(edge.parameters) == ["natural_period", "tf"]
    with pytest.raises(FlatarmError) as info:
        map_study(paper, np.linspace(0.4, 1.2, 101), np.linspace(0.3, 1.0, 100))
    assert str(info.value).startswith("map grid = 101 natural periods x 100 motion times = 10100 points must be 1 to "
                                      "10000 (about 12 min on one core at 0.07 s a point); for a larger grid write a "
                                      "study file")


def test_duration_flatarm_map_refuses_two_million_points_at_once(tmp_path, capsys, monkeypatch):
    """`flatarm map` with 2,000,000 points ran for hours; it is refused before anything is evaluated."""
    import flatarm.analysis.study
    from flatarm.cli import main

    def must_not_run(*args, **kwargs):
        raise AssertionError("the map was run")

    monkeypatch.setattr(flatarm.analysis.study, "run_study", must_not_run)
    out = tmp_path / "map.nc"
    start = time.monotonic()
    status = main(["map", "--tf", "0.3:1.0:2000", "--natural-period", "0.4:1.2:1000", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("flatarm: error: map grid = 1000 natural periods x 2000 motion times = 2000000 points must "
                          "be 1 to 10000")
    assert "flatarm study run FILE --out OUT --workers N (or --scheduler for Dask)" in err
    assert not out.exists() and time.monotonic() - start < 10


def test_the_paper_refuses_a_large_map_before_its_other_studies(tmp_path, monkeypatch):
    import flatarm.paper.compute
    from flatarm.paper.compute import compute_paper

    def must_not_run(*args, **kwargs):
        raise AssertionError("a study ran before the map was refused")

    monkeypatch.setattr(flatarm.paper.compute, "stiffness_study", must_not_run)
    with pytest.raises(FlatarmError, match=r"^map grid = 200 natural periods x 200 motion times = 40000 points"):
        compute_paper(tmp_path, map_tf=(0.3, 1.0, 200), map_period=(0.4, 1.2, 200))


def test_map_points_are_the_full_evaluation(paper):
    """Issue 23: a study point evaluates two output samples and only the outputs asked for; every output is of the
    continuous motion, so the values are the full evaluation's (1000 samples, every key), bit for bit."""
    from flatarm.analysis.evaluate import evaluate
    from flatarm.analysis.study import OUTPUTS, Study, evaluate_point, scenario_at

    outputs = tuple(k for k in OUTPUTS if k not in ("collision", "min_clearance_m", "intersection_area_m2"))
    study = Study(scenario=paper, parameters={"natural_period": (0.5, 1.1), "tf": (0.4, 0.9)}, outputs=outputs)
    for index in range(study.size):
        got, status, message = evaluate_point(study, index)
        assert status == 1, message
        full = evaluate(scenario_at(paper, study.point(index)), samples=1000, rtol=study.rtol).summary()
        for key in outputs:
            np.testing.assert_array_equal(np.asarray(got[key], float), np.asarray(full[key], float), err_msg=key)
    without_speed = Study(scenario=paper, parameters={"tf": (0.6,)}, outputs=("torque_cost",))
    assert set(evaluate_point(without_speed, 0)[0]) == {"torque_cost"}


#: A parabola through three samples of a parabola is that parabola: its vertex to rounding.
VERTEX_RTOL = 1e-12


def test_local_minima_are_the_vertices_of_the_curve_between_its_samples():
    """The one minimum finder (the explorer's map found its own, at grid points): every interior minimum,
    refined by the parabola through its neighbours, as valley_of_minima refines a map's."""
    import xarray as xr

    from flatarm.analysis.valley import local_minima, valley_of_minima

    x = np.linspace(0.0, 10.0, 21)  # step 0.5; the minima at 2.3 and 7.6 lie between samples
    y = np.where(x < 5, (x - 2.3) ** 2 + 1.0, 2 * (x - 7.6) ** 2 + 3.0)
    xm, ym = local_minima(x, y)
    assert xm == pytest.approx([2.3, 7.6], rel=VERTEX_RTOL) and ym == pytest.approx([1.0, 3.0], rel=VERTEX_RTOL)
    y[4] = np.nan  # beside the first minimum: it is no longer one, the second still is
    assert local_minima(x, y)[0] == pytest.approx([7.6], rel=VERTEX_RTOL)
    assert local_minima(x, x)[0].size == 0  # a monotone curve has none
    row = xr.DataArray([(x - 2.3) ** 2 + 1.0], dims=("T", "tf"), coords={"T": [1.0], "tf": x})
    assert float(valley_of_minima(row, along="tf", other="T").tf_at_min[0]) == pytest.approx(2.3, rel=VERTEX_RTOL)
