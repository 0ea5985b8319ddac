"""Link outlines from configuration: segments, bars with a width, polygons, DXF shapes."""

from __future__ import annotations

import numpy as np
import shapely

from ..base.errors import FlatarmError
from ..model.arm import Outline


def outline_from_polygon(points) -> Outline:
    """A polygon outline in the link frame (m); must be simple."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise FlatarmError(f"polygon outline needs at least 3 (x, y) points, got shape {pts.shape}")
    if not shapely.Polygon(pts).is_valid:
        raise FlatarmError("polygon outline is self-intersecting")
    return Outline(tuple(map(tuple, pts.tolist())))
