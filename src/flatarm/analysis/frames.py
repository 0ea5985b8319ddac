"""What the animation and the output figures draw of a motion: its frames, poses, growing region and torques.

:func:`motion_frames` turns one motion, or up to :data:`MAX_MOTIONS` side by
side, into a :class:`Frames` record: per frame the time, every link's
outline, the region swept so far, the tip and back-end paths so far and the
torques the motors apply.  :func:`flatarm.drawing.animation.animate` only
draws it.

The region up to frame ``k`` is the region up to frame ``k - 1`` united with
the sweep between the two frames (the paper's union of quadrilaterals over
the path samples between them, :func:`flatarm.geometry.swept.swept_region`),
so each frame unites only what it adds: the union never starts again from
0.  Each frame carries a bound on how far its area may be from the union of
all its pieces at once (the rounding of every step's union and of every
merge, and the area of steps too small to resolve), which the tests check
against :func:`~flatarm.geometry.swept.swept_region` of the whole motion.

:func:`simulation_view` and :func:`design_view` are the records
:mod:`flatarm.drawing.outputs` writes: an evaluation with its start and end
poses, a design with the segment of least clearance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError
from ..geometry.probes import RotationProbe, SamplingLimitError
from ..geometry.swept import swept_region
from ..geometry.union import CLIPPER_SCALE, drop_slits, ring_perimeter, rings_area, signed_area, union_rings
from ..model.kinematics import link_outlines, tip_and_back_end
from .design import clearance_segment

#: Frames per second of playback unless given.
DEFAULT_FPS = 20
#: Motions drawn side by side at most.
MAX_MOTIONS = 3
#: Highest frame rate (frames per second).
MAX_FPS = 120.0
#: Most frames of one animation: each unites its step with the region so far.
MAX_FRAMES = 5000
#: Settling shown after tf by ``flatarm animate`` unless given: this many natural periods of the passive joint...
SETTLE_PERIODS = 3.0
#: ...but no more than this many motion times (a very soft spring would otherwise make the video mostly stillness).
SETTLE_MAX_TF = 4.0
#: Playback speed of ``flatarm animate`` unless given (s of motion per s of video): a 0.6 s move plays for 1.2 s.
DEFAULT_SPEED = 0.5
#: Largest turn of any link between two samples of the paths and regions (rad): smooth to the eye.
PATH_ANGLE_STEP = 0.05
#: Most samples of the paths and regions (uniform in time beyond).
MAX_PATH_SAMPLES = 20000
#: Steps whose outline points all move less than this fraction of the arm's reach between two samples add
#: nothing the frame-to-frame union can resolve (its grid is :data:`~flatarm.geometry.union.CLIPPER_SCALE` units
#: per reach): their pieces are not united, and their area bound (perimeter times displacement) is counted instead.
STILL_FRACTION = 1.0 / CLIPPER_SCALE


def default_settle_time(arm, tf: float) -> float:
    """Time shown after tf unless given (s): :data:`SETTLE_PERIODS` natural periods, at most
    :data:`SETTLE_MAX_TF` motion times ``tf`` (s)."""
    return float(min(SETTLE_PERIODS * arm.natural_period, SETTLE_MAX_TF * tf))


def _playback(t_end: float, duration: float | None, speed: float | None) -> float:
    """Seconds of video: ``duration``, or ``t_end / speed``, or real time."""
    if duration is not None and speed is not None:
        raise FlatarmError(f"give duration ({duration!r} s) or speed ({speed!r}), not both")
    if speed is not None:
        if not (np.isfinite(speed) and speed > 0):
            raise FlatarmError(f"speed = {speed!r} must be > 0: seconds of motion per second of video "
                               "(0.25: slow motion, 1: real time)")
        return t_end / speed
    duration = t_end if duration is None else duration
    if not (np.isfinite(duration) and duration > 0):
        raise FlatarmError(f"duration = {duration!r} s must be > 0 (playback length)")
    return float(duration)


def frame_times(t_end: float, *, fps: float = DEFAULT_FPS, duration: float | None = None,
                speed: float | None = None) -> np.ndarray:
    """Motion times (s) of the frames of a video from 0 to ``t_end`` (s), evenly spaced, at least 2.

    Parameters
    ----------
    t_end : float
        Last motion time shown (s).
    fps : float
        Frames per second of playback, at least 2 frames over it and at most :data:`MAX_FPS`.
    duration : float, optional
        Playback length (s); default real time (``t_end``).
    speed : float, optional
        Instead of ``duration``: seconds of motion per second of video (0.25: slow motion, four times slower).

    Returns
    -------
    ndarray (F,)
        ``playback * fps + 1`` times, at most :data:`MAX_FRAMES`.

    Examples
    --------
    >>> frame_times(0.6, fps=5, speed=1.0)
    array([0. , 0.2, 0.4, 0.6])
    """
    if not (np.isfinite(t_end) and t_end > 0):
        raise FlatarmError(f"t_end = {t_end!r} s must be > 0 (the last motion time shown)")
    playback = _playback(float(t_end), duration, speed)
    slowest = 1.0 / playback  # one frame interval over the playback
    if not (np.isfinite(fps) and slowest <= fps <= MAX_FPS):
        raise FlatarmError(f"fps = {fps!r} must be in [{slowest:.3g}, {MAX_FPS:g}] frames per second (at least 2 "
                           f"frames over the {playback:.3g} s of playback)")
    count = round(playback * fps) + 1
    if count > MAX_FRAMES:
        raise FlatarmError(f"{playback:.3g} s of playback at {fps:g} fps is {count} frames, more than {MAX_FRAMES}: "
                           "a shorter time after tf, a faster speed, a shorter duration or a lower fps")
    return np.linspace(0.0, float(t_end), count)


def motor_torques(motion, t) -> np.ndarray | None:
    """The torques the motors apply at times ``t`` (N,), shape (N, n_motors) (N m); None for a motion with none.

    The motion's own ``motor_torque(t)`` (gravity-compensated in a vertical plane, a servo drive's inverse
    dynamics), else its plan's torques (zero after tf); None for a motion with neither (the equivalent fully
    actuated arm).
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    torque = getattr(motion, "motor_torque", None)  # None on a motion without motors (dynamics.base's contract)
    if torque is not None:
        return np.asarray(torque(t), dtype=float)
    plan = getattr(motion, "plan", None)
    return None if plan is None else np.asarray(plan.torque(t), dtype=float)


