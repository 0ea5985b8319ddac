"""The explorer's settle-time curve: the plan shown, open loop and in the closed loop, against the spring's error.

With the closed-loop box ticked, the page shows beside the V curve the settle
time after tf (to the controller's tolerance, 1 mrad by default) over
:data:`SETTLE_POINTS` stiffness errors of the real arm, torque drive, for
the plan shown open loop and tracked by the controller at the page's rate,
delay and encoder counts (:func:`flatarm.analysis.settle_study.settle_comparison`),
and the worst of each in the numbers.  One sampled-data run per error (about
0.15 s each on an idle 2-core machine): served, the curve is computed on one
thread beside the event loop, so the redraw of everything else does not wait
for it; a request that a newer one overtakes before it starts is cancelled,
and a result the inputs have moved on from is not drawn.  Without a server (a
script, a test) it is computed at once.
"""

from __future__ import annotations

import contextlib
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..analysis.settle_study import SettleMethod, settle_comparison
from ..base.errors import FlatarmError

#: Stiffness errors the curve spans (as the V curve's), and its points (odd: the nominal spring is one).
SETTLE_SPAN, SETTLE_POINTS = (-0.3, 0.3), 7
#: The curve's methods: the plan shown open loop and tracked by the controller, torque drive.
SETTLE_METHODS = (SettleMethod("plain", "torque"), SettleMethod("closed-loop", "torque"))
#: The curve's data with the closed loop off.
NO_SETTLE = {"error_pct": [], "open_s": [], "closed_s": []}
#: The figure's title: off, computing, drawn.
OFF_TITLE, COMPUTING_TITLE, DRAWN_TITLE = ("settle time: tick 'closed loop'", "settle time: computing...",
                                           "settle time after tf (torque drive)")

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None


def _executor() -> ThreadPoolExecutor:
    """The one thread the settle curves of every session are computed on."""
    global _pool
    with _lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flatarm-settle")
        return _pool


def settle_figure(source):
    """Settle time after tf (s, log axis) against the stiffness error: the plan open loop and in the closed loop."""
    from bokeh.models import Range1d
    from bokeh.plotting import figure

    lo, hi = SETTLE_SPAN
    fig = figure(width=280, height=210, y_axis_type="log", x_range=Range1d(100 * lo, 100 * hi),
                 y_range=Range1d(1e-3, 100.0), toolbar_location=None, tools="",
                 x_axis_label="stiffness error of the real arm (%)", y_axis_label="settle time after tf (s)",
                 title=OFF_TITLE)
    for key, color, label in (("open_s", "#1f77b4", "open loop"), ("closed_s", "#d62728", "closed loop")):
        fig.line("error_pct", key, source=source, color=color, line_width=2, legend_label=label, level="overlay")
    fig.legend.location = "bottom_right"
    fig.legend.label_text_font_size = "8pt"
    return fig


def settle_data(scenario, plan, settings) -> tuple[dict, tuple[float, float]]:
    """Settle times (s) of ``plan`` open loop and in the closed loop under ``settings`` over :data:`SETTLE_SPAN`,
    as column data, and the worst of each (s; ``inf``: not settled within the span followed)."""
    errors = np.linspace(*SETTLE_SPAN, SETTLE_POINTS)
    curves = settle_comparison(scenario, errors, methods=SETTLE_METHODS, control=settings, costs=False,
                               plan=plan).curves
    # the log axis has no zero (settled at tf: left out); not settled within the span: drawn at the span
    shown = [np.where(c.settle_s > 0, np.minimum(c.settle_s, c.span_s), np.nan) for c in curves]
    return ({"error_pct": (100 * errors).tolist(), "open_s": shown[0].tolist(), "closed_s": shown[1].tolist()},
            (curves[0].worst_s, curves[1].worst_s))


class SettleView:
    """The settle curve of one page: its source, figure, and the numbers and message it updates.

    Parameters
    ----------
    source : bokeh.models.ColumnDataSource
        Columns ``error_pct``, ``open_s``, ``closed_s``.
    figure : bokeh.plotting.figure
        :func:`settle_figure` of ``source``.
    numbers, message : panel.pane.Markdown
        The page's numbers (re-written with the worst settle times) and its message (a refused setting).
    """

    def __init__(self, source, figure, numbers, message):
        self.source, self.figure, self.numbers, self.message = source, figure, numbers, message
        self._latest = None
        self._future = None

    def request(self, scenario, plan, settings, numbers_text) -> None:
        """Show the settle curve of ``plan`` under ``settings`` (None: the closed loop off, the curve cleared);
        ``numbers_text(worst)`` is the numbers' text with the worst settle times."""
        import panel as pn

        token = self._latest = object()
        if self._future is not None:
            self._future.cancel()  # not started yet: overtaken
        if settings is None:
            self.source.data = dict(NO_SETTLE)
            self.figure.title.text = OFF_TITLE
            return
        doc = pn.state.curdoc
        if doc is None:  # no server: at once
            try:
                self._draw(token, *settle_data(scenario, plan, settings), numbers_text)
            except FlatarmError as exc:
                self.message.object = f"{exc}"
            return
        self.figure.title.text = COMPUTING_TITLE
        self._future = _executor().submit(settle_data, scenario, plan, settings)
        self._future.add_done_callback(lambda f: self._on_loop(doc, lambda: self._done(token, f, numbers_text)))

    @staticmethod
    def _on_loop(doc, callback) -> None:
        with contextlib.suppress(Exception):  # a session closed meanwhile: nothing left to draw
            doc.add_next_tick_callback(callback)

    def _done(self, token, future, numbers_text) -> None:
        if token is not self._latest or future.cancelled():
            return
        if future.exception() is not None:
            self.message.object = f"{future.exception()}"
            self.figure.title.text = OFF_TITLE
            return
        self._draw(token, *future.result(), numbers_text)

    def _draw(self, token, data, worst, numbers_text) -> None:
        if token is not self._latest:
            return
        self.source.data = data
        self.figure.title.text = DRAWN_TITLE
        self.numbers.object = numbers_text(worst)


__all__ = ["NO_SETTLE", "SETTLE_POINTS", "SettleView", "settle_data", "settle_figure"]
