"""Input shaping, the peer of robust flat plans: ZV, ZVD and EI shapers, their insensitivity, shaped commands.

A shaper is a train of impulses ``(A_i, t_i)`` (amplitudes summing to 1)
designed for a mode of natural frequency ``omega`` and damping ratio
``zeta`` (Singer and Seering 1990; Singhose's reviews); a command convolved
with it leaves no residual vibration of that mode.  The percentage residual
vibration of a mode of another frequency is::

    V(r) = exp(-zeta w t_n) abs(sum_i A_i exp(zeta w t_i) exp(i w_d t_i)),   w = r omega,

and the 5 % band is the range of frequency ratios ``r`` where V <= 5 %.

Examples
--------
>>> low, high = shaper_band("zv")
>>> round(high - low, 3)
0.064
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import FlatarmError
from .plans import rest_to_rest_polynomial

SHAPERS = ("zv", "zvd", "ei")
#: The tolerable vibration the EI shaper is designed for (5 %).
EI_TOLERANCE = 0.05


def impulses(name: str, omega: float = 2 * math.pi, zeta: float = 0.0,
             tolerance: float = EI_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """Amplitudes and times (s) of a shaper for a mode of ``omega`` (rad/s) and damping ratio ``zeta``.

    ZV and ZVD in their damped forms; EI in the undamped closed form with the
    damped times (the usual approximation for light damping).
    """
    if name not in SHAPERS:
        raise FlatarmError(f"shaper = {name!r} must be one of {SHAPERS}")
    if not (omega > 0 and math.isfinite(omega)) or not 0 <= zeta < 1:
        raise FlatarmError(f"shaper {name}: omega = {omega!r} must be > 0 and zeta = {zeta!r} in [0, 1)")
    half = math.pi / (omega * math.sqrt(1 - zeta * zeta))  # half the damped period
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta * zeta))
    if name == "zv":
        A = np.array([1.0, K])
    elif name == "zvd":
        A = np.array([1.0, 2 * K, K * K])
    else:
        A = np.array([(1 + tolerance) / 4, (1 - tolerance) / 2, (1 + tolerance) / 4])
    A = A / A.sum()
    return A, half * np.arange(A.size)


def residual_vibration(amplitudes, times, omega: np.ndarray, zeta: float = 0.0) -> np.ndarray:
    """Percentage residual vibration (as a fraction) of impulse trains for modes of ``omega`` (rad/s)."""
    A, t = np.asarray(amplitudes, float), np.asarray(times, float)
    w = np.atleast_1d(np.asarray(omega, float))[:, None]
    wd = w * math.sqrt(1 - zeta * zeta)
    terms = A * np.exp(zeta * w * (t - t[-1])) * np.exp(1j * wd * t)
    return np.abs(terms.sum(axis=1))


def shaper_curve(name: str, zeta: float = 0.0, ratios=None) -> tuple[np.ndarray, np.ndarray]:
    """A shaper's insensitivity curve: frequency ratios and V at each (designed for ratio 1)."""
    r = np.linspace(0.0, 2.0, 2001) if ratios is None else np.asarray(ratios, float)
    A, t = impulses(name, 1.0, zeta)
    return r, residual_vibration(A, t, r, zeta)


def shaper_band(name: str, zeta: float = 0.0, tol: float = 0.05) -> tuple[float, float]:
    """The range of frequency ratios around 1 where the shaper's residual vibration stays within ``tol``.

    Found on a fine curve and refined by bisection at both edges to 1e-9.
    """
    A, t = impulses(name, 1.0, zeta)
    slack = 1e-9 * tol  # EI is designed to leave exactly its tolerance at its own frequency
    V = lambda r: float(residual_vibration(A, t, [r], zeta)[0]) - tol - slack
    if V(1.0) > 0:
        raise FlatarmError(f"shaper {name} leaves {V(1.0) + tol:.3g} at its own frequency (tolerance {tol})")

    def edge(step: float) -> float:
        inside, r = 1.0, 1.0
        while V(r) <= 0:
            inside, r = r, r + step
            if not 0 < r < 10:
                return r
        outside = r
        while abs(outside - inside) > 1e-9:
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if V(mid) <= 0 else (inside, mid)
        return inside

    return edge(-1e-3), edge(1e-3)


def shaped_profile(name: str, omega: float, zeta: float, tf: float):
    """A rest-to-rest profile ``s(t)`` (0 to 1, and its second derivative) shaped to last ``tf`` seconds.

    The degree-5 rest-to-rest profile of eq. (22), of duration ``tf`` minus
    the shaper's length, convolved with the shaper's impulses.

    Raises
    ------
    FlatarmError
        When ``tf`` is not longer than the shaper.
    """

    A, t_i = impulses(name, omega, zeta)
    base = tf - t_i[-1]
    if base <= 0:
        raise FlatarmError(f"shaper {name} lasts {t_i[-1]:.4g} s for this mode (natural period "
                           f"{2 * math.pi / omega:.4g} s): longer than tf = {tf:.4g} s; give a longer tf")
    coef = rest_to_rest_polynomial(2)  # in u = t / base, 0 to 1
    P = np.polynomial.polynomial
    # each order's coefficients and scale made once: an ODE evaluates the profile at one time per call, thousands of
    # times (the derivative alone took 0.14 ms a call); the arithmetic below is np.polyval's, the values the same
    orders = [(P.polyder(coef, order) if order else coef, base ** order) for order in range(3)]
    scalars = [(d.tolist(), float(scale)) for d, scale in orders]
    impulse_list = [(float(a), float(ti)) for a, ti in zip(A, t_i)]
    width = float(base)

    def at(t: float, order: int) -> float:
        """The profile at one time, in floats: the same operations as the arrays' below, in the same order."""
        d, scale = scalars[order]
        out = 0.0
        for a, ti in impulse_list:
            u = min(max((t - ti) / width, 0.0), 1.0)
            part = d[-1] + u * 0
            for c in d[-2::-1]:  # Horner's rule, as np.polynomial.polynomial.polyval
                part = c + part * u
            part = part / scale
            out += a * (part if order == 0 or 0 < t - ti < width else 0.0)
        return out

    def value(t, order=0):
        """The shaped profile (order 0) or its first or second time derivative at ``t`` (s)."""
        t = np.asarray(t, float)
        if t.shape == (1,) and order in (0, 1, 2):
            return np.array([at(float(t[0]), order)])
        d, scale = orders[order] if order in (0, 1, 2) else (P.polyder(coef, order), base ** order)
        out = np.zeros_like(t)
        for a, ti in zip(A, t_i):
            u = np.clip((t - ti) / base, 0.0, 1.0)
            inside = (t - ti > 0) & (t - ti < base)
            part = d[-1] + u * 0
            for c in d[-2::-1]:  # Horner's rule, as np.polynomial.polynomial.polyval
                part = c + part * u
            part = part / scale
            out += a * (part if order == 0 else np.where(inside, part, 0.0))
        return out

    return value
