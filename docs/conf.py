"""Sphinx configuration of flatarm's documentation: ``sphinx-build -W -b html docs docs/_build/html``.

The build makes its own API pages (one per module), the CLI reference from the parser, and the figures and
animation frames it shows, from the installed package.  The explorer's screenshot is taken in a thread while Sphinx
reads the other pages (it waits mostly on Chromium and the map's worker process); the page that shows it is read
last, once the screenshot is there.
"""

from __future__ import annotations

import contextlib
import io
import pkgutil
import shutil
import threading
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).parent
GENERATED = HERE / "_generated"

project = "flatarm"
author = "the flatarm developers"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
napoleon_numpy_docstring = True
napoleon_google_docstring = False
autodoc_typehints = "none"
autodoc_member_order = "bysource"
html_theme = "furo"
html_title = "flatarm"
exclude_patterns = ["_build"]
# attribute names such as ``t`` recur across classes: an ambiguous cross-reference is not an error of the docs
suppress_warnings = ["ref.python"]
html_static_path: list[str] = []


def _api_page() -> None:
    """One section per module; packages are listed without their re-exported members (documented at home)."""
    import flatarm

    modules = sorted(m.name for m in pkgutil.walk_packages(flatarm.__path__, "flatarm.")
                     if not m.name.endswith("__main__"))
    packages = {m.name for m in pkgutil.walk_packages(flatarm.__path__, "flatarm.") if m.ispkg}
    lines = ["API reference", "=============", "", "Every public module, generated from its docstrings.", ""]
    for name in modules:
        lines += [name, "-" * len(name), "", f".. automodule:: {name}"]
        lines += [] if name in packages else ["   :members:"]
        lines.append("")
    (GENERATED / "api.rst").write_text("\n".join(lines))


def _cli_page() -> None:
    """``flatarm --help`` and every sub-command's help, from the parser itself."""
    import argparse

    from flatarm.cli import build_parser

    parser = build_parser()
    lines = ["Command line reference", "======================", "", "Generated from the parser.", ""]

    def section(p: argparse.ArgumentParser, title: str) -> None:
        nonlocal lines
        lines += [title, "-" * len(title), "", ".. code-block:: text", ""]
        lines += ["   " + line for line in p.format_help().splitlines()] + [""]
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    section(sub, f"{title} {name}")

    section(parser, "flatarm")
    (GENERATED / "cli.rst").write_text("\n".join(lines))


def _figures() -> None:
    """The figures the pages show: a swept region and frames of an animation, made by this build."""
    from PIL import Image

    from flatarm import evaluate, load_preset, plan
    from flatarm.analysis.frames import frame_times, motion_frames, simulation_view
    from flatarm.drawing.animation import animate
    from flatarm.drawing.outputs import write_simulation_outputs
    from flatarm.dynamics.closed_form import ClosedFormMotion

    scenario = load_preset("paper")
    ev = evaluate(scenario)
    with contextlib.redirect_stdout(io.StringIO()):
        write_simulation_outputs(simulation_view(ev), GENERATED / "simulate")
    times = frame_times(scenario.tf, fps=5)
    gif = animate(motion_frames(ev.motion, times, fps=5), GENERATED / "arm.gif", size=(480, 380))
    frames = Image.open(gif.path)
    for name, k in (("start", 0), ("middle", frames.n_frames // 2), ("end", frames.n_frames - 1)):
        frames.seek(k)
        frames.convert("RGB").save(GENERATED / f"frame_{name}.png")
    robust = replace(scenario, robust_order=1)
    pair = animate(motion_frames([ev.motion, ClosedFormMotion(plan(robust))], times, fps=5,
                                 labels=["plain flat plan", "robust flat plan, order 1"]),
                   GENERATED / "plain_robust.gif", size=(480, 380))
    frames = Image.open(pair.path)
    frames.seek(frames.n_frames // 2)
    frames.convert("RGB").save(GENERATED / "frame_side_by_side.png")


class _Screenshot:
    """A screenshot of ``flatarm explore`` in headless Chromium, made by this build in a thread (:meth:`start`);
    :meth:`wait` joins it (a warning, and so an error under ``-W``, where Chromium or Playwright is missing; any
    other failure is raised there, in Sphinx's thread)."""

    PAGE = "getting-started"  # the page that shows it

    def __init__(self):
        self.thread = threading.Thread(target=self._take, name="explorer screenshot", daemon=True)
        self.error: BaseException | None = None
        # the explorer's server prints its address: that one line is kept off the build's output (sys.stdout is the
        # process's, so it is set aside here, in Sphinx's thread, until wait(); Sphinx writes its own messages to
        # the streams it was given)
        self.quiet = contextlib.redirect_stdout(io.StringIO())

    def start(self) -> None:
        self.quiet.__enter__()
        self.thread.start()

    def _take(self) -> None:
        from flatarm import load_preset
        from flatarm.explorer import screenshot

        try:
            screenshot(load_preset("paper"), GENERATED / "explorer.png")
        except BaseException as exc:  # raised again by wait(), in Sphinx's thread
            self.error = exc

    def wait(self) -> None:
        """Join the thread (once; later calls return at once), then warn or raise as the screenshot failed."""
        from sphinx.util import logging

        from flatarm.base.errors import FlatarmError

        if self.quiet is None:
            return
        self.thread.join()
        self.quiet.__exit__(None, None, None)
        self.quiet = None
        if isinstance(self.error, FlatarmError):
            logging.getLogger(__name__).warning(f"no explorer screenshot: {self.error}; showing the committed one")
            shutil.copyfile(HERE / "images" / "explorer.png", GENERATED / "explorer.png")
        elif self.error is not None:
            raise self.error

    def read_last(self, app, _env, docnames: list) -> None:
        """``env-before-read-docs``: the page that shows the screenshot is read last, after the API pages (pages
        read in parallel, ``-j``, are read in forked processes: the thread is joined before they are forked)."""
        if app.parallel > 1:
            self.wait()
        elif self.PAGE in docnames:
            docnames.remove(self.PAGE)
            docnames.append(self.PAGE)

    def before_page(self, _app, docname: str, _source) -> None:
        """``source-read``: the screenshot is there before its page is read."""
        if docname == self.PAGE:
            self.wait()


def setup(app) -> None:
    """The screenshot's thread joined before its page is read, and in any case once every page is read."""
    app.connect("env-before-read-docs", _SCREENSHOT.read_last)
    app.connect("source-read", _SCREENSHOT.before_page)
    app.connect("env-updated", lambda _app, _env: _SCREENSHOT.wait() or [])
    app.connect("build-finished", lambda _app, _exc: _SCREENSHOT.wait())


GENERATED.mkdir(exist_ok=True)
_SCREENSHOT = _Screenshot()
_api_page()  # imports every module of flatarm, before the thread imports some of them
_SCREENSHOT.start()
_cli_page()
_figures()
