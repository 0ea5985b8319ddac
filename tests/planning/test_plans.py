"""Flat-output planning: boundary conditions (eq. 21-22), torques (eq. 17, 19, exact), IK."""

import math

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

import flatarm
from flatarm import Arm, FlatarmError, ReachError, inverse_kinematics, plan_motion
from flatarm.planning.plans import rest_to_rest_polynomial

from ..conftest import Q_END, Q_START

#: Torques must match an independent inverse-dynamics evaluation to this relative accuracy (issue 2).
INVERSE_DYNAMICS_RTOL = 1e-9


@pytest.mark.parametrize("order", [1, 2, 5, 7])
def test_rest_to_rest_polynomial(order):
    c = rest_to_rest_polynomial(order)
    assert len(c) == 2 * order + 2
    assert P.polyval(0.0, c) == 0.0
    assert P.polyval(1.0, c) == pytest.approx(1.0, abs=1e-12)
    for r in range(1, order + 1):
        d = P.polyder(c, r)
        assert abs(P.polyval(0.0, d)) < 1e-9 and abs(P.polyval(1.0, d)) < 1e-8 * math.factorial(2 * order)


@pytest.mark.parametrize("model", ["exact", "paper"])
def test_boundary_conditions_eq21_22(paper, model):
    plan = flatarm.plan(paper.with_changes(damping_model=model))
    t = np.array([0.0, plan.tf])
    y = plan.flat_outputs(t)
    # y1 = q1 + q2 + q3 and y2 = q1 at both ends
    assert y[0] == pytest.approx([Q_START.sum(), Q_START[0]], abs=1e-12)
    assert y[1] == pytest.approx([Q_END.sum(), Q_END[0]], abs=1e-9)
    for order in (1, 2):
        assert np.abs(plan.q(t, order)).max() < 1e-7
    assert plan.q(t)[:, 2] == pytest.approx([0, 0], abs=1e-9)
    # degree 11 and 5 (eq. 21-22); y1 = theta_3 in the paper model is exactly the degree-11 step
    assert len(plan.z_coef) == 12


def test_exact_torques_equal_inverse_dynamics(paper):
    for k in (1.5e-3, 2.6e-3, 5e-3):
        plan = flatarm.plan(paper.with_changes(stiffness=k))
        t = np.linspace(0, plan.tf, 301)
        residual = plan.inverse_dynamics_residual(t)
        scale = np.abs(plan.torque(t)).max()
        assert np.abs(residual).max() < INVERSE_DYNAMICS_RTOL * scale


def test_paper_torques_are_eq17_eq19(paper):
    """Eq. (17) and (19) written out independently from the degree-11 and degree-5 flat outputs."""
    plan = flatarm.plan(paper.with_changes(damping_model="paper"))
    arm, tf = plan.arm, plan.tf
    I1, I2, I3 = arm.inertias
    k, c = arm.stiffness[0], arm.damping[0]
    u = np.linspace(0, 1, 101)
    # only derivatives of order >= 2 enter: the constant offsets do not matter
    y1 = (Q_END.sum() - Q_START.sum()) * rest_to_rest_polynomial(5)
    y2 = (Q_END[0] - Q_START[0]) * rest_to_rest_polynomial(2)
    d = lambda poly, r: P.polyval(u, P.polyder(poly, r)) / tf ** r
    tau2 = I2 * d(y1, 2) + I3 * (I2 - I3) / k * d(y1, 4) - c * I3 * (I2 - I3) / k ** 2 * d(y1, 5)
    tau1 = tau2 + (I1 - I2) * d(y2, 2)
    got = plan.torque(u * tf)
    assert got[:, 1] == pytest.approx(tau2, rel=1e-9, abs=1e-12)
    assert got[:, 0] == pytest.approx(tau1, rel=1e-9, abs=1e-12)


def test_paper_model_leaves_a_passive_mismatch(paper):
    """The Taylor model's planned q3 misses row 3 of eq. (1) by exactly (c^2 I3* / k^2) y1^(4).

    With q3 = -(I3*/k)(y1^(2) - (c/k) y1^(3)), row 3 gives
    I3* y1^(2) + c q3' + k q3 = (c^2 I3* / k^2) y1^(4): the term the first-order
    expansion of 1/(k + c s) drops.
    """
    plan = flatarm.plan(paper.with_changes(damping_model="paper"))
    t = np.linspace(0, plan.tf, 601)
    res = plan.inverse_dynamics_residual(t)
    k, c, I3 = plan.arm.stiffness[0], plan.arm.damping[0], plan.arm.inertias[2]
    expected = c ** 2 * I3 / k ** 2 * plan.theta(t, 4)[:, 2]
    assert np.abs(res[:, :2]).max() < 1e-12
    assert res[:, 2] == pytest.approx(expected, rel=1e-8, abs=1e-15)
    # about 1 % of the spring torque for the paper's settings
    assert np.abs(res[:, 2]).max() / (k * np.abs(plan.q(t)[:, 2]).max()) == pytest.approx(0.0105, rel=0.01)


