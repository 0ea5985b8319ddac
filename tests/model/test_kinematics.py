"""Forward kinematics: the tip and back end against the joint positions and a closed form."""

import math

import numpy as np
import pytest

from flatarm import Arm
from flatarm.model.arm import Outline
from flatarm.model.kinematics import fused_chain, joint_positions, link_outlines, tip_and_back_end

#: The tip of a two-link chain against its closed form (a few roundings of a cosine and a sum), in m.
CLOSED_FORM_TIP_M = 1e-15

CHAINS = {
    "two links": Arm.from_inertias([1e-2, 2e-3], 2.6e-3, lengths=[0.3, 0.2], back_lengths=[0.0, 0.05]),
    "three links": Arm.from_inertias([1.2e-2, 1.4e-3, 2.6e-4], 2.6e-3, lengths=[0.2, 0.15, 0.12],
                                     back_lengths=[0.0, 0.03, 0.04]),
    "four links, a bar": Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], lengths=[0.1] * 4,
                                           outlines=[Outline.segment(0, 0.1)] * 3 + [Outline.bar(0.02, 0.1, 0.01)]),
}
CHAINS["one fused link"] = fused_chain(CHAINS["two links"])


@pytest.mark.parametrize("name", CHAINS)
def test_tip_and_back_end_are_the_joint_positions(name):
    """Issue 23: summed link by link in rows of samples, the same sums as joint_positions (to the bit)."""
    chain = CHAINS[name]
    q = np.random.default_rng(4).normal(size=(257, chain.n_links)) * 2.0
    theta = np.cumsum(q, axis=1)
    joints = joint_positions(chain.lengths, theta)
    axis = np.stack([np.cos(theta[:, -1]), np.sin(theta[:, -1])], axis=-1)
    tip, back = tip_and_back_end(chain, q)
    assert tip.shape == back.shape == (257, 2)
    np.testing.assert_array_equal(tip, joints[:, -1])
    np.testing.assert_array_equal(back, joints[:, -2] - chain.outlines[-1].back * axis)
    np.testing.assert_array_equal(tip_and_back_end(chain, q[0])[0], tip[:1])  # one configuration, shape (n,)


def test_tip_and_back_end_closed_form():
    """Two links: tip = a1 (cos q1, sin q1) + a2 (cos(q1 + q2), sin(q1 + q2)), back end 0.05 m behind joint 2."""
    chain = CHAINS["two links"]
    q1, q2 = 0.7, -2.1
    tip, back = tip_and_back_end(chain, np.array([[q1, q2]]))
    elbow = 0.3 * np.array([math.cos(q1), math.sin(q1)])
    along = np.array([math.cos(q1 + q2), math.sin(q1 + q2)])
    np.testing.assert_allclose(tip[0], elbow + 0.2 * along, rtol=0, atol=CLOSED_FORM_TIP_M)
    np.testing.assert_allclose(back[0], elbow - 0.05 * along, rtol=0, atol=CLOSED_FORM_TIP_M)
    # the back end is the rearmost point of the last link's outline
    np.testing.assert_allclose(back[0], link_outlines(chain, np.array([[q1, q2]]))[-1][0, 0], atol=CLOSED_FORM_TIP_M)
