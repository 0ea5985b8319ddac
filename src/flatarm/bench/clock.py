"""Clock alignment of the camera to the trigger: cross-correlation of the passive link's angle with the model's."""

from __future__ import annotations

import numpy as np
from scipy.signal import correlate

from .closed_loop import model_motion  # the plan's closed form, or a closed-loop run's model (also named here)

#: Shifts tried per camera frame period (the best is then refined by a parabola).
SHIFTS_PER_FRAME = 4
#: A window of the model whose rms spread is below this fraction of the model's range is at rest.
REST_FRACTION = 1e-6


def estimate_camera_offset(run, *, search: float | None = None) -> float:
    """Camera time minus trigger time (s), by cross-correlating the passive link's angle with the model's.

    The normalised cross-correlation of the measured and modelled link angle
    (both on a uniform grid of a quarter camera frame) is maximised over
    every shift that puts the motion's start within the camera record (the
    camera's clock may start anywhere: a record whose times are 10 s late is
    aligned as well as one on the trigger's clock), then refined by a
    parabola through the best three.

    Parameters
    ----------
    run : Run
        Its markers' times (N,) (s, camera clock), passive link angle (N,) (rad) and scenario.
    search : float, optional
        Only shifts within ``search`` seconds of 0 (s); default every shift where the camera sees the motion.

    Returns
    -------
    float
        The offset (s).
    """

    motion = model_motion(run.scenario, run.control)
    t = run.markers.t
    step = float(np.median(np.diff(t))) / SHIFTS_PER_FRAME
    grid = t[0] + step * np.arange(_steps(t[-1] - t[0], step))  # not arange(t0, t1): the same for any clock origin
    meas = np.interp(grid, t, run.link_angle)
    low, high = (t[0] - run.scenario.tf, t[-1]) if search is None else (-search, search)
    count = _steps(high - low, step)
    shifts = low + step * np.arange(count)  # relative to the record's start: the same for any clock origin
    # the model at grid - shift for every shift is one lattice read through a sliding window
    lattice = (grid[0] - shifts[-1]) + step * np.arange(grid.size + count - 1)
    model = motion.theta(np.clip(lattice, 0, None))[:, -1]
    model = model - model.mean()  # small sums below: the windows' spreads are differences of running sums
    a = meas - meas.mean()
    dot = correlate(model, a, mode="valid", method="fft")[::-1]  # window k is shift count - 1 - k
    n = grid.size
    sums, squares = (np.r_[0.0, np.cumsum(x)] for x in (model, model ** 2))
    window_sum = (sums[n:] - sums[:-n])[::-1]
    spread = np.sqrt(np.maximum((squares[n:] - squares[:-n])[::-1] - window_sum ** 2 / n, 0.0))
    score = dot / np.maximum(np.linalg.norm(a) * spread, 1e-300)
    # a window where the model is at rest (the motion outside it) matches nothing: its spread is rounding only
    score[spread <= REST_FRACTION * np.ptp(model) * np.sqrt(n)] = 0.0
    j = int(np.argmax(score))
    if 0 < j < shifts.size - 1:
        y0, y1, y2 = score[j - 1:j + 2]
        denom = y0 - 2 * y1 + y2
        if denom < 0:
            return float(shifts[j] + 0.5 * (y0 - y2) / denom * step)
    return float(shifts[j])


def _steps(span: float, step: float) -> int:
    """Points of a grid of ``step`` over ``span``, both ends included (the last one within rounding)."""
    return int(np.floor(span / step + 1e-9)) + 1
