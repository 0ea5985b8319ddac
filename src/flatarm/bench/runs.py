"""Measured runs: a run folder read, checked and aligned in time.

A measured run is a folder::

    run.toml            what was run and how to read it (below)
    arm.toml            the scenario (arm and motion) that was planned, same form as the presets
    encoder.csv         t [s], counts           (or t [s], angle [rad])
    markers.csv         t [s], m1_u [px], m1_v [px], m2_u, m2_v, m3_u, m3_v
                        (or m1_x [mm], m1_y [mm], ... in the work cell)
    calibration.toml    camera calibration, for pixel tracks

``run.toml``::

    [run]
    scenario = "arm.toml"
    encoder = "encoder.csv"
    markers = "markers.csv"
    calibration = "calibration.toml"
    [encoder]
    counts_per_rev = 5000          # needed with a counts column
    angle_offset_rad = 0.0
    [markers]
    link = 2                       # the link carrying the three markers (1-based)
    positions_link_m = [[0.02, 0.005], [0.05, -0.005], [0.075, 0.0]]   # in that link's frame
    [timing]
    align = "xcorr"                # camera clock found (any origin), or "trigger": camera time on the trigger's clock
    camera_offset_s = 0.0          # with "trigger": camera time minus trigger time

``calibration.toml``: see :mod:`flatarm.bench.camera`.

The encoder measures the motor joint(s); for the prototype (one motor) that
is the absolute angle of link 1.  The markers give the passive link's pose
by a least-squares rigid fit (Kabsch); its angle minus the motor's is the
passive joint angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..base.errors import MeasurementError
from ..base.io import read_toml
from ..files.scenario_file import load_scenario
from ..files.schema import RunFile, validated
from ..planning import plan
from .camera import read_calibration
from .checks import (
    check_motion_covered,
    check_rigid_fit,
    check_time_scale,
    check_time_spans,
    drop_outlier_frames,
    reject_spikes,
)
from .clock import estimate_camera_offset
from .closed_loop import ClosedLoopSetup, read_control
from .pose import rigid_fit
from .readers import MarkerTrack, read_encoder, read_markers

#: Fewest encoder samples or camera frames a run may have.
MIN_SAMPLES = 10


# ---------------------------------------------------------------------------
# a run


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class Run:
    """One measured run, read and checked.

    Attributes
    ----------
    folder : Path
    scenario : Scenario
        What was planned.
    t_enc, motor_angle : ndarray (N,)
        Encoder times (s) and motor angle (rad), on the trigger's clock.
    markers : MarkerTrack
    marker_link : int
        1-based index of the link carrying the markers.
    marker_positions : ndarray (3, 2)
        The markers in that link's frame (m).
    link_angle, link_origin, fit_residual : ndarray
        Pose of that link per frame (rad, m, m).
    align : str
    camera_offset : float
        Camera time minus trigger time (s), given or estimated.
    kind : {'driven', 'free'}
    encoder_outliers, outlier_frames : int
        Encoder samples rejected as spikes (and bridged), camera frames
        dropped because their markers do not fit a rigid link.
    control : ClosedLoopSetup or None
        How the controller ran, for a closed-loop run (its ``control.toml``, :mod:`flatarm.bench.closed_loop`).
    """

    folder: Path
    scenario: object
    t_enc: np.ndarray
    motor_angle: np.ndarray
    markers: MarkerTrack
    marker_link: int
    marker_positions: np.ndarray
    link_angle: np.ndarray
    link_origin: np.ndarray
    fit_residual: np.ndarray
    align: str
    camera_offset: float
    kind: str = "driven"
    encoder_outliers: int = 0
    outlier_frames: int = 0
    control: ClosedLoopSetup | None = None


def load_run(folder: str | Path, *, arm_file: str | Path | None = None, interpolate_gaps: bool = False) -> Run:
    """Read and check a measured run folder (see the module docstring).

    ``run.toml`` is validated by :class:`flatarm.files.schema.RunFile`; then the
    scenario, encoder, markers and calibration are read, checked against
    each other (:mod:`flatarm.bench.checks`) and the camera clock aligned.
    """

    folder = Path(folder)
    where = str(folder / "run.toml")
    cfg = validated(RunFile, read_toml(folder / "run.toml", error=MeasurementError), where=where,
                    error=MeasurementError)
    scenario = load_scenario(arm_file or folder / cfg.run.scenario)
    _check_plan(cfg, scenario, where)
    encoder_file, markers_file = folder / cfg.run.encoder, folder / cfg.run.markers
    t_enc, motor = read_encoder(encoder_file, counts_per_rev=cfg.encoder.counts_per_rev,
                                offset=cfg.encoder.angle_offset_rad,
                                planned_range=_planned_motor_range(scenario) if cfg.run.kind == "driven" else None)
    calibration = read_calibration(folder / cfg.run.calibration) if cfg.run.calibration else None
    track = read_markers(markers_file, calibration, interpolate_gaps=interpolate_gaps)
    for name, count in ((encoder_file, t_enc.size), (markers_file, track.t.size)):
        if count < MIN_SAMPLES:
            raise MeasurementError(f"{name}: {count} data rows; a run needs at least {MIN_SAMPLES}")
    local = np.asarray(cfg.markers.positions_link_m, dtype=float)
    link = cfg.markers.link or scenario.arm.n_links
    step = 2 * math.pi / cfg.encoder.counts_per_rev if cfg.encoder.counts_per_rev else 0.0
    motor, spikes = reject_spikes(motor, step)
    track, outliers = drop_outlier_frames(track, local)
    angle, origin, residual = rigid_fit(track.xy, local)
    check_rigid_fit(markers_file, residual, local)
    if cfg.run.kind == "driven":
        check_time_scale(encoder_file, t_enc, motor, scenario)
    check_time_spans(markers_file, t_enc, track.t)
    run = Run(folder, scenario, t_enc, motor, track, link, local, angle, origin, residual, cfg.timing.align,
              cfg.timing.camera_offset_s, cfg.run.kind, int(spikes.size), outliers,
              read_control(folder, scenario.arm.n_motors))
    if cfg.run.kind == "driven":
        run = _aligned_and_covered(run, encoder_file, markers_file)
    return run


def _aligned_and_covered(run: Run, encoder_file: Path, markers_file: Path) -> Run:
    """The camera aligned (by cross-correlation, unless on the trigger's clock), then both records checked to cover
    the motion: a camera clock 10 s late is found and corrected; a record that misses the motion is refused."""
    tf = run.scenario.tf
    check_motion_covered(encoder_file, run.t_enc, tf, "encoder time")
    if run.align == "xcorr":
        run = replace(run, camera_offset=estimate_camera_offset(run))
        clock = f"camera time minus the offset {run.camera_offset:.6g} s found by cross-correlation"
    else:
        clock = f"camera time minus [timing] camera_offset_s = {run.camera_offset:g} s"
    check_motion_covered(markers_file, run.markers.t - run.camera_offset, tf, clock)
    return run


def _planned_motor_range(scenario) -> float:
    """Range (max - min) of the plan's motor angle over the motion (rad); sampled, as the check it feeds only
    tells a factor of 2 from 1."""
    t = np.linspace(0.0, scenario.tf, 2001)
    return float(np.ptp(plan(scenario).q(t)[:, 0]))


def _check_plan(cfg, scenario, where: str) -> None:
    """The run must be of a one-motor arm with markers on its passive link, made with this plan's tf."""
    n = scenario.arm.n_links
    link = cfg.markers.link or n
    if link > n:
        raise MeasurementError(f"{where} [markers]: link = {link} must be in [1, {n}]")
    if scenario.arm.n_motors != 1 or link != n:
        raise MeasurementError("measured runs are supported for one motor and markers on the last (passive) link")
    tf = cfg.run.tf_s
    if tf is not None and abs(tf - scenario.tf) > 1e-9 * scenario.tf:
        raise MeasurementError(f"{where} [run]: tf_s = {tf!r} s differs from the scenario's tf_s = {scenario.tf!r} s: "
                               "the run was not made with this plan")


def measured_joint_angles(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """Frame times on the trigger's clock (N,) and joint angles (N, n) of the measured motion (rad)."""
    t = run.markers.t - run.camera_offset
    motor = np.interp(t, run.t_enc, run.motor_angle)
    q = np.column_stack([motor, run.link_angle - motor])
    return t, q


def find_runs(folder: str | Path) -> list[Path]:
    """Run folders (holding ``run.toml``) in ``folder`` and its sub-folders, sorted."""
    folder = Path(folder)
    if (folder / "run.toml").exists():
        return [folder]
    runs = sorted(p.parent for p in folder.glob("*/run.toml"))
    if not runs:
        raise MeasurementError(f"{folder}: no run.toml in it or its sub-folders")
    return runs


def _marker_spread(run: Run) -> float:
    """RMS distance of the markers from their centroid in the link frame (m)."""
    local = run.marker_positions
    return float(np.sqrt(np.mean(np.sum((local - local.mean(axis=0)) ** 2, axis=1))))


def _arm_with(arm, k: float, c: float, J_last: float):
    """The arm with another spring, damper and inertia of its last link (the others' J kept)."""
    return replace(arm.with_last_link_inertia(J_last), stiffness=(float(k),), damping=(float(c),))


