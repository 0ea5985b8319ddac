"""Exact Coulomb friction in the passive joints: the arm's motion integrated as a hybrid system, stick by slip.

Each passive joint j either *slips*, with the constant friction
``-tau_c sign(q_j')``, or *sticks*: ``q_j' = 0`` stays so while the torque
``lambda_j`` that holds it is within ``|lambda_j| <= tau_c``.  With the mass
matrix constant, a mode (which joints stick, which way the others slip) is
eq. (1) plus constant torques, with the stuck joints' accelerations held at
zero by the torques ``lambda_S`` that solve ``(M^-1 (f + phi))_S = 0``::

    lambda_S = -((M^-1)_SS)^-1 (M^-1 (f + phi_L))_S,   q'' = M^-1 (f + phi_L) + (M^-1)_:S lambda_S

(``f`` the smooth forces: motors, springs, dampers, stiffening, stops;
``phi_L = -tau_c sign(q_L')`` the slipping joints' friction).  Each mode is
smooth and not stiff, so ``solve_ivp`` integrates it until an event: a
slipping joint's velocity returns to zero (it then sticks if the torque that
holds it is within ``tau_c``, and slips back otherwise) or a stuck joint's
holding torque reaches ``tau_c`` (it slips, against that torque).  Between
events nothing is smoothed: this is the friction :mod:`flatarm.dynamics.settling`'s
rest angle assumes.  After tf, for one passive joint and friction alone, the
motion is the closed form :class:`flatarm.dynamics.settling.StickSlipDecay` (any
duration, evaluated at once); otherwise the events go on to the end.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import integrate

from ..base.errors import FlatarmError
from .settling import StickSlipDecay

#: Most right-hand-side evaluations of one ODE motion, smooth (:class:`flatarm.dynamics.ode.OdeMotion`) or stick-slip (a
#: few seconds): beyond, the motion is refused instead of running for minutes.
MAX_RHS_CALLS = 200_000
#: Most stick or slip switches of one motion: each restarts the integrator (1 to 5 ms), so a few seconds.
MAX_SWITCHES = 2_000
#: A phase shorter than this (s, relative to t) made no progress: its event was the previous one's rounding.
STALL_TIME = 1e-13
#: Most phases in a row without progress before the motion is refused (a joint that cannot choose a direction).
MAX_STALLS = 4


def negligible_friction(arm, friction_nm: float, span: float, atol: float) -> bool:
    """Whether a Coulomb friction of ``friction_nm`` in every passive joint cannot move any joint by ``atol``.

    The friction is a torque of at most ``tau_c`` in each passive joint; in
    the linear arm its effect on any angle over a span ``T`` is at most that
    of the largest inverse inertia on a free mass, ``n max|M^-1| tau_c T^2 / 2``
    (the elastic modes respond less than the rigid-body one).  Below the
    integrator's ``atol`` it is no friction at all, and the motion is
    integrated without its events (a 1e-300 N m friction would otherwise
    switch at every turn of the free vibration, however long).
    """
    bound = arm.n_links * np.abs(np.linalg.inv(arm.mass_matrix)).max() * friction_nm * span ** 2 / 2.0
    return bool(bound <= atol)


class _Mode:
    """One stick-slip mode: which passive joints stick (``stuck``, (n,) bool) and how the others slip (``sign``)."""

    def __init__(self, M_inv: np.ndarray, friction: np.ndarray, stuck: np.ndarray, sign: np.ndarray):
        self.stuck, self.sign = stuck, sign
        self.S = np.flatnonzero(stuck)
        self.slip_torque = -friction * sign  # (n,): zero in the motors and the stuck joints
        self.M_inv, self.M_inv_S = M_inv, M_inv[:, self.S]
        self.hold_gain = np.linalg.inv(M_inv[np.ix_(self.S, self.S)]) if self.S.size else np.zeros((0, 0))

    def accelerations(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint accelerations (n,) under ``force`` (n,) and the stuck joints' holding torques (len(S),)."""
        free = self.M_inv @ (force + self.slip_torque)
        hold = -self.hold_gain @ free[self.S]
        ddq = free + self.M_inv_S @ hold
        ddq[self.S] = 0.0  # exactly: a stuck joint's velocity stays exactly zero
        return ddq, hold


