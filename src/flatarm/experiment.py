"""Bench experiments: drive profiles, measured data, marker poses, comparison, identification, synthetic runs.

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

``calibration.toml``: ``[camera] mm_per_px, origin_px = [u0, v0], rotation_deg,
y_down = true`` (x = mm_per_px (u - u0), y = -mm_per_px (v - v0), then rotated),
or ``homography = [[...], [...], [...]]`` mapping (u, v, 1) to (x, y, w) in mm.

The encoder measures the motor joint(s); for the prototype (one motor) that
is the absolute angle of link 1.  The markers give the passive link's pose
by a least-squares rigid fit (Kabsch); its angle minus the motor's is the
passive joint angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import MeasurementError
from .io import read_csv_table, read_toml

#: Fewest encoder samples or camera frames a run may have.
MIN_SAMPLES = 10


# ---------------------------------------------------------------------------
# reading measurements


@dataclass(frozen=True)
class Calibration:
    """Pixel to work-cell transform of the camera (mm)."""

    mm_per_px: float = 1.0
    origin_px: tuple[float, float] = (0.0, 0.0)
    rotation_deg: float = 0.0
    y_down: bool = True
    homography: tuple | None = None

    def to_world_m(self, uv: np.ndarray) -> np.ndarray:
        """Pixel coordinates (..., 2) to work-cell metres (..., 2)."""
        uv = np.asarray(uv, dtype=float)
        if self.homography is not None:
            H = np.asarray(self.homography, dtype=float)
            h = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1) @ H.T
            return h[..., :2] / h[..., 2:3] * 1e-3
        x = (uv[..., 0] - self.origin_px[0]) * self.mm_per_px
        y = (uv[..., 1] - self.origin_px[1]) * self.mm_per_px * (-1.0 if self.y_down else 1.0)
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        return np.stack([c * x - s * y, s * x + c * y], axis=-1) * 1e-3

    def to_pixels(self, xy_m: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_world_m` (no homography)."""
        if self.homography is not None:
            H = np.linalg.inv(np.asarray(self.homography, dtype=float))
            xy = np.asarray(xy_m) * 1e3
            h = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1) @ H.T
            return h[..., :2] / h[..., 2:3]
        xy = np.asarray(xy_m, dtype=float) * 1e3
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        x, y = c * xy[..., 0] + s * xy[..., 1], -s * xy[..., 0] + c * xy[..., 1]
        u = x / self.mm_per_px + self.origin_px[0]
        v = y / self.mm_per_px * (-1.0 if self.y_down else 1.0) + self.origin_px[1]
        return np.stack([u, v], axis=-1)


def read_calibration(path: str | Path) -> Calibration:
    """Read ``calibration.toml`` (see the module docstring)."""
    path = Path(path)
    data = read_toml(path, error=MeasurementError)
    cam = data.get("camera")
    if not isinstance(cam, dict):
        raise MeasurementError(f"{path}: missing table [camera]")
    allowed = {"mm_per_px", "origin_px", "rotation_deg", "y_down", "homography"}
    if set(cam) - allowed:
        raise MeasurementError(f"{path} [camera]: unknown key {sorted(set(cam) - allowed)[0]!r}")
    if "homography" in cam:
        H = np.asarray(cam["homography"], dtype=float)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-300:
            raise MeasurementError(f"{path} [camera]: homography must be an invertible 3 x 3 matrix")
        return Calibration(homography=tuple(map(tuple, H.tolist())))
    scale = cam.get("mm_per_px")
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale < 1e6:
        raise MeasurementError(f"{path} [camera]: mm_per_px = {scale!r} must be a number in (0, 1e6)")
    origin = cam.get("origin_px", [0.0, 0.0])
    if not (isinstance(origin, list) and len(origin) == 2 and all(_is_number(v) for v in origin)):
        raise MeasurementError(f"{path} [camera]: origin_px = {origin!r} must be two finite numbers [u0, v0]")
    rotation = cam.get("rotation_deg", 0.0)
    if not _is_number(rotation):
        raise MeasurementError(f"{path} [camera]: rotation_deg = {rotation!r} must be a finite number")
    y_down = cam.get("y_down", True)
    if not isinstance(y_down, bool):
        raise MeasurementError(f"{path} [camera]: y_down = {y_down!r} must be true or false (a TOML boolean)")
    return Calibration(float(scale), (float(origin[0]), float(origin[1])), float(rotation), y_down)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def read_encoder(path: str | Path, *, counts_per_rev: float | None = None, offset: float = 0.0):
    """Times (N,) and motor angle (N,) (s, rad) from ``t, counts`` or ``t, angle`` columns (units honoured)."""
    table = read_csv_table(path, what="encoder data")
    if not table.has("t"):
        raise MeasurementError(f"{path}: missing column 't'; need t and counts or angle")
    t = table.column("t", "time", "s")
    if table.has("angle"):
        angle = table.column("angle", "angle", "rad")
    elif table.has("counts"):
        if not counts_per_rev:
            raise MeasurementError(f"{path}: a counts column needs [encoder] counts_per_rev in run.toml")
        angle = table.column("counts", "counts", "counts") / counts_per_rev * 2 * math.pi
    else:
        raise MeasurementError(f"{path}: missing column 'counts' or 'angle'")
    table.check_increasing(t)
    return t, angle + offset


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class MarkerTrack:
    """Marker positions per frame.

    Attributes
    ----------
    t : ndarray (N,)
        Frame times (s).
    xy : ndarray (N, 3, 2)
        Marker positions in the work cell (m); NaN where a marker was lost.
    gaps : list of (marker, first_time, last_time, frames)
        Runs of frames where a marker was lost.
    dropped : int
        Frames missing from the time base (gaps between frames longer than 1.5 periods).
    """

    t: np.ndarray
    xy: np.ndarray
    gaps: list = field(default_factory=list)
    dropped: int = 0


