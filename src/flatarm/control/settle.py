"""Settle time and tracking error of any motion, on the continuous motion (refined, not read off samples).

The settle time is the time after tf from which every joint stays within the
tolerance of its target: the last time any ``|q_j(t) - q_end,j|`` exceeds
the tolerance, found on a probe grid, moved to any later peak the grid
missed (each joint's extrema refined on the motion, :func:`flatarm.base.extrema.local_extrema`)
and bisected to the crossing.  It is known only up to the end of the span
the motion covers: a motion still outside the tolerance at its end has not
settled (``inf``).

Examples
--------
The open loop of the paper arm (torque drive) with a spring 30 % soft still
swings its passive joint by 1.2 rad after tf; at the paper's damping ratio
of 0.03 it takes 26 s to settle to 1 mrad:

>>> from flatarm import load_preset, plan as plan_of
>>> from flatarm.dynamics.closed_form import ClosedFormMotion
>>> s = load_preset("paper")
>>> plan = plan_of(s)
>>> motion = ClosedFormMotion(plan, arm=plan.arm.with_spring(0.7 * plan.arm.stiffness[0]))
>>> round(settle_time(motion, 1e-3, t_end=plan.tf + 60.0), 1)
26.3
"""

from __future__ import annotations

import numpy as np

from ..base.errors import check_positive
from ..base.extrema import local_extrema, max_abs

#: Bisection steps of the last crossing (to 2^-60 of a probe step).
CROSSING_BISECTIONS = 60
#: Probe step of the settle time, in the arm's shortest natural period (when the motion gives no period of its own).
PROBE_PER_PERIOD = 1 / 64
#: Most probes of one settle time (memory: a few MB).
MAX_PROBES = 2_000_000


def _probe_step(motion) -> float:
    """A probe step (s) that resolves the motion: a quarter of its controller's period, or 1/64 of the shortest
    natural period of its arm (motors free or locked)."""
    period = getattr(motion, "period", None)
    arm = motion.arm
    natural = min(1.0 / float(np.max(arm.natural_frequencies)), arm.locked_period)
    step = natural * PROBE_PER_PERIOD
    return min(step, period / 4) if period else step


def settle_time(motion, tolerance: float, *, t_end: float, target=None, step: float | None = None) -> float:
    """Time after tf (s) from which every joint stays within ``tolerance`` of its target, up to ``t_end``.

    Parameters
    ----------
    motion : Motion
        Evaluable on ``[tf, t_end]``.
    tolerance : float
        On every joint's angle (rad).
    t_end : float
        End of the span looked at (s); a motion outside the tolerance there has
        not settled: ``inf``.
    target : array_like, shape (n,), optional
        Joint angles to settle at (rad); default the plan's end.
    step : float, optional
        Probe step (s); default :func:`_probe_step`.

    Returns
    -------
    float
        0 if every joint is within the tolerance from tf on.
    """
    tolerance = check_positive("tolerance", tolerance, unit="rad")
    tf = motion.plan.tf
    target = np.asarray(motion.plan.q_end if target is None else target, dtype=float)
    step = _probe_step(motion) if step is None else check_positive("step", step, unit="s")
    count = int(min(MAX_PROBES, max(2, np.ceil((t_end - tf) / step) + 1)))
    t = np.linspace(tf, t_end, count)
    off = lambda times: motion.q(times) - target
    y = off(t)
    outside = np.nonzero(np.any(np.abs(y) > tolerance, axis=1))[0]
    last = t[outside[-1]] if outside.size else None
    if outside.size and outside[-1] == count - 1:
        return float("inf")
    times, _, values = local_extrema(off, t, y)  # a peak between two probes within the tolerance
    late = times[(np.abs(values) > tolerance) & (times > (tf if last is None else last))]
    if late.size:
        last = float(late.max())
    if last is None:
        return 0.0
    worst = lambda times: np.max(np.abs(off(times)), axis=1) - tolerance
    lo, hi = last, float(t[min(np.searchsorted(t, last, side="right"), count - 1)])
    for _ in range(CROSSING_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if worst(np.array([mid]))[0] > 0 else (lo, mid)
    return float(hi - tf)


def tracking_error(motion, t0: float = 0.0, t1: float | None = None) -> float:
    """Largest ``|q_j(t) - q_plan,j(t)|`` over the joints and ``[t0, t1]`` (default the motion, [0, tf]) (rad)."""
    plan = motion.plan
    t1 = plan.tf if t1 is None else t1
    return float(np.max(max_abs(lambda t: motion.q(t) - plan.q(t), t0, t1)))


__all__ = ["settle_time", "tracking_error"]
