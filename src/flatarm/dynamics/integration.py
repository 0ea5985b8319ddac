"""An ODE integrated in pieces (up to tf, then past it) by ``solve_ivp``, evaluable at any time of its span.

The ODE and servo motions share it: the input switches off at tf, a step
boundary the integrator must not smooth over, so each side is its own piece.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

from ..base.errors import FlatarmError


class PiecewiseSolution:
    """``x' = rhs(t, x)`` from ``x0`` at 0, integrated on [0, split] and then on [split, end], with dense output.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x) -> x'``.
    x0 : ndarray
        State at t = 0.
    split, end : float
        Where the first piece ends (s) and the span ends (s); ``end == split`` gives one piece.
    what : str
        The motion's name, for messages.
    """

    def __init__(self, rhs, x0, split: float, end: float, *, rtol: float, atol: float, method: str = "DOP853",
                 what: str = "motion"):
        self.split, self.end, self.what = float(split), float(end), what
        self.pieces = [self._solve(rhs, 0.0, self.split, x0, rtol, atol, method)]
        self.x_split = self.pieces[0].y[:, -1]
        if self.end > self.split:
            self.pieces.append(self._solve(rhs, self.split, self.end, self.x_split, rtol, atol, method))

    def _solve(self, rhs, t0, t1, x0, rtol, atol, method):
        sol = integrate.solve_ivp(rhs, (t0, t1), x0, method=method, rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise FlatarmError(f"the {self.what} failed between {t0:g} and {t1:g} s: {sol.message}")
        return sol

    def __call__(self, t) -> np.ndarray:
        """The state at times ``t`` (N,) in [0, end], shape (N, len(x0))."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.size and (t.min() < 0 or t.max() > self.end * (1 + 1e-12)):
            raise FlatarmError(f"t must be within [0, {self.end:g}] s, the span this {self.what} was integrated")
        x = np.empty((t.size, self.x_split.size))
        first = t <= self.split
        if np.any(first):  # solutions of solve_ivp refuse an empty time array
            x[first] = self.pieces[0].sol(t[first]).T
        if np.any(~first):
            x[~first] = self.pieces[1].sol(t[~first]).T
        return x