def read_markers(path: str | Path, calibration: Calibration | None, *, interpolate_gaps: bool = False) -> MarkerTrack:
    """Read a marker track; pixel columns need a calibration.

    Lost markers (NaN) are reported as gaps and are interpolated linearly in
    time only with ``interpolate_gaps``; a frame with no marker at all is an
    error unless interpolated.
    """
    table = read_csv_table(path, what="marker track")
    if not table.has("t"):
        raise MeasurementError(f"{path}: missing column 't'")
    px = [f"m{i}_{a}" for i in (1, 2, 3) for a in ("u", "v")]
    mm = [f"m{i}_{a}" for i in (1, 2, 3) for a in ("x", "y")]
    if all(table.has(c) for c in px):
        if calibration is None:
            raise MeasurementError(f"{path}: pixel columns need a calibration file ([run] calibration)")
        uv = np.column_stack([table.column(c, "pixels", "px", finite=False) for c in px])
        xy = calibration.to_world_m(uv.reshape(-1, 3, 2))
    elif all(table.has(c) for c in mm):
        xy = np.column_stack([table.column(c, "length", "mm", finite=False) for c in mm]).reshape(-1, 3, 2)
    else:
        missing = [c for c in px if not table.has(c)]
        raise MeasurementError(f"{path}: missing column(s) {', '.join(missing)} (or m1_x..m3_y in mm)")
    t = table.column("t", "time", "s")
    table.check_increasing(t)
    lost = ~np.all(np.isfinite(xy), axis=2)  # (N, 3)
    gaps = []
    for k in range(3):
        runs = np.flatnonzero(np.diff(np.r_[0, lost[:, k].astype(int), 0]))
        for a, b in zip(runs[::2], runs[1::2]):
            gaps.append((k + 1, float(t[a]), float(t[b - 1]), int(b - a)))
    if gaps and not interpolate_gaps:
        all_lost = np.flatnonzero(lost.all(axis=1))
        if all_lost.size:
            raise MeasurementError(f"{path}:{table.lines[all_lost[0]]} (t = {t[all_lost[0]]:g} s): every marker "
                                   "lost; pass interpolate_gaps (--interpolate-gaps) to bridge it")
    if interpolate_gaps and gaps:
        xy = xy.copy()
        for k in range(3):
            ok = ~lost[:, k]
            if ok.sum() < 2:
                raise MeasurementError(f"{path}: marker {k + 1} is seen in fewer than 2 frames")
            for a in range(2):
                xy[~ok, k, a] = np.interp(t[~ok], t[ok], xy[ok, k, a])
    period = np.median(np.diff(t)) if t.size > 1 else 0.0
    dropped = int(np.sum(np.round(np.diff(t) / period) - 1)) if period > 0 else 0
    return MarkerTrack(t, xy, gaps, dropped)


