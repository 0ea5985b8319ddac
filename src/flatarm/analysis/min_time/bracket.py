"""Where a measure of a motion time crosses its limit: regula falsi to narrow the crossing, then the bisection's own
bracket read off it.

The searches of :mod:`flatarm.analysis.min_time` bisect a bracket of motion times (infeasible below, feasible
above) to a width ``tol``.  When each time comes with a measure that crosses its limit smoothly (a plan's usage,
the bang-bang program's torque scale), :func:`narrow` finds the crossing in a few evaluations (regula falsi with the
Illinois rule, every step kept a little inside the bracket so that it closes from both sides, a bisection when three
steps do not halve it), and :func:`bisect` then decides every midpoint outside what is known from it without an
evaluation: the same bracket as the plain bisection whenever the measure crosses once inside it.
"""

from __future__ import annotations

import math

#: Regula falsi steps at most that first narrow where a measure crosses its limit in a bisection's bracket, and the
#: width (a fraction of the bisection's ``tol``) at which they stop: a bisection midpoint then falls inside that
#: width, and costs an evaluation, once in some 25 searches.
GUIDE_STEPS, GUIDE_WIDTH = 6, 0.02


def narrow(f, inside: float, outside: float, f_inside: float, f_outside: float, width: float,
           steps: float = math.inf) -> tuple[float, float]:
    """The bracket of a root of ``f`` (<= 0 at ``inside``, > 0 at ``outside``) narrowed to ``width`` (or for ``steps``
    evaluations at most, or until ``f`` is not finite): ``(inside, outside)``, the closest points known each side.

    ``inside`` may lie on either side of ``outside``.
    """
    a, b, fa, fb, last, widths = inside, outside, f_inside, f_outside, 0, [math.inf] * 3
    count = 0
    while abs(b - a) > width and count < steps:
        room = 0.25 * width  # a step this far inside the bracket can close it from either side
        if abs(b - a) > 0.5 * widths[-3]:  # the last three steps did not halve the bracket: bisect
            x = 0.5 * (a + b)
        else:
            x = min(max(b - fb * (b - a) / (fb - fa), min(a, b) + room), max(a, b) - room)
        widths.append(abs(b - a))
        fx = f(x)
        count += 1
        if not math.isfinite(fx):
            break
        if fx <= 0:
            a, fa = x, fx
            fb, last = (0.5 * fb if last < 0 else fb), -1  # Illinois: the end kept twice counts half
        else:
            b, fb = x, fx
            fa, last = (0.5 * fa if last > 0 else fa), 1
    return a, b


def bisect(within, a: float, b: float, tol: float, known: tuple[float, float] | None = None) -> tuple[float, float]:
    """The bracket [a, b] (``a`` infeasible, ``b`` feasible) bisected until it is ``tol`` wide.

    ``within(t)`` says whether ``t`` is feasible.  With ``known`` (the highest time known infeasible and the lowest
    known feasible, e.g. from :func:`narrow`), a midpoint at or below the first is taken as infeasible, at or above
    the second as feasible, without calling ``within``: the plain bisection's bracket when feasibility changes once
    inside [a, b] (check its ends if that is not known).
    """
    above, inside = known or (a, b)
    while b - a > tol:
        mid = 0.5 * (a + b)
        ok = False if mid <= above else True if mid >= inside else within(mid)
        if ok:
            b, inside = mid, min(inside, mid)
        else:
            a, above = mid, max(above, mid)
    return a, b


def guided_bisect(measure, a: float, b: float, tol: float, guide: bool = True) -> tuple[float, float]:
    """The bracket [a, b] of motion times, ``measure(a) > 1 >= measure(b)``, bisected to ``tol`` on ``measure(t) <= 1``.

    With ``guide`` (a measure that is a smooth function of t, finite and > 0 at both ends) the crossing is first
    narrowed by :func:`narrow` on ``log measure`` and the bisection reads its midpoints off it (:func:`bisect`); its
    ends are then checked, and a measure that crosses 1 more than once inside [a, b] gets the plain bisection.
    ``measure`` should remember its values: the ends and the narrowing's times are asked for again.
    """
    within = lambda t: measure(t) <= 1.0
    ma, mb = (measure(a), measure(b)) if guide else (math.nan, math.nan)
    if not (math.isfinite(ma) and math.isfinite(mb) and ma > 1.0 >= mb > 0.0):
        return bisect(within, a, b, tol)

    def log_measure(t):  # nan where there is no finite measure: the narrowing stops there
        m = measure(t)
        return math.log(m) if 0.0 < m < math.inf else math.nan

    inside, outside = narrow(log_measure, b, a, math.log(mb), math.log(ma), GUIDE_WIDTH * tol, GUIDE_STEPS)
    lo, hi = bisect(within, a, b, tol, (outside, inside))
    if within(lo) or not within(hi):  # the measure crosses 1 more than once inside [a, b]
        lo, hi = bisect(within, a, b, tol)
    return lo, hi


__all__ = ["GUIDE_STEPS", "GUIDE_WIDTH", "bisect", "guided_bisect", "narrow"]