def test_multi_passive_exact_plan_is_exact():
    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], damping_ratio=0.05, lengths=[0.1] * 4)
    plan = plan_motion(arm, [0, 0.2, 0, 0], [1.0, -0.5, 0, 0], 0.8, smoothness=(7, 2))
    t = np.linspace(0, plan.tf, 201)
    assert np.abs(plan.inverse_dynamics_residual(t)).max() < INVERSE_DYNAMICS_RTOL * np.abs(plan.torque(t)).max()
    assert plan.q([plan.tf])[0] == pytest.approx([1.0, -0.5, 0, 0], abs=1e-9)
    with pytest.raises(FlatarmError, match="smoothness"):
        plan_motion(arm, [0, 0.2, 0, 0], [1.0, -0.5, 0, 0], 0.8, smoothness=(4, 2))
    with pytest.raises(FlatarmError, match=r"paper.*one passive joint"):
        plan_motion(arm, [0, 0.2, 0, 0], [1.0, -0.5, 0, 0], 0.8, damping_model="paper", smoothness=(7, 2))


def test_plan_outside_motion_is_at_rest(paper):
    plan = flatarm.plan(paper)
    q = plan.q([-1.0, plan.tf + 1.0])
    assert q[0] == pytest.approx(Q_START) and q[1] == pytest.approx(Q_END)
    assert np.all(plan.torque([-1.0, 10.0]) == 0)


@pytest.mark.parametrize("bad, match", [
    (dict(tf=0.0), "tf = 0.0 must be finite and > 0"),
    (dict(tf=float("nan")), "tf"),
    (dict(q_start=[0, 0, 0.1]), "passive joints"),
    (dict(q_start=[0, 0]), "q_start needs 3"),
    (dict(damping_model="taylor"), "damping_model"),
])
def test_bad_plan_input(paper, bad, match):
    kw = dict(q_start=Q_START, q_end=Q_END, tf=0.6)
    kw.update(bad)
    with pytest.raises(FlatarmError, match=match):
        plan_motion(paper.arm, kw.pop("q_start"), kw.pop("q_end"), kw.pop("tf"), **kw)


@pytest.mark.parametrize("elbow", ["ccw", "cw"])
def test_inverse_kinematics_roundtrip(paper, elbow):
    from flatarm.model.kinematics import tip_and_back_end

    tip = np.array([0.12, 0.2])
    q = inverse_kinematics(paper.arm, tip, elbow=elbow)
    assert (q[1] > 0) == (elbow == "ccw")
    got, _ = tip_and_back_end(paper.arm, q[None, :])
    assert got[0] == pytest.approx(tip, abs=1e-12)


def test_inverse_kinematics_out_of_reach(paper):
    with pytest.raises(ReachError, match=r"reachable distances are \[0\.08, 0\.34\] m"):
        inverse_kinematics(paper.arm, [0.5, 0.0])


def test_inverse_kinematics_three_motors():
    from flatarm.model.kinematics import tip_and_back_end

    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3], lengths=[0.1, 0.1, 0.08, 0.05], n_passive=1)
    q = inverse_kinematics(arm, [0.15, 0.12], elbow="cw", orientation=0.7)
    tip, _ = tip_and_back_end(arm, q[None, :])
    assert tip[0] == pytest.approx([0.15, 0.12], abs=1e-12)
    assert np.cumsum(q)[-1] == pytest.approx(0.7) and q[1] < 0 and q[3] == 0
    with pytest.raises(FlatarmError, match="orientation"):
        inverse_kinematics(arm, [0.15, 0.12])


def test_plans_compare_by_value(paper):
    """Issue 10: frozen dataclasses holding arrays made Plan == Plan raise."""
    assert flatarm.plan(paper) == flatarm.plan(paper)
    assert flatarm.plan(paper) != flatarm.plan(paper.with_changes(tf=0.7))


