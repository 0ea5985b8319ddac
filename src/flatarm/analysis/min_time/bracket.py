"""Where a measure of a motion time crosses its limit: regula falsi to narrow the crossing, then the bisection's own
bracket read off it.

The searches of :mod:`flatarm.analysis.min_time` bisect a bracket of motion times (infeasible below, feasible
above) to a width ``tol``.  When each time comes with a measure that crosses its limit smoothly (a plan's usage,
the bang-bang program's torque scale), :func:`narrow` finds the crossing in a few evaluations (secant steps kept
inside the bracket, a last step across the crossing so that the bracket closes, a bisection when three steps do not
halve it), and :func:`bisect` then decides every midpoint outside what is known from it without an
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

    Each step is the secant through the last two points (regula falsi on the bracket where that leaves it): it
    converges superlinearly, from one side on a convex ``f``.  A step that falls within ``width`` of the last point
    goes ``width`` past it instead, across the root, so that the bracket closes; after three steps that do not
    halve the bracket, a bisection.  ``inside`` may lie on either side of ``outside``.
    """
    a, b, fa, fb = inside, outside, f_inside, f_outside
    previous, last, widths, count = (b, fb), (a, fa), [math.inf] * 3, 0
    while abs(b - a) > width and count < steps:
        lo, hi = min(a, b), max(a, b)
        (x0, f0), (x1, f1) = previous, last
        x = x1 - f1 * (x1 - x0) / (f1 - f0) if f1 != f0 else math.nan
        if not lo < x < hi:
            x = b - fb * (b - a) / (fb - fa)
        if abs(x - x1) < width:  # the root is within reach of the last point: step across it
            x = x1 + math.copysign(width, (b if x1 == a else a) - x1)
        elif abs(b - a) > 0.5 * widths[-3]:
            x = 0.5 * (a + b)
        x = min(max(x, lo + 0.25 * width), hi - 0.25 * width)
        widths.append(abs(b - a))
        fx = f(x)
        count += 1
        if not math.isfinite(fx):
            break
        previous, last = last, (x, fx)
        if fx <= 0:
            a, fa = x, fx
        else:
            b, fb = x, fx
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
    narrowed by :func:`narrow` on ``log measure`` and the bisection reads its midpoints off it (:func:`bisect`): the
    plain bisection's bracket when the measure crosses 1 once inside [a, b], the assumption of any bisection.  The
    feasible end returned is always checked (a measure found above 1 there gets the plain bisection); the other
    is, as in the plain bisection, known infeasible only under that assumption.  ``measure`` should remember its
    values: the ends and the narrowing's times are asked for again.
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
    if not within(hi):  # the measure crosses 1 more than once inside [a, b]: the plain bisection
        lo, hi = bisect(within, a, b, tol)
    return lo, hi


__all__ = ["GUIDE_STEPS", "GUIDE_WIDTH", "bisect", "guided_bisect", "narrow"]
