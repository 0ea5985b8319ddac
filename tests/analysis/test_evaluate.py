"""One trajectory evaluated: summary keys, and the scale law behind Figure 12's valley."""

import pytest

from flatarm import evaluate


def test_swept_area_depends_on_tf_over_T_only(paper):
    """The planned path is a function of omega * tf and zeta only, so (T, tf) and (2T, 2tf) sweep the same area."""
    a = evaluate(paper.with_changes(period=0.6, tf=0.45), samples=50).summary()
    b = evaluate(paper.with_changes(period=1.2, tf=0.9), samples=50).summary()
    assert b["swept_area_m2"] == pytest.approx(a["swept_area_m2"], rel=3e-4)  # both converged to 1e-4
    assert b["max_abs_q3_rad"] == pytest.approx(a["max_abs_q3_rad"], rel=1e-6)
    # the torques are not scale-free: twice the time, an eighth of the cost (tau ~ tf^-2, integral ~ tf)
    assert b["torque_cost"] == pytest.approx(a["torque_cost"] / 8, rel=1e-6)


def test_summary_has_no_area_keys_without_area(paper):
    s = evaluate(paper, samples=20, area=False).summary()
    assert "swept_area_m2" not in s and s["torque_cost"] > 0


def test_a_tiny_move_has_the_equivalent_area_of_its_own_size(paper):
    """A 1e-9 rad move used to be taken as a closed trajectory: an equivalent area of 0 and no reduction."""
    from dataclasses import replace

    import numpy as np

    def moved(d):
        end = tuple(np.asarray(paper.q_start, float) + [d, 0.0, 0.0])
        return evaluate(replace(paper, q_end=end), samples=20).summary()

    tiny, small = moved(1e-9), moved(1e-5)
    # a rigid rotation by a small angle sweeps an area proportional to it (to O(angle) relative)
    assert tiny["equivalent_area_m2"] == pytest.approx(small["equivalent_area_m2"] * 1e-4, rel=1e-4)
    # so small a move bends no spring: the arm sweeps what its rigid equivalent does, within the areas' 1e-4
    assert abs(tiny["area_reduction_pct"]) < 2e-2
    still = moved(0.0)
    assert still["equivalent_area_m2"] == 0.0 and still["area_reduction_pct"] is None  # no move, no reduction


def test_the_closed_loop_runs_with_the_scenarios_control_and_limits(paper):
    """Issue 21: ``motion='closed-loop'`` used the default settings and no torque limit whatever the scenario said
    (the motors then reached 0.39 N m against a 0.3 N m limit of [limits])."""
    from dataclasses import replace

    import numpy as np

    from flatarm.control import ClosedLoopMotion, Controller, ControlSettings
    from flatarm.model.limits import Limits
    from flatarm.planning import plan

    limits, control = Limits(torque_nm=(0.7, 0.3)), ControlSettings(rate_hz=500.0)
    scenario = replace(paper, limits=limits, control=control)
    ev = evaluate(scenario, motion="closed-loop", t_after=0.2, area=False, samples=20)
    assert ev.motion.controller.period == 0.002 and ev.motion.controller.limits.tolist() == [0.7, 0.3]
    planned = plan(scenario)
    direct = ClosedLoopMotion(planned, Controller(planned, control, limits=limits), t_after=0.2)
    t = np.linspace(0.0, 0.8, 41)
    np.testing.assert_array_equal(ev.motion.q(t), direct.q(t))
    assert ev.summary()["peak_torque_nm"][1] <= 0.3 * (1 + 1e-9)
    given = evaluate(scenario, motion="closed-loop", area=False, samples=20,
                     motion_options={"control": ControlSettings()})  # settings given: they, not the scenario's
    assert given.motion.controller.period == 1e-3 and given.motion.controller.limits is None
