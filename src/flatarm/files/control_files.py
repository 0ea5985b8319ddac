"""The files a real-time controller loads: ``gains.csv``, ``drive.csv``, ``observer.csv`` (and ``summary.json``).

Written by ``flatarm control --out DIR``; the contract between them (the
law, the estimator, the delay, the units) is ``docs/control.rst``.  Every
file has one row per controller sample ``t_k = k h`` from ``t_0 = 0``, ``h``
the controller's period; the last row holds after its time (the plan is at
rest there).  Shapes: ``n`` joints (motors first, in the arm's order), ``m``
motors, ``p`` passive joints, ``d`` samples of delay, ``S = 3n + 2p`` (or
``3n`` without the spring's estimate) the estimator's state.

- ``gains.csv``: ``t [s]``, then ``k_<i>_<j>`` for motor ``i`` and regulator
  state ``j`` (row-major): ``j = 1..n`` the angle deviations ``q_j - q_plan,j``,
  ``n+1..2n`` the speed deviations, then the ``d`` inputs in flight, oldest
  first (``2n + (l - 1) m + i'``: the l-th oldest input of motor ``i'``).
  Units in the header (torque drive: N m/rad, N m s/rad, 1; servo drive,
  whose input is a set-point correction in rad: 1, s, 1).
- ``drive.csv``: ``t [s]``, ``tau<i> [N m]`` the feed-forward of each motor
  (the plan's torque, gravity's compensation included), ``dtau<i> [N m/s]``
  its rate (so that a drive plays it between rows as the cubic Hermite
  interpolant: the plan's torque to ``max |tau''''| h^4 / 384``), and
  ``tau_low<i>``, ``tau_high<i> [N m]`` the feed-forward's lowest and highest
  over the sample ``[t_k, t_k+1]`` at the controller's saturation probes (what
  a torque command applied in that sample is clipped against), and
  ``q<j> [rad]``, ``dq<j> [rad/s]`` the planned state of every joint, the
  one the gains act on.
- ``observer.csv``: ``t [s]``, then per row the estimator's matrices,
  row-major: ``F_<r>_<c>`` (S, S), ``B_<r>_<i>`` (S, m), ``L_<r>_<j>`` (S, n),
  ``P_<r>_<j>`` (2n, p) and ``o_<r>`` (2n) (see
  :mod:`flatarm.control.estimator` and ``docs/control.rst``)::

      s_k|k   = s_k|k-1 + L_k (y_k - q_plan(t_k) - C s_k|k-1),   C = [I_n 0]
      s_k+1|k = F_k s_k|k + B_k u_k + o_k - [P_k (e_q,p * dk + e_dq,p * dc); 0]

  each entry in SI units of the states it links (``s = (e_q, e_dq, f, dk,
  dc)``: rad, rad/s, N m, N m/rad, N m s/rad).

The constants of the law (rate, delay, encoders, limits, servo gains, the
spring bounds of the estimate) are in each file's ``#`` header and in
``summary.json``'s ``controller``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.io import write_json, write_text
from ..control.controller import Controller

#: Nodes and spacing (s, relative to tf) of the differences that give the rates of gravity's part of the
#: feed-forward (the plan's own torque has exact derivatives): a degree-6 stencil inside [0, tf], so that its
#: truncation (``g^(7) (6 step)^5 / 7!``) and rounding (``eps |g| / step^2`` for the second derivative, 1e-10 N m/s^2
#: at the spacing) both leave the interpolated feed-forward well below 1e-14 N m.
STENCIL_NODES, STENCIL_STEP = 7, 1e-3
#: The files :func:`write_control_files` writes, by what they hold.
CONTROL_FILES = {"gains": "gains.csv", "drive": "drive.csv", "observer": "observer.csv", "summary": "summary.json"}


def _write_table(path: Path, columns: list[str], data: np.ndarray, comments: list[str]) -> Path:
    """A CSV table written atomically, ``# comment`` lines first, every number to 17 significant digits (it reads
    back as the same double: a controller loading the files runs the loop flatarm ran, not a rounded one)."""
    lines = [*(f"# {c}" for c in comments), ",".join(columns)]
    lines += [",".join(map(repr, row)) for row in np.asarray(data, dtype=float).tolist()]
    return write_text(path, "\n".join(lines) + "\n")


def sample_times(controller: Controller, rows: int | None = None) -> np.ndarray:
    """``t_k = k h`` (rows,) (s): by default the samples of the motion, the first at or after tf and the one after it,
    where the plan is at rest (so that the last row holds after its time exactly)."""
    rows = controller.motion_samples + 2 if rows is None else rows
    return np.arange(rows) * controller.period


def _stencil_derivatives(f, t: np.ndarray, tf: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives (N, k) of a smooth ``f(t) -> (N, k)`` on [0, tf] at times ``t`` (N,) in [0, tf]:
    a :data:`STENCIL_NODES`-point stencil shifted to stay inside (one-sided at the ends), weights from its
    Vandermonde system (one per time, solved as a batch)."""
    step = STENCIL_STEP * tf
    half = (STENCIL_NODES - 1) // 2
    start = np.clip(t - half * step, 0.0, tf - (STENCIL_NODES - 1) * step)
    nodes = start[:, None] + step * np.arange(STENCIL_NODES)  # (N, nodes)
    offsets = (nodes - t[:, None]) / step
    vandermonde = offsets[:, None, :] ** np.arange(STENCIL_NODES)[None, :, None]  # (N, power, node)
    moments = np.zeros((t.size, STENCIL_NODES, 2))
    moments[:, 1, 0], moments[:, 2, 1] = 1.0, 2.0  # d/dx x^1 and d2/dx2 x^2 at 0
    weights = np.linalg.solve(vandermonde, moments)  # (N, node, derivative)
    values = f(nodes.reshape(-1)).reshape(t.size, STENCIL_NODES, -1)
    return (np.einsum("nj,njk->nk", weights[:, :, 0], values) / step,
            np.einsum("nj,njk->nk", weights[:, :, 1], values) / step ** 2)


