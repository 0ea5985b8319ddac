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
folder) beside this tree's, each on its own port and page: the first paints one after the other (who goes
first alternates round by round), the redraws interleaved change by change, so both are timed on the same
machine load.  Reports medians and p95 over all rounds, with the load average.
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
    for (const el of root.querySelectorAll('*'))
      if (el.shadowRoot) { const h = find(el.shadowRoot, sel); if (h) return h; }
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

#: Stiffness values typed (N m/rad): jumps across the slider, the most violent motion (1.5e-3) among them.
TYPED = np.linspace(1.5e-3, 5e-3, 5)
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
                        "return [performance.timeOrigin + n.responseEnd, "
                        "performance.timeOrigin + n.domContentLoadedEventEnd]; }")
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


class _Changes:
    """Stiffness changes on one page, each waited for, timed in the page and from Playwright.

    Also the server's CPU time per change: its share of the critical path, which the machine's load inflates far
    less than the latencies.
    """

    def __init__(self, page, server_pid: int):
        self.page, self.server_pid = page, server_pid
        self.area = page.locator(".flatarm-area")
        self.area.evaluate(MARKS)
        self.element = self.area.element_handle()
        self.box = page.locator(".flatarm-stiffness input")
        self.handle = page.locator(".flatarm-stiffness .noUi-handle")
        self.outside, self.server_cpu = [], []

    def change(self, kind: str, i: int) -> None:
        """The ``i``-th change: typed into the number box (``typed``), or an arrow key on the handle (``slid``)."""
        cpu0 = _cpu_ms(self.server_pid)
        before = self.area.evaluate("e => (e.shadowRoot || e).textContent")
        t0 = time.perf_counter()
        if kind == "typed":
            self.box.fill(f"{TYPED[i % len(TYPED)] + 1e-6 * i:.7f}")
            self.box.press("Enter")
        else:
            self.handle.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")
        self.page.wait_for_function(CHANGED, arg=[self.element, before], polling="raf", timeout=60_000)
        self.outside.append(time.perf_counter() - t0)
        time.sleep(0.15)  # let the last frame paint before the next change
        self.server_cpu.append(_cpu_ms(self.server_pid) - cpu0)

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """In-page latencies, those seen from Playwright and the server's CPU per change (ms)."""
        marks = self.page.evaluate("() => window._marks")
        key, painted = np.array(marks["key"]), np.array(marks["painted"])
        inside = np.array([painted[painted > k].min() - k for k in key if np.any(painted > k)])
        return inside, np.array(self.outside) * 1e3, np.array(self.server_cpu)


def _round(browser, variants: dict, changes: int) -> dict:
    """Fresh servers of every variant: their start, first paints (cold, then a second page), then redraws with the
    variants' changes interleaved one by one (each sees the same load)."""
    names, servers, out, pages = list(variants), {}, {}, {}
    try:
        for name in names:
            port = _free_port()
            proc, listen_s = _start_server(variants[name], port)
            servers[name] = (proc, f"http://127.0.0.1:{port}/")
            out[name] = {"listen": listen_s}
        for name in names:
            pages[name], *out[name]["cold"] = _first_paint(browser, servers[name][1])
        for name in names:
            second, *out[name]["second"] = _first_paint(browser, servers[name][1])
            second.context.close()
        for kind in ("typed", "slid"):
            runs = {name: _Changes(pages[name], servers[name][0].pid) for name in names}
            for i in range(changes):
                for name in (names if i % 2 == 0 else names[::-1]):
                    runs[name].change(kind, i)
            for name in names:
                out[name][kind] = runs[name].result()
        return out
    finally:
        for proc, _ in servers.values():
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
                loads.append(os.getloadavg()[0])
                for name, result in _round(browser, {name: variants[name] for name in order}, args.changes).items():
                    results[name].append(result)
            browser.close()
    print(f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores; the paper's arm, "
          f"stiffness changes; 1-min load average at each round's start: {', '.join(f'{x:.2f}' for x in loads)}")
    for name, rounds in results.items():
        _report(name, rounds)


if __name__ == "__main__":
    main()
