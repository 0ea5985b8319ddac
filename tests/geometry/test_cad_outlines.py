"""Link outlines from DXF, polygon and bar shapes; region exports."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from flatarm import Outline, load_scenario
from flatarm.files.scenario_file import preset_path
from flatarm.geometry.cad import polygons_from_dxf
from flatarm.geometry.export import write_region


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
    segments = (Outline.segment(0, 0.13), Outline.segment(0.01, 0.13), Outline.segment(0.08, 0.08))
    thin = evaluate(replace(s, arm=replace(s.arm, outlines=segments)), samples=50).area.area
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


def bar_turning_area(L, w, turn=math.pi / 2):
    """Exact area swept by the bar [0, L] x [-w/2, w/2] turning by ``turn`` (<= pi/2) about the origin.

    In polar coordinates a circle of radius r meets the bar in angles [-b, b] (r <= L, b = asin(w / 2r), or
    pi/2 for r <= w/2) or in [a, b] and [-b, -a] (L < r <= R, a = acos(L / r)); turning adds ``turn`` to the
    covered angle: area = int r * extent(r) dr.
    """
    from scipy.integrate import quad

    R = math.hypot(L, w / 2)

    def extent(r):
        if r <= w / 2:
            return math.pi + turn
        if r <= L:
            return 2 * math.asin(w / (2 * r)) + turn
        a, b = math.acos(L / r), math.asin(w / (2 * r))
        return 2 * b + turn if turn - a >= a else 2 * (b - a + turn)

    return sum(quad(lambda r: r * extent(r), lo, hi, limit=200)[0] for lo, hi in ((0, w / 2), (w / 2, L), (L, R)))


def test_polygon_link_against_closed_form():
    """A bar of width w turning 90 degrees about the middle of its short side (first pose + edges' sweep)."""
    from flatarm.geometry import swept_area

    L, w, n = 0.1, 0.02, 800
    bar = np.array([[0, -w / 2], [L, -w / 2], [L, w / 2], [0, w / 2]])
    ang = np.linspace(0, math.pi / 2, n)
    poses = np.stack([bar @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]]) for a in ang])
    exact = bar_turning_area(L, w)
    # chords under-estimate by at most dtheta^2 / 6 of the area
    assert exact * (1 - (math.pi / 2 / (n - 1)) ** 2 / 6) <= swept_area(links=[poses]) <= exact * (1 + 1e-9)


def test_dxf_link_outline_in_config(tmp_path):
    import ezdxf

    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_lwpolyline([(-80, -5), (80, -5), (80, 5), (-80, 5)], close=True)
    doc.saveas(tmp_path / "link3.dxf")
    text = preset_path("paper").read_text().replace(
        "n_passive = 1", 'n_passive = 1\n\n[[arm.outlines]]\nlink = 3\ndxf = "link3.dxf"\n')
    (tmp_path / "arm.toml").write_text(text)
    s = load_scenario(tmp_path / "arm.toml")
    assert np.asarray(s.arm.outlines[2].points) == pytest.approx(
        np.array([[-0.08, -0.005], [0.08, -0.005], [0.08, 0.005], [-0.08, 0.005]]))
