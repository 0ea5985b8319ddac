"""``flatarm explore``: an interactive page on loopback: change the spring, the motion or the cell, see the region
change.

Built on Panel (HoloViz, on Bokeh): a well-kept framework for scientific
apps that serves plain Python callbacks over a websocket, with no
JavaScript of ours.  The figures are Bokeh plots whose data sources are
updated in place, so a change sends only the new region, paths and curves
to the browser (a matplotlib image had to be encoded as a PNG every time,
which took most of the redraw), all in one message.  Every change
re-plans, re-simulates and re-measures the scenario with
:func:`flatarm.evaluate`; a value the library refuses shows its one-line
message on the page.  The (tf, T) map is one curve of the time ratio
(:func:`flatarm.analysis.valley.area_over_time_ratio`), recomputed only when what it
depends on changes, so dragging the stiffness or the motion time only moves
its marker; it is computed by a worker process of lower priority, cached by
content and started as the server starts (:mod:`flatarm.explorer.atlas`), so
no page and no redraw waits for it.
"""

from __future__ import annotations

from .app import Explorer, build_app
from .serving import find_chromium, screenshot, serve

__all__ = ["Explorer", "build_app", "find_chromium", "screenshot", "serve"]
