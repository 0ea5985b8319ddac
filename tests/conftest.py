"""Shared fixtures: the paper's scenario and arms built from it."""

import numpy as np
import pytest

from flatarm import load_preset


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


@pytest.fixture(scope="session")
def synthetic_run(tmp_path_factory):
    """A synthetic measured run of the prototype (seed 4); copy it before editing its files."""
    from flatarm.bench.synthetic import synthesize

    return synthesize(tmp_path_factory.mktemp("bench") / "run", seed=4)
