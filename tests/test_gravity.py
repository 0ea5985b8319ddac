"""A vertical plane: the general Lagrangian chain against the paper's model, gravity-compensated flat plans."""

import tomllib
from dataclasses import replace

import numpy as np
import pytest

from flatarm.errors import FlatarmError
from flatarm.gravity import joint_space_model, simulate_lagrangian
from flatarm.model import Arm, LinkMass, required_counterbalance_masses
from flatarm.planning import plan_motion
from flatarm.scenario import preset_path


@pytest.fixture(scope="module")
def balanced():
    """Table 1's links with the counterbalances the mass conditions need, and the arm built from them."""
    doc = tomllib.loads(preset_path("paper-table1").read_text())
    links = [LinkMass(x["mass_kg"], x["counterbalance_mass_kg"], x["inertia_cog_kg_m2"], x["length_m"],
                      x["cog_distance_m"], x["counterbalance_distance_m"]) for x in doc["arm"]["links"]]
    need = required_counterbalance_masses(links)
    links = [link if i == 0 else replace(link, counterbalance_mass=float(need[i])) for i, link in enumerate(links)]
    return links, Arm.from_links(links, 2.6e-3, damping_ratio=0.03)


def test_mass_conditions_make_the_general_model_the_papers(balanced):
    links, arm = balanced
    q = np.random.default_rng(0).uniform(-3, 3, (20, 3))
    M, S, G = joint_space_model(links, q, 9.81)
    assert np.abs(M - arm.mass_matrix).max() <= 1e-12 * np.abs(arm.mass_matrix).max()  # constant, eq. (1)
    assert np.abs(G[:, 1:]).max() <= 1e-15  # gravity loads the first joint only
    first_moment = sum(x.mass * x.cog_distance - x.counterbalance_mass * x.counterbalance_distance for x in links[:1]) \
        + sum(x.mass + x.counterbalance_mass for x in links[1:]) * links[0].length
    assert G[:, 0] == pytest.approx(9.81 * first_moment * np.cos(q[:, 0]), rel=1e-12)


def test_compensated_flat_plan_moves_the_vertical_arm_exactly_as_planned(balanced, paper):
    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    x = simulate_lagrangian(plan, links)
    assert np.abs(x[:3] - np.asarray(paper.q_end)).max() < 1e-8  # the bound; measured 8e-12
    assert np.abs(x[3:]).max() < 1e-8
    t = 0.37
    mid = simulate_lagrangian(plan, links, t_end=t)
    assert mid[:3] == pytest.approx(plan.q([t])[0], abs=1e-8)
    # the same torques without gravity's: far off
    plain = simulate_lagrangian(plan, links, torque=lambda tt: plan.torque(np.clip(np.atleast_1d(tt), 0, plan.tf)))
    assert np.abs(plain[:3] - np.asarray(paper.q_end)).max() > 1.0


def test_a_centre_of_mass_offset_leaves_a_residual_that_grows_with_it(balanced, paper):
    links, arm = balanced
    plan = plan_motion(arm, paper.q_start, paper.q_end, paper.tf)
    errors = []
    for offset in (2.5e-4, 5e-4, 1e-3):
        off = links[:2] + [replace(links[2], cog_distance=links[2].cog_distance + offset)]
        errors.append(abs(simulate_lagrangian(plan, off)[2]))
    assert errors[0] > 1e-4  # measured 0.037 rad at 1 mm
    assert errors[1] / errors[0] == pytest.approx(2.0, rel=0.15) and errors[2] / errors[1] == pytest.approx(2.0, rel=0.15)
    with pytest.raises(FlatarmError, match="links: 2 given for an arm of 3 links"):
        simulate_lagrangian(plan, links[:2])
