"""The explorer's page: its widgets, callbacks and Bokeh figures (see :mod:`flatarm.explorer`)."""

from __future__ import annotations

import contextlib
from dataclasses import replace

import numpy as np
import shapely

from ..analysis.evaluate import evaluate
from ..analysis.frames import motor_torques, pose_outlines
from ..analysis.sensitivity import band
from ..base.errors import FlatarmError
from ..control import ControlSettings
from ..model.kinematics import inverse_kinematics, tip_and_back_end
from ..planning.robust import RobustBand, residual_curve
from .atlas import (
    cached_curve,
    map_curve,
    map_data,
    map_inputs,
    map_request,
    pending_curve,
    period_span,
    slider_spans,
    submit_curve,
)
from .inputs import area_text, degrees_text, parse_joints, parse_obstacles, parse_vias
from .settle_view import NO_SETTLE, SettleView, settle_figure

#: How far the drawn region may stray from the computed one (m): a tenth of a millimetre, below a pixel.
DRAW_TOLERANCE_M = 1e-4
#: CSS classes the page's parts carry (what a browser test looks for).
AREA_CLASS, MESSAGE_CLASS = "flatarm-area", "flatarm-message"
#: Panel waits this long (ms) after a change from the browser before handling it (its default, 50 ms, was a
#: third of the redraw); changes that arrive meanwhile are still merged into one, so a drag stays smooth.
DEBOUNCE_MS = 5
#: The map's title, and its title while its curve is computed.
MAP_TITLE, MAP_COMPUTING_TITLE = "swept area (m²), plain plans; valley dashed", "computing the (tf, T) map..."
#: Stiffness errors the V curve spans, and its points (an odd count: the nominal spring is one of them).
ROBUSTNESS_SPAN, ROBUSTNESS_POINTS = (-0.3, 0.3), 61
#: The robustness select's choices: (order, band) as ``Scenario.with_robustness`` takes them.
ROBUST_OPTIONS = {"plain flat plan": (0, None), "robust, order 1": (1, None), "robust, order 2": (2, None),
                  "robust, order 3": (3, None), "band-robust, -30 % to +30 %": (0, RobustBand(-0.3, 0.3))}


def _rings_xy(geometry) -> tuple[list, list]:
    """Bokeh multi-polygon columns (mm) of a shapely (multi)polygon, simplified below a pixel."""

    shape = shapely.simplify(geometry, DRAW_TOLERANCE_M)
    polys = [g for g in shapely.get_parts(shape) if g.geom_type == "Polygon" and not g.is_empty]
    rings = [[[np.asarray(r.coords) * 1e3 for r in (p.exterior, *p.interiors)]] for p in polys]
    return [[[r[:, 0] for r in poly[0]]] for poly in rings], [[[r[:, 1] for r in poly[0]]] for poly in rings]


def _as_lists(value):
    """Column data with every numpy array made a list of floats (exact: Python's shortest repr round-trips).

    Bokeh sends each array of a change as a websocket frame of its own, and a header frame: 70 frames per redraw,
    each a write to the socket that wakes the browser, 40-65 ms of the server's time on a loaded machine.  As
    lists they travel inside the message's one JSON frame, encoded in a few milliseconds.
    """
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, dict):
        return {k: _as_lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_lists(v) for v in value]
    return value


def _region_data(ev, *, ends_changed: bool = True) -> dict:
    """The swept regions, paths, poses, tip handles and time curves of an evaluation as Bokeh column data.

    ``ends_changed=False``: leave out what depends on the end poses only (the equivalent arm's region, the tip
    handles), drawn already.
    """

    arm, plan = ev.plan.arm, ev.plan
    xs, ys = _rings_xy(ev.area.region.geometry)
    poses = [o * 1e3 for q in (plan.q_start, ev.motion.q_end) for o in pose_outlines(arm, q)]
    t = ev.result.t
    torque = motor_torques(ev.motion, t)  # what the motors apply: gravity-compensated, a servo's inverse dynamics
    curves = {"t": t, **{f"q{i + 1}": ev.result.q[:, i] for i in range(arm.n_links)},
              **{f"tau{i + 1}": torque[:, i] for i in range(arm.n_motors)}}
    data = {"region": {"xs": xs, "ys": ys},
            "tip": {"x": ev.result.tip[:, 0] * 1e3, "y": ev.result.tip[:, 1] * 1e3},
            "back": {"x": ev.result.back_end[:, 0] * 1e3, "y": ev.result.back_end[:, 1] * 1e3},
            "poses": {"xs": [p[:, 0] for p in poses], "ys": [p[:, 1] for p in poses]},
            "curves": curves}
    if ends_changed:
        tips = tip_and_back_end(arm, np.array([plan.q_start, plan.q_end]))[0] * 1e3
        exs, eys = _rings_xy(ev.equivalent_area.region.geometry) if ev.equivalent_area else ([], [])
        data.update(equivalent={"xs": exs, "ys": eys},
                    handles={"x": tips[:, 0], "y": tips[:, 1], "color": ["#2ca02c", "#d62728"]})
    return data


