"""Obstacles in the work cell: collision, intersection area, clearance, first contact."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable

import numpy as np
import shapely

from ..errors import ConfigError, GeometryError



@dataclass(frozen=True)
class Obstacle:
    """A polygonal obstacle (m)."""

    polygon: tuple[tuple[float, float], ...]
    name: str = ""

    def __post_init__(self) -> None:
        pts = np.asarray(self.polygon, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 or not np.all(np.isfinite(pts)):
            raise GeometryError(f"obstacle {self.name!r} needs at least 3 finite (x, y) points, got shape {pts.shape}")
        if not shapely.Polygon(pts).is_valid:
            raise GeometryError(f"obstacle {self.name!r}: polygon is self-intersecting")
        object.__setattr__(self, "polygon", tuple(map(tuple, pts.tolist())))

    @property
    def geometry(self) -> shapely.Polygon:
        """The obstacle as a shapely polygon."""
        return shapely.Polygon(self.polygon)


def obstacles_from_config(items, *, where: str, base_dir: Path) -> tuple[Obstacle, ...]:
    """Obstacles from validated ``[[obstacles]]`` tables (:class:`flatarm.schema.ObstacleTable`).

    Each is ``polygon_m = [[x, y], ...]`` (m) or ``dxf = "file"`` (every closed
    outline of the file, optional ``layer`` and ``chord_tolerance_m``).
    """
    from .cad import DXF_CHORD_TOLERANCE, polygons_from_dxf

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
    from ..io import read_toml
    from .cad import polygons_from_dxf

    path = Path(path)
    if path.suffix.lower() == ".dxf":
        return tuple(Obstacle(tuple(map(tuple, p)), f"{path.stem} #{j + 1}")
                     for j, p in enumerate(polygons_from_dxf(path)))
    return obstacles_from_document(read_toml(path), where=str(path), base_dir=path.parent)


def obstacles_from_document(doc: dict, *, where: str, base_dir: Path) -> tuple[Obstacle, ...]:
    """Obstacles from a parsed obstacles file (``[[obstacles]]`` tables), checked by the schema."""
    from ..schema import ObstaclesFile, validated

    return obstacles_from_config(validated(ObstaclesFile, doc, where=where).obstacles, where=f"{where} [obstacles]",
                                 base_dir=base_dir)


@dataclass(frozen=True)
class CollisionReport:
    """How a motion meets the obstacles.

    Attributes
    ----------
    collision : bool
    intersection_area : float
        Area of the swept region inside obstacles (m^2).
    min_clearance : float
        Smallest distance between any link and any obstacle over the continuous motion (m), at most
        1e-7 m above the true minimum; 0 on contact.
    min_clearance_time : float
        When it occurs (s).
    first_contact_time : float or None
        A time at which a link touches an obstacle, at most 1e-6 s after the first contact (s).
    """

    collision: bool
    intersection_area: float
    min_clearance: float
    min_clearance_time: float
    first_contact_time: float | None


def collision_report(
    obstacles, region_geometry, outlines_at: Callable[[np.ndarray], list[np.ndarray]], t: np.ndarray,
) -> CollisionReport:
    """Collision, intersection area, clearance and first contact of a continuous motion.

    The clearance and the first contact are those of the continuous motion,
    found from the samples ``t`` by bisection with a bound on how fast the
    links move (see :mod:`flatarm.geometry.clearance`), not the samples' own.

    Parameters
    ----------
    obstacles : sequence of Obstacle
    region_geometry : shapely geometry
        The swept region (m).
    outlines_at : callable
        ``outlines_at(t)`` -> list of (N, k_l, 2) link outlines (m).
    t : ndarray, shape (N,)
        Sample times spanning the motion, increasing (s).

    Returns
    -------
    CollisionReport
    """
    from .clearance import first_contact, minimum_clearance, outline_distances, vertex_speed

    if not obstacles:
        raise GeometryError("collision_report needs at least one obstacle")
    cell = shapely.union_all([o.geometry for o in obstacles])
    shapely.prepare(cell)
    inter = float(shapely.intersection(region_geometry, cell).area)
    sampled = outlines_at(t)
    speed, d = vertex_speed(sampled, t), outline_distances(sampled, cell)
    contact = first_contact(outlines_at, cell, t, d, speed)
    clearance, when = (0.0, contact) if contact is not None else minimum_clearance(outlines_at, cell, t, d, speed)
    return CollisionReport(
        collision=bool(contact is not None or inter > 0),
        intersection_area=inter,
        min_clearance=clearance,
        min_clearance_time=float(when),
        first_contact_time=contact,
    )