class StickSlipSolution:
    """``M q'' = f(t, q, q') + friction`` from ``x0`` at 0 to ``end``, exact Coulomb friction, dense in time.

    Parameters
    ----------
    arm : Arm
        Its constant mass matrix (and, for the closed form after the split,
        its passive joint's spring and damper).
    forces : (callable, callable)
        ``f(t, q, dq) -> (n,)`` smooth generalised forces (N m) on [0, split]
        and on [split, end]: the input switches off at the split (tf).
    x0 : ndarray, shape (2n,)
        ``(q, dq)`` at t = 0.
    split, end : float
        End of the first piece (s) and of the span (s).
    friction : ndarray, shape (n,)
        Coulomb friction torque of each joint (N m), zero in the motors.
    closed_form_after : bool
        Whether [split, end] is the free decay of one passive joint with
        friction alone (:class:`flatarm.dynamics.settling.StickSlipDecay`), used when
        that joint is underdamped.
    rtol, atol : float
        Integrator tolerances.
    method : str
        A ``solve_ivp`` method.

    Attributes
    ----------
    x_split : ndarray, shape (2n,)
        The state at the split.
    segments : list of (float, float, callable)
        Each integrated stick or slip phase: start, end (s), dense output.
    switches : int
        How many times a joint stuck or slipped anew.
    """

    def __init__(self, arm, forces: tuple[Callable, Callable], x0, split: float, end: float, *, friction,
                 closed_form_after: bool = False, rtol: float = 1e-10, atol: float = 1e-12, method: str = "DOP853"):
        self.arm, self.split, self.end = arm, float(split), float(end)
        self.n, self.M_inv = arm.n_links, np.linalg.inv(arm.mass_matrix)
        self.friction = np.asarray(friction, dtype=float)
        self._options = {"rtol": rtol, "atol": atol, "method": method}
        self._calls, self.switches = 0, 0
        self.segments: list[tuple[float, float, Callable]] = []  # (start, end, dense output of x)
        x0 = np.asarray(x0, dtype=float)
        at_rest = np.zeros(self.n, bool)  # every passive joint at rest is tested for sticking
        mode, x = self._next_mode(forces[0], 0.0, x0, at_rest, np.sign(x0[self.n:]) * (self.friction > 0))
        x, mode = self._integrate(forces[0], 0.0, self.split, x, mode)
        self.x_split = x
        self._decay = None
        if self.end > self.split:
            if closed_form_after and self._underdamped():
                self._decay = self._free_decay(x)
            else:
                mode, x = self._next_mode(forces[1], self.split, x, mode.stuck, mode.sign)
                self._integrate(forces[1], self.split, self.end, x, mode)

    # -- the hybrid integration ---------------------------------------------------------------------------------

    def _integrate(self, force: Callable, t0: float, t1: float, x: np.ndarray, mode: _Mode):
        """Integrate mode after mode from (t0, x) to t1; returns the state and mode at t1."""
        t, stalls = t0, 0
        while t < t1:
            sol = self._solve(force, t, t1, x, mode)
            stalled = not sol.t[-1] > t + STALL_TIME * max(1.0, abs(t))
            if sol.t[-1] > t:
                self.segments.append((t, float(sol.t[-1]), sol.sol))
            t, x = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.status != 1:
                break
            self.switches += 1
            stalls = stalls + 1 if stalled else 0
            if self.switches > MAX_SWITCHES:
                raise FlatarmError(f"coulomb_friction: the stick-slip motion switches between stick and slip more than "
                                   f"{MAX_SWITCHES} times by t = {t:.6g} s (of {self.end:g} s): a shorter t_after")
            if stalls > MAX_STALLS:
                raise FlatarmError(f"coulomb_friction: the stick-slip motion stalls at t = {t:.6g} s: a passive joint "
                                   "can neither stick nor slip (a larger friction torque, or none)")
            fired = np.flatnonzero([te.size > 0 for te in sol.t_events])
            mode, x = self._after_event(force, t, x, mode, fired, stalled)
        return x, mode

    def _after_event(self, force: Callable, t: float, x: np.ndarray, mode: _Mode, fired, stalled: bool):
        """The mode after the events ``fired`` (indices into the mode's events) at (t, x).

        A stuck joint whose holding torque reached the friction slips against
        that torque; a slipping joint whose velocity returned to zero is
        tested for sticking, unless it started this phase at rest and turned
        back at once (``stalled``, a velocity that only touches zero): it
        then slips the other way, which is where it goes.
        """
        n = self.n
        events = np.concatenate([mode.S, np.flatnonzero(~mode.stuck & (mode.sign != 0))])[fired]
        released = events[mode.stuck[events]]
        stopped = events[~mode.stuck[events]]
        x[n + stopped] = 0.0  # the event's root: zero velocity, to the root finder's rounding
        _, hold = mode.accelerations(force(t, x[:n], x[n:]))
        sign = mode.sign.copy()
        sign[mode.S] = -np.sign(hold)  # a released joint slips against the torque that held it
        stuck = mode.stuck.copy()
        stuck[released] = False
        sign[stuck] = 0.0
        sign[stopped] = -mode.sign[stopped] if stalled else 0.0  # 0: to be tested for sticking
        return self._next_mode(force, t, x, stuck, sign)

    def _solve(self, force: Callable, t0: float, t1: float, x: np.ndarray, mode: _Mode):
        """One mode's ``solve_ivp`` from t0 towards t1, stopped by its first event."""
        n = self.n

        def rhs(t, x):
            self._calls += 1
            if self._calls > MAX_RHS_CALLS:
                raise FlatarmError(f"coulomb_friction: the stick-slip motion needs more than {MAX_RHS_CALLS} "
                                   f"evaluations by t = {t:.6g} s (of {self.end:g} s): a shorter t_after")
            return np.concatenate([x[n:], mode.accelerations(force(t, x[:n], x[n:]))[0]])

        events = [self._hold_event(force, mode, i) for i in range(mode.S.size)]
        events += [self._stop_event(j, mode.sign[j], t0 if x[n + j] == 0.0 else None)
                   for j in np.flatnonzero(~mode.stuck & (mode.sign != 0))]
        sol = integrate.solve_ivp(rhs, (t0, t1), x, dense_output=True, events=events or None, **self._options)
        if sol.status == -1:
            raise FlatarmError(f"the stick-slip motion failed between {t0:g} and {t1:g} s: {sol.message}")
        if not events:
            sol.t_events = []
        return sol

    def _hold_event(self, force: Callable, mode: _Mode, i: int):
        """The i-th stuck joint's holding torque reaching its friction limit (upwards)."""
        n, j = self.n, mode.S[i]

        def event(t, x):
            return abs(mode.accelerations(force(t, x[:n], x[n:]))[1][i]) - self.friction[j]

        event.terminal, event.direction = True, 1
        return event

    def _stop_event(self, j: int, sign: float, start: float | None):
        """Slipping joint j's velocity coming back to zero (from the side it slips to).

        A joint that starts to slip from rest at ``start`` is counted as moving
        there: its zero velocity at the start is not the event, so the root
        finder looks for the next zero (a velocity that only touches zero
        before turning back), or, if it goes the wrong way at once, finds the
        start again (a stall: it then slips the other way).
        """
        n = self.n

        def event(t, x):
            return 1.0 if t == start else sign * x[n + j]

        event.terminal, event.direction = True, -1
        return event

    def _next_mode(self, force: Callable, t: float, x: np.ndarray, stuck: np.ndarray, sign: np.ndarray):
        """The mode at (t, x): joints at zero velocity stick while their holding torques are within the friction.

        ``stuck`` and ``sign`` are the candidates: joints to test for sticking
        (besides any passive joint at rest without a slip direction), and the
        slip direction of the others (a joint that released at t has its
        direction and is not tested again, so it leaves the event).  The
        joint whose holding torque exceeds its friction the most is released
        first (the others' torques then change through the mass matrix).
        """
        n, x = self.n, x.copy()
        sign = np.asarray(sign, dtype=float).copy()
        passive = self.friction > 0
        backwards = passive & (sign * x[n:] < 0)  # a slip crossed zero in the same step as the event: stop it
        sign[backwards] = 0.0
        stuck = passive & (stuck | (sign == 0))
        x[n:][stuck] = 0.0
        while True:
            mode = _Mode(self.M_inv, self.friction, stuck, np.where(stuck, 0.0, sign))
            _, hold = mode.accelerations(force(t, x[:n], x[n:]))
            excess = np.abs(hold) - self.friction[mode.S]
            if not excess.size or excess.max() <= 0:
                return mode, x
            worst = mode.S[int(np.argmax(excess))]
            stuck = stuck.copy()
            stuck[worst] = False
            sign[worst] = -math.copysign(1.0, hold[int(np.argmax(excess))])

    # -- the closed form after the split --------------------------------------------------------------------------

    def _underdamped(self) -> bool:
        """Whether the one passive joint is underdamped about its effective inertia (the closed form's case)."""
        inertia = 1.0 / self.M_inv[-1, -1]
        return float(self.arm.damping[0]) < 2.0 * math.sqrt(float(self.arm.stiffness[0]) * inertia)

    def _free_decay(self, x: np.ndarray) -> StickSlipDecay:
        """The passive joint's stick-slip decay from the state at the split."""
        n = self.n
        return StickSlipDecay(float(x[n - 1]), float(x[2 * n - 1]), inertia=1.0 / self.M_inv[-1, -1],
                              stiffness=float(self.arm.stiffness[0]), damping=float(self.arm.damping[0]),
                              friction=float(self.friction[-1]))

    def _after_split(self, t: np.ndarray) -> np.ndarray:
        """States (N, 2n) at times t >= split of the closed form: the motors follow the passive joint's momentum."""
        n, x = self.n, self.x_split
        M = self.arm.mass_matrix
        coupling = np.linalg.solve(M[: n - 1, : n - 1], M[: n - 1, n - 1])  # M_aa^-1 M_ap: M_aa qa' + M_ap qp' const.
        qp, dqp = self._decay(t - self.split)
        elapsed = (t - self.split)[:, None]
        drift = x[n: 2 * n - 1] + coupling * x[2 * n - 1]  # the motors' velocity with the passive joint at rest
        qa = x[: n - 1] + drift * elapsed - np.outer(qp - x[n - 1], coupling)
        dqa = x[n: 2 * n - 1] - np.outer(dqp - x[2 * n - 1], coupling)
        return np.hstack([qa, qp[:, None], dqa, dqp[:, None]])

    # -- evaluation ---------------------------------------------------------------------------------------------------

    def __call__(self, t) -> np.ndarray:
        """The state at times ``t`` (N,) in [0, end], shape (N, 2n)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.size and (t.min() < 0 or t.max() > self.end * (1 + 1e-12)):
            raise FlatarmError(f"t must be within [0, {self.end:g}] s, the span this ODE motion was integrated")
        x = np.empty((t.size, 2 * self.n))
        closed = (t > self.split) if self._decay is not None else np.zeros(t.size, bool)
        if np.any(closed):
            x[closed] = self._after_split(t[closed])
        ends = np.array([end for _, end, _ in self.segments])
        piece = np.minimum(np.searchsorted(ends, t, side="left"), len(ends) - 1)
        for i in np.unique(piece[~closed]):  # one call per stick or slip phase, not per sample
            mask = (piece == i) & ~closed
            x[mask] = self.segments[i][2](t[mask]).T
        return x


__all__ = ["MAX_RHS_CALLS", "MAX_SWITCHES", "StickSlipSolution", "negligible_friction"]
