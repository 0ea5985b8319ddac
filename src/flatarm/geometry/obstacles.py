"""Obstacles in the work cell: collision, intersection area, clearance, first contact."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely

from ..base.errors import GeometryError
from .clearance import first_contact, minimum_clearance, outline_distances, vertex_speed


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