def pose_outlines(arm, q) -> list[np.ndarray]:
    """Every link's outline (k_l, 2) (m) at one joint configuration ``q`` (n,) (rad)."""
    return [o[0] for o in link_outlines(arm, np.asarray(q, dtype=float)[None, :])]


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class MotionFrames:
    """One motion's frames (``F`` frames, ``S`` path samples, the frame times among them).

    Attributes
    ----------
    label : str
        Its title.
    reach_m : float
        The arm's length, joint 1 to the tip stretched out (m): the drawing's scale.
    poses : tuple of ndarray
        Per link its outline at every frame, shape (F, k_l, 2) (m).
    tip : ndarray (F, 2)
        The tip at every frame (m).
    path_times : ndarray (S,)
        Times of the path and region samples (s).
    tip_path, back_end_path : ndarray (S, 2)
        Tip and back-end at those times (m).
    path_counts : ndarray (F,) of int
        Samples up to each frame: frame ``k`` shows ``tip_path[:path_counts[k]]``.
    regions : tuple of list of ndarray
        Per frame, the rings of the region swept so far (outer counter-clockwise, holes clockwise) (m); the
        first frame's is the start pose of polygon links (none for segments).
    region_areas : ndarray (F,)
        Their areas (m²).
    region_errors : ndarray (F,)
        Bound on how far each area may be from the union of all the pieces up to that frame at once (m²).
    motor_torques : ndarray (F, n_motors) or None
        The torques the motors apply at each frame (N m, :func:`motor_torques`); None for a motion without.
    peak_motor_torque : float or None
        Largest ``|torque|`` over the path samples (N m): the torque scale.
    """

    label: str
    reach_m: float
    poses: tuple
    tip: np.ndarray
    path_times: np.ndarray
    tip_path: np.ndarray
    back_end_path: np.ndarray
    path_counts: np.ndarray
    regions: tuple
    region_areas: np.ndarray
    region_errors: np.ndarray
    motor_torques: np.ndarray | None
    peak_motor_torque: float | None


@dataclass(frozen=True, eq=False)
class Frames:
    """The frames of an animation: ``panels`` side by side on one clock.

    Attributes
    ----------
    times : ndarray (F,)
        Motion time of each frame (s), ascending.
    fps : float
        Frames per second of playback.
    panels : tuple of MotionFrames
        One per motion, 1 to :data:`MAX_MOTIONS`.
    """

    times: np.ndarray
    fps: float
    panels: tuple


def _checked_times(times) -> np.ndarray:
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or not 2 <= times.size <= MAX_FRAMES:
        raise FlatarmError(f"times must be 2 to {MAX_FRAMES} frame times (s), got shape {times.shape}")
    if not (np.all(np.isfinite(times)) and times[0] >= 0 and np.all(np.diff(times) > 0)):
        raise FlatarmError(f"times = {times!r} must be finite, from 0 s on and increasing (see frame_times)")
    return times


