"""The explorer in a real headless Chromium: load the page, change the stiffness, read the area, look at it."""

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest

from flatarm.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def explorer():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("CI must install Debian's chromium (.ci/run does)")
        pytest.skip("Debian's chromium is not installed")
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "flatarm.cli", "explore", "--no-browser", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + 60
    while True:
        try:
            urllib.request.urlopen(url, timeout=2)
            break
        except OSError:
            if time.monotonic() > deadline or proc.poll() is not None:
                proc.kill()
                pytest.fail(f"the explorer did not start: {proc.stderr.read().decode()[-500:]}")
            time.sleep(0.3)
    yield url
    proc.terminate()
    proc.wait(timeout=20)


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


def test_stiffness_change_redraws_the_area_of_flatarm_simulate(explorer, tmp_path, capsys):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 700})
            page.goto(explorer)
            before = wait_for(lambda: text_of(page, ".flatarm-area"), lambda text: "swept area" in text)
            box = page.locator(".flatarm-stiffness input")
            box.fill("0.0015")
            box.press("Enter")
            wait_for(lambda: text_of(page, ".flatarm-area"), lambda text: text != before)
            after = text_of(page, ".flatarm-area")
            shot = tmp_path / "explorer.png"
            page.screenshot(path=str(shot))
        finally:
            browser.close()
    shown = float(after.split("swept area")[1].split("m²")[0])
    assert main(["simulate", "--k3", "1.5e-3", "--json", "--samples", "400"]) == 0
    expected = json.loads(capsys.readouterr().out)["swept_area_m2"]
    assert shown == pytest.approx(round(expected, 4), abs=5e-5)  # to the displayed precision
    from PIL import Image

    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.std() > 10  # not blank: text, axes and the region are drawn


def test_bad_value_shows_a_message_not_a_dead_page():
    from flatarm import load_preset
    from flatarm.explorer import build_app

    app = build_app(load_preset("paper"))
    column = app[0]
    k, message = column[1], column[6]
    k.value = -1.0
    assert "stiffness" in message.object and "must" in message.object
    k.value = 2.0e-3
    assert message.object == ""


def test_bad_port_is_refused(capsys):
    assert main(["explore", "--port", "80", "--no-browser"]) == 2
    assert "--port = 80 must be in [1024, 65535]" in capsys.readouterr().err
