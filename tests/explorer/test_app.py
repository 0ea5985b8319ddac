"""The explorer in a real headless Chromium: load the page, change the stiffness, read the area, look at it."""

import json
import os
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import flatarm
from flatarm.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def text_of(page, css: str) -> str:
    """Text of the element ``css`` (Playwright's locators reach into Bokeh's shadow roots)."""
    locator = page.locator(css)
    return locator.evaluate("e => (e.shadowRoot || e).textContent") if locator.count() else ""


def wait_for(read, done, timeout: float = 60.0):
    """Poll ``read()`` until ``done(value)``; the value, or a failure after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = read()
        if done(value):
            return value
        time.sleep(0.1)
    pytest.fail(f"the page did not show what was expected in {timeout:g} s (last: {read()!r})")


def test_bad_value_shows_a_message_not_a_dead_page(explorer_app):
    e = explorer_app
    e.stiffness.value = -1.0
    assert "stiffness" in e.message.object and "must" in e.message.object
    e.stiffness.value = 2.0e-3
    assert e.message.object == ""
    e.q_end.value = "180, 45"
    assert e.message.object == "end joints = '180, 45' must be 3 finite angles in degrees"
    e.q_end.value = "180, 45, 0"
    e.via.value = "0.9, 100, 200"
    assert e.message.object == "via point 1: t = 0.9 s must be inside the motion, in (0, tf = 0.6) s"
    e.via.value = "0.3 x 1"
    assert "must be three numbers" in e.message.object
    e.via.value = ""
    e.obstacles.filename, e.obstacles.value = "cell.toml", b"[[obstacles]]\npolygon = 1\n"
    assert "cell.toml [obstacles #1]: unknown key 'polygon'" in e.message.object
    assert e.message.object.count("\n") == 0  # one line


@pytest.fixture
def explorer_app():
    from flatarm import load_preset
    from flatarm.explorer import Explorer

    return Explorer(load_preset("paper"))


def shown_area(e) -> float:
    return float(e.numbers.object.split("**swept area**")[1].split("m²")[0])


def test_dragging_the_end_tip_replans_to_the_inverse_kinematics():
    from flatarm import load_preset
    from flatarm.explorer import Explorer
    from flatarm.model.kinematics import tip_and_back_end

    e = Explorer(load_preset("paper"), draw_map=False)  # a new end pose: the map of it (28 areas) is not looked at
    old = dict(e.sources["handles"].data)
    new = {k: list(v) for k, v in old.items()}
    new["x"][1], new["y"][1] = 100.0, 200.0  # the red handle: the end tip (mm)
    e._dragged("data", old, new)
    assert e.message.object == ""
    q_end = e.scenario().q_end
    assert tip_and_back_end(e.base.arm, np.array([q_end]))[0][0] * 1e3 == pytest.approx([100, 200], abs=0.02)
    assert e.sources["handles"].data["x"][1] == pytest.approx(100, abs=0.02)  # redrawn where it was dropped
    new["x"][1], new["y"][1] = 900.0, 0.0
    e._dragged("data", old, new)
    assert "tip" in e.message.object and "reach" in e.message.object


def test_via_point_robust_order_and_obstacles_change_what_is_shown(explorer_app):
    from dataclasses import replace

    from flatarm.analysis.evaluate import evaluate
    from flatarm.geometry.obstacles import Obstacle

    e = explorer_app
    plain = shown_area(e)
    e.via.value = "0.3, 0, 250"
    assert e.message.object == "" and shown_area(e) != plain
    s = e.scenario()
    assert len(s.via) == 1 and s.via[0].tip == pytest.approx((0.0, 0.25))
    assert shown_area(e) == round(evaluate(s).summary()["swept_area_m2"], 4)
    e.via.value = ""
    e.robust.value = "robust, order 1"
    assert e.scenario().robust_order == 1 and shown_area(e) == round(
        evaluate(replace(e.scenario())).summary()["swept_area_m2"], 4)
    e.robust.value = "band-robust, -30 % to +30 %"
    assert e.scenario().robust_band.high == 0.3 and shown_area(e) == round(
        evaluate(e.scenario()).summary()["swept_area_m2"], 4)
    e.robust.value = "plain flat plan"
    e.obstacles.filename = "post.toml"
    e.obstacles.value = b"[[obstacles]]\npolygon_m = [[0.0, 0.25], [0.02, 0.25], [0.02, 0.27], [0.0, 0.27]]\n"
    assert e.scenario().obstacles == (Obstacle(((0.0, 0.25), (0.02, 0.25), (0.02, 0.27), (0.0, 0.27)),
                                               "obstacle 1"),)
    assert "**obstacles** collision" in e.numbers.object
    assert len(e.sources["obstacles"].data["xs"]) == 1


def test_map_marker_sits_at_the_design_and_the_curve_is_the_map(explorer_app):
    from flatarm.analysis.valley import area_over_time_ratio

    e = explorer_app
    s = e.scenario()
    assert e.map_sources["marker"].data == {"x": [s.tf], "y": [s.arm.natural_period]}
    e.tf.value = 0.5
    assert e.map_sources["marker"].data["x"] == [0.5]
    # the map is one curve of tf / T: scaling tf and T together (same damping ratio) keeps the area
    doubled = s.with_changes(tf=2 * s.tf, natural_period=2 * s.arm.natural_period)
    r = s.tf / s.arm.natural_period
    assert area_over_time_ratio(doubled, [r])[0] == pytest.approx(area_over_time_ratio(s, [r])[0], rel=2e-4)
    image = e.map_sources["image"].data["image"][0]
    assert image.shape == (120, 120) and np.isfinite(image).mean() > 0.95
    assert len(e.map_sources["valley"].data["xs"]) >= 1


def test_bad_port_is_refused(capsys):
    assert main(["explore", "--port", "80", "--no-browser"]) == 2
    assert "--port = 80 must be in [1024, 65535]" in capsys.readouterr().err


def integrated_band(scenario, plan, errors, tol_pct: float = 5.0) -> list[float] | None:
    """:func:`flatarm.analysis.sensitivity.band` of the integrated V of ``plan`` over the grid ``errors``, integrating
    only the errors it reads: from the nominal spring out to the first one past ``tol_pct`` on each side.

    ``band`` walks out from the nominal error and stops at the first V above the tolerance (or at the grid's end),
    so the errors beyond cannot change its result: the same band as of the whole grid, at some 2/3 of the
    integrations for the order-1 plan (42 of 61 errors).
    """
    from flatarm.analysis.sensitivity import band, sensitivity

    rows = {}

    def v(i: int) -> float:
        if i not in rows:
            rows[i] = sensitivity(scenario, {"p": plan}, [errors[i]], drive="servo")["p"][0]
        return rows[i]["residual_pct"]

    nominal = int(np.argmin(np.abs(errors)))
    if v(nominal) <= tol_pct:
        for step in (-1, 1):
            i = nominal + step
            while 0 <= i < len(errors) and v(i) <= tol_pct:
                i += step
    return band([rows[i] for i in sorted(rows)], tol_pct)


def test_the_robustness_curve_is_the_integrated_v_and_follows_the_plan(explorer_app):
    from flatarm.analysis.sensitivity import sensitivity

    e = explorer_app
    picks = [0, 15, 45, 60]  # -30 %, -15 %, +15 %, +30 %
    shown, plans, errors = {}, {}, {}
    for choice in ("plain flat plan", "robust, order 1"):
        e.robust.value = choice
        data = e.sources["robustness"].data
        shown[choice], errors[choice] = np.asarray(data["v_pct"])[picks], np.asarray(data["error_pct"])[picks] / 100
        plans[choice] = flatarm.plan(e.scenario())
    assert np.array_equal(*errors.values())
    # both plans in one study: the V of each is against the rigid motion on the same perturbed arm, which depends on
    # the arm and the move, not on the plan (one integration of it per error serves both)
    rows = sensitivity(e.scenario(), plans, errors["plain flat plan"], drive="servo")
    for choice, curve in shown.items():
        assert curve == pytest.approx([r["residual_pct"] for r in rows[choice]], rel=1e-6)
    # the band shown is the band of the integrated arm's V (order 1: about -20 % to +19 %)
    low, high = (float(x.split("%")[0]) for x in e.numbers.object.split("**5 % band** ")[1].split(" to "))
    integrated = integrated_band(e.scenario(), plans["robust, order 1"], np.linspace(-0.3, 0.3, 61))
    assert (low, high) == pytest.approx((100 * integrated[0], 100 * integrated[1]), abs=0.05)


#: The map's period axis and the model's natural period are one computation (eq. (24) by the model's conversion):
#: they agree to rounding; the locked-motor period the axis once used is 3.5 % off.
PERIOD_RTOL = 1e-12


def test_map_period_axis_is_the_models_natural_period_at_the_sliders_stiffness(explorer_app):
    from flatarm.explorer.app import period_span

    e = explorer_app
    image = e.map_sources["image"].data
    shortest, longest = image["y"][0], image["y"][0] + image["dh"][0]
    at = lambda k: e.base.with_changes(stiffness=k).arm.natural_period
    assert (shortest, longest) == pytest.approx((at(e.stiffness.end), at(e.stiffness.start)), rel=PERIOD_RTOL)
    for k in (e.stiffness.start, e.stiffness.value, 1.7e-3, e.stiffness.end):  # anywhere on the slider
        assert period_span(e.base.arm, [k, k])[0] == pytest.approx(at(k), rel=PERIOD_RTOL)
    e.stiffness.value = 1.7e-3
    assert e.map_sources["marker"].data["y"][0] == pytest.approx(at(1.7e-3), rel=PERIOD_RTOL)


#: The valley's ratio: the vertex of a parabola through three samples of a parabola is its own, to rounding.
VALLEY_RTOL = 1e-12


def test_the_maps_valley_is_the_librarys_refined_minimum_of_the_curve(paper):
    """Issue 20: the map found its minima itself, at grid ratios; they are analysis.valley.local_minima's now,
    refined between the ratios (a curve with its minimum between two of them shows it there)."""
    from flatarm.analysis.valley import local_minima
    from flatarm.explorer.atlas import MAP_RATIOS, map_data, period_span, slider_spans

    k_span, tf_span = slider_spans(paper)
    periods = period_span(paper.arm, k_span)
    ratios = np.geomspace(tf_span[0] / periods[1], tf_span[1] / periods[0], MAP_RATIOS)
    best = np.sqrt(ratios[10] * ratios[11])  # halfway (in log r) between two ratios of the curve
    areas = 0.1 + np.log(ratios / best) ** 2
    lines = map_data(paper, k_span, tf_span, (ratios, areas))["valley"]
    assert len(lines["xs"]) == 1
    (x0, x1), (y0, y1) = lines["xs"][0], lines["ys"][0]
    assert x0 / y0 == pytest.approx(best, rel=VALLEY_RTOL) and x1 / y1 == pytest.approx(best, rel=VALLEY_RTOL)
    assert np.exp(local_minima(np.log(ratios), areas)[0]) == pytest.approx([best], rel=VALLEY_RTOL)


#: The curve is the motion's torque at the sampled times, the same computation: equal to rounding (N m).
TORQUE_ATOL = 1e-12


@pytest.fixture
def vertical(vertical_paper):
    """The paper's move in a vertical plane on Table 1's balanced links (tests/conftest.py)."""
    return vertical_paper


def test_torque_curves_are_what_the_motors_apply_gravity_included(vertical):
    from flatarm.dynamics.gravity import compensated_torque
    from flatarm.explorer import Explorer

    e = Explorer(vertical, draw_map=False)  # the (tf, T) map of this arm (28 swept areas) is not what is looked at
    assert e.message.object == ""
    curves = e.sources["curves"].data
    t = np.asarray(curves["t"])
    s = e.scenario()
    expected = compensated_torque(flatarm.plan(s), s.arm.links, s.gravity_m_s2)(t)
    shown = np.column_stack([curves["tau1"], curves["tau2"]])
    assert np.abs(shown - expected).max() <= TORQUE_ATOL
    # gravity's share is what the plan's torques lack: the first motor holds the arm up, even at rest after tf
    assert np.abs(shown[:, 0] - flatarm.plan(s).torque(np.clip(t, 0, s.tf))[:, 0] * (t <= s.tf)).max() > 0.01
    e.stiffness.value = 3.0e-3  # redrawn with the new spring
    s = e.scenario()
    t = np.asarray(e.sources["curves"].data["t"])
    assert np.asarray(e.sources["curves"].data["tau1"]) == pytest.approx(
        compensated_torque(flatarm.plan(s), s.arm.links, s.gravity_m_s2)(t)[:, 0], abs=TORQUE_ATOL)


def test_torque_curves_of_the_horizontal_arm_are_the_plans(explorer_app):
    e = explorer_app
    curves = e.sources["curves"].data
    t, plan = np.asarray(curves["t"]), flatarm.plan(e.scenario())
    shown = np.column_stack([curves["tau1"], curves["tau2"]])
    assert t[-1] == pytest.approx(plan.tf) and np.abs(shown - plan.torque(t)).max() <= TORQUE_ATOL


# --- issue 23: the map off the event loop, cached by content; a redraw in one frame; the first page built ahead ---

#: A change's data go inside the message's JSON (Bokeh gives each numpy array a websocket frame of its own, and each
#: frame is a write that wakes the browser): no binary buffer at all, the map's image aside (not sent on a redraw).
REDRAW_BUFFERS = 0


def served_explorer(scenario):
    """An Explorer built as in a served session (Panel's current document set), its page added to the document."""
    from bokeh.document import Document
    from panel.io.state import set_curdoc

    from flatarm.explorer import Explorer

    doc = Document()
    with set_curdoc(doc):
        e = Explorer(scenario)
        doc.add_root(e.layout.get_root(doc))
    return e, doc


def run_event_loop(doc):
    """Run what waits for the server's event loop (its next-tick callbacks), as the loop would."""
    from panel.io.state import set_curdoc

    for callback in list(doc.session_callbacks):
        with set_curdoc(doc):
            callback.callback()


@pytest.fixture
def fresh_map_cache(monkeypatch):
    """The map's cache and worker of a server just started; the worker ends with the test."""
    from collections import OrderedDict

    try:
        from flatarm.explorer import atlas
    except ImportError:  # before issue 23 there was neither: the tests' own assertions say what was wrong
        yield None
        return
    monkeypatch.setattr(atlas, "_cache", OrderedDict())
    monkeypatch.setattr(atlas, "_pending", {})
    monkeypatch.setattr(atlas, "_worker", None)
    yield atlas
    if atlas._worker is not None:
        atlas._worker.close()


def test_a_served_page_goes_out_without_the_map_and_draws_the_librarys_curve_from_the_worker(fresh_map_cache,
                                                                                          monkeypatch):
    from panel.io.state import state

    import flatarm.analysis.valley as valley
    from flatarm import load_preset

    library = valley.area_over_time_ratio
    on_server = []  # the map computed on the server's own thread: what held the first paint back
    monkeypatch.setattr(valley, "area_over_time_ratio", lambda *a, **k: on_server.append(a) or library(*a, **k))
    e, doc = served_explorer(load_preset("paper"))
    assert e.map_sources["image"].data["image"] == []  # the page is served without it
    run_event_loop(doc)  # the session's next ticks: nothing of the map
    state._on_load(doc)  # the browser has painted the page: the worker starts
    from flatarm.explorer.atlas import map_data, map_request

    # the reference, computed here (not through the spy) while the worker starts and computes its own
    _, plain, ratios = map_request(e.scenario(), e.k_span, e.tf_span)
    expected = map_data(plain, e.k_span, e.tf_span, (ratios, library(plain, ratios)))["image"]["image"][0]
    deadline = time.monotonic() + 120
    while e._map_key is None and time.monotonic() < deadline:
        time.sleep(0.1)
        run_event_loop(doc)  # the worker's answer waits for the event loop
    assert on_server == [] and e._map_key is not None
    # the same computation in another process: equal to the last bit
    assert np.array_equal(e.map_sources["image"].data["image"][0], expected, equal_nan=True)


def test_a_second_page_draws_the_cached_map_at_once(fresh_map_cache, monkeypatch):
    import flatarm.analysis.valley as valley
    from flatarm import load_preset
    from flatarm.explorer import Explorer

    s = load_preset("paper")
    first = Explorer(s)  # no server: computed here, and cached by content
    calls = []
    library = valley.area_over_time_ratio
    monkeypatch.setattr(valley, "area_over_time_ratio", lambda *a, **k: calls.append(a) or library(*a, **k))
    second, _ = served_explorer(s)
    assert calls == [] and second._map_key is not None  # drawn with the page, nothing computed again
    assert np.array_equal(second.map_sources["image"].data["image"][0], first.map_sources["image"].data["image"][0],
                          equal_nan=True)
    # a scenario differing in what the curve depends on is its own entry
    from flatarm.explorer.atlas import map_curve, map_request

    key, plain, ratios = map_request(s.with_changes(damping_ratio=0.1), second.k_span, second.tf_span)
    assert fresh_map_cache.cached_curve(key) is None
    assert map_curve(key, plain, ratios)[1] == pytest.approx(library(plain, ratios), rel=0, abs=0, nan_ok=True)


def test_a_redraw_travels_as_json_with_the_exact_values(fresh_map_cache):
    from bokeh.document.events import DocumentPatchedEvent
    from bokeh.protocol import Protocol
    from panel.io.state import set_curdoc, state

    from flatarm import load_preset
    from flatarm.analysis.evaluate import evaluate
    from flatarm.explorer.app import _region_data

    e, doc = served_explorer(load_preset("paper"))
    state._on_load(doc)
    with set_curdoc(doc):
        e.stiffness.value = 1.5e-3
    events = [ev for ev in doc.callbacks._held_events if isinstance(ev, DocumentPatchedEvent)]
    assert len(events) >= 8  # region, paths, poses, curves, V curve, marker, ranges, numbers
    assert len(Protocol().create("PATCH-DOC", events).buffers) == REDRAW_BUFFERS
    ev = evaluate(e.scenario(), samples=240)
    arrays = _region_data(ev)
    for name in ("region", "tip", "back", "poses", "curves"):
        shown = e.sources[name].data
        for column, values in arrays[name].items():
            flat = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in np.ravel(np.asarray(values,
                                                                                                     dtype=object))])
            got = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in np.ravel(np.asarray(shown[column],
                                                                                                    dtype=object))])
            assert np.array_equal(got, flat), (name, column)  # lists of Python floats: exact


