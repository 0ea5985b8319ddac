"""``flatarm explore``: an interactive page on loopback: change the spring or the motion time, see the region change.

Built on Panel (HoloViz, on Bokeh): a well-kept framework for scientific
apps that serves plain Python callbacks over a websocket, with no
JavaScript of ours.  The figure is a Bokeh plot whose data sources are
updated in place, so a change sends only the new region and paths to the
browser (a matplotlib image had to be encoded as a PNG every time, which
took most of the redraw).  Every change re-plans,
re-simulates and re-measures the scenario with :func:`flatarm.evaluate`; a
value the library refuses shows its one-line message on the page.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .errors import FlatarmError

#: How far the drawn region may stray from the computed one (m): a tenth of a millimetre, below a pixel.
DRAW_TOLERANCE_M = 1e-4
#: CSS classes the page's parts carry (what a browser test looks for).
AREA_CLASS, MESSAGE_CLASS = "flatarm-area", "flatarm-message"


def _region_data(ev) -> dict:
    """The swept region, paths and poses of an evaluation as Bokeh column data (mm)."""
    import shapely

    from .kinematics import link_outlines

    # drawn simplified to 0.1 mm (far below a pixel): fewer vertices to send; the area shown is the exact one
    shape = shapely.simplify(ev.area.region.geometry, DRAW_TOLERANCE_M)
    polys = [g for g in shapely.get_parts(shape) if g.geom_type == "Polygon" and not g.is_empty]
    xs = [[[np.asarray(r.coords)[:, 0] * 1e3 for r in (poly.exterior, *poly.interiors)]] for poly in polys]
    ys = [[[np.asarray(r.coords)[:, 1] * 1e3 for r in (poly.exterior, *poly.interiors)]] for poly in polys]
    arm = ev.plan.arm
    poses = [o[0] * 1e3 for q in (ev.plan.q_start, ev.motion.q_end) for o in link_outlines(arm, q[None, :])]
    return {"region": {"xs": xs, "ys": ys},
            "tip": {"x": ev.result.tip[:, 0] * 1e3, "y": ev.result.tip[:, 1] * 1e3},
            "back": {"x": ev.result.back_end[:, 0] * 1e3, "y": ev.result.back_end[:, 1] * 1e3},
            "poses": {"xs": [p[:, 0] for p in poses], "ys": [p[:, 1] for p in poses]}}


def _bokeh_figure(sources: dict, reach_mm: float, obstacles):
    """A Bokeh figure of the swept region (as Figure 7) drawn from column data sources updated in place."""
    from bokeh.plotting import figure

    fig = figure(width=620, height=520, match_aspect=True, x_range=(-reach_mm, reach_mm),
                 y_range=(-0.75 * reach_mm, reach_mm), x_axis_label="x (mm)", y_axis_label="y (mm)",
                 toolbar_location="above", tools="pan,wheel_zoom,reset,save")
    for ob in obstacles:
        p = np.asarray(ob.polygon) * 1e3
        fig.patch(p[:, 0], p[:, 1], fill_color="#bbbbbb", line_color="#444444", hatch_pattern="/")
    fig.multi_polygons("xs", "ys", source=sources["region"], fill_color="#9ecae1", line_color="#3182bd")
    fig.line("x", "y", source=sources["tip"], color="red", line_width=1.5, legend_label="tip")
    fig.line("x", "y", source=sources["back"], color="blue", line_width=1.5, legend_label="back-end")
    fig.multi_line("xs", "ys", source=sources["poses"], color="black", line_width=3)
    fig.legend.location = "bottom_center"
    return fig


def area_text(summary: dict) -> str:
    """The numbers shown beside the figure (4 significant decimals, as ``flatarm simulate`` prints them)."""
    return (f"**swept area** {summary['swept_area_m2']:.4f} m²  \n"
            f"**equivalent fully actuated arm** {summary['equivalent_area_m2']:.4f} m²  \n"
            f"**reduction** {summary['area_reduction_pct']:.2f} %  \n"
            f"**peak torques** {', '.join(f'{x:.3f}' for x in summary['peak_torque_nm'])} N m  \n"
            f"**max passive swing** {summary['max_abs_passive_rad']:.3f} rad")


def build_app(scenario):
    """The explorer's Panel layout for ``scenario``: inputs, the numbers, a message line and the figure."""
    import panel as pn

    from .evaluate import evaluate

    k0, tf0 = scenario.arm.stiffness[0], scenario.tf
    # sliders over a useful span, each with a box to type any value (the library checks it)
    k = pn.widgets.EditableFloatSlider(name="stiffness (N m/rad)", value=k0, start=k0 / 4, end=k0 * 4, step=k0 / 100,
                                       fixed_start=None, fixed_end=None, css_classes=["flatarm-stiffness"],
                                       format="0.00000")
    tf = pn.widgets.EditableFloatSlider(name="motion time tf (s)", value=tf0, start=tf0 / 3, end=tf0 * 3,
                                        step=tf0 / 100, fixed_start=None, fixed_end=None, css_classes=["flatarm-tf"])
    zeta = pn.widgets.EditableFloatSlider(name="damping ratio", value=scenario.damping_ratio or 0.0, start=0.0,
                                          end=0.5, step=0.005, fixed_start=None, fixed_end=None,
                                          css_classes=["flatarm-zeta"])
    model = pn.widgets.Select(name="damping model", options=["exact", "paper"], value=scenario.damping_model)
    numbers = pn.pane.Markdown("", css_classes=[AREA_CLASS], width=320)
    message = pn.pane.Markdown("", css_classes=[MESSAGE_CLASS], width=320, styles={"color": "#b00020"})
    from bokeh.models import ColumnDataSource

    sources = {name: ColumnDataSource(data) for name, data in
               {"region": {"xs": [], "ys": []}, "tip": {"x": [], "y": []}, "back": {"x": [], "y": []},
                "poses": {"xs": [], "ys": []}}.items()}
    figure = pn.pane.Bokeh(_bokeh_figure(sources, 1.1e3 * sum(scenario.arm.lengths), scenario.obstacles))

    def update(*_):
        try:
            s = scenario.with_changes(stiffness=float(k.value), tf=float(tf.value), damping_ratio=float(zeta.value),
                                      damping_model=model.value)
            ev = evaluate(replace(s, linear_range=None), samples=240)  # 240 path samples: smooth on screen
        except (FlatarmError, TypeError, ValueError) as exc:  # shown on the page, never a dead page
            message.object = f"{exc}"
            return
        with pn.io.hold():  # one message to the browser for all of it
            for name, data in _region_data(ev).items():  # only the data travel: no image to encode
                sources[name].data = data
            numbers.object = area_text(ev.summary())
            message.object = ""

    for widget in (k, tf, zeta, model):
        widget.param.watch(update, "value")
    update()
    return pn.Row(pn.Column("## flatarm explorer", k, tf, zeta, model, numbers, message, width=340), figure)


def serve(scenario, *, port: int = 5006, open_browser: bool = True) -> None:
    """Serve the explorer on ``127.0.0.1:port`` until interrupted."""
    import panel as pn

    if not 1024 <= port <= 65535:
        raise FlatarmError(f"--port = {port} must be in [1024, 65535]")
    origins = [f"127.0.0.1:{port}", f"localhost:{port}"]
    pn.serve(lambda: build_app(scenario), port=port, address="127.0.0.1", show=open_browser,
             websocket_origin=origins, title="flatarm explorer", threaded=False, print=False)
