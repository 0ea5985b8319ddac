"""Sphinx configuration of flatarm's documentation: ``sphinx-build -W -b html docs docs/_build/html``.

The build makes its own API pages (one per module), the CLI reference from the parser, and the figures and
animation frames it shows, from the installed package.  The figures and the explorer's screenshot are made in a
forked process while Sphinx reads the other pages (the screenshot waits mostly on Chromium and the map's worker
process); the page that shows them is read last, once they are there.
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import pkgutil
import shutil
import traceback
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


def _explorer_screenshot() -> str | None:
    """A screenshot of ``flatarm explore`` in headless Chromium, made by this build; why not, where Chromium or
    Playwright is missing (the committed one is shown then)."""
    from flatarm import load_preset
    from flatarm.base.errors import FlatarmError
    from flatarm.explorer import screenshot

    try:
        screenshot(load_preset("paper"), GENERATED / "explorer.png")
    except FlatarmError as exc:
        shutil.copyfile(HERE / "images" / "explorer.png", GENERATED / "explorer.png")
        return f"no explorer screenshot: {exc}; showing the committed one"
    return None


def _make_images(conn) -> None:
    """In the forked process: the figures and the screenshot; sends ``("made", refusal or None)``, or
    ``("failed", traceback)``."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # the explorer's server prints its address
            _figures()
            conn.send(("made", _explorer_screenshot()))
    except BaseException:
        conn.send(("failed", traceback.format_exc()))
        raise


class _Images:
    """The images the pages show, made in a process forked before Sphinx reads (:meth:`start`); :meth:`wait` joins
    it in Sphinx's process: a warning (an error under ``-W``) where the screenshot could not be taken, an error
    where anything failed."""

    PAGE = "getting-started"  # the page that shows them

    def __init__(self):
        self.conn, self.child = multiprocessing.Pipe(duplex=False)
        self.process = None
        self.waited = False

    def start(self) -> None:
        if "fork" not in multiprocessing.get_all_start_methods():  # made here and now, as before
            _make_images(self.child)
            return
        # not a daemon: the screenshot starts the map's worker process
        self.process = multiprocessing.get_context("fork").Process(target=_make_images, args=(self.child,),
                                                                   name="docs images")
        self.process.start()
        self.child.close()  # the process's end: a process that dies without a word is then an EOFError here

    def wait(self) -> None:
        """Join the process (once; later calls return at once), then warn or raise as it failed."""
        from sphinx.errors import ExtensionError
        from sphinx.util import logging

        if self.waited:
            return
        self.waited = True
        try:
            outcome, detail = self.conn.recv()
        except EOFError:
            outcome, detail = "failed", "the process ended without a word"
        code = 0 if self.process is None else self.process.join() or self.process.exitcode
        if outcome == "failed" or code != 0:
            raise ExtensionError(f"the docs' figures or screenshot failed (exit code {code}):\n{detail}")
        if detail is not None:
            logging.getLogger(__name__).warning(detail)

    def read_last(self, app, _env, docnames: list) -> None:
        """``env-before-read-docs``: the page that shows the images is read last, after the API pages (pages read in
        parallel, ``-j``, are read in processes of their own, which cannot join this one: joined before)."""
        if app.parallel > 1:
            self.wait()
        elif self.PAGE in docnames:
            docnames.remove(self.PAGE)
            docnames.append(self.PAGE)

    def before_page(self, _app, docname: str, _source) -> None:
        """``source-read``: the images are there before their page is read."""
        if docname == self.PAGE:
            self.wait()


def setup(app) -> None:
    """The images' process joined before their page is read, and in any case once every page is read."""
    app.connect("env-before-read-docs", _IMAGES.read_last)
    app.connect("source-read", _IMAGES.before_page)
    app.connect("env-updated", lambda _app, _env: _IMAGES.wait() or [])


GENERATED.mkdir(exist_ok=True)
_IMAGES = _Images()
_api_page()
_cli_page()
_IMAGES.start()  # forked once the parser and every package of flatarm are imported
