"""Measured runs against the model: paths, swept areas and their errors (Figures 14-16, Tables 5-6)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.evaluate import equivalent_swept_area, motion_swept_area, sampled_motion_swept_area
from ..base.errors import MeasurementError
from ..model.kinematics import tip_and_back_end
from .closed_loop import model_motion
from .records import Comparison
from .runs import Run, find_runs, load_run, measured_joint_angles


def compare_run(run: Run, *, rtol: float = 1e-4) -> Comparison:
    """Measured against modelled paths and swept areas (Figures 14-16, Tables 5-6).

    The measured swept area is the paper's algorithm on the measured motion
    refined by a cubic spline through the frames and converged to ``rtol``
    (within the motion time ``[0, tf]``).

    Returns
    -------
    Comparison
        ``area_measured_m2``, ``area_model_m2``, ``area_error_pct``,
        ``tip_rms_deviation_m``, ``tip_max_deviation_m``,
        ``back_end_rms_deviation_m``, ``back_end_max_deviation_m``,
        ``equivalent_area_m2``, ``reduction_measured_pct``, ``camera_offset_s``,
        ``fit_residual_rms_m``, ``tf_s``, the paths ``tip_m``, ``back_end_m``
        and ``model_tip_m``, ``model_back_end_m`` (lists of [x, y]).
    """

    s = run.scenario
    t, q = measured_joint_angles(run)
    inside = (t >= 0) & (t <= s.tf)
    motion = model_motion(s, run.control)  # a closed-loop run: the model's closed loop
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
    return Comparison(**_after_tf(run, t, q, q_model), **{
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
        "marker_gaps": tuple(tuple(g) for g in run.markers.gaps),
        "dropped_frames": run.markers.dropped,
        "encoder_outliers": run.encoder_outliers,
        "outlier_frames": run.outlier_frames,
        "tip_m": tip[inside],
        "back_end_m": back[inside],
        "model_tip_m": tip_m[inside],
        "model_back_end_m": back_m[inside],
    })


def _after_tf(run: Run, t: np.ndarray, q: np.ndarray, q_model: np.ndarray) -> dict:
    """A closed-loop run's rate and the rms of the passive joint's deviation from its target after tf, measured
    and modelled (rad); nothing for an open-loop run (its comparison unchanged)."""
    if run.control is None:
        return {}
    after, target = t > run.scenario.tf, run.scenario.q_end[-1]
    if not np.any(after):
        raise MeasurementError(f"{run.folder}: a closed-loop run needs camera frames after tf = {run.scenario.tf:g} s "
                               "(its holding is what is compared)")
    rms = lambda x: float(np.sqrt(np.mean((x[after, -1] - target) ** 2)))
    return {"closed_loop_rate_hz": run.control.settings.rate_hz, "after_tf_rms_measured_rad": rms(q),
            "after_tf_rms_model_rad": rms(q_model)}


def compare_folder_runs(folder: str | Path) -> dict:
    """Compare every run under ``folder`` (for ``flatarm paper --measured``): ``{"runs": [summary, ...]}``."""
    return {"runs": [compare_run(load_run(r)).summary() for r in find_runs(folder)]}


__all__ = ["compare_folder_runs", "compare_run"]