# ---------------------------------------------------------------------------
# issue 10: the constraint-based planner


def test_rest_to_rest_through_the_planner_is_unchanged(paper):
    """With no free terms the planner's plan is the analytic rest-to-rest step, to the last bit."""
    from flatarm.planning.plans import flat_planner, plan_from, rest_to_rest_step

    plan = plan_from(*(lambda p: (p, p.solve()))(flat_planner(paper.arm, paper.q_start, paper.q_end, paper.tf)))
    theta0, theta1 = np.cumsum(paper.q_start)[-1], np.cumsum(paper.q_end)[-1]
    expected = (theta1 - theta0) * rest_to_rest_step(5)
    expected[0] += theta0
    np.testing.assert_array_equal(plan.z_coef, expected)
    assert plan == flatarm.plan(paper)


@pytest.mark.parametrize("model", ["exact", "paper"])
def test_interior_condition_through_the_planner_api(paper, model):
    """Issue 10: a via-point-shaped condition added with no change outside planning, hit to 1e-9 rad."""
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.planning.plans import flat_planner, plan_from

    planner = flat_planner(paper.arm, paper.q_start, paper.q_end, paper.tf, damping_model=model, free=(3, 1))
    planner.add(planner.joint_row(1, 0.2), 0.3, "q2 at 0.2 s")
    planner.add(planner.joint_row(0, 0.35), 1.2, "q1 at 0.35 s")
    planner.add(planner.joint_row(2, 0.35, order=1), 0.0, "q3 at rest at 0.35 s")
    plan = plan_from(planner, planner.solve())
    np.testing.assert_allclose(plan.q([0.2])[0, 1], 0.3, atol=1e-12)
    np.testing.assert_allclose(plan.q([0.35])[0, 0], 1.2, atol=1e-12)
    if model == "exact":  # the simulated arm passes there too, and still ends at rest at the target
        motion = ClosedFormMotion(plan)
        assert abs(motion.q([0.2])[0, 1] - 0.3) < 1e-9 and abs(motion.q([0.35])[0, 0] - 1.2) < 1e-9
        assert abs(motion.q([0.35], )[0, 2] - plan.q([0.35])[0, 2]) < 1e-9
        assert np.abs(motion.q_end - plan.q_end).max() < 1e-9


def test_interior_condition_two_passive_joints():
    from flatarm import Arm
    from flatarm.dynamics.simulation import ClosedFormMotion
    from flatarm.planning.plans import flat_planner, plan_from

    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], damping_ratio=0.05, lengths=[0.1] * 4)
    planner = flat_planner(arm, [0, 0.2, 0, 0], [1.0, -0.5, 0, 0], 0.8, smoothness=(7, 2), free=(2, 0))
    planner.add(planner.joint_row(3, 0.4), 0.05, "q4 at 0.4 s")
    motion = ClosedFormMotion(plan_from(planner, planner.solve()))
    assert abs(motion.q([0.4])[0, 3] - 0.05) < 1e-9
    assert np.abs(motion.q_end - [1.0, -0.5, 0, 0]).max() < 1e-9


def test_conflicting_conditions_are_named(paper):
    from flatarm.planning.planner import ConditionError
    from flatarm.planning.plans import flat_planner

    planner = flat_planner(paper.arm, paper.q_start, paper.q_end, paper.tf, free=(2, 0))
    planner.add(planner.joint_row(1, 0.2), 0.3, "via A")
    planner.add(planner.joint_row(1, 0.2), 0.4, "via B")
    with pytest.raises(ConditionError, match="'via B' contradicts 'via A'"):
        planner.solve()
    with pytest.raises(ConditionError, match=r"t = 0.6 s must be inside the motion, in \(0, tf = 0.6\) s"):
        planner.joint_row(1, 0.6)
    rigid = flat_planner(paper.arm, paper.q_start, paper.q_end, paper.tf)
    rigid.add(rigid.joint_row(1, 0.2), 0.3, "via C")
    with pytest.raises(ConditionError, match="'via C': the plan has no free coefficients"):
        rigid.solve()


# ---------------------------------------------------------------------------
# issue 19: smoothness orders are integers in a range, not truncated by int()

#: End error of the exact plan at the highest smoothness order: the closed form's promise at the paper's (5, 2)
#: (measured 1.1e-10 rad at (12, 2) on the paper's arm, 2.6e-5 rad at (26, 2), which is why the orders stop at 12).
TOP_ORDER_END_ERROR_RAD = 1e-9


