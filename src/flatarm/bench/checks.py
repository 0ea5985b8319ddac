"""Plausibility checks of a measured run: encoder spikes, outlier camera frames, a rigid fit, the time scale.

Each either repairs what a bench records by accident (an isolated spike,
a frame with a wild marker), counted in the results, or refuses data that
cannot be what was planned (markers that are not on one rigid link, a move
a thousand times too long: a wrong unit) with a message naming the file.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..base.errors import MeasurementError
from ..planning import plan
from .pose import rigid_fit
from .records import MarkerTrack

#: Spike rejection: threshold in robust standard deviations of the second differences.
SPIKE_SIGMAS = 8.0
#: A frame whose rigid-fit residual exceeds this many times the median is an outlier.
OUTLIER_FRAME_FACTOR = 10.0
#: Largest rms rigid-fit residual relative to the markers' spread: beyond, they are not on one rigid link.
RIGID_FIT_LIMIT = 0.05
#: Largest ratio between the measured and the planned duration of the motor's move.
TIME_SCALE_LIMIT = 3.0
#: Largest ratio between the measured and the planned range of the motor's angle: a real motor follows its plan
#: within 5 % even with the spring off by -50 % to +100 % or the passive inertia by +-50 % (synthetic runs); a wrong
#: unit is off by 2 pi (rev and rad), 57.3 (deg and rad) or counts_per_rev / 360 (counts read as degrees).
MOVE_RATIO_LIMIT = 2.0
#: Largest gap (in sample periods) between the start or end of the motion and a record's first or last sample:
#: the rest-to-rest plan barely moves in its first and last few milliseconds, which padding with the rest poses
#: then covers.
EDGE_PERIODS = 3.0


def reject_spikes(angle: np.ndarray, step: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Replace isolated spikes of a sampled angle by the mean of their neighbours.

    A smooth, finely sampled motion has tiny second differences; a spike of
    height h gives ``-2h`` at the spike and ``h`` beside it.  The largest
    second difference beyond :data:`SPIKE_SIGMAS` robust standard deviations
    (and 4 quantisation ``step``) is bridged, and the search repeated.

    Returns
    -------
    angle : ndarray (N,)
        With spikes bridged.
    spikes : ndarray of int
        Their indices.
    """
    out = np.asarray(angle, dtype=float).copy()
    if out.size < 5:
        return out, np.zeros(0, dtype=int)
    d2 = out[:-2] - 2 * out[1:-1] + out[2:]
    limit = max(SPIKE_SIGMAS * 1.4826 * float(np.median(np.abs(d2 - np.median(d2)))), 4 * step, 1e-12)
    spikes = []
    for _ in range(max(out.size // 100, 1)):
        d2 = out[:-2] - 2 * out[1:-1] + out[2:]
        i = int(np.argmax(np.abs(d2)))
        if abs(d2[i]) <= limit:
            break
        out[i + 1] = 0.5 * (out[i] + out[i + 2])
        spikes.append(i + 1)
    return out, np.asarray(sorted(spikes), dtype=int)


def drop_outlier_frames(track: MarkerTrack, local: np.ndarray) -> tuple[MarkerTrack, int]:
    """The track without frames whose markers do not fit the rigid link (residual far above the median)."""
    _, _, residual = rigid_fit(track.xy, local)
    limit = OUTLIER_FRAME_FACTOR * max(float(np.median(residual)), 1e-9)
    bad = residual > limit
    if not np.any(bad) or bad.sum() > track.t.size // 10:
        return track, 0
    return replace(track, t=track.t[~bad], xy=track.xy[~bad]), int(bad.sum())


def check_rigid_fit(path: Path, residual: np.ndarray, local: np.ndarray) -> None:
    """Refuse markers whose rms rigid-fit residual exceeds :data:`RIGID_FIT_LIMIT` of their spread."""
    spread = float(np.sqrt(np.mean(np.sum((local - local.mean(axis=0)) ** 2, axis=1))))
    rms = float(np.sqrt(np.mean(residual ** 2)))
    if rms > RIGID_FIT_LIMIT * spread:
        raise MeasurementError(f"{path}: the markers do not move as one rigid link: rms fit residual "
                               f"{rms * 1e3:.3g} mm against a marker spread of {spread * 1e3:.3g} mm "
                               f"(limit {RIGID_FIT_LIMIT:.0%}); "
                               "swapped columns, a wrong calibration or wrong positions_link_m?")


def _move_duration(t: np.ndarray, angle: np.ndarray) -> float:
    """Time between 5 % and 95 % of a sampled move (s); 0 for no move."""
    travel = np.abs(angle - angle[0])
    total = float(np.abs(angle[-1] - angle[0]))
    if total == 0:
        return 0.0
    return float(t[np.argmax(travel >= 0.95 * total)] - t[np.argmax(travel >= 0.05 * total)])


def check_time_scale(path: Path, t: np.ndarray, motor: np.ndarray, scenario) -> None:
    """Refuse an encoder record whose move lasts far longer or shorter than the plan's (a wrong time unit)."""
    plan_t = np.linspace(0.0, scenario.tf, 2001)
    planned = _move_duration(plan_t, plan(scenario).q(plan_t)[:, 0])
    measured = _move_duration(t, motor)
    if planned > 0 and measured > 0 and not 1 / TIME_SCALE_LIMIT <= measured / planned <= TIME_SCALE_LIMIT:
        raise MeasurementError(f"{path}: the motor's move takes {measured:.4g} s, the plan's {planned:.4g} s "
                               f"(tf = {scenario.tf:g} s): check the time column's unit (t [s] or t [ms]) and that "
                               "the scenario is the plan that was run")


def check_time_spans(path: Path, t_enc: np.ndarray, t_cam: np.ndarray) -> None:
    """Refuse a camera record far longer or shorter than the encoder's (a wrong time unit in one of them)."""
    spans = (float(t_enc[-1] - t_enc[0]), float(t_cam[-1] - t_cam[0]))
    if not 1 / TIME_SCALE_LIMIT <= spans[1] / max(spans[0], 1e-300) <= TIME_SCALE_LIMIT:
        raise MeasurementError(f"{path}: the camera records {spans[1]:.4g} s, the encoder {spans[0]:.4g} s: "
                               "check the time columns' units (t [s] or t [ms])")


def check_angle_unit(path: Path, column: str, unit: str, written: np.ndarray, angle: np.ndarray,
                     planned_range: float, counts_per_rev: float | None = None) -> None:
    """Refuse a motor angle whose range is far from the plan's: a column in the wrong unit (say encoder counts
    under ``angle [deg]``), or a scenario that is not the plan that was run.

    Parameters
    ----------
    path : Path
        The encoder file, named in the error.
    column, unit : str
        The column's name and its declared unit.
    written : ndarray (N,)
        The values as written in the file.
    angle : ndarray (N,)
        The same read in that unit (rad).
    planned_range : float
        Range (max - min) of the plan's motor angle over the motion (rad); 0 skips the check (no planned move).
    counts_per_rev : float, optional
        The run's encoder resolution, to say what the values give read as counts.
    """
    measured = float(np.ptp(angle))
    if planned_range <= 0 or 1 / MOVE_RATIO_LIMIT <= measured / planned_range <= MOVE_RATIO_LIMIT:
        return
    looks = _what_the_values_look_like(written, unit, measured / planned_range, planned_range, counts_per_rev)
    raise MeasurementError(f"{path}: column {column!r} [{unit}]: the motor moves {measured:.4g} rad "
                           f"({float(np.ptp(written)):.4g} {unit} as written), {measured / planned_range:.3g} times "
                           f"the plan's {planned_range:.4g} rad: {looks}; check the column's unit and that the "
                           "scenario is the plan that was run")


def _what_the_values_look_like(written: np.ndarray, unit: str, ratio: float, planned_range: float,
                               counts_per_rev: float | None) -> str:
    """A phrase saying which unit the values fit: counts (integers), degrees or radians, or none."""
    span = float(np.ptp(written))
    if unit == "counts":
        return (f"[encoder] counts_per_rev = {counts_per_rev:g} in run.toml looks wrong: about "
                f"{span * 2 * math.pi / planned_range:.4g} would give the plan's move")
    if span >= 100 and np.all(written == np.round(written)):
        fits = (f"at counts_per_rev = {counts_per_rev:g} they give {span / counts_per_rev * 2 * math.pi:.4g} rad): "
                "name the column 'counts'") if counts_per_rev else \
            "): name the column 'counts' and give [encoder] counts_per_rev in run.toml"
        return f"they look like encoder counts (whole numbers spanning {span:.6g}{'; ' if counts_per_rev else ''}{fits}"
    for other, factor in (("rad", 1.0), ("deg", math.pi / 180)):
        if other != unit and 1 / MOVE_RATIO_LIMIT <= span * factor / planned_range <= MOVE_RATIO_LIMIT:
            return f"they look like {'radians' if other == 'rad' else 'degrees'}: write the column as [{other}]"
    return f"they fit no angle unit ({ratio:.3g} times too {'large' if ratio > 1 else 'small'})"


def check_motion_covered(path: Path, t: np.ndarray, tf: float, clock: str) -> None:
    """Refuse a record that does not cover the motion ``[0, tf]`` on the trigger's clock.

    Parameters
    ----------
    path : Path
        The record's file, named in the error.
    t : ndarray (N,)
        Its sample times on the trigger's clock (s), increasing.
    tf : float
        The motion time (s).
    clock : str
        How ``t`` was put on the trigger's clock, named in the error (say "camera time minus an offset of 0 s").
    """
    edge = EDGE_PERIODS * float(np.median(np.diff(t)))
    if t[0] <= edge and t[-1] >= tf - edge:
        return
    overlap = "does not overlap it" if t[0] > tf or t[-1] < 0 else "covers only part of it"
    raise MeasurementError(f"{path}: the samples span {t[0]:.4g} to {t[-1]:.4g} s on the trigger's clock ({clock}), "
                           f"the motion 0 to {tf:.4g} s: the record {overlap} (at most {edge:.3g} s may be missing "
                           "at either end); check the time column and [timing] in run.toml")


__all__ = ["check_angle_unit", "check_motion_covered", "check_rigid_fit", "check_time_scale", "check_time_spans",
           "drop_outlier_frames", "reject_spikes"]