def motion_frames(motions, times, *, fps: float = DEFAULT_FPS, labels=None) -> Frames:
    """The frames of one motion, or of several side by side, at the motion ``times`` (s) of the frames.

    Parameters
    ----------
    motions : Motion or sequence of Motion
        Motions with ``q(t)`` and their ``arm``; up to :data:`MAX_MOTIONS`, on the same clock.  Their torques
        are :func:`motor_torques`.
    times : array_like (F,)
        Motion time of each frame (s), ascending from 0 or later (e.g. :func:`frame_times`).
    fps : float
        Frames per second of playback (carried to the writer).
    labels : sequence of str, optional
        A title per motion.

    Returns
    -------
    Frames
    """
    motions = list(motions) if isinstance(motions, (list, tuple)) else [motions]
    if not 1 <= len(motions) <= MAX_MOTIONS:
        raise FlatarmError(f"animate draws 1 to {MAX_MOTIONS} motions side by side, not {len(motions)}")
    labels = [""] * len(motions) if labels is None else [str(x) for x in labels]
    if len(labels) != len(motions):
        raise FlatarmError(f"labels = {labels!r} must name each of the {len(motions)} motions")
    if not (np.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise FlatarmError(f"fps = {fps!r} must be in (0, {MAX_FPS:g}] frames per second")
    times = _checked_times(times)
    panels = tuple(_panel_frames(m, label, times) for m, label in zip(motions, labels, strict=True))
    return Frames(times, float(fps), panels)


def _path_times(motion, times: np.ndarray) -> np.ndarray:
    """Times (s) of the paths and regions: every frame's, and enough that no link turns more than
    :data:`PATH_ANGLE_STEP` between two (uniform if that takes over :data:`MAX_PATH_SAMPLES`)."""
    t_end = float(times[-1])
    try:
        grid = RotationProbe(lambda t: np.cumsum(motion.q(t), axis=1), 0.0, t_end).grid(PATH_ANGLE_STEP)
    except SamplingLimitError:
        grid = np.empty(MAX_PATH_SAMPLES + 1)
    if grid.size > MAX_PATH_SAMPLES:
        grid = np.linspace(0.0, t_end, MAX_PATH_SAMPLES)
    return np.union1d(grid[grid >= times[0]], times)


def _panel_frames(motion, label: str, times: np.ndarray) -> MotionFrames:
    """:class:`MotionFrames` of one motion at the frame ``times``."""
    arm = motion.arm
    path_times = _path_times(motion, times)
    q = np.asarray(motion.q(path_times), dtype=float)
    if not np.all(np.isfinite(q)):
        raise FlatarmError(f"the motion {label or type(motion).__name__!r} has non-finite joint angles within "
                           f"[0, {times[-1]:.4g}] s: nothing to draw")
    at_frame = np.searchsorted(path_times, times)  # the frame times are path samples
    outlines = link_outlines(arm, q)
    tips, backs = tip_and_back_end(arm, q)
    regions, areas, errors = _growing_regions(outlines, at_frame, float(sum(arm.lengths)))
    torque = motor_torques(motion, path_times)
    return MotionFrames(
        label=label, reach_m=float(sum(arm.lengths)), poses=tuple(o[at_frame] for o in outlines), tip=tips[at_frame],
        path_times=path_times, tip_path=tips, back_end_path=backs, path_counts=at_frame + 1, regions=regions,
        region_areas=areas, region_errors=errors, motor_torques=None if torque is None else torque[at_frame],
        peak_motor_torque=None if torque is None else float(np.abs(torque).max(initial=0.0)))


def _merge(rings: list[np.ndarray], scale: float) -> tuple[list[np.ndarray], float, float]:
    """The NonZero union of ``rings`` (holes clockwise: a union's rings may be given together) on a grid of
    :data:`~flatarm.geometry.union.CLIPPER_SCALE` units per ``scale`` (m); its rings, area (m²) and rounding
    bound (twice its perimeter times the grid step, as :func:`flatarm.geometry.swept.swept_region` bounds its own)
    (m²)."""
    if not rings:
        return [], 0.0, 0.0
    united = union_rings(np.empty((0, 4, 2)), [np.asarray(r) / scale for r in rings], engine="clipper")
    united = [np.asarray(r, dtype=float) * scale for r in united]
    area = rings_area(united)
    united = drop_slits(united, area)
    perimeter = sum(ring_perimeter(r) for r in united)
    return united, area, 2.0 * perimeter * scale / CLIPPER_SCALE


def _step_bound(outlines: list[np.ndarray], lo: int, hi: int) -> tuple[float, float]:
    """The largest displacement of an outline point between two samples in ``[lo, hi)`` (m), and a bound on the
    area the links sweep there (m²): per sample step, per edge, its length times the displacement plus half its
    square (the quadrilateral an edge sweeps)."""
    moves = [np.hypot(*np.moveaxis(np.diff(o[lo:hi], axis=0), -1, 0)).max(axis=1) for o in outlines]  # (steps,)
    d = np.max(moves, axis=0)
    lengths = [np.hypot(*(np.roll(o[lo], -1, axis=0) - o[lo]).T) for o in outlines]
    edges = [ln[:1] if len(ln) == 2 else ln for ln in lengths]  # a segment is one edge, a polygon closes
    perimeter, count = float(sum(e.sum() for e in edges)), sum(len(e) for e in edges)
    return float(d.max()), float(np.sum(perimeter * d + 0.5 * count * d ** 2))


def _growing_regions(outlines: list[np.ndarray], at_frame: np.ndarray, reach: float):
    """Per frame the rings, area (m²) and error bound (m²) of the region swept up to it, each the previous frame's
    united with the sweep between the two (see the module notes)."""
    first = [o[at_frame[0]] for o in outlines if o.shape[1] > 2]  # polygon links' start pose (counter-clockwise)
    rings, area, error = _merge([r if signed_area(r) > 0 else r[::-1] for r in first], reach)
    regions, areas, errors = [rings], [area], [error]
    for lo, hi in zip(at_frame[:-1], at_frame[1:] + 1, strict=True):  # the samples from the last frame's to this one's
        moved, bound = _step_bound(outlines, lo, hi)
        if moved < STILL_FRACTION * reach:
            error += bound  # below the union's grid: nothing it could add, at most this area
        else:
            step = swept_region(links=[o[lo:hi] for o in outlines], check=False)
            rings, area, merged = _merge(rings + [np.asarray(r) for r in step.rings], reach)
            error += step.rounding_error + merged
        regions.append(rings)
        areas.append(area)
        errors.append(error)
    return tuple(regions), np.array(areas), np.array(errors)


@dataclass(frozen=True, eq=False)
class SimulationView:
    """What :func:`flatarm.drawing.outputs.write_simulation_outputs` writes of one evaluation.

    Attributes
    ----------
    evaluation : Evaluation
        The evaluation (its time series, summary, swept region).
    poses : tuple of list of ndarray
        The start and end poses: every link's outline (k_l, 2) (m), as :func:`pose_outlines`.
    obstacles : tuple of Obstacle
        The obstacles drawn with the swept region.
    """

    evaluation: object
    poses: tuple
    obstacles: tuple


def simulation_view(evaluation, obstacles=None) -> SimulationView:
    """The :class:`SimulationView` of an evaluation: its start and end poses, its scenario's obstacles unless
    ``obstacles`` are given."""
    arm = evaluation.plan.arm
    poses = (pose_outlines(arm, evaluation.plan.q_start), pose_outlines(arm, evaluation.motion.q_end))
    obstacles = evaluation.scenario.obstacles if obstacles is None else obstacles
    return SimulationView(evaluation, poses, tuple(obstacles))


@dataclass(frozen=True, eq=False)
class DesignView:
    """What :func:`flatarm.drawing.outputs.write_design_outputs` writes of a design.

    Attributes
    ----------
    design : Design
        The design (its scenario, summary, evaluation and front; :func:`flatarm.analysis.design.design_search`).
    default_rings : list of ndarray
        The region the scenario's own motion sweeps (m), dashed in the figure; empty without its area.
    clearance_segment : ndarray (2, 2) or None
        The shortest segment between the links and the obstacles at the time of least clearance (m).
    """

    design: object
    default_rings: list
    clearance_segment: np.ndarray | None


def design_view(design, default_evaluation) -> DesignView:
    """The :class:`DesignView` of a design, beside the evaluation of the scenario's own motion."""
    area = default_evaluation.area
    return DesignView(design, list(area.region.rings) if area is not None else [],
                      clearance_segment(design.evaluation, design.scenario.obstacles))


__all__ = ["DEFAULT_FPS", "DEFAULT_SPEED", "MAX_FPS", "MAX_FRAMES", "MAX_MOTIONS", "DesignView", "Frames",
           "MotionFrames", "SimulationView", "default_settle_time", "design_view", "frame_times", "motion_frames",
           "motor_torques", "pose_outlines", "simulation_view"]