def test_map_worker_computes_the_librarys_curve_below_the_servers_priority_and_ends_with_its_input():
    import os

    from flatarm import load_preset
    from flatarm.analysis.valley import area_over_time_ratio
    from flatarm.explorer.map_worker import WORKER_NICENESS, MapWorker

    s = load_preset("paper")
    ratios = np.geomspace(0.3, 3.0, 4)
    worker = MapWorker()
    try:
        job = worker.submit(s, ratios)
        expected = area_over_time_ratio(s, ratios)  # here, while the worker starts
        answered, areas = job.result(timeout=120)
        assert np.array_equal(answered, ratios) and np.array_equal(areas, expected)
        niceness = os.getpriority(os.PRIO_PROCESS, worker.process.pid) - os.getpriority(os.PRIO_PROCESS, 0)
        assert niceness == min(WORKER_NICENESS, 19 - os.getpriority(os.PRIO_PROCESS, 0))
        failed = worker.submit("not a scenario", ratios)  # a failing job is the server's to show
        with pytest.raises(RuntimeError, match="TypeError: replace"):
            failed.result(timeout=60)
        assert worker.alive
    finally:
        worker.close()
    assert worker.process.wait(timeout=30) == 0  # its input closed: it ends, as with the server


def test_the_first_page_is_built_before_the_server_listens():
    import gc

    from bokeh.document import Document
    from panel.io.state import set_curdoc

    from flatarm import load_preset
    from flatarm.analysis.evaluate import evaluate
    from flatarm.explorer.serving import Pages

    s = load_preset("paper")
    try:
        pages = Pages(s)
        assert gc.get_freeze_count() > 100_000  # the imports set aside from the cyclic collector
    finally:
        gc.unfreeze()
    ahead = pages._ahead
    with set_curdoc(Document()):
        first, second = pages(), pages()
    assert first is ahead.layout and second is not first  # the first session takes it, the next ones build anew
    assert shown_area(ahead) == round(evaluate(s).summary()["swept_area_m2"], 4)