@pytest.mark.parametrize("smoothness, name", [((5.5, 2), "smoothness[0] = 5.5"), ((5, 2.0), "smoothness[1] = 2.0"),
                                              ((True, 2), "smoothness[0] = True"), ((13, 2), "smoothness[0] = 13"),
                                              ((5, 13), "smoothness[1] = 13"), ((2, 2), "smoothness[0] = 2")])
def test_smoothness_must_be_integers_in_their_range(paper, smoothness, name):
    from dataclasses import replace

    with pytest.raises(FlatarmError) as info:
        plan_motion(paper.arm, paper.q_start, paper.q_end, paper.tf, smoothness=smoothness)
    low = 1 if name.startswith("smoothness[1]") else 3  # the exact model of one passive joint needs z''' at rest
    assert str(info.value).startswith(f"{name} must be an integer in [{low}, 12]")
    with pytest.raises(FlatarmError, match=r"must be an integer in \["):
        flatarm.plan(replace(paper, smoothness=smoothness))


def test_the_highest_smoothness_still_ends_at_the_target(paper):
    from flatarm import simulate
    from flatarm.planning.plans import MAX_SMOOTHNESS

    plan = plan_motion(paper.arm, paper.q_start, paper.q_end, paper.tf, smoothness=(MAX_SMOOTHNESS, MAX_SMOOTHNESS))
    assert plan.smoothness == (12, 12)
    assert np.abs(simulate(plan, samples=50).final_joint_error).max() < TOP_ORDER_END_ERROR_RAD
    from_array = plan_motion(paper.arm, paper.q_start, paper.q_end, paper.tf, smoothness=np.array([6, 2]))
    assert from_array.smoothness == (6, 2)


def test_a_file_smoothness_out_of_range_names_the_file(tmp_path):
    from flatarm import ConfigError, load_scenario
    from flatarm.files.scenario_file import preset_path

    path = tmp_path / "arm.toml"
    path.write_text(preset_path("paper").read_text().replace("smoothness = [5, 2]", "smoothness = [13, 2]"))
    scenario = load_scenario(path)  # reading never plans: the smoothness is checked when the motion is planned
    with pytest.raises(ConfigError, match=rf"^{path} \[motion\]: smoothness\[0\] = 13 must be an integer in \[3, 12\]"):
        flatarm.plan(scenario)


#: Rows of a degree-70 term are values of size 1 (and their derivatives of size degree^2k / half^k): evaluated as
#: Chebyshev series they are right to round-off; through the monomials (coefficients near 1e20) they were off by 1e6.
HIGH_DEGREE_ROW_ATOL = 1e-12


def test_free_terms_rows_stay_exact_at_high_degree(paper):
    """Issue 19: the rows over 60 free terms against Legendre's recurrence times the bump, evaluated directly."""
    from numpy.polynomial import legendre as L

    from flatarm.planning.plans import flat_planner

    planner = flat_planner(paper.arm, paper.q_start, paper.q_end, paper.tf, free=(60, 0))
    t = np.array([0.01, 0.2, 0.35, 0.59])
    v = 2 * t / paper.tf - 1
    bump = (1 - v ** 2) ** (paper.smoothness[0] + 1)
    expected = np.column_stack([L.legval(v, np.eye(60)[j]) * bump for j in range(60)])
    rows = np.array([planner.output_row(0, float(ti), series=True)[0] for ti in t])
    assert np.abs(rows - expected).max() < HIGH_DEGREE_ROW_ATOL
    # an array of times gives the rows of each time, and the same constants
    for i, ti in enumerate(t):
        for series in (False, True):
            row, const = planner.output_row(0, float(ti), 2, series=series)
            assert np.array_equal(planner.output_row(0, t, 2, series=series)[0][i], row)
            assert planner.output_row(0, t, 2, series=series)[1][i] == const
    with pytest.raises(FlatarmError, match="must be inside the motion"):
        planner.output_row(0, np.array([0.1, paper.tf]))
    with pytest.raises(FlatarmError, match="must be inside the motion"):
        planner.output_row(0, "0.3")


# ---------------------------------------------------------------------------
# issue 23: the same plans, without numpy.polynomial on the hot path

#: A plan against the straightforward construction: both make the same coefficients by the same operations, and
#: the angles then differ only by Horner's rule against the Vandermonde product (a few eps of the l1 norm).
REFERENCE_PLAN_RTOL = 1e-15