def feedforward_derivatives(controller: Controller, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The feed-forward and its first two time derivatives (each (N, m); N m, N m/s, N m/s^2) at times ``t`` (N,),
    from inside the motion (one-sided at 0 and tf); after tf, where the plan rests, the holding torque and zeros.

    The plan's torque has exact derivatives (its polynomials); what the drive adds to it (gravity's compensation
    in a vertical plane) is differentiated by a stencil (:data:`STENCIL_NODES`)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    plan, ff = controller.plan, controller.feedforward
    inside = np.clip(t, 0.0, plan.tf)
    rest = (t > plan.tf)[:, None]
    rates = [plan.torque(inside, order) for order in (1, 2)]
    if controller.drive.g:  # gravity's part: smooth along the plan
        added = lambda times: ff(times) - plan.torque(times)
        rates = [r + a for r, a in zip(rates, _stencil_derivatives(added, inside, plan.tf), strict=True)]
    return ff(t), np.where(rest, 0.0, rates[0]), np.where(rest, 0.0, rates[1])


def _header(controller: Controller, what: str) -> list[str]:
    """Comment lines: what the file is, and the constants of the law."""
    c, s = controller, controller.settings
    limits = "none" if c.limits is None else c.limits.tolist()
    servo = "" if c.drive.kind != "servo" else f", servo kp = {c.drive.kp.tolist()} N m/rad, kd = " \
                                                f"{c.drive.kd.tolist()} N m s/rad"
    return [f"flatarm control: {what}; the contract: docs/control.rst",
            f"plan: tf = {c.plan.tf:.12g} s, arm {c.arm.name!r}; drive = {c.drive.kind}{servo}",
            f"rate = {s.rate_hz:.12g} Hz (h = {c.period:.12g} s), delay = {s.delay_samples} samples, "
            f"encoder counts = {s.counts(c.arm.n_links).astype(int).tolist()} per revolution, "
            f"torque limit = {limits} N m, feedforward = {s.feedforward}",
            "one row per controller sample t_k = k h; the last row holds after its time"]


def gains_table(controller: Controller) -> tuple[list[str], np.ndarray]:
    """Columns and rows (R, 1 + m (2n + d m)) of ``gains.csv``: ``K_k`` row-major at each sample."""
    c = controller
    n, m, d = c.arm.n_links, c.arm.n_motors, c.settings.delay_samples
    t = sample_times(c)
    gains = c.gains[np.minimum(np.arange(t.size), len(c.gains) - 1)]  # (R, m, 2n + d m)
    servo = c.drive.kind == "servo"
    units = ["1" if servo else "N m/rad"] * n + ["s" if servo else "N m s/rad"] * n + ["1"] * (d * m)
    columns = ["t [s]"] + [f"k_{i + 1}_{j + 1} [{units[j]}]" for i in range(m) for j in range(2 * n + d * m)]
    return columns, np.column_stack([t, gains.reshape(t.size, -1)])


