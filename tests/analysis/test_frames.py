"""The frames the animation draws: each frame's region is the last one's plus its step, and it is the swept region."""

from dataclasses import replace

import numpy as np
import pytest

import flatarm
import flatarm.analysis.frames as frames_module
from flatarm.analysis.frames import (
    STILL_FRACTION,
    frame_times,
    motion_frames,
    motor_torques,
    pose_outlines,
    simulation_view,
)
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.models import make_motion
from flatarm.geometry.swept import swept_region
from flatarm.model.arm import Outline
from flatarm.model.kinematics import link_outlines, tip_and_back_end

#: The poses, paths and torques of a frame are the motion's at the frame's time, the same computation: equal.
SAME = dict(rel=0, abs=0)


def _full_region(panel, arm, motion, upto=None):
    """The swept region of all path samples up to ``upto`` at once (the paper's union, from sample 0)."""
    t = panel.path_times[:upto]
    return swept_region(links=link_outlines(arm, motion.q(t)))


def _within(panel, k, full) -> bool:
    """Frame ``k``'s area against ``full``'s: within the sum of both rounding bounds (the union's tolerance)."""
    return abs(panel.region_areas[k] - full.area) <= panel.region_errors[k] + full.rounding_error


@pytest.fixture(scope="module")
def settling(paper):
    """The paper's move and three natural periods of settling after it: what ``flatarm animate`` shows."""
    t_end = paper.tf + 3 * paper.arm.natural_period
    motion = make_motion(flatarm.plan(paper), "closed-form", t_after=t_end - paper.tf)
    return motion, frame_times(t_end, fps=20, speed=0.5)


