"""The settle figure draws the comparison it is given: every fitting curve's times, the unsettled at their span."""

import numpy as np

from flatarm.analysis.settle_study import SettleComparison, SettleCurve, SettleMethod
from flatarm.drawing.results import SETTLE_LINEAR_S, settle_figure


def test_settle_figure_draws_each_curve_with_the_unsettled_at_their_span_and_names_what_does_not_fit():
    errors = np.array([-0.3, 0.0, 0.3])
    plain = SettleCurve(SettleMethod("plain", "torque"), np.array([26.3, 0.0, np.inf]), 60.0)
    closed = SettleCurve(SettleMethod("closed-loop", "torque"), np.array([0.281, 0.0, 0.168]), 1.0)
    zvd = SettleCurve(SettleMethod("zvd", "servo"), np.full(3, np.nan), 60.0, note="the ZVD shaper lasts 0.7293 s")
    fig = settle_figure(SettleComparison(errors, 0.6, 1e-3, 1.0, (plain, zvd, closed)), goal_s=0.3)
    ax = fig.axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    np.testing.assert_array_equal(lines[plain.method.label].get_ydata(), [26.3, 0.0, 60.0])  # inf at its span
    np.testing.assert_array_equal(lines[closed.method.label].get_ydata(), [0.281, 0.0, 0.168])
    np.testing.assert_array_equal(lines[plain.method.label].get_xdata(), [-30.0, 0.0, 30.0])  # in %
    hollow = [line for line in ax.get_lines() if line.get_markerfacecolor() == "none"]
    assert [list(h.get_ydata()) for h in hollow if len(h.get_ydata())] == [[60.0]]  # the one unsettled point
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"{zvd.method.label}: does not fit in tf" in legend and "goal: 0.3 s" in legend
    assert ax.get_yscale() == "symlog" and ax.get_ylim()[0] == 0.0  # 0 s is on the axis
    assert ax.yaxis.get_transform().linthresh == SETTLE_LINEAR_S
