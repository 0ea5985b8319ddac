"""Export a swept region as GeoJSON, SVG and DXF."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely

from ..base.io import write_text
from .cad import write_dxf
from .swept import rings_to_geometry


def write_region(rings: list[np.ndarray], stem: str | Path) -> list[Path]:
    """Write ``stem.geojson`` (m), ``stem.svg`` (mm, y up) and ``stem.dxf`` (mm); returns the paths."""
    stem = Path(stem)
    geom = rings_to_geometry(rings)
    feature = {"type": "FeatureCollection", "features": [{
        "type": "Feature", "properties": {"area_m2": float(geom.area), "units": "m"},
        "geometry": json.loads(shapely.to_geojson(geom))}]}
    files = [write_text(stem.with_suffix(".geojson"), json.dumps(feature) + "\n")]
    minx, miny, maxx, maxy = (np.array(geom.bounds) * 1e3) if not geom.is_empty else (0, 0, 1, 1)
    pad = 0.05 * max(maxx - minx, maxy - miny, 1e-9)
    paths = []
    for r in rings:
        r = np.asarray(r) * 1e3
        paths.append("M " + " L ".join(f"{x:.4f},{-y:.4f}" for x, y in r) + " Z")
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{minx - pad:.3f} {-maxy - pad:.3f} '
           f'{maxx - minx + 2 * pad:.3f} {maxy - miny + 2 * pad:.3f}" width="{maxx - minx + 2 * pad:.1f}mm" '
           f'height="{maxy - miny + 2 * pad:.1f}mm">\n'
           f'<path d="{" ".join(paths)}" fill="#9ecae1" stroke="#3182bd" stroke-width="0.3" '
           'fill-rule="nonzero"/>\n</svg>\n')
    files.append(write_text(stem.with_suffix(".svg"), svg))
    files.append(write_dxf(stem.with_suffix(".dxf"), rings))
    return files