def test_the_last_frames_region_is_the_whole_swept_region(paper, settling):
    motion, times = settling
    panel = motion_frames(motion, times).panels[0]
    full = _full_region(panel, paper.arm, motion)
    assert _within(panel, -1, full)
    assert panel.region_errors[-1] < 1e-6 * full.area  # the tolerance is the rounding, not a loose allowance
    for k in (1, 7, len(times) // 3):  # and every frame is the region of the samples up to it
        assert _within(panel, k, _full_region(panel, paper.arm, motion, panel.path_counts[k]))
    assert np.all(np.diff(panel.region_areas) >= -panel.region_errors[1:])  # it only grows


def test_each_frame_unites_only_its_step(paper, settling, monkeypatch):
    """The union of frame k is frame k-1's with the pieces since: every path sample is swept at most twice (the
    one each step shares with the last), where a union from 0 at every frame sweeps S^2 / 2 samples."""
    swept = []

    def counting(*, links, check):
        swept.append(links[0].shape[0])
        return swept_region(links=links, check=check)

    monkeypatch.setattr(frames_module, "swept_region", counting)
    motion, times = settling
    panel = motion_frames(motion, times).panels[0]
    samples = panel.path_times.size
    assert len(swept) <= len(times) - 1 and sum(swept) <= samples + len(times)
    assert samples > 3 * len(times)  # so a union from 0 would have swept far more


def test_frames_hold_the_motions_poses_paths_and_torques(paper):
    from flatarm.dynamics.servo import ServoMotion

    real = paper.arm.with_spring(paper.arm.stiffness[0] * 1.3)  # the motors hold against the swing after tf
    motion = ServoMotion(flatarm.plan(paper), arm=real, t_after=1.0)
    times = np.array([0.0, 0.3, 1.2])
    panel = motion_frames(motion, times, labels=["servo"]).panels[0]
    q = motion.q(times)
    for got, want in zip(panel.poses, link_outlines(real, q), strict=True):
        assert got == pytest.approx(want, **SAME)
    assert panel.tip == pytest.approx(tip_and_back_end(real, q)[0], **SAME)
    assert panel.motor_torques == pytest.approx(motion.motor_torque(times), **SAME)
    assert np.abs(panel.motor_torques[2]).max() > 1e-3  # after tf: the servo's torques, not the plan's zero
    assert panel.peak_motor_torque >= np.abs(panel.motor_torques).max()
    assert panel.path_times[panel.path_counts - 1] == pytest.approx(times, **SAME)  # frame k ends its paths
    assert panel.label == "servo" and panel.reach_m == pytest.approx(sum(real.lengths), **SAME)


def test_a_motion_without_motors_has_no_torques_and_a_plan_only_motion_its_plans(paper):
    from flatarm.dynamics.equivalent import EquivalentArmMotion

    class PlanOnly:  # a motion with a plan and no motor_torque: the plan's torques, zero after tf
        def __init__(self, motion):
            self.plan, self.arm, self.q = motion.plan, motion.arm, motion.q

    times = [0.0, 0.3, 1.0]
    plan_only = PlanOnly(make_motion(flatarm.plan(paper), "closed-form"))
    assert motor_torques(plan_only, times) == pytest.approx(flatarm.plan(paper).torque(times), **SAME)
    assert np.all(motor_torques(plan_only, times)[2] == 0.0)
    rigid = EquivalentArmMotion.of(paper.arm, paper.q_start, paper.q_end, paper.tf)
    both = motion_frames([plan_only, rigid], times)
    assert both.panels[1].motor_torques is None and both.panels[1].peak_motor_torque is None


def test_still_steps_add_nothing_and_their_area_is_bounded(paper):
    """After an exact rest-to-rest plan the arm moves 1e-14 rad: a union of that step alone cannot resolve it (it
    raised), so it is not united, and its area bound is counted."""
    motion = make_motion(flatarm.plan(paper.with_changes(damping_ratio=0.0)), "closed-form", t_after=1.0)
    times = np.r_[np.linspace(0.0, paper.tf, 7), paper.tf + np.linspace(0.1, 1.0, 10)]
    panel = motion_frames(motion, times).panels[0]
    still = times[:-1] >= paper.tf  # the steps after tf
    moved = np.abs(np.diff(panel.poses[-1], axis=0)).max(axis=(1, 2))
    assert np.all(moved[still] < STILL_FRACTION * panel.reach_m) and np.all(moved[~still] > 1e-3)
    assert np.all(panel.region_areas[1:][still] == panel.region_areas[6])
    # what they could add (their perimeter times their displacement): 1e-14 of the area, rounding
    assert np.all(np.diff(panel.region_errors)[still] < 1e-12 * panel.region_areas[-1])
    assert _within(panel, -1, _full_region(panel, paper.arm, motion))


def test_polygon_links_start_from_their_pose_and_match_the_whole_sweep(paper):
    bars = replace(paper.arm, outlines=tuple(Outline.bar(o.back, a, 0.02) for o, a in
                                              zip(paper.arm.outlines, paper.arm.lengths, strict=True)))
    motion = make_motion(flatarm.plan(replace(paper, arm=bars)), "closed-form")
    panel = motion_frames(motion, frame_times(paper.tf, fps=10)).panels[0]
    start = swept_region(links=[np.repeat(o[:1], 2, axis=0) for o in link_outlines(bars, motion.q([0.0]))])
    assert panel.region_areas[0] == pytest.approx(start.area, rel=1e-9)  # the three bars at rest, overlaps once
    each = [0.02 * (o.back + a) for o, a in zip(bars.outlines, bars.lengths, strict=True)]
    assert max(each) < panel.region_areas[0] < sum(each)  # the bars overlap at the joints
    assert _within(panel, -1, _full_region(panel, bars, motion))


@pytest.mark.parametrize("times, message", [
    ([0.0], "times must be 2 to 5000 frame times"),
    ([0.0, 0.2, 0.1], "must be finite, from 0 s on and increasing"),
    ([-1.0, 0.2], "must be finite, from 0 s on and increasing"),
    ([0.0, np.nan], "must be finite, from 0 s on and increasing"),
])
def test_bad_frame_times_are_one_line(paper, times, message):
    with pytest.raises(FlatarmError, match=message):
        motion_frames(make_motion(flatarm.plan(paper), "closed-form"), times)


def test_bad_labels_motions_and_rates_are_refused(paper):
    motion = make_motion(flatarm.plan(paper), "closed-form")
    with pytest.raises(FlatarmError, match=r"labels = \['a', 'b'\] must name each of the 1 motions"):
        motion_frames(motion, [0.0, 0.1], labels=["a", "b"])
    with pytest.raises(FlatarmError, match="animate draws 1 to 3 motions side by side, not 4"):
        motion_frames([motion] * 4, [0.0, 0.1])
    with pytest.raises(FlatarmError, match=r"fps = 0 must be in \(0, 120\]"):
        motion_frames(motion, [0.0, 0.1], fps=0)
    with pytest.raises(FlatarmError, match=r"t_end = 0.0 s must be > 0"):
        frame_times(0.0)


def test_the_simulation_view_holds_the_start_and_end_poses(paper):
    from flatarm.analysis.evaluate import evaluate

    ev = evaluate(paper, area=False)
    view = simulation_view(ev)
    for pose, q in zip(view.poses, (paper.q_start, ev.motion.q_end), strict=True):
        for got, want in zip(pose, link_outlines(paper.arm, np.asarray(q)[None, :]), strict=True):
            assert got == pytest.approx(want[0], **SAME)
    assert view.obstacles == tuple(paper.obstacles) and view.evaluation is ev
    assert pose_outlines(paper.arm, paper.q_start)[-1].shape == (2, 2)