#: A killed server's map worker is gone within this (s): it looks for its server every 0.5 s once its imports are
#: done (a first small job's answer shows they are: at a low priority on a loaded machine they took over 10 s).
WORKER_END_S = 10.0


def test_the_map_worker_ends_when_its_server_is_killed():
    """Without the watch it went on with its job (here 1000 areas, a minute and more at a low priority) before it saw
    its input close."""
    import psutil

    server_code = ("import time, numpy as np; from flatarm import load_preset; "
                   "from flatarm.explorer.map_worker import MapWorker; w = MapWorker(); "
                   "w.submit(load_preset('paper'), np.geomspace(0.2, 5.0, 2)).result(); "  # its imports are done
                   "w.submit(load_preset('paper'), np.geomspace(0.2, 5.0, 1000)); print(w.process.pid, flush=True); "
                   "time.sleep(120)")
    server = subprocess.Popen([sys.executable, "-c", server_code], stdout=subprocess.PIPE)
    try:
        worker = psutil.Process(int(server.stdout.readline()))
        time.sleep(1.0)  # the long job has started
    finally:
        server.kill()  # as kill -9: no clean-up of any kind
        server.wait(timeout=20)
    deadline = time.monotonic() + WORKER_END_S
    while time.monotonic() < deadline:
        try:
            if worker.status() == psutil.STATUS_ZOMBIE:
                break
        except psutil.NoSuchProcess:
            break
        time.sleep(0.1)
    else:
        worker.kill()
        pytest.fail(f"the map worker outlived its killed server by {WORKER_END_S:g} s")