def _on_event_loop(doc, callback) -> None:
    """Run ``callback`` on the event loop of the served document ``doc`` (from any thread)."""
    # the one thread-safe way into a served document; a session closed meanwhile refuses it: nothing left to draw
    with contextlib.suppress(Exception):
        doc.add_next_tick_callback(callback)


def _figures(sources: dict, scenario, map_sources: dict, k_span, tf_span):
    """The Bokeh figures: the swept region (as Figure 7) with draggable tips, the time curves and the (tf, T) map."""
    from bokeh.models import ColorBar, LinearColorMapper, PointDrawTool, Range1d
    from bokeh.palettes import Category10, Viridis256
    from bokeh.plotting import figure

    reach = 1.1e3 * sum(scenario.arm.lengths)
    region = figure(width=560, height=470, match_aspect=True, x_range=(-reach, reach), y_range=(-0.75 * reach, reach),
                    x_axis_label="x (mm)", y_axis_label="y (mm)", toolbar_location="above",
                    tools="pan,wheel_zoom,reset,save", title="swept region (drag the green start or red end tip)")
    region.patches("xs", "ys", source=sources["obstacles"], fill_color="#bbbbbb", line_color="#444444",
                   hatch_pattern="/")
    region.multi_polygons("xs", "ys", source=sources["region"], fill_color="#9ecae1", line_color="#3182bd")
    region.multi_polygons("xs", "ys", source=sources["equivalent"], fill_alpha=0.0, line_color="#636363",
                          line_dash="dashed", legend_label="equivalent fully actuated arm")
    region.line("x", "y", source=sources["tip"], color="red", line_width=1.5, legend_label="tip")
    region.line("x", "y", source=sources["back"], color="blue", line_width=1.5, legend_label="back-end")
    region.multi_line("xs", "ys", source=sources["poses"], color="black", line_width=3)
    handles = region.scatter("x", "y", source=sources["handles"], size=13, color="color", line_color="black")
    drag = PointDrawTool(renderers=[handles], add=False, drag=True)
    region.add_tools(drag)
    region.toolbar.active_tap = drag
    region.legend.location = "bottom_center"
    region.legend.label_text_font_size = "9pt"
    n, n_a = scenario.arm.n_links, scenario.arm.n_motors
    # fixed ranges, set with the data: auto-ranging made every redraw lay the page out again (about 40 ms)
    joints = figure(width=380, height=220, x_axis_label="t (s)", y_axis_label="joint angle (rad)",
                    toolbar_location=None, tools="", x_range=Range1d(0, 1), y_range=Range1d(-1, 1))
    torques = figure(width=380, height=220, x_axis_label="t (s)", y_axis_label="motor torque (N m)",
                     toolbar_location=None, tools="", x_range=joints.x_range, y_range=Range1d(-1, 1))
    colors = Category10[10]
    for i in range(n):
        joints.line("t", f"q{i + 1}", source=sources["curves"], color=colors[i], legend_label=f"q{i + 1}")
    for i in range(n_a):
        torques.line("t", f"tau{i + 1}", source=sources["curves"], color=colors[i], legend_label=f"τ{i + 1}")
    for f in (joints, torques):
        f.legend.location = "top_right"
        f.legend.label_text_font_size = "8pt"
    periods = period_span(scenario.arm, k_span)
    atlas = figure(width=380, height=300, x_axis_label="motion time tf (s)", y_axis_label="natural period T (s)",
                   toolbar_location=None, tools="", title=MAP_TITLE,
                   x_range=tuple(tf_span), y_range=tuple(periods))
    mapper = LinearColorMapper(palette=Viridis256, nan_color="white")
    atlas.image("image", x="x", y="y", dw="dw", dh="dh", source=map_sources["image"], color_mapper=mapper)
    atlas.add_layout(ColorBar(color_mapper=mapper, width=8), "right")
    atlas.multi_line("xs", "ys", source=map_sources["valley"], color="white", line_dash="dashed", line_width=2)
    # the marker moves with every change: on the overlay layer, the map under it is not painted again (~8 ms)
    atlas.scatter("x", "y", source=map_sources["marker"], size=12, marker="x", color="red", line_width=3,
                  level="overlay")
    return region, joints, torques, atlas, _robustness_figure(sources["robustness"]), settle_figure(sources["settle"])


