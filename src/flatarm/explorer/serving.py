"""Serving the explorer on loopback, and its screenshot from headless Chromium."""

from __future__ import annotations

from pathlib import Path

from ..errors import FlatarmError
from .app import Explorer, build_app


def serve(scenario, *, port: int = 5006, open_browser: bool = True) -> None:
    """Serve the explorer on ``127.0.0.1:port`` until interrupted.

    Before anyone opens the page, the server starts the first page's (tf, T) map in the map's worker process
    (:func:`flatarm.explorer.atlas.prefetch`) and, once listening, builds one page and drops it
    (:func:`warm_up`), so that the first page is painted as fast as the next ones, its map with it if done.
    """
    import panel as pn

    from .atlas import prefetch

    if not 1024 <= port <= 65535:
        raise FlatarmError(f"--port = {port} must be in [1024, 65535]")
    origins = [f"127.0.0.1:{port}", f"localhost:{port}"]
    prefetch(scenario)
    server = pn.serve(lambda: build_app(scenario), port=port, address="127.0.0.1", show=False,
                      websocket_origin=origins, title="flatarm explorer", threaded=False, print=False, start=False)
    server.io_loop.add_callback(_start_up, scenario)  # first on the event loop: a page asked for meanwhile waits
    if open_browser:
        server.io_loop.add_callback(server.show, "/")
    server.start()
    try:
        server.io_loop.start()
    except RuntimeError:  # the loop was stopped (Ctrl-C), as Panel's own serve() takes it
        pass


def _start_up(scenario) -> None:
    """Warm the server up, then set aside for good what it holds so far from Python's cyclic garbage collector.

    A full collection walks every object the process holds (some 200 000: Panel, Bokeh, SciPy...), 70 ms on a
    loaded machine, and it fell now and then inside a redraw.  Frozen, the modules and the warm-up's leftovers
    are never walked again; each page's own objects still are.
    """
    import gc

    warm_up(scenario)
    gc.collect()
    gc.freeze()


def warm_up(scenario) -> None:
    """Build the explorer's page for ``scenario`` once (no map) and drop it.

    What a server's first page would pay on top of the next ones' (about half a second): imports, the first use
    of Panel's and Bokeh's models, the equivalent arm's area (cached by the library) and the V curve's nodes.
    """
    from bokeh.document import Document

    layout = Explorer(scenario, draw_map=False).layout
    root = layout.get_root(Document())
    layout._cleanup(root)  # Panel keeps a page's models until told: nothing will show this one


def find_chromium() -> str | None:
    """The path of Debian's ``chromium`` (or ``chromium-browser``), or None."""
    import shutil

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
    import socket
    import time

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
