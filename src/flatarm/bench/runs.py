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
    align = "xcorr"                # or "trigger": camera time already on the trigger's clock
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

from ..errors import MeasurementError
from ..io import read_toml
from .camera import read_calibration
from .checks import check_rigid_fit, check_time_scale, check_time_spans, drop_outlier_frames, reject_spikes
from .clock import estimate_camera_offset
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


def _run_config(folder: Path) -> dict:
    path = folder / "run.toml"
    data = read_toml(path, error=MeasurementError)
    allowed = {"run": {"scenario", "encoder", "markers", "calibration", "tf_s", "note", "kind"},
               "encoder": {"counts_per_rev", "angle_offset_rad"}, "markers": {"link", "positions_link_m"},
               "timing": {"align", "camera_offset_s"}}
    for table, keys in data.items():
        if table not in allowed or not isinstance(keys, dict):
            raise MeasurementError(f"{path}: unknown table [{table}]; allowed: {', '.join(allowed)}")
        bad = set(keys) - allowed[table]
        if bad:
            raise MeasurementError(f"{path} [{table}]: unknown key {sorted(bad)[0]!r}")
    kinds = {("run", k): str for k in ("scenario", "encoder", "markers", "calibration", "note", "kind")}
    kinds.update({("encoder", "counts_per_rev"): "positive", ("encoder", "angle_offset_rad"): "number",
                  ("run", "tf_s"): "positive", ("markers", "link"): int, ("timing", "align"): str,
                  ("timing", "camera_offset_s"): "number"})
    for (table, key), kind in kinds.items():
        if key not in data.get(table, {}):
            continue
        val = data[table][key]
        number = isinstance(val, (int, float)) and not isinstance(val, bool) and math.isfinite(val)
        ok = {str: isinstance(val, str), int: isinstance(val, int) and not isinstance(val, bool),
              "number": number, "positive": number and val > 0}[kind]
        if not ok:
            want = {str: "a string", int: "an integer", "number": "a number", "positive": "a number > 0"}[kind]
            raise MeasurementError(f"{path} [{table}]: {key} = {val!r} must be {want}")
    return data


def load_run(folder: str | Path, *, arm_file: str | Path | None = None, interpolate_gaps: bool = False) -> Run:
    """Read and check a measured run folder (see the module docstring)."""
    from ..scenario import load_scenario

    folder = Path(folder)
    cfg = _run_config(folder)
    run_t = cfg.get("run", {})
    scenario = load_scenario(arm_file or folder / run_t.get("scenario", "arm.toml"))
    enc = cfg.get("encoder", {})
    t_enc, motor = read_encoder(folder / run_t.get("encoder", "encoder.csv"),
                                counts_per_rev=enc.get("counts_per_rev"), offset=float(enc.get("angle_offset_rad", 0.0)))
    calibration = read_calibration(folder / run_t["calibration"]) if "calibration" in run_t else None
    markers_file = folder / run_t.get("markers", "markers.csv")
    track = read_markers(markers_file, calibration, interpolate_gaps=interpolate_gaps)
    for name, count in ((folder / run_t.get("encoder", "encoder.csv"), t_enc.size), (markers_file, track.t.size)):
        if count < MIN_SAMPLES:
            raise MeasurementError(f"{name}: {count} data rows; a run needs at least {MIN_SAMPLES}")
    mk = cfg.get("markers", {})
    try:
        local = np.asarray(mk.get("positions_link_m", []), dtype=float)
    except (TypeError, ValueError):
        local = np.zeros(0)
    if local.shape != (3, 2) or not np.all(np.isfinite(local)):
        raise MeasurementError(f"{folder / 'run.toml'} [markers]: positions_link_m must be three [x, y] pairs")
    link = int(mk.get("link", scenario.arm.n_links))
    if not 1 <= link <= scenario.arm.n_links:
        raise MeasurementError(f"{folder / 'run.toml'} [markers]: link = {link} must be in [1, {scenario.arm.n_links}]")
    if scenario.arm.n_motors != 1 or link != scenario.arm.n_links:
        raise MeasurementError("measured runs are supported for one motor and markers on the last (passive) link")
    timing = cfg.get("timing", {})
    align = timing.get("align", "xcorr")
    if align not in ("xcorr", "trigger"):
        raise MeasurementError(f"{folder / 'run.toml'} [timing]: align = {align!r} must be 'xcorr' or 'trigger'")
    offset = float(timing.get("camera_offset_s", 0.0))
    kind = run_t.get("kind", "driven")
    if kind not in ("driven", "free"):
        raise MeasurementError(f"{folder / 'run.toml'} [run]: kind = {kind!r} must be 'driven' or 'free'")
    if "tf_s" in run_t and abs(run_t["tf_s"] - scenario.tf) > 1e-9 * scenario.tf:
        raise MeasurementError(f"{folder / 'run.toml'} [run]: tf_s = {run_t['tf_s']!r} s differs from the scenario's "
                               f"tf_s = {scenario.tf!r} s: the run was not made with this plan")
    step = 2 * math.pi / enc["counts_per_rev"] if "counts_per_rev" in enc else 0.0
    motor, spikes = reject_spikes(motor, step)
    track, outliers = drop_outlier_frames(track, local)
    angle, origin, residual = rigid_fit(track.xy, local)
    check_rigid_fit(markers_file, residual, local)
    if kind == "driven":
        check_time_scale(folder / run_t.get("encoder", "encoder.csv"), t_enc, motor, scenario)
    check_time_spans(markers_file, t_enc, track.t)
    run = Run(folder, scenario, t_enc, motor, track, link, local, angle, origin, residual, align, offset, kind,
              int(spikes.size), outliers)
    if align == "xcorr" and kind == "driven":
        run = replace(run, camera_offset=estimate_camera_offset(run))
    return run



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
    J = arm.link_inertias.copy()
    J[-1] = J_last
    inertias = tuple(float(x) for x in np.cumsum(J[::-1])[::-1])
    return replace(arm, inertias=inertias, stiffness=(float(k),), damping=(float(c),))


