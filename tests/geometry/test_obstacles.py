"""Obstacles: collision, intersection area, clearance, first contact; TOML and DXF input."""

import math

import numpy as np
import pytest
import shapely

from flatarm import ConfigError, FlatarmError
from flatarm.files.obstacles_file import load_obstacles
from flatarm.geometry.obstacles import Obstacle, collision_report
from flatarm.geometry.swept import swept_region


def rotating_rod(t):
    """A rod 0..0.2 m rotating about the origin at 1 rad/s: list of (N, 2, 2) outlines."""
    u = np.stack([np.cos(t), np.sin(t)], axis=-1)
    return [np.stack([0 * u, 0.2 * u], axis=1)]


def test_clear_and_colliding():
    t = np.linspace(0, math.pi / 2, 400)
    region = swept_region(links=rotating_rod(t)).geometry
    far = Obstacle(((0.3, 0.0), (0.4, 0.0), (0.4, 0.1), (0.3, 0.1)))
    rep = collision_report([far], region, rotating_rod, t)
    assert not rep.collision and rep.first_contact_time is None
    assert rep.min_clearance == pytest.approx(0.1, abs=1e-9)
    # the rod first meets the corner (0.1, 0.05) of this box, at t = atan2(0.05, 0.1)
    box = Obstacle(((0.05, 0.05), (0.1, 0.05), (0.1, 0.3), (0.05, 0.3)))
    rep = collision_report([box], region, rotating_rod, t)
    assert rep.collision and rep.min_clearance == 0.0
    assert rep.first_contact_time == pytest.approx(math.atan2(0.05, 0.1), abs=2e-6)
    exact = shapely.intersection(region, box.geometry).area
    assert rep.intersection_area == pytest.approx(exact)


def test_obstacles_from_toml_and_dxf(tmp_path):
    import ezdxf

    toml = tmp_path / "cell.toml"
    toml.write_text('[[obstacles]]\nname = "post"\npolygon_m = [[0.1, 0.1], [0.2, 0.1], [0.2, 0.2]]\n')
    obs = load_obstacles(toml)
    assert obs[0].name == "post" and obs[0].geometry.area == pytest.approx(0.005)
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4  # mm
    doc.modelspace().add_circle((100, 0), 20)
    doc.modelspace().add_lwpolyline([(0, 0), (50, 0), (50, 50)], close=True)
    path = tmp_path / "cell.dxf"
    doc.saveas(path)
    obs = load_obstacles(path)
    areas = sorted(o.geometry.area for o in obs)
    assert areas[0] == pytest.approx(0.05 * 0.05 / 2, rel=1e-9)
    # flattened with chords at most 0.1 mm from the arc: the area lost is below perimeter * 0.1 mm
    deficit = math.pi * 0.02 ** 2 - areas[1]
    assert 0 < deficit < 2 * math.pi * 0.02 * 1e-4


def test_bad_obstacles(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[obstacles]]\npolygon_m = [[0, 0], [1, 1], [1, 0], [0, 1]]\n')
    with pytest.raises(FlatarmError, match="'obstacle 1': polygon is self-intersecting"):
        load_obstacles(bad)
    bad.write_text('[[obstacles]]\npolgon_m = [[0, 0]]\n')
    with pytest.raises(ConfigError, match="unknown key 'polgon_m'"):
        load_obstacles(bad)


def test_simulate_with_obstacles(tmp_path, capsys):
    import json

    from flatarm.cli import main

    cell = tmp_path / "cell.toml"
    cell.write_text('[[obstacles]]\npolygon_m = [[-0.05, 0.30], [0.05, 0.30], [0.05, 0.40], [-0.05, 0.40]]\n'
                    '[[obstacles]]\npolygon_m = [[0.5, 0.5], [0.6, 0.5], [0.6, 0.6]]\n')
    assert main(["simulate", "--json", "--obstacles", str(cell)]) == 0
    out = json.loads(capsys.readouterr().out)
    # the exact plan at k3 = 2.6e-3 reaches y = 0.34 m near x = 0 (Figure 7): it hits the first box
    assert out["collision"] is True and out["min_clearance_m"] == 0.0
    assert 0.0 < out["first_contact_s"] < 0.6
    assert 0 < out["intersection_area_m2"] < 0.1 * 0.1  # part of the 0.1 m box


def _dense(outlines_at, obstacle, tf, n=200_001):
    """Distances on a dense uniform sampling (an independent check, 3 microseconds apart)."""
    from flatarm.geometry.clearance import distances

    t = np.linspace(0.0, tf, n)
    return t, np.concatenate([distances(outlines_at, obstacle.geometry, t[i:i + 20_000])
                              for i in range(0, n, 20_000)])


def test_clearance_of_the_continuous_motion(paper):
    """Issue 10: min_clearance_m was the samples' minimum (26.31 mm against 26.02 mm), on the unsafe side."""
    from flatarm import evaluate
    from flatarm.model.kinematics import link_outlines

    box = Obstacle(((0.17, 0.22), (0.21, 0.22), (0.21, 0.26), (0.17, 0.26)))
    ev = evaluate(paper, obstacles=(box,), equivalent=False)
    _, d = _dense(lambda tt: link_outlines(paper.arm, ev.motion.q(tt)), box, paper.tf)
    assert not ev.collision.collision
    assert d.min() - 1e-7 <= ev.collision.min_clearance <= d.min()
    assert abs(ev.collision.min_clearance - d.min()) < 1e-5


def test_first_contact_is_a_contact(paper):
    """Issue 10: the bisection reported 0.471 s, when the links were still clear (contact at 0.498 s)."""
    from flatarm import evaluate
    from flatarm.geometry.clearance import distances
    from flatarm.model.kinematics import link_outlines

    rod = Obstacle(((-0.05, 0.20), (0.05, 0.20), (0.05, 0.2005), (-0.05, 0.2005)))  # thinner than a sample step
    ev = evaluate(paper, obstacles=(rod,), equivalent=False)
    outlines_at = lambda tt: link_outlines(paper.arm, ev.motion.q(tt))
    t, d = _dense(outlines_at, rod, paper.tf)
    dense_first = t[np.argmax(d == 0)]
    contact = ev.collision.first_contact_time
    assert abs(contact - dense_first) < 1e-4
    assert distances(outlines_at, rod.geometry, np.array([contact]))[0] < 1e-12  # the links do touch then
    assert ev.collision.collision and ev.collision.min_clearance == 0.0
