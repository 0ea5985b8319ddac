"""``flatarm explore``: an interactive page on loopback: change the spring or the motion time, see the region change.

Built on Panel (HoloViz, on Bokeh): a well-kept framework for scientific
apps that serves plain Python callbacks over a websocket, with no
JavaScript of ours, and renders matplotlib figures (so the explorer draws
exactly the figures of :mod:`flatarm.plotting`).  Every change re-plans,
re-simulates and re-measures the scenario with :func:`flatarm.evaluate`; a
value the library refuses shows its one-line message on the page.
"""

from __future__ import annotations

from dataclasses import replace

from .errors import FlatarmError

#: CSS classes the page's parts carry (what a browser test looks for).
AREA_CLASS, MESSAGE_CLASS = "flatarm-area", "flatarm-message"


def _figure(ev):
    """Figure 7 for one evaluation: the swept region, tip and back-end paths, start and end poses."""
    from .kinematics import link_outlines
    from .plotting import plot_swept_region

    arm = ev.plan.arm
    poses = [[p[0] for p in link_outlines(arm, q[None, :])] for q in (ev.plan.q_start, ev.motion.q_end)]
    fig = plot_swept_region(ev.area.region.rings, ev.result.tip, ev.result.back_end, poses,
                            obstacles=ev.scenario.obstacles, area=ev.area.area, title=ev.scenario.name)
    fig.set_size_inches(6.0, 5.0)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.1, top=0.9)  # fixed margins: no tight bounding box to find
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
    import matplotlib

    matplotlib.use("Agg")
    import panel as pn

    from . import plotting
    from .evaluate import evaluate

    k = pn.widgets.FloatInput(name="stiffness (N m/rad)", value=scenario.arm.stiffness[0], step=1e-4,
                              css_classes=["flatarm-stiffness"], format="0.00000")
    tf = pn.widgets.FloatInput(name="motion time tf (s)", value=scenario.tf, step=0.01, css_classes=["flatarm-tf"])
    zeta = pn.widgets.FloatInput(name="damping ratio", value=scenario.damping_ratio or 0.0, step=0.01,
                                 css_classes=["flatarm-zeta"])
    model = pn.widgets.Select(name="damping model", options=["exact", "paper"], value=scenario.damping_model)
    numbers = pn.pane.Markdown("", css_classes=[AREA_CLASS], width=320)
    message = pn.pane.Markdown("", css_classes=[MESSAGE_CLASS], width=320, styles={"color": "#b00020"})
    figure = pn.pane.Matplotlib(None, dpi=80, tight=False)  # a tight bounding box would double the PNG's cost

    def update(*_):
        try:
            s = scenario.with_changes(stiffness=float(k.value), tf=float(tf.value), damping_ratio=float(zeta.value),
                                      damping_model=model.value)
            ev = evaluate(replace(s, linear_range=None), samples=400)
        except (FlatarmError, TypeError, ValueError) as exc:  # shown on the page, never a dead page
            message.object = f"{exc}"
            return
        old = figure.object
        figure.object = _figure(ev)
        if old is not None:
            plotting._plt().close(old)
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
