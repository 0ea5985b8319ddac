"""Clock alignment of the camera to the trigger: cross-correlation of the passive link's angle with the model's."""

from __future__ import annotations

import numpy as np


def model_motion(scenario):
    """The closed-form motion of a scenario's plan (what the bench was driven with)."""
    from ..dynamics import ClosedFormMotion

    return ClosedFormMotion(scenario.plan())


def estimate_camera_offset(run, *, search: float = 0.25) -> float:
    """Camera time minus trigger time, by cross-correlating the passive link's angle with the model's.

    The normalised cross-correlation of the measured and modelled link angle
    (resampled at the camera rate) is maximised over shifts within
    ``search`` seconds, then refined by a parabola through the best three.
    """
    motion = model_motion(run.scenario)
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

