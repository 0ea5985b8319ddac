"""Benchmark: the explorer's first paint and its redraw latency after a value change, in a real headless Chromium.

Run:  python benchmarks/bench_explorer.py [--changes 20] [--rounds 1] [--baseline REF]

Each round starts ``flatarm explore`` (the paper's arm) on a free loopback port, in a fresh process, and
waits for the port to accept a connection (a plain TCP connect: an HTTP request would open a session, whose
work would warm the server up). Then, in a browser context with an empty cache:

* **first paint**: from ``page.goto`` to the first painted frame that shows the numbers (the swept area, its
  region and the curves travel in the same document), and to the first frame with the (tf, T) map drawn;
  once on the fresh server (``cold``) and once more in a second context (``second page``: the server has
  served one session);
* **redraw**: the stiffness changed ``--changes`` times two ways: typed into the slider's number box
  (alternating values from 1.5e-3 to 5e-3 N m/rad, then Enter), and with the slider's handle moved by the
  arrow keys (one step of k0/100 each). Each change is timed in the page, from the key event to the first
  painted frame after the new numbers appear (a MutationObserver on the numbers, then two animation frames):
  re-plan, simulate, converged area, equivalent arm, the figures' data, websocket both ways and the browser's
  drawing. The figures' data arrive in the same message as the numbers. The redraws start once the map is
  drawn, and each change waits for the numbers in the page (polled every animation frame there, no
  round trips from Python, which loaded the 2 cores the page and the server share). Also given per change:
  the server's CPU time, its share of the critical path, which a loaded machine inflates far less than
  the latencies.

``--baseline REF`` also runs the server of the git commit REF (its ``src/flatarm``, extracted to a temporary
folder), alternating with this tree's round by round, so both are timed on the same machine load.  Reports
medians and p95 over all rounds, with the load average.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

MARKS = """host => {
  if (window._marks) { window._marks = {key: [], painted: []}; return; }
  window._marks = {key: [], painted: []};
  document.addEventListener('keydown', e => {
    if (e.key === 'Enter' || e.key === 'ArrowRight' || e.key === 'ArrowLeft') window._marks.key.push(performance.now());
  }, true);
  new MutationObserver(() => requestAnimationFrame(() => requestAnimationFrame(
    () => window._marks.painted.push(performance.now()))))
    .observe(host.shadowRoot || host, {subtree: true, childList: true, characterData: true});
}"""

#: Installed before the page loads: every animation frame, look (through the shadow roots) for the numbers and
#: for the map's image data; the frame after the one where each first appears is the one that painted it.
FIRST_PAINT = """(() => {
  const find = (root, sel) => {
    const hit = root.querySelector(sel);
    if (hit) return hit;
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const h = find(el.shadowRoot, sel); if (h) return h; }
    return null;
  };
  const hasMap = () => {
    const docs = window.Bokeh && window.Bokeh.documents;
    if (!docs || !docs.length) return false;
    for (const m of docs[0].all_models)
      if (m.data && m.data.image && m.data.image.length) return true;
    return false;
  };
  window._first = {};
  const tick = () => {
    const now = Date.now();
    if (window._first.numbers_seen === undefined) {
      const el = find(document, '.flatarm-area');
      if (el && (el.shadowRoot || el).textContent.includes('swept area')) window._first.numbers_seen = now;
    } else if (window._first.numbers === undefined) window._first.numbers = now;
    if (window._first.map_seen === undefined) { if (hasMap()) window._first.map_seen = now; }
    else if (window._first.map === undefined) window._first.map = now;
    if (window._first.map === undefined || window._first.numbers === undefined) requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
})();"""

#: The numbers' text differs from ``before``: polled in the page every animation frame.
CHANGED = "([el, before]) => (el.shadowRoot || el).textContent !== before"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_server(src: Path, port: int) -> tuple[subprocess.Popen, float]:
    """``flatarm explore`` of the package under ``src`` on ``port``; the process and its seconds to listen."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "flatarm.cli", "explore", "--no-browser", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return proc, time.perf_counter() - t0
        except OSError:
            if proc.poll() is not None:
                break
            time.sleep(0.05)
    proc.kill()
    raise RuntimeError(f"the explorer of {src} did not start")


def _first_paint(browser, url: str) -> tuple:
    """A new context (empty cache) opens ``url``: the page, and seconds to the numbers painted, to the map painted,
    to the page's HTML received (the server built the session) and to the scripts run (DOMContentLoaded)."""
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    context.add_init_script(FIRST_PAINT)
    page = context.new_page()
    t0 = time.time() * 1e3
    page.goto(url, wait_until="commit", timeout=120_000)
    page.wait_for_function("() => window._first && window._first.map !== undefined && "
                           "window._first.numbers !== undefined", timeout=120_000, polling=100)
    first = page.evaluate("() => window._first")
    nav = page.evaluate("() => { const n = performance.getEntriesByType('navigation')[0]; "
                        "return [performance.timeOrigin + n.responseEnd, performance.timeOrigin + n.domContentLoadedEventEnd]; }")
    return page, *((x - t0) / 1e3 for x in (first["numbers"], first["map"], *nav))