def rigid_fit(xy: np.ndarray, local: np.ndarray):
    """Least-squares rigid pose (Kabsch) of a link from its markers, per frame.

    Parameters
    ----------
    xy : ndarray (N, K, 2)
        Measured marker positions (m); NaN markers are left out of that frame's fit.
    local : ndarray (K, 2)
        Marker positions in the link frame (m).

    Returns
    -------
    angle : ndarray (N,)
        Absolute angle of the link (rad).
    origin : ndarray (N, 2)
        Position of the link frame's origin (its joint) (m).
    residual : ndarray (N,)
        RMS distance between the fitted and measured markers (m).
    """
    xy = np.asarray(xy, dtype=float)
    local = np.asarray(local, dtype=float)
    w = np.all(np.isfinite(xy), axis=2).astype(float)  # (N, K)
    if np.any(w.sum(axis=1) < 2):
        i = int(np.flatnonzero(w.sum(axis=1) < 2)[0])
        raise MeasurementError(f"frame {i + 1}: fewer than 2 markers seen, no pose")
    X = np.where(w[..., None] > 0, xy, 0.0)
    wn = w / w.sum(axis=1, keepdims=True)
    cx = np.einsum("nk,nkd->nd", wn, X)
    cl = wn @ local  # (N, 2)
    P = X - cx[:, None, :]
    Q = local[None] - cl[:, None, :]
    # 2-D Kabsch: the rotation angle maximising sum w (Q_k rotated . P_k)
    sxx = np.einsum("nk,nk->n", w, Q[..., 0] * P[..., 0] + Q[..., 1] * P[..., 1])
    sxy = np.einsum("nk,nk->n", w, Q[..., 0] * P[..., 1] - Q[..., 1] * P[..., 0])
    angle = np.arctan2(sxy, sxx)
    c, s = np.cos(angle), np.sin(angle)
    origin = cx - np.stack([c * cl[:, 0] - s * cl[:, 1], s * cl[:, 0] + c * cl[:, 1]], axis=-1)
    fitted = origin[:, None, :] + np.stack([c[:, None] * local[:, 0] - s[:, None] * local[:, 1],
                                            s[:, None] * local[:, 0] + c[:, None] * local[:, 1]], axis=-1)
    err2 = np.where(w > 0, np.sum((fitted - X) ** 2, axis=-1), 0.0)
    residual = np.sqrt(err2.sum(axis=1) / w.sum(axis=1))
    return np.unwrap(angle), origin, residual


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
    from .scenario import load_scenario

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
    from .run_checks import check_rigid_fit, check_time_scale, check_time_spans, drop_outlier_frames, reject_spikes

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


def _model_motion(scenario):
    from .dynamics import ClosedFormMotion

    return ClosedFormMotion(scenario.plan())


def estimate_camera_offset(run: Run, *, search: float = 0.25) -> float:
    """Camera time minus trigger time, by cross-correlating the passive link's angle with the model's.

    The normalised cross-correlation of the measured and modelled link angle
    (resampled at the camera rate) is maximised over shifts within
    ``search`` seconds, then refined by a parabola through the best three.
    """
    motion = _model_motion(run.scenario)
    t = run.markers.t
    period = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], period / 4)
    meas = np.interp(grid, t, run.link_angle)
    shifts = np.arange(-search, search + 1e-12, period / 4)
    score = np.empty(shifts.size)
    for i, d in enumerate(shifts):
        model = motion.theta(np.clip(grid - d, 0, None))[:, -1]
        a, b = meas - meas.mean(), model - model.mean()
        score[i] = np.dot(a, b) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-300)
    j = int(np.argmax(score))
    if 0 < j < shifts.size - 1:
        y0, y1, y2 = score[j - 1:j + 2]
        denom = y0 - 2 * y1 + y2
        if denom < 0:
            return float(shifts[j] + 0.5 * (y0 - y2) / denom * (shifts[1] - shifts[0]))
    return float(shifts[j])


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


__all__ = ["Calibration", "MarkerTrack", "Run", "estimate_camera_offset", "find_runs", "load_run",
           "measured_joint_angles", "read_calibration", "read_encoder", "read_markers", "rigid_fit"]