# --- issue 21: the closed loop's settle time against the spring's error, beside the V curve ---

def _library_settle(scenario, plan, **settings):
    from flatarm.analysis.settle_study import SettleMethod, settle_comparison
    from flatarm.control import ControlSettings

    methods = (SettleMethod("plain", "torque"), SettleMethod("closed-loop", "torque"))
    return settle_comparison(scenario, np.linspace(-0.3, 0.3, 7), methods=methods, costs=False, plan=plan,
                             control=ControlSettings(**settings)).curves


def _shown(values):
    return np.asarray(values, dtype=float)


def test_the_closed_loop_box_draws_the_librarys_settle_times_and_names_the_worst(explorer_app):
    from param.parameterized import discard_events

    import flatarm

    e = explorer_app
    assert e.sources["settle"].data["closed_s"] == []  # off by default: nothing computed
    e.closed_loop.value = True
    s = e.scenario()
    open_, closed = _library_settle(s, flatarm.plan(s))
    nominal = 3  # the nominal spring settles at tf: left off the log axis
    for column, curve in (("open_s", open_), ("closed_s", closed)):
        shown = _shown(e.sources["settle"].data[column])
        assert np.isnan(shown[nominal]) and curve.settle_s[nominal] == 0.0
        np.testing.assert_array_equal(np.delete(shown, nominal), np.delete(curve.settle_s, nominal))
    assert closed.worst_s < 1.0 < 20.0 < open_.worst_s  # the loop settles in a fraction of a second, not 26 s
    assert (f"**settle time**, worst over ±30 %: closed loop {closed.worst_s:.3g} s, open loop {open_.worst_s:.3g} s"
            in e.numbers.object)
    # one redraw with the three: each of them redrew (and computed the settle curve) before, the last with all three
    with discard_events(e.rate), discard_events(e.delay):
        e.rate.value, e.delay.value = 500.0, 2
    e.counts.value = 4096
    slower = _library_settle(s, flatarm.plan(s), rate_hz=500.0, delay_samples=2, encoder_counts=4096)[1]
    # not settled within the span followed (inf): drawn at the span
    np.testing.assert_array_equal(np.delete(_shown(e.sources["settle"].data["closed_s"]), nominal),
                                  np.delete(np.minimum(slower.settle_s, slower.span_s), nominal))
    assert slower.worst_s > closed.worst_s  # coarser, slower and later: the settings reach the controller
    e.closed_loop.value = False
    assert e.sources["settle"].data["closed_s"] == [] and "settle time" not in e.numbers.object


