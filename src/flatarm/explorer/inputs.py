"""The explorer's text: the numbers shown, and the joints, via points and obstacle files typed or uploaded."""

from __future__ import annotations

import math
import tempfile
import tomllib
from pathlib import Path

from ..base.errors import FlatarmError
from ..files.obstacles_file import load_obstacles, obstacles_from_document
from ..planning.via import Via


def area_text(summary: dict, band_5pct=None, settle_s=None) -> str:
    """The numbers shown beside the figure (4 significant decimals, as ``flatarm simulate`` prints them).

    ``band_5pct``: the plan's 5 % band in relative stiffness error (servo drive), ``[low, high]``, if known.
    ``settle_s``: the worst settle times (s) over the spring's errors open loop and in the closed loop, if known.
    """
    text = (f"**swept area** {summary['swept_area_m2']:.4f} m²  \n"
            f"**equivalent fully actuated arm** {summary['equivalent_area_m2']:.4f} m²  \n"
            f"**reduction** {summary['area_reduction_pct']:.2f} %  \n"
            f"**peak torques** {', '.join(f'{x:.3f}' for x in summary['peak_torque_nm'])} N m  \n"
            f"**max passive swing** {summary['max_abs_passive_rad']:.3f} rad")
    if band_5pct is not None:
        text += f"  \n**5 % band** {100 * band_5pct[0]:+.1f} % to {100 * band_5pct[1]:+.1f} % of stiffness (servo)"
    if settle_s is not None:
        shown = [f"{x:.3g} s" if math.isfinite(x) else "not settled" for x in settle_s]
        text += f"  \n**settle time**, worst over ±30 %: closed loop {shown[1]}, open loop {shown[0]}"
    if "min_clearance_m" in summary:
        text += (f"  \n**obstacles** {'collision' if summary['collision'] else 'clear'}, "
                 f"min clearance {summary['min_clearance_m'] * 1e3:.1f} mm")
    return text


def degrees_text(q) -> str:
    """Joint angles (rad) as the text of a joints field: degrees to 1e-4 (a tip within a micrometre)."""
    return ", ".join(f"{round(math.degrees(v), 4):g}" for v in q)


def parse_joints(text: str, arm, name: str) -> tuple[float, ...]:
    """Joint angles (rad) from ``text``: the arm's n angles in degrees, separated by commas or spaces."""
    parts = [p for p in text.replace(",", " ").split() if p]
    try:
        values = [math.radians(float(p)) for p in parts]
    except ValueError:
        raise FlatarmError(f"{name} = {text!r} must be {arm.n_links} angles in degrees") from None
    if len(values) != arm.n_links or not all(map(math.isfinite, values)):
        raise FlatarmError(f"{name} = {text!r} must be {arm.n_links} finite angles in degrees")
    return tuple(values)


def parse_vias(text: str, tf: float) -> tuple:
    """Tip via points from ``text``: one per line, ``t (s), x (mm), y (mm)``."""

    out = []
    for i, line in enumerate(ln for ln in text.splitlines() if ln.strip()):
        parts = line.replace(",", " ").split()
        try:
            t, x, y = (float(p) for p in parts)
        except ValueError:
            raise FlatarmError(f"via point {i + 1}: {line.strip()!r} must be three numbers: t (s), x (mm), "
                               "y (mm)") from None
        if not 0.0 < t < tf:
            raise FlatarmError(f"via point {i + 1}: t = {t:g} s must be inside the motion, in (0, tf = {tf:g}) s")
        out.append(Via(t=t, tip=(x * 1e-3, y * 1e-3), label=f"via point {i + 1}"))
    return tuple(out)


def parse_obstacles(filename: str, content: bytes) -> tuple:
    """Obstacles from an uploaded file's bytes: a TOML obstacles file, or a DXF drawing."""


    if filename.lower().endswith(".dxf"):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / Path(filename).name
            path.write_bytes(content)
            return load_obstacles(path)
    try:
        doc = tomllib.loads(content.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise FlatarmError(f"{filename}: not a valid TOML obstacles file ({exc})") from None
    return obstacles_from_document(doc, where=filename, base_dir=Path.cwd())
