"""Benchmark: the explorer's redraw latency after a value change, in a real headless Chromium.

Run:  python benchmarks/bench_explorer.py [--changes 20]

Starts ``flatarm explore`` on a free loopback port, types a new stiffness 20 times (alternating values
from 1.5e-3 to 5e-3 N m/rad), and times each change from the Enter key to the new area shown on the page:
re-plan, simulate, converged area, equivalent arm, figure, websocket round trip. Reports the median and p95.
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
            page = browser.new_page(viewport={"width": 1100, "height": 700})
            page.goto(url)
            area = page.locator(".flatarm-area")
            read = lambda: area.evaluate("e => (e.shadowRoot || e).textContent") if area.count() else ""  # noqa: E731
            while "swept area" not in read():
                time.sleep(0.05)
            box = page.locator(".flatarm-stiffness input")
            times = []
            for i, k in enumerate(np.tile(np.linspace(1.5e-3, 5e-3, 5), args.changes)[: args.changes]):
                before = read()
                box.fill(f"{k + 1e-6 * i:.7f}")
                t0 = time.perf_counter()
                box.press("Enter")
                while read() == before:
                    time.sleep(0.002)
                times.append(time.perf_counter() - t0)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    ms = np.array(times) * 1e3
    print(f"python {platform.python_version()}, {platform.machine()}; {len(ms)} changes of the stiffness")
    print(f"redraw latency: median {np.median(ms):.0f} ms, p95 {np.percentile(ms, 95):.0f} ms, max {ms.max():.0f} ms")


if __name__ == "__main__":
    main()