@pytest.mark.parametrize(("widget", "value", "message"), [
    # the paper arm's highest natural frequency (motors free) is 1.41941 Hz
    ("rate", 1.0, "control.rate_hz = 1 must be in [2.83882, 100000] Hz: at least twice the highest natural"),
    ("delay", -1, "control.delay_samples = -1 must be an integer in [0, 100] (samples)"),
    ("counts", 0, "control.encoder_counts = 0 must be an integer in [1, 2147483648]"),
])
def test_bad_controller_settings_show_one_line_with_the_range(explorer_app, widget, value, message):
    e = explorer_app
    getattr(e, widget).value = value  # typed first: ticked first, the box computed a settle curve of the defaults
    assert e.message.object == ""  # the loop is off: no controller to refuse it yet
    e.closed_loop.value = True
    assert message in e.message.object and "\n" not in e.message.object


def test_a_served_page_computes_the_settle_curve_off_the_event_loop_and_draws_only_the_latest():
    from panel.io.state import set_curdoc

    import flatarm
    from flatarm import load_preset
    from flatarm.explorer.settle_view import COMPUTING_TITLE, DRAWN_TITLE

    e, doc = served_explorer(load_preset("paper"))
    with set_curdoc(doc):
        e.closed_loop.value = True
        assert e.sources["settle"].data["closed_s"] == [] and e._settle.figure.title.text == COMPUTING_TITLE
        e.stiffness.value = 2.0e-3  # overtakes the first request
    deadline = time.monotonic() + 120
    while e._settle.figure.title.text != DRAWN_TITLE and time.monotonic() < deadline:
        time.sleep(0.1)
        run_event_loop(doc)  # the thread's answer waits for the event loop
    s = e.scenario()
    closed = _library_settle(s, flatarm.plan(s))[1]
    np.testing.assert_array_equal(np.delete(_shown(e.sources["settle"].data["closed_s"]), 3),
                                  np.delete(closed.settle_s, 3))  # the latest inputs' curve, not the first's


