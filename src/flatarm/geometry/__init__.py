"""Geometry: swept regions and areas, link outlines, obstacles and exports."""

from .swept import (
    AREA_RTOL,
    ConvergedArea,
    SweptRegion,
    UnionCheckError,
    converged_swept_area,
    swept_area,
    swept_region,
)

__all__ = ["AREA_RTOL", "ConvergedArea", "SweptRegion", "UnionCheckError", "converged_swept_area",
           "swept_area", "swept_region"]
