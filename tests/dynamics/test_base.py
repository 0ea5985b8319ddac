"""The Motion contract: every registered motion and the equivalent arm follow it; the motion seam has no circle."""

import ast
import pathlib

import numpy as np
import pytest

import flatarm
from flatarm.dynamics.base import MOTION_OPTIONS, Motion
from flatarm.dynamics.equivalent import EquivalentArmMotion
from flatarm.dynamics.gravity import STANDARD_GRAVITY
from flatarm.dynamics.models import MOTIONS, make_motion

DYNAMICS = pathlib.Path(__file__).resolve().parents[2] / "src" / "flatarm" / "dynamics"
#: A velocity against a central difference of the angles over 1e-6 s: the truncation (dt^2 q''' / 6, about 1e-10
#: rad/s here) and the rounding (1e-16 rad / 1e-6 s) well below it.
DIFFERENCE_RAD_S = 1e-6


def _imports(path: pathlib.Path):
    """(module imported within dynamics, whether at the top of the module) for every import of ``path``."""
    tree = ast.parse(path.read_text())
    top = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [node.module or ""] if isinstance(node, ast.ImportFrom) else [a.name for a in node.names]
            local = node.level == 1 if isinstance(node, ast.ImportFrom) else False
            for name in names:
                yield (name.split(".")[0] if local else None), id(node) in top, node.lineno


def test_dynamics_has_no_function_local_import_and_no_import_circle():
    """Issue 20: dynamics <-> motions <-> gravity <-> servo was a circle held open by imports inside functions."""
    graph, local = {}, []
    for path in sorted(DYNAMICS.glob("*.py")):
        graph[path.stem] = set()
        for target, at_top, line in _imports(path):
            if not at_top:
                local.append(f"{path.name}:{line}")
            if target:
                graph[path.stem].add(target)
    assert not local, f"imports inside functions: {local}"
    done, on_path = set(), []

    def visit(module):  # depth first: a module met again on the current path closes a circle
        if module in on_path:
            raise AssertionError(f"import circle: {' -> '.join([*on_path[on_path.index(module):], module])}")
        if module in done:
            return
        on_path.append(module)
        for target in sorted(graph.get(module, ())):
            visit(target)
        on_path.pop()
        done.add(module)

    for module in sorted(graph):
        visit(module)
    assert graph["models"] >= {"closed_form", "ode", "servo", "gravity"}  # the one place that knows every model


@pytest.mark.parametrize("name", list(MOTIONS))
def test_every_registered_motion_follows_the_contract(paper, vertical_paper, name):
    scenario = vertical_paper if name.startswith("vertical") else paper
    options = {"servo-pd": {"servo_gains": (5.0, 0.05)}}.get(name, {})
    options.update({"gravity_m_s2": STANDARD_GRAVITY} if name.startswith("vertical") else {})
    plan = flatarm.plan(scenario)
    motion = make_motion(plan, name, t_after=0.3, **options)
    cls = MOTIONS[name]
    assert isinstance(motion, Motion) and motion.method == name and motion.plan is plan
    assert set(cls.options) <= set(MOTION_OPTIONS) and set(cls.required_options) <= set(cls.options)
    t = np.linspace(0.0, plan.tf + 0.3, 7)
    q, dq = motion.state(t)
    assert q.shape == dq.shape == (7, plan.arm.n_links) and motion.motor_torque(t).shape == (7, plan.arm.n_motors)
    np.testing.assert_array_equal(motion.theta(t), np.cumsum(q, axis=1))
    np.testing.assert_allclose(motion.q([plan.tf])[0], motion.q_end, rtol=0, atol=1e-12)
    assert motion.final_passive_offset().shape == (plan.arm.n_passive,)
    assert motion.residual_amplitude >= 0.0


def test_the_equivalent_arm_is_a_motion_without_plan_or_torques(paper):
    motion = EquivalentArmMotion.of(paper.arm, paper.q_start, paper.q_end, paper.tf)
    assert isinstance(motion, Motion) and motion.plan is None and motion.motor_torque is None
    t = np.linspace(0.05, paper.tf - 0.05, 9)
    step = 1e-6
    difference = (motion.q(t + step) - motion.q(t - step)) / (2 * step)
    np.testing.assert_allclose(motion.dq(t), difference, rtol=0, atol=DIFFERENCE_RAD_S)
    np.testing.assert_array_equal(motion.q([paper.tf])[0], motion.q_end)
    assert not motion.dq_end.any() and motion.residual_amplitude == 0.0 and motion.final_passive_offset().size == 0
