"""Shared fixtures: the paper's scenario and arms built from it; the longest files first."""

import numpy as np
import pytest

from flatarm import load_preset

#: The files whose tests take the longest wall time (the docs build, the killed studies and their Dask clusters, the
#: served explorer and its browser, the paper runs): collected first, so that pytest-xdist, which hands each worker
#: whole files in collection order (tools/test: --dist loadfile), starts them first and no worker is left with one at
#: the end while the others idle.
LONGEST_FILES = ("tests/test_docs.py", "tests/analysis/test_study.py", "tests/explorer/test_app.py",
                 "tests/paper/test_report.py", "tests/analysis/test_min_time.py")


def pytest_collection_modifyitems(config, items):
    """Run LONGEST_FILES first (a stable sort: every file's own order is kept)."""
    rank = {name: i for i, name in enumerate(LONGEST_FILES)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))


@pytest.fixture(scope="session")
def paper():
    """The paper preset (Tables 1-2, eq. 20, tf = 0.6 s, k3 = 2.6e-3, zeta = 0.03)."""
    return load_preset("paper")


@pytest.fixture(scope="session")
def prototype():
    return load_preset("prototype")


#: Paper's Table 3 stiffness values (N m/rad) and Table 4 motion times (s).
TABLE3_K = (1.5e-3, 2.5e-3, 4.0e-3, 5.0e-3)
TABLE4_TF = (0.45, 0.55, 0.7, 0.8)
Q_START = np.array([0.0, -np.pi / 3, 0.0])
Q_END = np.array([np.pi, np.pi / 4, 0.0])


def balanced_table1_links():
    """Table 1's links with the counterbalances the mass conditions need (a vertical plane keeps them flat)."""
    import tomllib
    from dataclasses import replace

    from flatarm.files.scenario_file import preset_path
    from flatarm.model.arm import LinkMass, required_counterbalance_masses

    doc = tomllib.loads(preset_path("paper-table1").read_text())
    links = [LinkMass(x["mass_kg"], x["counterbalance_mass_kg"], x["inertia_cog_kg_m2"], x["length_m"],
                      x["cog_distance_m"], x["counterbalance_distance_m"]) for x in doc["arm"]["links"]]
    need = required_counterbalance_masses(links)
    return [link if i == 0 else replace(link, counterbalance_mass=float(need[i])) for i, link in enumerate(links)]


@pytest.fixture(scope="session")
def balanced():
    """Table 1's balanced links, and the arm built from them (k3 = 2.6e-3 N m/rad, zeta = 0.03)."""
    from flatarm.model.arm import Arm

    links = balanced_table1_links()
    return links, Arm.from_links(links, 2.6e-3, damping_ratio=0.03)


@pytest.fixture(scope="session")
def vertical_paper(paper, balanced):
    """The paper's move on the balanced arm in a vertical plane (standard gravity)."""
    from dataclasses import replace

    from flatarm.dynamics.gravity import STANDARD_GRAVITY

    return replace(paper, arm=balanced[1], gravity_m_s2=STANDARD_GRAVITY)


@pytest.fixture(scope="session")
def synthetic_run(tmp_path_factory):
    """A synthetic measured run of the prototype (seed 4); copy it before editing its files."""
    from flatarm.bench.synthetic import synthesize

    return synthesize(tmp_path_factory.mktemp("bench") / "run", seed=4)
