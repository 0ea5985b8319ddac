"""Bodies for model files: the mass conditions hold and the link inertias are flatarm's."""

import numpy as np
import pytest

from flatarm import load_preset
from flatarm.base.errors import FlatarmError
from flatarm.files.bodies import (
    balanced_bodies,
    bodies_of,
    body_from_link,
    chain_inertias,
    check_balanced,
    mass_condition_offsets,
)
from flatarm.model.arm import Arm

from ..conftest import balanced_table1_links

#: Rounding of a few products and sums of numbers of order one (relative).
RTOL = 1e-13


def _four_link_arm():
    return Arm.from_inertias([2e-2, 4e-3, 9e-4, 1e-4], [3e-3, 1e-3], lengths=[0.2, 0.15, 0.1, 0.07], damping_ratio=0.05)


@pytest.mark.parametrize("arm", [load_preset("paper").arm, load_preset("prototype").arm, _four_link_arm()],
                         ids=["paper", "prototype", "four-link"])
def test_balanced_bodies_meet_the_conditions_and_the_inertias(arm):
    bodies = balanced_bodies(arm)
    np.testing.assert_allclose(chain_inertias(bodies), arm.inertias, rtol=RTOL)
    assert np.abs(mass_condition_offsets(bodies)[1:]).max() < RTOL * max(arm.lengths)
    assert all(b.mass > 0 and b.inertia_zz > 0 for b in bodies)
    check_balanced(bodies, where="test")


def test_balanced_links_become_their_own_bodies():
    arm = Arm.from_links(balanced_table1_links(), 2.6e-3, damping_ratio=0.03)
    bodies = bodies_of(arm)
    link = arm.links[1]
    assert bodies[1].mass == pytest.approx(link.mass + link.counterbalance_mass, rel=RTOL)
    assert bodies[1] == body_from_link(link)
    np.testing.assert_allclose(chain_inertias(bodies), arm.inertias, rtol=RTOL)


def test_unbalanced_links_get_the_balanced_equivalent_with_a_warning():
    arm = load_preset("paper-table1").arm
    with pytest.warns(UserWarning, match="mass conditions"):
        bodies = bodies_of(arm)
    np.testing.assert_allclose(chain_inertias(bodies), arm.inertias, rtol=RTOL)


def test_an_unbalanced_chain_is_named():
    bodies = list(balanced_bodies(load_preset("paper").arm))
    from dataclasses import replace
    bodies[1] = replace(bodies[1], com=(0.0, 0.01))
    with pytest.raises(FlatarmError, match=r"links 2\.\.3 .* joint 2"):
        check_balanced(bodies, where="arm.xml")
