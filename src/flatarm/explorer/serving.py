"""Serving the explorer on loopback, and its screenshot from headless Chromium."""

from __future__ import annotations

import contextlib
import gc
import shutil
import socket
import time
from pathlib import Path

from ..base.errors import FlatarmError
from .app import Explorer, build_app


def serve(scenario, *, port: int = 5006, open_browser: bool = True) -> None:
    """Serve the explorer on ``127.0.0.1:port`` until interrupted.

    Before it listens, the server starts the first page's (tf, T) map in the map's worker process
    (:func:`flatarm.explorer.atlas.prefetch`) and builds the first page (:class:`Pages`): a page opened once it
    listens is served at once, its map with it if done.
    """
    import panel as pn

    from .atlas import prefetch

    if not 1024 <= port <= 65535:
        raise FlatarmError(f"--port = {port} must be in [1024, 65535]")
    origins = [f"127.0.0.1:{port}", f"localhost:{port}"]
    prefetch(scenario)
    pages = Pages(scenario)
    server = pn.serve(pages.__call__, port=port, address="127.0.0.1", show=False, websocket_origin=origins,
                      title="flatarm explorer", threaded=False, print=False, start=False)  # a method: Panel calls it
    if open_browser:
        server.io_loop.add_callback(server.show, "/")
    server.start()
    with contextlib.suppress(RuntimeError):  # the loop was stopped (Ctrl-C), as Panel's own serve() takes it
        server.io_loop.start()


class Pages:
    """The server's page maker: the first page is built ahead (before the server listens), the next ones on demand.

    Building a page (its widgets, five figures and first redraw) takes half a second, twice that for the first
    one of a process (imports, first uses); built ahead, a page opened later does not wait for it.  What the
    process holds once imported is also set aside for good from Python's cyclic garbage collector
    (``gc.freeze``): a full collection walked some 200 000 objects, 70 ms on a loaded machine, and it fell now and
    then inside a redraw; each page's own objects are still collected.

    Parameters
    ----------
    scenario : Scenario
        What every page shows first.
    """

    def __init__(self, scenario):

        import bokeh.plotting  # noqa: F401 - imported before the freeze, with what a page uses
        import panel  # noqa: F401


        gc.collect()
        gc.freeze()
        self.scenario = scenario
        self._ahead = Explorer(scenario, draw_map=False)

    def __call__(self):
        """The layout of a new session's page."""
        explorer, self._ahead = self._ahead, None
        if explorer is None:
            return build_app(self.scenario)
        explorer.attach()
        return explorer.layout


def find_chromium() -> str | None:
    """The path of Debian's ``chromium`` (or ``chromium-browser``), or None."""

    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(scenario, path, *, size=(1400, 900), timeout: float = 120.0) -> Path:
    """Serve the explorer for ``scenario`` on a free loopback port, load it in headless Chromium, save a PNG.

    Waits for the numbers and the (tf, T) map to be drawn.  Needs Playwright
    for Python and Debian's ``chromium`` (browser downloads are not used).

    Raises
    ------
    FlatarmError
        When Chromium or Playwright is missing, or the page does not draw within ``timeout`` seconds.
    """

    import panel as pn

    chromium = find_chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if chromium is None or sync_playwright is None:
        raise FlatarmError("a screenshot needs Debian's chromium (apt-get install chromium) and Playwright for Python "
                           "(pip install playwright)")
    from .atlas import prefetch

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    prefetch(scenario)
    apps = []
    server = pn.serve(lambda: apps.append(Explorer(scenario)) or apps[-1].layout, port=port, address="127.0.0.1",
                      show=False, threaded=True, start=True, websocket_origin=[f"127.0.0.1:{port}"], print=False)
    path = Path(path)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
            try:
                page = browser.new_page(viewport={"width": size[0], "height": size[1]})
                page.goto(f"http://127.0.0.1:{port}/", timeout=timeout * 1e3)
                deadline = time.monotonic() + timeout
                while not (apps and apps[-1]._map_key is not None and "swept area" in apps[-1].numbers.object):
                    if time.monotonic() > deadline:
                        raise FlatarmError(f"the explorer did not draw within {timeout:g} s")
                    time.sleep(0.2)
                time.sleep(1.5)  # the map's data reach the browser and are painted
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_name(f".{path.stem}.partial.png")
                page.screenshot(path=str(tmp))
                tmp.replace(path)  # atomic
            finally:
                browser.close()
    finally:
        server.stop()
    return path