def drive_table(controller: Controller) -> tuple[list[str], np.ndarray]:
    """Columns and rows (R, 1 + 5m + 2n) of ``drive.csv``: the feed-forward, its rates, its lowest and highest over
    the sample (what the command is saturated against) and the planned state (at rest after tf)."""
    c = controller
    n, m = c.arm.n_links, c.arm.n_motors
    t = sample_times(c)
    loop = c.start(len(t) - 1)  # the controller's own saturation bounds, over each sample
    motor = lambda name, unit: [f"{name}{i + 1} [{unit}]" for i in range(m)]
    columns = (["t [s]", *motor("tau", "N m"), *motor("dtau", "N m/s"), *motor("d2tau", "N m/s^2"),
                *motor("tau_low", "N m"), *motor("tau_high", "N m")]
               + [f"q{j + 1} [rad]" for j in range(n)] + [f"dq{j + 1} [rad/s]" for j in range(n)])
    plan = c.plan  # the planned state as the controller computes it (the rest after tf)
    return columns, np.column_stack([t, *feedforward_derivatives(c, t), loop.ff_low, loop.ff_high, plan.q(t),
                                     plan.q(t, 1)])


def observer_table(controller: Controller) -> tuple[list[str], np.ndarray]:
    """Columns and rows (R, ...) of ``observer.csv``: ``F_k``, ``B_k``, ``L_k``, ``P_k``, ``o_k`` at each sample,
    R the most rows any of them has (their last row holds after it)."""
    c, model = controller, controller.estimator_model
    n, m, S = c.arm.n_links, c.arm.n_motors, model.size
    rows = max(len(model.F), len(model.L), c.motion_samples + 1)
    t = sample_times(c, rows)
    k = np.arange(rows)
    at = lambda x: x[np.minimum(k, len(x) - 1)].reshape(rows, -1)
    offset = c.start(rows).offset  # the held feed-forward's known drift (None when it is played continuously)
    offset = np.zeros((rows, 2 * n)) if offset is None else offset
    names = lambda prefix, r, q: [f"{prefix}_{i + 1}_{j + 1}" for i in range(r) for j in range(q)]
    columns = (["t [s]"] + names("F", S, S) + names("B", S, m) + names("L", S, n) + names("P", 2 * n, model.n_p)
               + [f"o_{r + 1}" for r in range(2 * n)])
    return columns, np.column_stack([t, at(model.F), at(model.Gamma), at(model.L), at(model.passive), offset])


def _observer_header(controller: Controller) -> list[str]:
    model = controller.estimator_model
    n, p = model.n, model.n_p
    state = f"s = (e_q 1..{n} [rad], e_dq 1..{n} [rad/s], f 1..{n} [N m]" + (
        f", dk 1..{p} [N m/rad], dc 1..{p} [N m s/rad])" if model.spring else ")")
    lines = [f"estimator state {state}; entries in SI units of the states they link",
             "update:  s = s + L_k (y_k - q_plan(t_k) - s[:n]); then dk, dc clipped to their bounds",
             "predict: s = F_k s + B_k u_k + o_k - [P_k (s[n-p:n] * dk + s[2n-p:2n] * dc); 0] (the spring errors on "
             "the estimated deviation, with dk, dc of the updated s)"]
    if model.bounds is not None:
        lines.append(f"spring bounds: (dk, dc) low = {model.bounds[0].tolist()}, high = {model.bounds[1].tolist()}")
    return lines


def write_control_files(out: str | Path, controller: Controller, summary: dict) -> dict[str, Path]:
    """Write ``gains.csv``, ``drive.csv``, ``observer.csv`` and ``summary.json`` into ``out`` (made if missing),
    each atomically; return their paths by :data:`CONTROL_FILES` key."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {key: out / name for key, name in CONTROL_FILES.items()}
    _write_table(paths["gains"], *gains_table(controller),
                 comments=[*_header(controller, "the regulator's gains, u_k = -K_k z_k"),
                           "z_k = (x_hat - x_plan at t_k: q1..qn, dq1..dqn; then the inputs in flight, oldest first)"])
    _write_table(paths["drive"], *drive_table(controller),
                 comments=[*_header(controller, "the feed-forward and the planned state"),
                           "tau between rows (continuous feedforward): the quintic Hermite interpolant of tau, dtau, "
                           "d2tau at the two rows, constant from the row at tf on; held: tau held"])
    _write_table(paths["observer"], *observer_table(controller),
                 comments=[*_header(controller, "the estimator, a Kalman filter along the plan"),
                           *_observer_header(controller)])
    write_json(paths["summary"], summary)
    return paths


__all__ = ["CONTROL_FILES", "STENCIL_NODES", "STENCIL_STEP", "drive_table", "feedforward_derivatives", "gains_table",
           "observer_table", "sample_times", "write_control_files"]
