"""Benchmark: the explorer's redraw latency after a value change, in a real headless Chromium.

Run:  python benchmarks/bench_explorer.py [--changes 20]

Starts ``flatarm explore`` on a free loopback port (the paper's arm) and changes the stiffness ``--changes``
times two ways: typed into the slider's number box (alternating values from 1.5e-3 to 5e-3 N m/rad, then
Enter), and with the slider's handle moved by the arrow keys (one step of k0/100 each). Each change is timed
in the page, from the key event to the first painted frame after the new numbers appear (a
MutationObserver on the numbers, then two animation frames): re-plan, simulate, converged area, equivalent
arm, the figures' data, websocket both ways and the browser's drawing. The figures' data arrive in the same
message as the numbers. Also printed: the same changes timed from Playwright (which adds its own round
trips of about 10 ms each way). Reports the median and p95.
"""

from __future__ import annotations

import argparse
import platform
import shutil
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np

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


def _latencies(marks: dict) -> np.ndarray:
    """Per key event, the first painted frame after it (ms)."""
    key, painted = np.array(marks["key"]), np.array(marks["painted"])
    return np.array([painted[painted > k].min() - k for k in key if np.any(painted > k)])


def _run(page, read, act, changes: int) -> tuple[np.ndarray, np.ndarray]:
    """Apply ``act(i)`` ``changes`` times, each waiting for the numbers to change; (in-page, Playwright) ms."""
    page.locator(".flatarm-area").evaluate(MARKS)
    outside = []
    for i in range(changes):
        before = read()
        t0 = time.perf_counter()
        act(i)
        while read() == before:
            time.sleep(0.002)
        outside.append(time.perf_counter() - t0)
        time.sleep(0.15)  # let the last frame paint before the next change
    return _latencies(page.evaluate("() => window._marks")), np.array(outside) * 1e3


def _report(name: str, ms: np.ndarray) -> None:
    print(f"  {name}: median {np.median(ms):.0f} ms, p95 {np.percentile(ms, 95):.0f} ms, max {ms.max():.0f} ms "
          f"({len(ms)} changes)")


def main() -> None:
    from playwright.sync_api import sync_playwright

    ap = argparse.ArgumentParser()
    ap.add_argument("--changes", type=int, default=20)
    args = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "flatarm.cli", "explore", "--no-browser", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"
    try:
        for _ in range(200):
            try:
                urllib.request.urlopen(url, timeout=2)
                break
            except OSError:
                time.sleep(0.3)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url)
            area = page.locator(".flatarm-area")
            read = lambda: area.evaluate("e => (e.shadowRoot || e).textContent") if area.count() else ""  # noqa: E731
            while "swept area" not in read():
                time.sleep(0.05)
            time.sleep(3.0)  # the (tf, T) map is computed once after the first redraw
            box = page.locator(".flatarm-stiffness input")
            values = np.tile(np.linspace(1.5e-3, 5e-3, 5), args.changes)[: args.changes]

            def typed(i):
                box.fill(f"{values[i] + 1e-6 * i:.7f}")
                box.press("Enter")

            typed_ms = _run(page, read, typed, args.changes)
            handle = page.locator(".flatarm-stiffness .noUi-handle")
            slid_ms = _run(page, read, lambda i: handle.press("ArrowRight" if i % 2 == 0 else "ArrowLeft"),
                           args.changes)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    print(f"python {platform.python_version()}, {platform.machine()}, {platform.processor() or 'cpu'}; "
          "the paper's arm, stiffness changes")
    print("in the page (key event to the painted frame):")
    _report("typed into the number box", typed_ms[0])
    _report("slider handle moved", slid_ms[0])
    print("seen from Playwright (adds its round trips):")
    _report("typed into the number box", typed_ms[1])
    _report("slider handle moved", slid_ms[1])


if __name__ == "__main__":
    main()