def _reference_step(order):
    """The rest-to-rest step in v with numpy.polynomial: ``int_{-1}^v (1 - w^2)^r dw``, normalised."""
    step = P.polyint(P.polypow([1.0, 0.0, -1.0], order), lbnd=-1)
    return step / P.polyval(1.0, step)


def _reference_theta(arm, q_start, q_end, tf, damping_model, smoothness):
    """Link angles in v (n, d) of the rest-to-rest plan, built plainly with numpy.polynomial (before issue 23)."""
    from .test_planner import reference_apply, reference_operators

    theta0, theta1 = np.cumsum(q_start), np.cumsum(q_end)
    z = (theta1[-1] - theta0[-1]) * _reference_step(smoothness[0])
    z[0] += theta0[-1]
    rows = []
    for i in range(arm.n_motors - 1):
        y = (q_end[i] - q_start[i]) * _reference_step(smoothness[1])
        y[0] += q_start[i]
        rows.append(P.polyadd(rows[-1], y) if rows else y)
    rows += [reference_apply(op, z, tf / 2) for op in reference_operators(arm, damping_model)]
    out = np.zeros((len(rows), max(len(r) for r in rows)))
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


PLANS = {
    "paper": dict(),
    "paper model": dict(damping_model="paper"),
    "stiff, fast": dict(stiffness=5e-3, tf=0.45),
    "heavy damper": dict(damping=5.8e-4),
    "smoother": dict(smoothness=(8, 4)),
}


@pytest.mark.parametrize("name", PLANS)
def test_plans_are_the_straightforward_construction(paper, name):
    """Issue 23: the direct coefficient arithmetic and the caches leave every plan as it was."""
    s = paper.with_changes(**{k: v for k, v in PLANS[name].items() if k != "smoothness"})
    smoothness = PLANS[name].get("smoothness", (5, 2))
    plan = plan_motion(s.arm, s.q_start, s.q_end, s.tf, damping_model=s.damping_model, smoothness=smoothness)
    reference = _reference_theta(s.arm, np.asarray(s.q_start), np.asarray(s.q_end), s.tf, s.damping_model, smoothness)
    np.testing.assert_allclose(plan.theta_coef, reference, rtol=0, atol=REFERENCE_PLAN_RTOL * np.abs(reference).max())
    t = np.linspace(0.0, s.tf, 301)
    q = np.diff(P.polyval(plan.normalised_time(t), reference.T).T, axis=1, prepend=0.0)
    scale = np.abs(reference).sum(axis=1).max()  # what the evaluation sums
    assert np.abs(plan.q(t) - q).max() <= 4 * REFERENCE_PLAN_RTOL * scale


def test_two_passive_plan_is_the_straightforward_construction():
    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], damping_ratio=0.05, lengths=[0.1] * 4)
    q0, q1 = np.array([0, 0.2, 0, 0]), np.array([1.0, -0.5, 0, 0])
    plan = plan_motion(arm, q0, q1, 0.8, smoothness=(7, 2))
    reference = _reference_theta(arm, q0, q1, 0.8, "exact", (7, 2))
    np.testing.assert_allclose(plan.theta_coef, reference, rtol=0, atol=REFERENCE_PLAN_RTOL * np.abs(reference).max())


def test_plan_and_simulation_call_no_numpy_polynomial_helper(paper, monkeypatch):
    """Issue 23: numpy.polynomial's argument checks took a third of a plan; what is made once per order (the
    rest-to-rest steps) may use it, a plan and its closed-form simulation then never do."""
    import flatarm
    from flatarm.planning import planner as flatness
    from flatarm.planning import plans as planning

    scenarios = (paper, paper.with_changes(stiffness=4e-3, damping_model="paper"))
    before = [flatarm.simulate(flatarm.plan(s), samples=1000) for s in scenarios]  # and the steps of their orders made
    for module in (planning, flatness):
        for name in ("polyadd", "polysub", "polymul", "polymulx", "polypow", "polyder", "polyint", "polyval"):
            monkeypatch.setattr(module.P, name, lambda *a, **k: pytest.fail("numpy.polynomial called"))
    for s, expected in zip(scenarios, before):
        result = flatarm.simulate(flatarm.plan(s.with_changes(tf=s.tf)), samples=1000)
        np.testing.assert_array_equal(result.q, expected.q)
        np.testing.assert_array_equal(result.torque, expected.torque)
