"""The explorer's (tf, T) map: one curve of the time ratio, computed off the server's event loop, cached by content.

The map is :func:`flatarm.analysis.valley.area_over_time_ratio` at :data:`MAP_RATIOS`
ratios: 28 converged areas, one to two seconds, more on a loaded machine.
Computed on the server's event loop it held back everything queued behind
it, the page's first paint included (the browser's scripts are served by
the same loop).  So it runs on one worker: a page is painted without
it and the map follows; a curve already computed (by another session, or at
server start by :func:`prefetch`) is drawn at once, as the same numbers:
the cache is keyed by everything the curve depends on.

The worker is a process of its own (:mod:`flatarm.explorer.map_worker`), at a
lower priority: a thread of the server would hold Python's global lock for
most of the map's two seconds and halve the speed of the page it is drawn
for, and at equal priority it would take a core from the browser and the
server.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from concurrent.futures import Future
from dataclasses import replace

import numpy as np

from ..analysis.valley import local_minima
from .map_worker import MapWorker, compute_curve

#: Time ratios tf/T of the map's curve, and its grid (cells per side).
MAP_RATIOS, MAP_CELLS = 28, 120
#: Curves kept (each is 2 x MAP_RATIOS floats): the damping ratios and end poses a session tried lately.
CACHE_SIZE = 64

_lock = threading.Lock()
_cache: OrderedDict = OrderedDict()  # key -> (ratios, areas)
_pending: dict = {}  # key -> Future of the curve being computed
_worker: MapWorker | None = None


def slider_spans(scenario) -> tuple[tuple[float, float], tuple[float, float]]:
    """The stiffness (N m/rad) and motion time (s) sliders' spans: a quarter to 4x and a third to 3x the scenario's."""
    k0, tf0 = scenario.arm.stiffness[0], scenario.tf
    return (k0 / 4, k0 * 4), (tf0 / 3, tf0 * 3)


def period_span(arm, k_span) -> np.ndarray:
    """The natural periods (s), eq. (24), of the stiffness slider's ends, ascending: the map's period axis.

    The model's conversion (:meth:`flatarm.model.arm.Arm.period_at_stiffness`), so the axis is the ``natural_period``
    of the arm at the slider's stiffness, where the marker and the map's curve of tf/T put it.
    """
    return np.sort(arm.period_at_stiffness(np.asarray(k_span, dtype=float)))


def map_inputs(s) -> tuple:
    """What the (tf, T) map depends on besides tf and T (the map is redrawn when one of these changes)."""
    return s.damping_ratio, s.damping_model, s.q_start, s.q_end


def map_request(scenario, k_span, tf_span) -> tuple:
    """``(key, plain, ratios)``: the curve's cache key, the scenario it is computed on and its ratios (N,).

    ``plain`` is ``scenario`` planned plainly (the paper's map: robust plans at tf << T are violent) without what
    the curve leaves out (via points, the linear range, obstacles); ``key`` is None when the scenario cannot be
    hashed (it is then computed, not cached).
    """
    plain = replace(scenario.with_robustness(), via=(), linear_range=None, obstacles=(), name="", description="")
    periods = period_span(plain.arm, k_span)
    ratios = np.geomspace(tf_span[0] / periods[1], tf_span[1] / periods[0], MAP_RATIOS)
    key = (plain, tuple(ratios.tolist()))
    try:
        hash(key)
    except TypeError:
        key = None
    return key, plain, ratios


def cached_curve(key) -> tuple | None:
    """The curve of ``key`` if computed, else None."""
    with _lock:
        if key in _cache:
            _cache.move_to_end(key)
            return _cache[key]
    return None


def map_curve(key, plain, ratios) -> tuple[np.ndarray, np.ndarray]:
    """The curve ``(ratios (N,), areas (N,) m²)`` now, on the calling thread (cached)."""
    curve = cached_curve(key) if key is not None else None
    if curve is None:
        curve = compute_curve(plain, ratios)
        _store(key, curve)
    return curve


def _store(key, curve) -> None:
    if key is None:
        return
    with _lock:
        _cache[key] = curve
        _cache.move_to_end(key)
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)


def pending_curve(key) -> Future | None:
    """The future of the curve of ``key`` if the worker is computing it (or has it queued), else None."""
    with _lock:
        return _pending.get(key) if key is not None else None


def submit_curve(key, plain, ratios) -> Future:
    """A future of the curve, computed by the map's worker process: done at once if cached, shared if pending."""
    global _worker
    curve = cached_curve(key) if key is not None else None
    if curve is not None:
        done: Future = Future()
        done.set_result(curve)
        return done
    with _lock:
        if key is not None and key in _pending:
            return _pending[key]
        if _worker is None or not _worker.alive:  # the first, or the last one died (killed, out of memory)
            _worker = MapWorker()
        future = _worker.submit(plain, ratios)
        if key is not None:
            _pending[key] = future
    future.add_done_callback(lambda f: _settle(key, f))
    return future


def _settle(key, future: Future) -> None:
    with _lock:
        _pending.pop(key, None)
    if not future.cancelled() and future.exception() is None:
        _store(key, future.result())


def prefetch(scenario) -> Future:
    """Start the map of ``scenario``'s explorer page (its sliders at their first values) in the worker process.

    What the server does before anyone opens the page: the first session then draws the map with its first
    paint, or as soon as this is done.
    """
    k_span, tf_span = slider_spans(scenario)
    return submit_curve(*map_request(scenario, k_span, tf_span))


def map_data(scenario, k_span, tf_span, curve) -> dict:
    """The (tf, T) map as an image of ``area(tf/T)`` over the sliders' span, and the valley ``tf = r* T``.

    ``r*``: the curve's local minima (:func:`flatarm.analysis.valley.local_minima`, refined in ``log r``, where the
    ratios are evenly spaced)."""
    ratios, areas = curve
    periods = period_span(scenario.arm, k_span)
    tf_grid = np.linspace(*tf_span, MAP_CELLS)
    T_grid = np.linspace(*periods, MAP_CELLS)
    finite = np.isfinite(areas)
    image = np.interp(np.log(tf_grid[None, :] / T_grid[:, None]), np.log(ratios[finite]), areas[finite],
                      left=np.nan, right=np.nan)
    log_minima, _ = local_minima(np.log(ratios), areas)
    lines = []
    for r in np.exp(log_minima):  # the line tf = r* T, clipped to the map
        T = np.linspace(max(periods[0], tf_span[0] / r), min(periods[1], tf_span[1] / r), 2)
        if T[0] < T[1]:
            lines.append((r * T, T))
    return {"image": {"image": [image], "x": [tf_span[0]], "y": [periods[0]], "dw": [tf_span[1] - tf_span[0]],
                      "dh": [periods[1] - periods[0]]},
            "valley": {"xs": [list(x) for x, _ in lines], "ys": [list(y) for _, y in lines]}}
