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

from .errors import FlatarmError, MeasurementError
from .io import check_increasing, read_csv_table, read_toml

#: Fewest encoder samples or camera frames a run may have.
MIN_SAMPLES = 10
#: Frame rate of synthetic cameras (Hz).
CAMERA_FPS_DEFAULT = 100.0


# ---------------------------------------------------------------------------
# drive profile


def drive_profile(plan, rate: float, *, torque_constant: float | None = None, gear_ratio: float = 1.0):
    """Torque (and motor current) of a plan at a drive's sample rate.

    Parameters
    ----------
    rate : float
        Sample rate (Hz).
    torque_constant : float, optional
        Motor torque constant ``kt`` (N m / A); gives the current
        ``tau / (kt * N)`` of a motor behind a gear of ratio ``N``.

    Returns
    -------
    t : ndarray (N,), torque : ndarray (N, n - m), current : ndarray (N, n - m) or None
    """
    if not (rate > 0 and math.isfinite(rate)):
        raise FlatarmError(f"rate = {rate!r} must be > 0 (Hz)")
    n = int(np.floor(plan.tf * rate + 1e-9)) + 1
    t = np.arange(n) / rate
    if t[-1] < plan.tf:
        t = np.append(t, plan.tf)
    tau = plan.torque(t)
    current = None
    if torque_constant is not None:
        if not (torque_constant > 0 and gear_ratio > 0):
            raise FlatarmError(f"torque_constant = {torque_constant!r} N m/A and gear_ratio = {gear_ratio!r} "
                               "must be > 0")
        current = tau / (torque_constant * gear_ratio)
    return t, tau, current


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
    if not isinstance(scale, (int, float)) or not scale > 0:
        raise MeasurementError(f"{path} [camera]: mm_per_px = {scale!r} must be > 0")
    origin = cam.get("origin_px", [0.0, 0.0])
    return Calibration(float(scale), (float(origin[0]), float(origin[1])), float(cam.get("rotation_deg", 0.0)),
                       bool(cam.get("y_down", True)))


def read_encoder(path: str | Path, *, counts_per_rev: float | None = None, offset: float = 0.0):
    """Times (N,) and motor angle (N,) (s, rad) from ``t, counts`` or ``t, angle`` columns."""
    header, data = read_csv_table(path, what="encoder data")
    if "t" not in header:
        raise MeasurementError(f"{path}: missing column 't'; need t and counts or angle")
    t = data[:, header.index("t")]
    if "angle" in header:
        angle = data[:, header.index("angle")]
    elif "counts" in header:
        if not counts_per_rev:
            raise MeasurementError(f"{path}: a counts column needs [encoder] counts_per_rev in run.toml")
        angle = data[:, header.index("counts")] / counts_per_rev * 2 * math.pi
    else:
        raise MeasurementError(f"{path}: missing column 'counts' or 'angle'")
    bad = np.flatnonzero(~(np.isfinite(t) & np.isfinite(angle)))
    if bad.size:
        raise MeasurementError(f"{path}: data row {bad[0] + 1}: missing or non-finite value")
    check_increasing(path, t)
    return t, angle + offset


