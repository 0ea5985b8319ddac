"""Link outlines from DXF, polygon and bar shapes; region exports."""

import json
import math

import numpy as np
import pytest

from flatarm import Outline, load_scenario
from flatarm.geometry.cad import polygons_from_dxf
from flatarm.geometry.export import write_region
from flatarm.scenario import preset_path


def test_dxf_spline_and_bulge_flattening(tmp_path):
    import ezdxf

    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    # a stadium: two half circles by bulges (bulge 1 = 180 degrees), radius 10 mm, straight 80 mm
    doc.modelspace().add_lwpolyline([(0, -10, 0, 0, 0), (80, -10, 0, 0, 1), (80, 10, 0, 0, 0), (0, 10, 0, 0, 1)],
                                    format="xyseb", close=True)
    path = tmp_path / "link.dxf"
    doc.saveas(path)
    (poly,) = polygons_from_dxf(path, chord_tolerance=1e-5)
    import shapely

    exact = 0.08 * 0.02 + math.pi * 0.01 ** 2
    assert shapely.Polygon(poly).area == pytest.approx(exact, rel=2e-3)


def test_outlines_in_config(tmp_path):
    text = preset_path("paper").read_text() + (
        "\n[[arm.outlines]]\nlink = 3\nwidth_m = 0.01\n"
        "\n[[arm.outlines]]\nlink = 1\npolygon_m = [[0, -0.01], [0.13, -0.005], [0.13, 0.005], [0, 0.01]]\n")
    text = text.replace("[spring]", "[spring]")  # outlines belong to [arm]: keep them before [spring]
    head, spring = text.split("[spring]", 1)
    spring, extra = spring.split("\n[[arm.outlines]]", 1)
    cfg = tmp_path / "arm.toml"
    cfg.write_text(head + "[[arm.outlines]]" + extra + "\n[spring]" + spring)
    s = load_scenario(cfg)
    assert len(s.arm.outlines[2].points) == 4 and len(s.arm.outlines[0].points) == 4
    from flatarm import evaluate

    wide = evaluate(s, samples=50).area.area
    thin = evaluate(s.__class__(**{**s.__dict__, "arm": s.arm.__class__(**{**s.arm.__dict__, "outlines": (
        Outline.segment(0, 0.13), Outline.segment(0.01, 0.13), Outline.segment(0.08, 0.08))})}), samples=50).area.area
    assert wide > thin


def test_region_exports(tmp_path):
    ring = np.array([[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]])
    files = write_region([ring], tmp_path / "r")
    assert [f.suffix for f in files] == [".geojson", ".svg", ".dxf"]
    gj = json.loads(files[0].read_text())
    assert gj["features"][0]["properties"]["area_m2"] == pytest.approx(0.01)
    (back,) = polygons_from_dxf(files[2])
    assert back == pytest.approx(ring, abs=1e-9)
    assert "<path" in files[1].read_text()
