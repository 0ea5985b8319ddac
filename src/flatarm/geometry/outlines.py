"""Link outlines from configuration: segments, bars with a width, polygons, DXF shapes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely

from ..errors import ConfigError, FlatarmError
from ..model import Outline
from .cad import DXF_CHORD_TOLERANCE, polygons_from_dxf


def outline_from_polygon(points) -> Outline:
    """A polygon outline in the link frame (m); must be simple."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise FlatarmError(f"polygon outline needs at least 3 (x, y) points, got shape {pts.shape}")
    if not shapely.Polygon(pts).is_valid:
        raise FlatarmError("polygon outline is self-intersecting")
    return Outline(tuple(map(tuple, pts.tolist())))


def outlines_from_config(items, arm, back_lengths, *, where: str, base_dir: Path) -> tuple[Outline, ...]:
    """Replace link outlines from ``[[arm.outlines]]`` tables.

    Each table names ``link`` (1-based) and one of ``width_m`` (a bar of that
    width around the link's segment), ``polygon_m`` (points in the link frame)
    or ``dxf`` (a file, optional ``layer`` and ``chord_tolerance_m``; the
    largest closed outline is used).
    """
    outlines = list(arm.outlines)
    if not isinstance(items, list):
        raise ConfigError(f"{where}: must be an array of tables")
    for i, item in enumerate(items):
        unknown = sorted(set(item) - {"link", "width_m", "polygon_m", "dxf", "layer", "chord_tolerance_m"})
        if unknown:
            raise ConfigError(f"{where} #{i + 1}: unknown key {unknown[0]!r}")
        link = item.get("link")
        if not isinstance(link, int) or not 1 <= link <= arm.n_links:
            raise ConfigError(f"{where} #{i + 1}: link = {link!r} must be an integer in [1, {arm.n_links}]")
        given = [k for k in ("width_m", "polygon_m", "dxf") if k in item]
        if len(given) != 1:
            raise ConfigError(f"{where} #{i + 1}: give exactly one of width_m, polygon_m, dxf")
        try:
            if "width_m" in item:
                outlines[link - 1] = Outline.bar(back_lengths[link - 1], arm.lengths[link - 1], item["width_m"])
            elif "polygon_m" in item:
                outlines[link - 1] = outline_from_polygon(item["polygon_m"])
            else:
                polys = polygons_from_dxf(base_dir / item["dxf"], layer=item.get("layer"),
                                          chord_tolerance=item.get("chord_tolerance_m", DXF_CHORD_TOLERANCE))
                biggest = max(polys, key=lambda p: abs(shapely.Polygon(p).area))
                outlines[link - 1] = outline_from_polygon(biggest)
        except FlatarmError as exc:
            raise ConfigError(f"{where} #{i + 1}: {exc}") from None
    return tuple(outlines)