@dataclass(frozen=True)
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
    header, data = read_csv_table(path, what="marker track")
    if "t" not in header:
        raise MeasurementError(f"{path}: missing column 't'")
    px = [f"m{i}_{a}" for i in (1, 2, 3) for a in ("u", "v")]
    mm = [f"m{i}_{a}" for i in (1, 2, 3) for a in ("x", "y")]
    if all(c in header for c in px):
        if calibration is None:
            raise MeasurementError(f"{path}: pixel columns need a calibration file ([run] calibration)")
        xy = calibration.to_world_m(data[:, [header.index(c) for c in px]].reshape(-1, 3, 2))
    elif all(c in header for c in mm):
        xy = data[:, [header.index(c) for c in mm]].reshape(-1, 3, 2) * 1e-3
    else:
        missing = [c for c in px if c not in header]
        raise MeasurementError(f"{path}: missing column(s) {', '.join(missing)} (or m1_x..m3_y in mm)")
    t = data[:, header.index("t")]
    if not np.all(np.isfinite(t)):
        raise MeasurementError(f"{path}: data row {int(np.flatnonzero(~np.isfinite(t))[0]) + 1}: time is missing")
    check_increasing(path, t)
    lost = ~np.all(np.isfinite(xy), axis=2)  # (N, 3)
    gaps = []
    for k in range(3):
        runs = np.flatnonzero(np.diff(np.r_[0, lost[:, k].astype(int), 0]))
        for a, b in zip(runs[::2], runs[1::2]):
            gaps.append((k + 1, float(t[a]), float(t[b - 1]), int(b - a)))
    if gaps and not interpolate_gaps:
        all_lost = np.flatnonzero(lost.all(axis=1))
        if all_lost.size:
            raise MeasurementError(f"{path}: data row {all_lost[0] + 1} (t = {t[all_lost[0]]:g} s): every marker "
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


@dataclass(frozen=True)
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
    angle, origin, residual = rigid_fit(track.xy, local)
    timing = cfg.get("timing", {})
    align = timing.get("align", "xcorr")
    if align not in ("xcorr", "trigger"):
        raise MeasurementError(f"{folder / 'run.toml'} [timing]: align = {align!r} must be 'xcorr' or 'trigger'")
    offset = float(timing.get("camera_offset_s", 0.0))
    kind = run_t.get("kind", "driven")
    if kind not in ("driven", "free"):
        raise MeasurementError(f"{folder / 'run.toml'} [run]: kind = {kind!r} must be 'driven' or 'free'")
    run = Run(folder, scenario, t_enc, motor, track, link, local, angle, origin, residual, align, offset, kind)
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


# ---------------------------------------------------------------------------
# comparison


def compare_run(run: Run, *, rtol: float = 1e-4) -> dict:
    """Measured against modelled paths and swept areas (Figures 14-16, Tables 5-6).

    The measured swept area is the paper's algorithm on the measured motion
    refined by a cubic spline through the frames and converged to ``rtol``
    (within the motion time ``[0, tf]``).

    Returns
    -------
    dict
        ``area_measured_m2``, ``area_model_m2``, ``area_error_pct``,
        ``tip_rms_deviation_m``, ``tip_max_deviation_m``,
        ``back_end_rms_deviation_m``, ``back_end_max_deviation_m``,
        ``equivalent_area_m2``, ``reduction_measured_pct``, ``camera_offset_s``,
        ``fit_residual_rms_m``, ``tf_s``, the paths ``tip_m``, ``back_end_m``
        and ``model_tip_m``, ``model_back_end_m`` (lists of [x, y]).
    """
    from .evaluate import equivalent_swept_area, motion_swept_area, sampled_motion_swept_area
    from .kinematics import tip_and_back_end

    s = run.scenario
    t, q = measured_joint_angles(run)
    inside = (t >= 0) & (t <= s.tf)
    motion = _model_motion(s)
    q_model = motion.q(np.clip(t, 0, None))
    tip, back = tip_and_back_end(s.arm, q)
    tip_m, back_m = tip_and_back_end(s.arm, q_model)
    dev_tip = np.linalg.norm(tip - tip_m, axis=1)[inside]
    dev_back = np.linalg.norm(back - back_m, axis=1)[inside]
    # the measured motion on [0, tf], padded by the rest poses at both ends
    tt = np.r_[0.0, t[inside], s.tf]
    qq = np.vstack([np.asarray(s.q_start), q[inside], q[inside][-1]])
    keep = np.r_[True, np.diff(tt) > 1e-9]
    measured = sampled_motion_swept_area(s.arm, tt[keep], qq[keep], rtol=rtol)
    model = motion_swept_area(s.arm, motion, rtol=rtol)
    eq = equivalent_swept_area(s.arm, s.q_start, s.q_end, rtol=rtol).area
    return {
        "tf_s": s.tf,
        "area_measured_m2": measured.area,
        "area_model_m2": model.area,
        "area_error_pct": 100 * (measured.area / model.area - 1),
        "tip_rms_deviation_m": float(np.sqrt(np.mean(dev_tip ** 2))),
        "tip_max_deviation_m": float(dev_tip.max()),
        "back_end_rms_deviation_m": float(np.sqrt(np.mean(dev_back ** 2))),
        "back_end_max_deviation_m": float(dev_back.max()),
        "equivalent_area_m2": eq,
        "reduction_measured_pct": 100 * (1 - measured.area / eq),
        "camera_offset_s": run.camera_offset,
        "fit_residual_rms_m": float(np.sqrt(np.mean(run.fit_residual ** 2))),
        "marker_gaps": [list(g) for g in run.markers.gaps],
        "dropped_frames": run.markers.dropped,
        "tip_m": tip[inside].tolist(),
        "back_end_m": back[inside].tolist(),
        "model_tip_m": tip_m[inside].tolist(),
        "model_back_end_m": back_m[inside].tolist(),
    }


def find_runs(folder: str | Path) -> list[Path]:
    """Run folders (holding ``run.toml``) in ``folder`` and its sub-folders, sorted."""
    folder = Path(folder)
    if (folder / "run.toml").exists():
        return [folder]
    runs = sorted(p.parent for p in folder.glob("*/run.toml"))
    if not runs:
        raise MeasurementError(f"{folder}: no run.toml in it or its sub-folders")
    return runs


def compare_folder_runs(folder: str | Path) -> dict:
    """Compare every run under ``folder`` (for ``flatarm paper --measured``)."""
    return {"runs": [compare_run(load_run(r)) for r in find_runs(folder)]}


# ---------------------------------------------------------------------------
# identification


def passive_response(theta_prev_t: np.ndarray, theta_prev: np.ndarray, k: float, c: float, J: float,
                     t_out: np.ndarray) -> np.ndarray:
    """Angle of the last (passive) link driven by the measured angle of the link before it.

    Solves ``J th'' + c th' + k th = k u + c u'`` from rest, with ``u`` the
    previous link's angle (linear interpolation between its samples, as
    ``scipy.signal.lsim``), and returns ``th`` at ``t_out``.
    """
    from scipy import signal

    u = theta_prev - theta_prev[0]
    system = signal.lti([c, k], [J, c, k])
    _, y, _ = signal.lsim(system, u, theta_prev_t - theta_prev_t[0])
    return np.interp(t_out, theta_prev_t, y) + theta_prev[0]


def identify_free_oscillation(t: np.ndarray, q: np.ndarray, inertia: float) -> dict:
    """Stiffness and damping from a free oscillation of the passive joint (the motor held still).

    Fits ``q(t) = q_inf + exp(-s t) (a cos(w t) + b sin(w t))`` by least
    squares; with the link's inertia ``J``, ``k = J (w^2 + s^2)`` and
    ``c = 2 J s``, their standard deviations propagated from the fit's
    covariance.

    Parameters
    ----------
    t, q : ndarray (N,)
        Times (s) and passive joint angle (rad), after the release.
    inertia : float
        Inertia of the passive link about its joint (kg m^2).
    """
    from scipy import optimize, signal

    t = np.asarray(t, float) - t[0]
    q = np.asarray(q, float)
    # start values: dominant frequency of the detrended signal, decay from the envelope
    f, p = signal.periodogram(q - q.mean(), fs=1.0 / float(np.median(np.diff(t))))
    w0 = 2 * math.pi * f[1 + int(np.argmax(p[1:]))]
    x0 = np.array([q.mean(), q[0] - q.mean(), 0.0, w0, 0.1])

    def model(x):
        q_inf, a, b, w, s = x
        return q_inf + np.exp(-s * t) * (a * np.cos(w * t) + b * np.sin(w * t))

    res = optimize.least_squares(lambda x: model(x) - q, x0, method="lm", xtol=1e-14, ftol=1e-14)
    dof = max(t.size - 5, 1)
    cov = np.linalg.pinv(res.jac.T @ res.jac) * float(res.fun @ res.fun) / dof
    w, s = res.x[3], res.x[4]
    J = float(inertia)
    grad_k = np.array([0, 0, 0, 2 * J * w, 2 * J * s])
    grad_c = np.array([0, 0, 0, 0, 2 * J])
    return {"k3_nm_per_rad": J * (w * w + s * s), "k3_std": float(np.sqrt(grad_k @ cov @ grad_k)),
            "c3_nm_s_per_rad": 2 * J * s, "c3_std": float(np.sqrt(grad_c @ cov @ grad_c)),
            "damped_frequency_hz": abs(w) / (2 * math.pi), "residual_rms_rad": float(np.sqrt(np.mean(res.fun ** 2))),
            "n_frames": int(t.size), "method": "free oscillation, damped sinusoid"}


def identify_run(run: Run, *, fit_inertia: bool = False) -> dict:
    """Fit the passive joint's stiffness and damping (and optionally its link's inertia) to a run.

    Output-error least squares: the passive link's measured angle against
    :func:`passive_response` driven by the encoder's motor angle, with the
    camera time offset as an extra unknown.  Without ``fit_inertia`` the
    link's inertia is the model's (the kinematics alone fix only k/J and
    c/J); with it, the motor equation is used as well: the full arm is
    driven by the planned torque (closed form) and both the encoder and the
    camera angles are fitted.  Standard deviations come from the Jacobian at
    the optimum, scaled by the residual variance.

    Returns
    -------
    dict
        ``k3_nm_per_rad``, ``k3_std``, ``c3_nm_s_per_rad``, ``c3_std``,
        (``inertia_kg_m2``, ``inertia_std``), ``camera_offset_s``,
        ``residual_rms_rad``, ``n_frames``, ``nominal_k3_nm_per_rad``,
        ``nominal_c3_nm_s_per_rad``.
    """
    from scipy import optimize

    arm = run.scenario.arm
    k0, c0 = arm.stiffness[0], max(arm.damping[0], 1e-9)
    J0 = arm.link_inertias[-1]
    if run.kind == "free":
        if fit_inertia:
            raise FlatarmError("a free oscillation fixes only k/J and c/J: the inertia cannot be fitted from it")
        t = run.markers.t
        motor = np.interp(t, run.t_enc, run.motor_angle)
        out = identify_free_oscillation(t, run.link_angle - motor, J0)
        out.update(nominal_k3_nm_per_rad=k0, nominal_c3_nm_s_per_rad=arm.damping[0])
        return out
    t_cam = run.markers.t
    theta = run.link_angle
    # resample the encoder on a uniform grid for lsim
    dt = float(np.median(np.diff(run.t_enc)))
    grid = np.arange(run.t_enc[0], run.t_enc[-1], dt)
    motor = np.interp(grid, run.t_enc, run.motor_angle)

    if not fit_inertia:
        def residual(p):
            k, c, off = k0 * p[0], c0 * p[1], p[2]
            return passive_response(grid, motor, k, c, J0, t_cam - off) - theta

        x0 = np.array([1.0, 1.0, run.camera_offset])
        scale = np.array([0.05, 0.5, 0.01])
    else:
        from .dynamics import ClosedFormMotion

        plan = run.scenario.plan()
        # weights: the encoder's quantisation step and the camera's angle noise (fit residual over marker spread)
        steps = np.abs(np.diff(run.motor_angle))
        enc_sigma = max(float(steps[steps > 0].min()) if np.any(steps > 0) else 1e-4, 1e-9) / math.sqrt(12)
        cam_sigma = max(float(np.sqrt(np.mean(run.fit_residual ** 2))) / _marker_spread(run), 1e-6)

        def residual(p):
            k, c, J, off = k0 * p[0], c0 * p[1], J0 * p[2], p[3]
            motion = ClosedFormMotion(plan, arm=_arm_with(arm, k, c, J))
            q_enc = motion.q(np.clip(grid, 0, None))[:, 0]
            th = motion.theta(np.clip(t_cam - off, 0, None))[:, -1]
            return np.concatenate([(th - theta) / cam_sigma, (q_enc - motor) / enc_sigma])

        x0 = np.array([1.0, 1.0, 1.0, run.camera_offset])
        scale = np.array([0.05, 0.5, 0.05, 0.01])
    lower = np.r_[np.full(x0.size - 1, 1e-3), -1.0]
    upper = np.r_[np.full(x0.size - 1, 1e3), 1.0]
    res = optimize.least_squares(residual, x0, x_scale=scale, bounds=(lower, upper), method="trf",
                                 xtol=1e-12, ftol=1e-12, gtol=1e-12)
    if not res.success:
        raise FlatarmError(f"identification did not converge: {res.message}")
    dof = max(res.fun.size - x0.size, 1)
    s2 = float(res.fun @ res.fun) / dof
    cov = np.linalg.pinv(res.jac.T @ res.jac) * s2
    std = np.sqrt(np.diag(cov))
    out = {
        "k3_nm_per_rad": k0 * res.x[0], "k3_std": k0 * std[0],
        "c3_nm_s_per_rad": c0 * res.x[1], "c3_std": c0 * std[1],
        "camera_offset_s": float(res.x[-1]), "camera_offset_std": float(std[-1]),
        "residual_rms_rad": float(np.sqrt(np.mean(residual(res.x)[: t_cam.size] ** 2)))
        * (1.0 if not fit_inertia else cam_sigma),
        "n_frames": int(t_cam.size), "nominal_k3_nm_per_rad": k0, "nominal_c3_nm_s_per_rad": arm.damping[0],
        "method": "output error, passive link driven by the encoder angle" if not fit_inertia
        else "output error, full arm driven by the planned torque",
    }
    if fit_inertia:
        out.update(inertia_kg_m2=J0 * res.x[2], inertia_std=J0 * std[2], nominal_inertia_kg_m2=J0)
    return out


def _free_motion(arm, deflection: float):
    """q(t) of a free oscillation: motor at 0, passive joint released from ``deflection`` at rest."""
    J, k, c = arm.link_inertias[-1], arm.stiffness[0], arm.damping[0]
    s = c / (2 * J)
    w = math.sqrt(k / J - s * s)

    def q(t):
        t = np.asarray(t, float)
        qp = deflection * np.exp(-s * t) * (np.cos(w * t) + s / w * np.sin(w * t))
        return np.column_stack([np.zeros_like(t), qp])

    return q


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


# ---------------------------------------------------------------------------
# synthetic experiments


def synthesize(
    out: str | Path,
    *,
    seed: int = 0,
    scenario=None,
    tf: float | None = None,
    stiffness_error: float = 0.03,
    damping_error: float = 0.0,
    inertia_error: float = 0.0,
    t_after: float = 2.0,
    encoder_rate: float = 1000.0,
    counts_per_rev: int = 5000,
    fps: float = CAMERA_FPS_DEFAULT,
    mm_per_px: float = 0.30,
    pixel_noise: float = 0.5,
    drop_rate: float = 0.02,
    lost_marker_frames: int = 3,
    camera_offset: float = 0.0123,
    markers_link: tuple = ((0.02, 0.006), (0.05, -0.006), (0.075, 0.0)),
    free_deflection: float | None = None,
) -> Path:
    """Write a synthetic measured run of the prototype, with the true parameters in ``truth.json``.

    The arm that "really" moves has its stiffness, damping and last-link
    inertia off the model's by the given relative errors; it is driven by the
    model's planned torques (what the bench does).  The encoder is quantised
    to ``counts_per_rev``; the camera runs at ``fps`` with a clock offset,
    Gaussian pixel noise of ``pixel_noise`` px at ``mm_per_px`` (the paper:
    about 0.30 mm per pixel), a fraction ``drop_rate`` of frames dropped and
    one marker lost for ``lost_marker_frames`` frames.  With
    ``free_deflection`` (rad) the run is a free oscillation instead: the
    motor held at 0 and the passive link released from that deflection at
    rest, recorded for ``t_after`` seconds.
    """
    from .dynamics import ClosedFormMotion
    from .io import write_csv, write_json, write_text
    from .kinematics import joint_positions
    from .scenario import load_preset, preset_path

    rng = np.random.default_rng(seed)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    nominal = scenario or load_preset("prototype")
    if tf is not None:
        nominal = nominal.with_changes(tf=tf)
    arm = nominal.arm
    if arm.n_motors != 1:
        raise FlatarmError("synthetic runs are for a one-motor arm (the prototype)")
    true_arm = _arm_with(arm, arm.stiffness[0] * (1 + stiffness_error), arm.damping[0] * (1 + damping_error),
                         arm.link_inertias[-1] * (1 + inertia_error))
    plan = nominal.plan()
    if free_deflection is None:
        motion_q = ClosedFormMotion(plan, arm=true_arm).q
        t_end = nominal.tf + t_after
    else:
        motion_q = _free_motion(true_arm, float(free_deflection))
        t_end = t_after
    t_enc = np.arange(0.0, t_end, 1.0 / encoder_rate)
    q_enc = motion_q(t_enc)
    counts = np.round(q_enc[:, 0] / (2 * math.pi) * counts_per_rev)
    write_csv(out / "encoder.csv", ["t [s]", "counts"], np.column_stack([t_enc, counts]),
              comments=[f"synthetic encoder, {counts_per_rev} counts per revolution, {encoder_rate:g} Hz"])
    t_cam = np.arange(camera_offset, t_end, 1.0 / fps)
    t_cam = t_cam[rng.random(t_cam.size) >= drop_rate]
    q_cam = motion_q(np.clip(t_cam - camera_offset, 0, None))
    theta = np.cumsum(q_cam, axis=1)
    joints = joint_positions(arm.lengths, theta)
    c, s = np.cos(theta[:, -1]), np.sin(theta[:, -1])
    local = np.asarray(markers_link, dtype=float)
    world = joints[:, -2, None, :] + np.stack([c[:, None] * local[:, 0] - s[:, None] * local[:, 1],
                                                s[:, None] * local[:, 0] + c[:, None] * local[:, 1]], axis=-1)
    calibration = Calibration(mm_per_px=mm_per_px, origin_px=(1032.0, 772.0), rotation_deg=1.5)
    px = calibration.to_pixels(world) + rng.normal(0.0, pixel_noise, world.shape)
    if lost_marker_frames:
        start = rng.integers(t_cam.size // 4, t_cam.size // 2)
        px[start:start + lost_marker_frames, 1] = np.nan
    cols = ["t [s]"] + [f"m{i}_{a} [px]" for i in (1, 2, 3) for a in ("u", "v")]
    write_csv(out / "markers.csv", cols, np.column_stack([t_cam, px.reshape(len(t_cam), 6)]),
              comments=[f"synthetic camera, {fps:g} fps, {pixel_noise:g} px noise, camera clock offset unknown"])
    write_text(out / "calibration.toml", f"[camera]\nmm_per_px = {mm_per_px!r}\norigin_px = [1032.0, 772.0]\n"
                                         "rotation_deg = 1.5\ny_down = true\n")
    scenario_text = preset_path("prototype").read_text() if scenario is None else None
    if scenario_text is None:
        raise FlatarmError("synthesize writes the prototype preset as arm.toml; pass no scenario")
    scenario_text = scenario_text.replace("tf_s = 0.6", f"tf_s = {nominal.tf!r}")
    write_text(out / "arm.toml", scenario_text)
    write_text(out / "run.toml", (
        '[run]\nscenario = "arm.toml"\nencoder = "encoder.csv"\nmarkers = "markers.csv"\n'
        f'calibration = "calibration.toml"\ntf_s = {nominal.tf!r}\n'
        + ('kind = "free"\n' if free_deflection is not None else "")
        + f"[encoder]\ncounts_per_rev = {counts_per_rev}\n"
        f"[markers]\nlink = {arm.n_links}\npositions_link_m = {[list(p) for p in markers_link]!r}\n"
        '[timing]\nalign = "xcorr"\n'))
    truth = {"kind": "driven" if free_deflection is None else "free", "k3_nm_per_rad": true_arm.stiffness[0], "c3_nm_s_per_rad": true_arm.damping[0],
             "inertia_kg_m2": float(true_arm.link_inertias[-1]), "camera_offset_s": camera_offset,
             "nominal_k3_nm_per_rad": arm.stiffness[0], "nominal_c3_nm_s_per_rad": arm.damping[0],
             "seed": seed, "tf_s": nominal.tf, "pixel_noise_px": pixel_noise, "mm_per_px": mm_per_px,
             "fps": fps, "drop_rate": drop_rate, "counts_per_rev": counts_per_rev}
    write_json(out / "truth.json", truth)
    return out

