"""Link outlines read from a scenario's ``[[arm.outlines]]`` tables: bars, polygons and DXF drawings."""

from __future__ import annotations

from pathlib import Path

import shapely

from ..base.errors import ConfigError, FlatarmError
from ..geometry.cad import DXF_CHORD_TOLERANCE, polygons_from_dxf
from ..geometry.outlines import outline_from_polygon
from ..model.arm import Outline


def outlines_from_config(items, arm, back_lengths, *, where: str, base_dir: Path) -> tuple[Outline, ...]:
    """Replace link outlines from validated ``[[arm.outlines]]`` tables (:class:`flatarm.files.schema.OutlineTable`).

    Each table names ``link`` (1-based) and one of ``width_m`` (a bar of that
    width around the link's segment), ``polygon_m`` (points in the link frame)
    or ``dxf`` (a file, optional ``layer`` and ``chord_tolerance_m``; the
    largest closed outline is used).
    """
    outlines = list(arm.outlines)
    for i, item in enumerate(items):
        if item.link > arm.n_links:
            raise ConfigError(f"{where} #{i + 1}: link = {item.link} must be an integer in [1, {arm.n_links}]")
        k = item.link - 1
        try:
            if item.width_m is not None:
                outlines[k] = Outline.bar(back_lengths[k], arm.lengths[k], item.width_m)
            elif item.polygon_m is not None:
                outlines[k] = outline_from_polygon(item.polygon_m)
            else:
                polys = polygons_from_dxf(base_dir / item.dxf, layer=item.layer,
                                          chord_tolerance=item.chord_tolerance_m or DXF_CHORD_TOLERANCE)
                outlines[k] = outline_from_polygon(max(polys, key=lambda p: abs(shapely.Polygon(p).area)))
        except FlatarmError as exc:
            raise ConfigError(f"{where} #{i + 1}: {exc}") from None
    return tuple(outlines)


__all__ = ["outlines_from_config"]
