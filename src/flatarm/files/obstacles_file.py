"""Obstacles read from files: ``[[obstacles]]`` tables of a scenario or an obstacles file (checked by the schema),
and DXF drawings (every closed outline)."""

from __future__ import annotations

from pathlib import Path

from ..base.errors import ConfigError, GeometryError
from ..base.io import read_toml
from ..geometry.cad import DXF_CHORD_TOLERANCE, polygons_from_dxf
from ..geometry.obstacles import Obstacle
from .schema import ObstaclesFile, validated


def obstacles_from_config(items, *, where: str, base_dir: Path) -> tuple[Obstacle, ...]:
    """Obstacles from validated ``[[obstacles]]`` tables (:class:`flatarm.files.schema.ObstacleTable`).

    Each is ``polygon_m = [[x, y], ...]`` (m) or ``dxf = "file"`` (every closed
    outline of the file, optional ``layer`` and ``chord_tolerance_m``).
    """
    out: list[Obstacle] = []
    for i, item in enumerate(items):
        name = item.name or f"obstacle {i + 1}"
        try:
            if item.polygon_m is not None:
                out.append(Obstacle(tuple(map(tuple, item.polygon_m)), name))
            else:
                polys = polygons_from_dxf(base_dir / item.dxf, layer=item.layer,
                                          chord_tolerance=item.chord_tolerance_m or DXF_CHORD_TOLERANCE)
                out.extend(Obstacle(tuple(map(tuple, p)), f"{name} #{j + 1}") for j, p in enumerate(polys))
        except GeometryError as exc:
            raise ConfigError(f"{where} #{i + 1}: {exc}") from None
    return tuple(out)


def load_obstacles(path: str | Path) -> tuple[Obstacle, ...]:
    """Obstacles from a TOML file with ``[[obstacles]]`` tables, or from a DXF file (closed outlines)."""
    path = Path(path)
    if path.suffix.lower() == ".dxf":
        return tuple(Obstacle(tuple(map(tuple, p)), f"{path.stem} #{j + 1}")
                     for j, p in enumerate(polygons_from_dxf(path)))
    return obstacles_from_document(read_toml(path), where=str(path), base_dir=path.parent)


def obstacles_from_document(doc: dict, *, where: str, base_dir: Path) -> tuple[Obstacle, ...]:
    """Obstacles from a parsed obstacles file (``[[obstacles]]`` tables), checked by the schema."""
    return obstacles_from_config(validated(ObstaclesFile, doc, where=where).obstacles, where=f"{where} [obstacles]",
                                 base_dir=base_dir)


__all__ = ["load_obstacles", "obstacles_from_config", "obstacles_from_document"]