def _robustness_figure(source):
    """V against the spring's error for the plan shown (servo drive), the 5 % line marked."""
    from bokeh.models import Range1d, Span
    from bokeh.plotting import figure

    lo, hi = ROBUSTNESS_SPAN
    fig = figure(width=280, height=210, y_axis_type="log", x_range=Range1d(100 * lo, 100 * hi),
                 y_range=Range1d(0.1, 300.0), toolbar_location=None, tools="", x_axis_label="stiffness error of the real arm (%)",
                 y_axis_label="V (%)", title="residual vibration V (servo drive)")
    # on fixed ranges, only the curve changes: on the overlay layer its axes and labels are not painted again
    fig.line("error_pct", "v_pct", source=source, color="#d62728", line_width=2, level="overlay")
    fig.add_layout(Span(location=5.0, dimension="width", line_dash="dotted", line_color="black"))
    return fig


def _robustness_data(plan) -> tuple[dict, list | None]:
    """V (%) of ``plan`` over :data:`ROBUSTNESS_SPAN` (closed form, servo drive) as column data, and its 5 % band."""

    errors = np.linspace(*ROBUSTNESS_SPAN, ROBUSTNESS_POINTS)
    v = residual_curve(plan, errors)
    shown = np.where(v > 1e-3, v, np.nan)  # the log axis has no zero: the nominal spring's V = 0 is left out
    return ({"error_pct": 100 * errors, "v_pct": shown},
            band([{"stiffness_error": e, "residual_pct": x} for e, x in zip(errors, v)]))