def _cpu_ms(pid: int) -> float:
    """CPU time (ms) the server's main thread, its event loop, has used so far (its map worker excluded).

    Linux's scheduler statistics (nanoseconds); elsewhere psutil's process times (10 ms ticks).
    """
    try:
        with open(f"/proc/{pid}/schedstat") as f:
            return int(f.read().split()[0]) / 1e6
    except OSError:
        import psutil

        times = psutil.Process(pid).cpu_times()
        return (times.user + times.system) * 1e3


def _run(page, act, changes: int, server_pid: int) -> tuple[np.ndarray, ...]:
    """Apply ``act(i)`` ``changes`` times, each waiting for the numbers to change.

    Returns the in-page latencies (ms), those seen from Playwright (ms), and per change the server's CPU time (ms):
    its share of the critical path, which the machine's load inflates far less than the latencies.
    """
    area = page.locator(".flatarm-area")
    area.evaluate(MARKS)
    element = area.element_handle()
    outside, server_cpu = [], []
    for i in range(changes):
        cpu0 = _cpu_ms(server_pid)
        before = area.evaluate("e => (e.shadowRoot || e).textContent")
        t0 = time.perf_counter()
        act(i)
        page.wait_for_function(CHANGED, arg=[element, before], polling="raf", timeout=60_000)
        outside.append(time.perf_counter() - t0)
        time.sleep(0.15)  # let the last frame paint before the next change
        server_cpu.append(_cpu_ms(server_pid) - cpu0)
    marks = page.evaluate("() => window._marks")
    key, painted = np.array(marks["key"]), np.array(marks["painted"])
    inside = np.array([painted[painted > k].min() - k for k in key if np.any(painted > k)])
    return inside, np.array(outside) * 1e3, np.array(server_cpu)


def _redraws(page, changes: int, server_pid: int) -> dict:
    """In-page and Playwright latencies (ms) of typed and slider changes of the stiffness."""
    box = page.locator(".flatarm-stiffness input")
    values = np.tile(np.linspace(1.5e-3, 5e-3, 5), changes)[:changes]

    def typed(i):
        box.fill(f"{values[i] + 1e-6 * i:.7f}")
        box.press("Enter")

    handle = page.locator(".flatarm-stiffness .noUi-handle")
    typed_ms = _run(page, typed, changes, server_pid)
    slid_ms = _run(page, lambda i: handle.press("ArrowRight" if i % 2 == 0 else "ArrowLeft"), changes, server_pid)
    return {"typed": typed_ms, "slid": slid_ms}


def _round(browser, src: Path, changes: int) -> dict:
    """One fresh server of ``src``: its start, first paints (cold and second page) and redraws."""
    port = _free_port()
    proc, listen_s = _start_server(src, port)
    url = f"http://127.0.0.1:{port}/"
    try:
        page, *cold = _first_paint(browser, url)
        second, *warm = _first_paint(browser, url)
        second.context.close()
        out = {"listen": listen_s, "cold": cold, "second": warm, **_redraws(page, changes, proc.pid)}
        page.context.close()
        return out
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def _stats(ms: np.ndarray) -> str:
    return f"median {np.median(ms):.0f} ms, p95 {np.percentile(ms, 95):.0f} ms, max {ms.max():.0f} ms ({len(ms)})"


def _report(name: str, rounds: list[dict]) -> None:
    print(f"{name}:")
    listen = ", ".join(f"{r['listen']:.2f}" for r in rounds)
    print(f"  server start to listening: {listen} s")
    for kind in ("cold", "second"):
        numbers, drawn, html, scripts = (", ".join(f"{r[kind][i]:.2f}" for r in rounds) for i in range(4))
        print(f"  first paint, {kind:6s}: numbers {numbers} s; map {drawn} s (HTML {html} s, scripts run {scripts} s)")
    for kind, label in (("typed", "typed into the number box"), ("slid", "slider handle moved")):
        print(f"  redraw, {label} (in the page): {_stats(np.concatenate([r[kind][0] for r in rounds]))}")
        print(f"     seen from Playwright: {_stats(np.concatenate([r[kind][1] for r in rounds]))}")
        cpu = np.concatenate([r[kind][2] for r in rounds])
        print(f"     server CPU per change: median {np.median(cpu):.0f} ms, p95 {np.percentile(cpu, 95):.0f} ms")


def _extract(ref: str, into: Path) -> Path:
    """``src/flatarm`` of the git commit ``ref`` under ``into``; the folder to put on PYTHONPATH."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "src/flatarm"], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into / "src"


def main() -> None:
    from playwright.sync_api import sync_playwright

    ap = argparse.ArgumentParser()
    ap.add_argument("--changes", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--baseline", default=None, metavar="REF", help="also time the server of this git commit")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        variants = {"this tree": ROOT / "src"}
        if args.baseline:
            variants = {f"baseline {args.baseline}": _extract(args.baseline, Path(tmp)), **variants}
        results = {name: [] for name in variants}
        loads = []
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox"])
            for r in range(args.rounds):
                order = list(variants) if r % 2 == 0 else list(variants)[::-1]  # alternate who goes first
                for name in order:
                    loads.append(os.getloadavg()[0])
                    results[name].append(_round(browser, variants[name], args.changes))
            browser.close()
    print(f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores; the paper's arm, "
          f"stiffness changes; 1-min load average at each round's start: {', '.join(f'{x:.2f}' for x in loads)}")
    for name, rounds in results.items():
        _report(name, rounds)


if __name__ == "__main__":
    main()
