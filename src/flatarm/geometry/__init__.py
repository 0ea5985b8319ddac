"""Geometry: swept regions and areas, link outlines, obstacles and exports."""

from .convergence import AREA_RTOL, ConvergedArea, converged_swept_area
from .swept import SweptRegion, swept_area, swept_region
from .union import UnionCheckError

__all__ = ["AREA_RTOL", "ConvergedArea", "SweptRegion", "UnionCheckError", "converged_swept_area",
           "swept_area", "swept_region"]
