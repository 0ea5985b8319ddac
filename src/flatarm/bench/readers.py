"""Readers of a run's measurements: encoder angles and marker tracks (CSV with units)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..base.errors import MeasurementError
from ..base.io import read_csv_table
from .camera import Calibration
from .checks import check_angle_unit
from .records import MarkerTrack


def read_encoder(path: str | Path, *, counts_per_rev: float | None = None, offset: float = 0.0,
                 planned_range: float | None = None):
    """Times (N,) and motor angle (N,) (s, rad) from ``t, counts`` or ``t, angle`` columns (units honoured).

    With ``planned_range`` (the range of the plan's motor angle, rad), a record whose range is far from it is
    refused (:func:`flatarm.bench.checks.check_angle_unit`): encoder counts under ``angle [deg]``, say.
    """

    table = read_csv_table(path, what="encoder data")
    if not table.has("t"):
        raise MeasurementError(f"{path}: missing column 't'; need t and counts or angle")
    t = table.column("t", "time", "s")
    if table.has("angle"):
        column, angle = "angle", table.column("angle", "angle", "rad")
    elif table.has("counts"):
        if not counts_per_rev:
            raise MeasurementError(f"{path}: a counts column needs [encoder] counts_per_rev in run.toml")
        column, angle = "counts", table.column("counts", "counts", "counts") / counts_per_rev * 2 * math.pi
    else:
        raise MeasurementError(f"{path}: missing column 'counts' or 'angle'")
    table.check_increasing(t)
    if planned_range is not None:
        i = table.names.index(column)
        check_angle_unit(Path(path), column, table.units[i] or ("rad" if column == "angle" else "counts"),
                         table.data[:, i], angle, planned_range, counts_per_rev)
    return t, angle + offset


def _marker_positions(path, table, calibration: Calibration | None) -> np.ndarray:
    """Marker positions (N, 3, 2) in the work cell (m), from pixel columns (through the calibration) or mm columns."""
    px = [f"m{i}_{a}" for i in (1, 2, 3) for a in ("u", "v")]
    mm = [f"m{i}_{a}" for i in (1, 2, 3) for a in ("x", "y")]
    if all(table.has(c) for c in px):
        if calibration is None:
            raise MeasurementError(f"{path}: pixel columns need a calibration file ([run] calibration)")
        uv = np.column_stack([table.column(c, "pixels", "px", finite=False) for c in px])
        return calibration.to_world_m(uv.reshape(-1, 3, 2))
    if all(table.has(c) for c in mm):
        return np.column_stack([table.column(c, "length", "mm", finite=False) for c in mm]).reshape(-1, 3, 2)
    missing = [c for c in px if not table.has(c)]
    raise MeasurementError(f"{path}: missing column(s) {', '.join(missing)} (or m1_x..m3_y in mm)")


def _gaps(t: np.ndarray, lost: np.ndarray) -> list[tuple[int, float, float, int]]:
    """Runs of lost frames per marker: ``(marker, first_time, last_time, frames)``; ``lost`` is (N, 3)."""
    gaps = []
    for k in range(lost.shape[1]):
        runs = np.flatnonzero(np.diff(np.r_[0, lost[:, k].astype(int), 0]))
        gaps.extend((k + 1, float(t[a]), float(t[b - 1]), int(b - a)) for a, b in zip(runs[::2], runs[1::2]))
    return gaps


def _bridged(path, t: np.ndarray, xy: np.ndarray, lost: np.ndarray) -> np.ndarray:
    """``xy`` with each marker's lost frames interpolated linearly in time."""
    xy = xy.copy()
    for k in range(lost.shape[1]):
        ok = ~lost[:, k]
        if ok.sum() < 2:
            raise MeasurementError(f"{path}: marker {k + 1} is seen in fewer than 2 frames")
        for a in range(2):
            xy[~ok, k, a] = np.interp(t[~ok], t[ok], xy[ok, k, a])
    return xy


def read_markers(path: str | Path, calibration: Calibration | None, *, interpolate_gaps: bool = False) -> MarkerTrack:
    """Read a marker track; pixel columns need a calibration.

    Lost markers (NaN) are reported as gaps and are interpolated linearly in
    time only with ``interpolate_gaps``; a frame with no marker at all is an
    error unless interpolated.
    """
    table = read_csv_table(path, what="marker track")
    if not table.has("t"):
        raise MeasurementError(f"{path}: missing column 't'")
    xy = _marker_positions(path, table, calibration)
    t = table.column("t", "time", "s")
    table.check_increasing(t)
    lost = ~np.all(np.isfinite(xy), axis=2)  # (N, 3)
    gaps = _gaps(t, lost)
    if gaps and not interpolate_gaps:
        all_lost = np.flatnonzero(lost.all(axis=1))
        if all_lost.size:
            raise MeasurementError(f"{path}:{table.lines[all_lost[0]]} (t = {t[all_lost[0]]:g} s): every marker "
                                   "lost; pass interpolate_gaps (--interpolate-gaps) to bridge it")
    if interpolate_gaps and gaps:
        xy = _bridged(path, t, xy, lost)
    period = np.median(np.diff(t)) if t.size > 1 else 0.0
    dropped = int(np.sum(np.round(np.diff(t) / period) - 1)) if period > 0 else 0
    return MarkerTrack(t, xy, gaps, dropped)

