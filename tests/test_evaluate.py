"""One trajectory evaluated: summary keys, and the scale law behind Figure 12's valley."""

import pytest

from flatarm import evaluate


def test_swept_area_depends_on_tf_over_T_only(paper):
    """The planned path is a function of omega * tf and zeta only, so (T, tf) and (2T, 2tf) sweep the same area."""
    a = evaluate(paper.with_changes(period=0.6, tf=0.45), samples=50).summary()
    b = evaluate(paper.with_changes(period=1.2, tf=0.9), samples=50).summary()
    assert b["swept_area_m2"] == pytest.approx(a["swept_area_m2"], rel=3e-4)  # both converged to 1e-4
    assert b["max_abs_q3_rad"] == pytest.approx(a["max_abs_q3_rad"], rel=1e-6)
    # the torques are not scale-free: twice the time, an eighth of the cost (tau ~ tf^-2, integral ~ tf)
    assert b["torque_cost"] == pytest.approx(a["torque_cost"] / 8, rel=1e-6)


def test_summary_has_no_area_keys_without_area(paper):
    s = evaluate(paper, samples=20, area=False).summary()
    assert "swept_area_m2" not in s and s["torque_cost"] > 0