# --- in a real browser (last: see the fixture `browser`) ---

def need_chromium() -> None:
    """Skip without Debian's chromium, or fail where the README's test command must have installed it."""
    if CHROMIUM is None:
        if os.environ.get("CI") or os.environ.get("FLATARM_REQUIRE_BROWSER"):
            pytest.fail("the README's test command (tools/test) installs Debian's chromium; it is missing")
        pytest.skip("Debian's chromium is not installed")


class Served:
    """``flatarm explore`` started on a free port: its address once it listens (:meth:`url`)."""

    def __init__(self, folder):
        self.port, self.log = free_port(), folder / "stderr.txt"
        with open(self.log, "wb") as stderr:  # a file: a pipe nobody reads could fill up and block the server
            self.proc = subprocess.Popen([sys.executable, "-m", "flatarm.cli", "explore", "--no-browser", "--port",
                                          str(self.port)], stdout=subprocess.DEVNULL, stderr=stderr)
        self.listening = False

    def url(self) -> str:
        """The page's address, once the server accepts a connection: it listens once its first page is built (a GET
        of the page, as this waited before, took that page for a session no browser opened)."""
        deadline = time.monotonic() + 120  # a loaded 2-core machine: imports, the first page built before it listens
        while not self.listening:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=2).close()
                self.listening = True
            except OSError:
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    self.proc.kill()
                    pytest.fail(f"the explorer did not start: {self.log.read_text()[-500:]}")
                time.sleep(0.1)
        return f"http://127.0.0.1:{self.port}/"


