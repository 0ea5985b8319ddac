"""CAD outlines: closed shapes from DXF files (ezdxf), flattened to a chord tolerance."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.errors import GeometryError
from ..base.io import atomic_path

#: Default largest distance between a flattened arc or spline and its chords (m).
DXF_CHORD_TOLERANCE = 1e-4
_CLOSED_TYPES = ("LWPOLYLINE", "POLYLINE", "CIRCLE", "ELLIPSE", "SPLINE")


def polygons_from_dxf(path: str | Path, *, layer: str | None = None, chord_tolerance: float = DXF_CHORD_TOLERANCE,
                      units_to_m: float | None = None) -> list[np.ndarray]:
    """Closed outlines of a DXF file's modelspace as polygons, each (k, 2) (m).

    Closed polylines (with bulges), circles, ellipses and closed splines are
    read; arcs and curves are flattened so that no chord strays more than
    ``chord_tolerance`` from the curve.  Coordinates are scaled to metres from
    the file's ``$INSUNITS`` (millimetres if unset) unless ``units_to_m`` is
    given.

    Raises
    ------
    GeometryError
        If the file cannot be read or holds no closed outline.
    """
    import ezdxf
    from ezdxf import path as dxfpath

    path = Path(path)
    try:
        doc = ezdxf.readfile(path)
    except (OSError, ezdxf.DXFStructureError) as exc:
        raise GeometryError(f"{path}: cannot read DXF ({exc})") from None
    if units_to_m is None:
        units = doc.header.get("$INSUNITS", 4)
        units_to_m = {1: 0.0254, 2: 0.3048, 4: 1e-3, 5: 1e-2, 6: 1.0}.get(units, 1e-3)
    polys = []
    for entity in doc.modelspace():
        if entity.dxftype() not in _CLOSED_TYPES or (layer is not None and entity.dxf.layer != layer):
            continue
        if entity.dxftype() in ("LWPOLYLINE", "POLYLINE") and not entity.is_closed:
            continue
        if entity.dxftype() == "SPLINE" and not entity.closed:
            continue
        p = dxfpath.make_path(entity)
        pts = np.array([(v.x, v.y) for v in p.flattening(chord_tolerance / units_to_m)]) * units_to_m
        if len(pts) > 1 and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]
        if len(pts) >= 3:
            polys.append(pts)
    if not polys:
        raise GeometryError(f"{path}: no closed outline (closed polyline, circle, ellipse or closed spline)"
                            + (f" on layer {layer!r}" if layer else ""))
    return polys


def write_dxf(path: str | Path, rings: list[np.ndarray], *, layer: str = "SWEPT") -> Path:
    """Write rings (m) as closed LWPOLYLINEs in millimetres to a DXF file, atomically."""
    import ezdxf


    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    msp = doc.modelspace()
    for ring in rings:
        msp.add_lwpolyline((np.asarray(ring) * 1e3).tolist(), close=True, dxfattribs={"layer": layer})
    with atomic_path(path) as tmp:
        doc.saveas(tmp)
    return Path(path)