class Explorer:
    """The explorer's widgets, sources and callbacks for a scenario; :attr:`layout` is the page.

    Attributes
    ----------
    stiffness, tf, damping_ratio, damping_model, q_start, q_end, via, robust, obstacles
        The input widgets (Panel); setting a value redraws.
    closed_loop, rate, delay, counts
        The closed-loop box and the controller's rate (Hz), delay (samples) and encoder counts per revolution: with
        the box ticked, the settle time against the spring's error is drawn beside the V curve
        (:mod:`flatarm.explorer.settle_view`).
    numbers, message : panel.pane.Markdown
        The numbers shown, and the last refused value's message (empty when none).
    sources, map_sources : dict of bokeh.models.ColumnDataSource
        What the figures draw.

    Parameters
    ----------
    scenario : Scenario
        What the page shows first.
    draw_map : bool
        False: no (tf, T) map yet (a page built ahead of its session, :class:`flatarm.explorer.serving.Pages`; its
        :meth:`attach` draws it).
    """

    def __init__(self, scenario, *, draw_map: bool = True):
        import panel as pn
        from bokeh.models import ColumnDataSource

        self.base = scenario
        k0, tf0 = scenario.arm.stiffness[0], scenario.tf
        self.k_span, self.tf_span = slider_spans(scenario)  # a quarter to 4x k0, a third to 3x tf0
        slider = dict(fixed_start=None, fixed_end=None)
        # sliders over a useful span, each with a box to type any value (the library checks it)
        self.stiffness = pn.widgets.EditableFloatSlider(name="stiffness (N m/rad)", value=k0, start=self.k_span[0],
                                                        end=self.k_span[1], step=k0 / 100, format="0.0000000",
                                                        css_classes=["flatarm-stiffness"], **slider)
        self.tf = pn.widgets.EditableFloatSlider(name="motion time tf (s)", value=tf0, start=self.tf_span[0],
                                                 end=self.tf_span[1], step=tf0 / 100, css_classes=["flatarm-tf"],
                                                 **slider)
        self.damping_ratio = pn.widgets.EditableFloatSlider(name="damping ratio", value=scenario.damping_ratio or 0.0,
                                                            start=0.0, end=0.5, step=0.005,
                                                            css_classes=["flatarm-zeta"], **slider)
        self.damping_model = pn.widgets.Select(name="damping model", options=["exact", "paper"],
                                               value=scenario.damping_model)
        self.q_start = pn.widgets.TextInput(name="start joints (deg)", value=degrees_text(scenario.q_start),
                                            css_classes=["flatarm-start"])
        self.q_end = pn.widgets.TextInput(name="end joints (deg)", value=degrees_text(scenario.q_end),
                                          css_classes=["flatarm-end"])
        self.via = pn.widgets.TextAreaInput(name="tip via points: t (s), x (mm), y (mm) per line", value="",
                                            height=70, css_classes=["flatarm-via"])
        self.robust = pn.widgets.Select(name="robustness to the spring's error", options=list(ROBUST_OPTIONS),
                                        value=next((k for k, v in ROBUST_OPTIONS.items()
                                                    if v == (scenario.robust_order, scenario.robust_band)),
                                                   "plain flat plan"))
        defaults = ControlSettings()
        self.closed_loop = pn.widgets.Checkbox(name="closed loop (settle time against the spring's error)",
                                               value=False, css_classes=["flatarm-closed-loop"])
        self.rate = pn.widgets.FloatInput(name="rate (Hz)", value=defaults.rate_hz, step=100.0,
                                          css_classes=["flatarm-rate"], width=95)
        self.delay = pn.widgets.IntInput(name="delay (samples)", value=defaults.delay_samples, step=1,
                                         css_classes=["flatarm-delay"], width=95)
        self.counts = pn.widgets.IntInput(name="counts per turn", value=defaults.encoder_counts, step=1024,
                                          css_classes=["flatarm-counts"], width=95)
        self.obstacles = pn.widgets.FileInput(accept=".toml,.dxf", css_classes=["flatarm-obstacles"])
        self.obstacle_items = tuple(scenario.obstacles)
        self.numbers = pn.pane.Markdown("", css_classes=[AREA_CLASS], width=330, height=200)  # fixed: no re-layout
        self.message = pn.pane.Markdown("", css_classes=[MESSAGE_CLASS], width=330, height=90,
                                       styles={"color": "#b00020"})
        empty = {"region": {"xs": [], "ys": []}, "equivalent": {"xs": [], "ys": []}, "tip": {"x": [], "y": []},
                 "back": {"x": [], "y": []}, "poses": {"xs": [], "ys": []},
                 "handles": {"x": [], "y": [], "color": []}, "obstacles": {"xs": [], "ys": []},
                 "curves": {"t": [], **{f"q{i + 1}": [] for i in range(scenario.arm.n_links)},
                            **{f"tau{i + 1}": [] for i in range(scenario.arm.n_motors)}},
                 "robustness": {"error_pct": [], "v_pct": []}, "settle": dict(NO_SETTLE)}
        self.sources = {name: ColumnDataSource(data) for name, data in empty.items()}
        self.map_sources = {"image": ColumnDataSource({"image": [], "x": [], "y": [], "dw": [], "dh": []}),
                            "valley": ColumnDataSource({"xs": [], "ys": []}),
                            "marker": ColumnDataSource({"x": [], "y": []})}
        self._map_key = self._map_wanted = None  # the map inputs of the map drawn, and of the one asked for
        self._draws_map = draw_map
        self._syncing = False
        self._sent_ends = None
        figures = _figures(self.sources, scenario, self.map_sources, self.k_span, self.tf_span)
        self._curve_figures, self._atlas = figures[1:3], figures[3]
        self._settle = SettleView(self.sources["settle"], figures[5], self.numbers, self.message)
        for widget in (self.stiffness, self.tf, self.damping_ratio, self.damping_model, self.q_start, self.q_end,
                       self.via, self.robust, self.closed_loop, self.rate, self.delay, self.counts):
            widget.param.watch(self.update, "value")
        self.obstacles.param.watch(self._load_obstacles, "value")
        self.sources["handles"].on_change("data", self._dragged)
        self._draw_obstacles()
        self.update()  # and the map: known, or computed once the page is painted
        if pn.state.curdoc is not None:
            self.attach()
        controls = pn.Column("## flatarm explorer", self.stiffness, self.tf, self.damping_ratio, self.damping_model,
                             self.q_start, self.q_end, self.via, self.robust, self.closed_loop,
                             pn.Row(self.rate, self.delay, self.counts), "obstacles file (TOML or DXF)",
                             self.obstacles, self.numbers, self.message, width=350)
        self.layout = pn.Row(controls, pn.Column(pn.pane.Bokeh(figures[0]),
                                                 pn.Row(pn.pane.Bokeh(figures[4]), pn.pane.Bokeh(figures[5]))),
                             pn.Column(pn.pane.Bokeh(figures[1]), pn.pane.Bokeh(figures[2]),
                                       pn.pane.Bokeh(figures[3])))
        for widget in self.layout.select(pn.widgets.Widget):  # the sliders' inner number boxes too
            widget._debounce = DEBOUNCE_MS

    def control_settings(self) -> ControlSettings | None:
        """The controller's settings the inputs describe, or None with the closed loop off (raises
        :class:`flatarm.control.ControlSettingsError` for a refused value)."""
        if not self.closed_loop.value:
            return None
        return ControlSettings(rate_hz=self.rate.value, delay_samples=self.delay.value,
                               encoder_counts=self.counts.value)

    def scenario(self):
        """The scenario the inputs describe (raises FlatarmError for a refused value)."""
        s = self.base.with_changes(stiffness=float(self.stiffness.value), tf=float(self.tf.value),
                                   damping_ratio=float(self.damping_ratio.value),
                                   damping_model=self.damping_model.value)
        s = s.with_robustness(*ROBUST_OPTIONS[self.robust.value])
        return replace(s, q_start=parse_joints(self.q_start.value, s.arm, "start joints"),
                       q_end=parse_joints(self.q_end.value, s.arm, "end joints"),
                       via=parse_vias(self.via.value, s.tf), obstacles=self.obstacle_items, linear_range=None)

    def update(self, *_):
        """Re-plan, re-simulate and redraw; a refused value shows its message instead."""
        import panel as pn


        try:
            s = self.scenario()
            ev = evaluate(s, samples=240)  # 240 path samples: smooth on screen
            curve, band_5pct = _robustness_data(ev.plan)
            settings = self.control_settings()
        except (FlatarmError, TypeError, ValueError) as exc:  # shown on the page, never a dead page
            self.message.object = f"{exc}"
            return
        with pn.io.hold():  # one message to the browser for all of it
            self._syncing = True
            try:
                ends = (s.q_start, s.q_end)
                region = _region_data(ev, ends_changed=self._sent_ends != ends)  # unchanged: not sent, not drawn
                self._set_curve_ranges(region["curves"])
                for name, data in region.items():  # only the data travel: no image to encode
                    self.sources[name].data = _as_lists(data)
                self._sent_ends = ends
            finally:
                self._syncing = False
            self.sources["robustness"].data = _as_lists(curve)
            self.map_sources["marker"].data = {"x": [s.tf], "y": [s.arm.natural_period]}
            summary = ev.summary()
            self.numbers.object = area_text(summary, band_5pct)
            self.message.object = ""
            # the closed loop's settle curve: computed off the event loop when served, then the numbers name it
            self._settle.request(s, ev.plan, settings, lambda worst: area_text(summary, band_5pct, worst))
            if map_inputs(s) != self._map_wanted:  # the map changes too: drawn now if known, else when computed
                self._request_map(s)

    def _set_curve_ranges(self, curves: dict) -> None:
        """Fit the time curves' fixed ranges to their data (5 % margins)."""
        t = curves["t"]
        self._curve_figures[0].x_range.update(start=float(t[0]), end=float(t[-1]))
        for fig, prefix in zip(self._curve_figures, ("q", "tau")):
            values = np.concatenate([np.asarray(v) for k, v in curves.items() if k.startswith(prefix)])
            lo, hi = float(values.min()), float(values.max())
            pad = 0.05 * max(hi - lo, 1e-9)
            fig.y_range.update(start=lo - pad, end=hi + pad)

    def update_map(self):
        """Compute the (tf, T) map's curve for the current inputs (:data:`flatarm.explorer.atlas.MAP_RATIOS` swept areas) and draw it."""
        try:
            s = self.scenario()
        except FlatarmError:
            return
        request = map_request(s, self.k_span, self.tf_span)
        self._map_wanted = map_inputs(s)
        self._draw_map(self._map_wanted, request[1], map_curve(*request))

    def _request_map(self, s) -> None:
        """Draw the map of the inputs of ``s``: now if its curve is known, else once computed.

        Without a server (a script, a test) it is computed here.  Served, it is computed by the map's worker
        process (:mod:`flatarm.explorer.atlas`), the page's first one once the page is painted (unless the server
        is computing it already), and drawn on the server's event loop when done, if still the one wanted.
        """
        import panel as pn

        if not self._draws_map:
            return
        inputs = map_inputs(s)
        self._map_wanted = inputs
        request = map_request(s, self.k_span, self.tf_span)
        curve = cached_curve(request[0]) if request[0] is not None else None
        doc = pn.state.curdoc
        if curve is not None or doc is None:
            self._draw_map(inputs, request[1], curve if curve is not None else map_curve(*request))
            return
        self._atlas.title.text = MAP_COMPUTING_TITLE

        def start():
            future = submit_curve(*request)
            future.add_done_callback(lambda f: _on_event_loop(doc, lambda: self._map_done(inputs, request[1], f)))

        if self._map_key is None and pending_curve(request[0]) is None:
            pn.state.onload(start)  # the page's first map: its first paint goes first
        else:
            start()

    def attach(self) -> None:
        """Serve this page in the session being built (Panel's current document).

        Draws the map if it is not (a page built ahead, with ``draw_map=False``) and sets what follows the page's
        first paint.
        """
        import panel as pn

        self._draws_map = True
        if self._map_wanted is None:
            try:
                self._request_map(self.scenario())
            except FlatarmError:
                pass  # the numbers show the message already
        doc = pn.state.curdoc
        doc.add_next_tick_callback(lambda: self._settle_styles(doc))

    def _settle_styles(self, doc) -> None:
        """Before the browser pulls the page: have Panel set now what it sets on the numbers' first update.

        Panel builds the numbers' pane with style sheets of no document and gives it the document's own on its first
        update (the same sheets, new objects), which made the browser lay the whole page out again: 40-90 ms of the
        first redraw.  Updated on the next tick after the session is built, the page goes out with them.
        """
        from panel.io.state import set_curdoc

        with set_curdoc(doc):
            self.numbers.param.trigger("object")

    def _map_done(self, inputs, plain, future) -> None:
        """A map's curve is computed (on the event loop): draw it, unless the inputs have moved on."""
        if inputs != self._map_wanted or future.cancelled():
            return
        if future.exception() is not None:
            self._atlas.title.text = f"the (tf, T) map could not be computed: {future.exception()}"
            return
        self._draw_map(inputs, plain, future.result())

    def _draw_map(self, inputs, plain, curve) -> None:
        for name, data in map_data(plain, self.k_span, self.tf_span, curve).items():
            self.map_sources[name].data = data
        self._atlas.title.text = MAP_TITLE
        self._map_key = inputs

    def _dragged(self, attr, old, new):
        """A tip handle was dragged: the inverse kinematics sets that end's joints (passive joints straight)."""

        if self._syncing:
            return
        moved = [i for i in range(min(len(old["x"]), len(new["x"])))
                 if (old["x"][i], old["y"][i]) != (new["x"][i], new["y"][i])]
        if not moved:
            return
        i = moved[0]
        field = self.q_start if i == 0 else self.q_end
        try:
            current = parse_joints(field.value, self.base.arm, "joints")
            elbow = "ccw" if self.base.arm.n_motors < 2 or current[1] >= 0 else "cw"
            q = inverse_kinematics(self.base.arm, (new["x"][i] * 1e-3, new["y"][i] * 1e-3), elbow=elbow)
        except FlatarmError as exc:
            self.message.object = f"{exc}"
            return
        field.value = degrees_text(q)

    def _load_obstacles(self, *_):
        try:
            self.obstacle_items = parse_obstacles(self.obstacles.filename or "obstacles.toml", self.obstacles.value)
        except FlatarmError as exc:
            self.message.object = f"{exc}"
            return
        self._draw_obstacles()
        self.update()

    def _draw_obstacles(self):
        polys = [np.asarray(ob.polygon) * 1e3 for ob in self.obstacle_items]
        self.sources["obstacles"].data = _as_lists({"xs": [p[:, 0] for p in polys], "ys": [p[:, 1] for p in polys]})


def build_app(scenario):
    """The explorer's Panel layout for ``scenario``."""
    return Explorer(scenario).layout
