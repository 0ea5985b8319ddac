"""Sphinx configuration of flatarm's documentation: ``sphinx-build -W -b html docs docs/_build/html``.

The build makes its own API pages (one per module), the CLI reference from the parser, and the figures and
animation frames it shows, from the installed package.
"""

from __future__ import annotations

import contextlib
import io
import pkgutil
import shutil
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


def _explorer_screenshot() -> None:
    """A screenshot of ``flatarm explore`` in headless Chromium, made by this build (a warning, and so an error
    under ``-W``, where Chromium or Playwright is missing)."""
    from sphinx.util import logging

    from flatarm import load_preset
    from flatarm.base.errors import FlatarmError
    from flatarm.explorer import screenshot

    try:
        with contextlib.redirect_stdout(io.StringIO()):
            screenshot(load_preset("paper"), GENERATED / "explorer.png")
    except FlatarmError as exc:
        logging.getLogger(__name__).warning(f"no explorer screenshot: {exc}; showing the committed one")
        shutil.copyfile(HERE / "images" / "explorer.png", GENERATED / "explorer.png")


GENERATED.mkdir(exist_ok=True)
_api_page()
_cli_page()
_figures()
_explorer_screenshot()
