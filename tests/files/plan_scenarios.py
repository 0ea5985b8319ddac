"""Scenarios the trajectory exports are checked on: the paper preset, the balanced arm in a vertical plane, and a
four-link arm with two passive joints (tests/conftest.py has the first two as fixtures)."""

from dataclasses import replace

import numpy as np

from flatarm.model.arm import Arm


def four_link(paper):
    """Two motors and two passive joints (springs 1e-2 and 2.6e-3 N m/rad, zeta = 0.03), the paper's move."""
    arm = Arm.from_inertias([9.8e-3, 5.3e-4, 1.5e-4, 3.5e-5], [1e-2, 2.6e-3], damping_ratio=0.03,
                            lengths=[0.13, 0.13, 0.1, 0.08], name="four-link")
    return replace(paper, name="four-link", arm=arm, q_start=(0.0, -1.0, 0.0, 0.0), q_end=(np.pi, 0.7, 0.0, 0.0))


#: The scenarios every format is checked on: tests/conftest.py's fixtures, and :func:`four_link`.
SCENARIOS = ("paper", "vertical_paper", "four_link")


def scenario_named(name: str, request):
    """The scenario ``name`` of :data:`SCENARIOS` (``request``: the test's pytest request, for the fixtures)."""
    return four_link(request.getfixturevalue("paper")) if name == "four_link" else request.getfixturevalue(name)