@pytest.fixture(scope="module")
def explorer(tmp_path_factory):
    """The explorer served for the browser tests of this module (each opens a page of its own, a session of its own);
    started as the module starts (`start_the_explorer_first`), it builds its first page while the tests above run."""
    need_chromium()
    served = Served(tmp_path_factory.mktemp("explorer"))
    yield served
    served.proc.terminate()
    served.proc.wait(timeout=20)


@pytest.fixture(scope="module", autouse=True)
def start_the_explorer_first(request):
    """Start the served explorer with the module when a test of it chosen to run needs it: its start (imports, the map
    worker, the first page: seconds) then runs beside the in-process tests instead of before the browser tests."""
    wanted = any("explorer" in item.fixturenames for item in request.session.items if item.module is request.module)
    if wanted and CHROMIUM is not None:  # without it, the browser tests alone skip (or fail: FLATARM_REQUIRE_BROWSER)
        request.getfixturevalue("explorer")


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium (Playwright), for the browser tests of this module, each in a page of its own.

    They come last in the module: Playwright's sync API marks its event loop as the running one in this thread
    while it is open, which the in-process Panel tests must not see.
    """
    from playwright.sync_api import sync_playwright

    need_chromium()
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            yield chromium
        finally:
            chromium.close()


def test_stiffness_change_redraws_the_area_of_flatarm_simulate(explorer, browser, tmp_path, capsys):
    """The first page the browser opens: the one the server built before it listened."""
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    try:
        page.goto(explorer.url())
        before = wait_for(lambda: text_of(page, ".flatarm-area"), lambda text: "swept area" in text)
        box = page.locator(".flatarm-stiffness input")
        box.fill("0.0015")
        box.press("Enter")
        wait_for(lambda: text_of(page, ".flatarm-area"), lambda text: text != before)
        after = text_of(page, ".flatarm-area")
        shot = tmp_path / "explorer.png"
        page.screenshot(path=str(shot))
        # the slider itself: one arrow-key step of its handle (k0 / 100) from the typed value
        page.locator(".flatarm-stiffness .noUi-handle").press("ArrowRight")
        wait_for(lambda: text_of(page, ".flatarm-area"), lambda text: text != after)
        slid = text_of(page, ".flatarm-area")
        k_slid = float(page.locator(".flatarm-stiffness input").input_value())
    finally:
        page.close()
    shown = float(after.split("swept area")[1].split("m²")[0])
    assert main(["simulate", "--k3", "1.5e-3", "--json", "--samples", "400"]) == 0
    expected = json.loads(capsys.readouterr().out)["swept_area_m2"]
    assert shown == pytest.approx(round(expected, 4), abs=5e-5)  # to the displayed precision
    # one step of k0 / 100 on the slider's grid (start k0 / 4): the box shows the value to 1e-10 N m/rad
    assert 1.5e-3 < k_slid <= 1.5e-3 + 2 * 2.6e-3 / 100
    assert main(["simulate", "--k3", repr(k_slid), "--json", "--samples", "400"]) == 0
    expected_slid = json.loads(capsys.readouterr().out)["swept_area_m2"]
    assert float(slid.split("swept area")[1].split("m²")[0]) == pytest.approx(round(expected_slid, 4), abs=5e-5)
    from PIL import Image

    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.std() > 10  # not blank: text, axes and the region are drawn


#: What the page's websocket receives, kept by a wrapper installed before the page's scripts run.
RECORD_WEBSOCKET = """
window._received = [];
const Original = window.WebSocket;
window.WebSocket = function (...args) {
  const ws = new Original(...args);
  ws.addEventListener('message', m => { if (typeof m.data === 'string') window._received.push(m.data); });
  return ws;
};
window.WebSocket.prototype = Original.prototype;
Object.assign(window.WebSocket, Original);
"""


def test_the_first_change_does_not_lay_the_page_out_again(explorer, browser):
    """Panel gave the numbers' pane new style sheets on its first update, and the browser laid out the whole page
    again inside the first redraw (40-90 ms); they now go out with the page (here a page the server builds when
    asked: the test above took the one built ahead)."""
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    try:
        page.add_init_script(RECORD_WEBSOCKET)
        page.goto(explorer.url())
        before = wait_for(lambda: text_of(page, ".flatarm-area"), lambda text: "swept area" in text)
        page.evaluate("() => { window._received = []; }")
        box = page.locator(".flatarm-stiffness input")
        box.fill("0.002")
        box.press("Enter")
        wait_for(lambda: text_of(page, ".flatarm-area"), lambda text: text != before)
        time.sleep(0.5)
        received = page.evaluate("() => window._received")
    finally:
        page.close()
    changes = [event for frame in received if frame.startswith('{"events"') for event in json.loads(frame)["events"]]
    assert any(event.get("attr") == "text" for event in changes)  # the numbers were redrawn
    assert [event for event in changes if event.get("attr") == "stylesheets"] == []
