"""Identification of the passive joint from measured runs: output-error fits with honest uncertainties.

Every fit is checked before it is reported: a fit that stops at a bound,
a Jacobian that does not determine a parameter, or a residual far above
the measurement noise is an error or a warning, never a confident number.
Standard deviations come from a sandwich (Newey-West) covariance, which
stays honest when the residuals are correlated in time, as the encoder's
rounding is on a slow motion; it is never below the classical one.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg, optimize, signal

from .. import planning
from ..base.errors import FlatarmError
from ..dynamics.simulation import ClosedFormMotion
from .records import Identification
from .runs import Run, _arm_with, _marker_spread

#: A fit parameter within this relative distance of a bound has stopped there.
BOUND_RTOL = 1e-6
#: Singular values of the scaled Jacobian below this fraction of the largest leave a parameter undetermined.
RANK_RTOL = 1e-9
#: A residual above this many times the expected measurement noise is reported as a misfit.
MISFIT_FACTOR = 5.0


class IdentificationError(FlatarmError):
    """A fit that cannot be trusted: at a bound, or not determined by the data."""


def _check_fit(res, names, lower, upper) -> None:
    """Raise :class:`IdentificationError` for a fit at a bound or with a rank-deficient Jacobian."""
    if lower is not None:
        span = np.maximum(np.abs(upper - lower), 1e-300)
        at = np.flatnonzero((np.abs(res.x - lower) <= BOUND_RTOL * span) | (np.abs(upper - res.x) <= BOUND_RTOL * span))
        if at.size:
            i = int(at[0])
            raise IdentificationError(f"the fit stopped at its bound: {names[i]} = {res.x[i]:.6g} (allowed "
                                      f"[{lower[i]:g}, {upper[i]:g}] relative to nominal); the data do not fit this "
                                      "scenario (wrong arm file, wrong run, or a time offset beyond the search)")
    sv = np.linalg.svd(res.jac, compute_uv=False) if res.jac.size else np.zeros(1)
    if not np.all(np.isfinite(sv)) or sv.min() <= RANK_RTOL * max(sv.max(), 1e-300):
        _, _, vt = np.linalg.svd(np.nan_to_num(res.jac))
        i = int(np.argmax(np.abs(vt[-1])))
        raise IdentificationError(f"the data do not determine {names[i]}: the fit's Jacobian is singular (a run with "
                                  "no motion, no visible oscillation, or data that do not depend on it)")


def _bandwidth(r: np.ndarray) -> int:
    """Newey-West lag: where the residuals' autocorrelation first falls below 0.05 (at least the usual rule)."""
    n = r.size
    base = math.ceil(4 * (n / 100) ** (2 / 9))
    r = r - r.mean()
    denom = float(r @ r)
    if denom == 0:
        return base
    for lag in range(1, n // 4):
        if float(r[lag:] @ r[:-lag]) / denom < 0.05:
            return max(base, lag)
    return max(base, n // 4)


def _covariance(jac: np.ndarray, fun: np.ndarray, blocks, n_params: int) -> np.ndarray:
    """Parameter covariance: the larger (per parameter) of the classical and the Newey-West sandwich estimate.

    ``blocks`` are slices of consecutive residuals of one channel each (the
    camera, the encoder), correlated within and independent between.
    """
    bread = np.linalg.pinv(jac.T @ jac)
    dof = max(fun.size - n_params, 1)
    classical = bread * float(fun @ fun) / dof
    meat = np.zeros((n_params, n_params))
    for sl in blocks:
        g = jac[sl] * fun[sl, None]
        S = g.T @ g
        lags = _bandwidth(fun[sl])
        for lag in range(1, lags + 1):
            G = g[lag:].T @ g[:-lag]
            S += (1 - lag / (lags + 1)) * (G + G.T)
        meat += S
    sandwich = bread @ meat @ bread * fun.size / dof
    scale = np.sqrt(np.maximum(np.diag(sandwich), np.diag(classical)) / np.maximum(np.diag(classical), 1e-300))
    return classical * np.outer(scale, scale)


def passive_response(theta_prev_t: np.ndarray, theta_prev: np.ndarray, k: float, c: float, J: float,
                     t_out: np.ndarray) -> np.ndarray:
    """Angle of the last (passive) link driven by the measured angle of the link before it.

    Solves ``J th'' + c th' + k th = k u + c u'`` from rest, with ``u`` the
    previous link's angle (linear interpolation between its samples, on
    equally spaced ``theta_prev_t``, as ``scipy.signal.lsim``), and returns
    ``th`` at ``t_out``.

    Raises
    ------
    FlatarmError
        When the times ``theta_prev_t`` are not equally spaced.
    """

    t = np.asarray(theta_prev_t, float) - theta_prev_t[0]
    u = np.asarray(theta_prev, float) - theta_prev[0]
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    if not np.allclose(np.diff(t), dt):
        raise FlatarmError("passive_response: theta_prev_t must be equally spaced (an encoder grid)")
    y = _first_order_hold(*signal.tf2ss([c, k], [J, c, k]), u, dt)
    return np.interp(t_out, theta_prev_t, y) + theta_prev[0]


def _first_order_hold(A, B, C, D, u: np.ndarray, dt: float) -> np.ndarray:
    """Output (N,) from rest of the two-state system (A, B, C, D) driven by ``u`` (N,) interpolated linearly
    between samples ``dt`` apart: ``scipy.signal.lsim``'s discretisation (the same matrix exponential), its
    recurrence ``x[i] = x[i-1] Ad + u[i-1] Bd0 + u[i] Bd1`` run by four second-order IIR filters (compiled) instead
    of lsim's Python loop, the same to rounding (tests/bench/test_runs.py); a fit calls it a hundred times."""
    n = A.shape[0]
    if (n, B.shape[1]) != (2, 1):
        raise FlatarmError(f"_first_order_hold: a system of 2 states and 1 input, not {n} and {B.shape[1]}")
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:n + 1], M[n, n + 1] = A * dt, B * dt, 1.0
    expMT = linalg.expm(M.T)
    Ad, Bd1 = expMT[:n, :n], expMT[n + 1:, :n]
    Bd0 = expMT[n:n + 1, :n] - Bd1
    w = u[:-1, None] * Bd0 + u[1:, None] * Bd1  # (N - 1, 2): what drives x[1:]
    P = Ad.T  # x[i] as a column: P x[i-1] + w[i-1]; (I - P/z)^-1 is its adjugate over its determinant
    den = [1.0, -(P[0, 0] + P[1, 1]), P[0, 0] * P[1, 1] - P[0, 1] * P[1, 0]]
    x = np.zeros((u.size, n))
    x[1:, 0] = signal.lfilter([1.0, -P[1, 1]], den, w[:, 0]) + signal.lfilter([0.0, P[0, 1]], den, w[:, 1])
    x[1:, 1] = signal.lfilter([0.0, P[1, 0]], den, w[:, 0]) + signal.lfilter([1.0, -P[0, 0]], den, w[:, 1])
    return x @ C[0] + u * D[0, 0]


def identify_free_oscillation(t: np.ndarray, q: np.ndarray, inertia: float) -> dict:
    """Stiffness and damping from a free oscillation of the passive joint (the motor held still).

    Fits ``q(t) = q_inf + exp(-s t) (a cos(w t) + b sin(w t))`` by least
    squares; with the link's inertia ``J``, ``k = J (w^2 + s^2)`` and
    ``c = 2 J s``, their standard deviations propagated from the fit's
    covariance.

    Parameters
    ----------
    t, q : ndarray (N,)
        Times (s) and passive joint angle (rad), after the release.
    inertia : float
        Inertia of the passive link about its joint (kg m^2).
    """

    t = np.asarray(t, float) - t[0]
    q = np.asarray(q, float)
    # start values: dominant frequency of the detrended signal, decay from the envelope
    f, p = signal.periodogram(q - q.mean(), fs=1.0 / float(np.median(np.diff(t))))
    w0 = 2 * math.pi * f[1 + int(np.argmax(p[1:]))]
    x0 = np.array([q.mean(), q[0] - q.mean(), 0.0, w0, 0.1])

    def model(x):
        q_inf, a, b, w, s = x
        return q_inf + np.exp(-s * t) * (a * np.cos(w * t) + b * np.sin(w * t))

    res = optimize.least_squares(lambda x: model(x) - q, x0, method="lm", xtol=1e-14, ftol=1e-14)
    names = ("q_inf", "a", "b", "frequency", "decay")
    _check_fit(res, names, None, None)
    cov = _covariance(res.jac, res.fun, [slice(0, t.size)], x0.size)
    w, s = res.x[3], res.x[4]
    J = float(inertia)
    grad_k = np.array([0, 0, 0, 2 * J * w, 2 * J * s])
    grad_c = np.array([0, 0, 0, 0, 2 * J])
    return {"stiffness_nm_per_rad": J * (w * w + s * s), "stiffness_std": float(np.sqrt(grad_k @ cov @ grad_k)),
            "damping_nm_s_per_rad": 2 * J * s, "damping_std": float(np.sqrt(grad_c @ cov @ grad_c)),
            "damped_frequency_hz": abs(w) / (2 * math.pi), "residual_rms_rad": float(np.sqrt(np.mean(res.fun ** 2))),
            "n_frames": int(t.size), "method": "free oscillation, damped sinusoid"}


def _encoder_grid(run: Run):
    """The encoder resampled on a uniform grid (for lsim): times (N,), motor angle (N,)."""
    dt = float(np.median(np.diff(run.t_enc)))
    grid = np.arange(run.t_enc[0], run.t_enc[-1], dt)
    return grid, np.interp(grid, run.t_enc, run.motor_angle)


def _kinematic_fit(run: Run, k0: float, c0: float, J0: float):
    """Residual function, start, scales and names of the fit with the encoder driving the passive link."""
    grid, motor = _encoder_grid(run)
    t_cam, theta = run.markers.t, run.link_angle

    def residual(p):
        return passive_response(grid, motor, k0 * p[0], c0 * p[1], J0, t_cam - p[2]) - theta

    blocks = [slice(0, t_cam.size)]
    return residual, np.array([1.0, 1.0, run.camera_offset]), np.array([0.05, 0.5, 0.01]), blocks, 1.0


def _dynamic_fit(run: Run, k0: float, c0: float, J0: float):
    """The same for the full arm driven by the planned torque, fitting encoder and camera together."""

    arm, plan = run.scenario.arm, planning.plan(run.scenario)
    grid, motor = _encoder_grid(run)
    t_cam, theta = run.markers.t, run.link_angle
    # weights: the encoder's quantisation step and the camera's angle noise (fit residual over marker spread)
    steps = np.abs(np.diff(run.motor_angle))
    enc_sigma = max(float(steps[steps > 0].min()) if np.any(steps > 0) else 1e-4, 1e-9) / math.sqrt(12)
    cam_sigma = max(float(np.sqrt(np.mean(run.fit_residual ** 2))) / _marker_spread(run), 1e-6)

    def residual(p):
        motion = ClosedFormMotion(plan, arm=_arm_with(arm, k0 * p[0], c0 * p[1], J0 * p[2]))
        q_enc = motion.q(np.clip(grid, 0, None))[:, 0]
        th = motion.theta(np.clip(t_cam - p[3], 0, None))[:, -1]
        return np.concatenate([(th - theta) / cam_sigma, (q_enc - motor) / enc_sigma])

    blocks = [slice(0, t_cam.size), slice(t_cam.size, t_cam.size + grid.size)]
    return (residual, np.array([1.0, 1.0, 1.0, run.camera_offset]), np.array([0.05, 0.5, 0.05, 0.01]), blocks,
            cam_sigma)


def identify_run(run: Run, *, fit_inertia: bool = False) -> Identification:
    """Fit the passive joint's stiffness and damping (and optionally its link's inertia) to a run.

    Output-error least squares: the passive link's measured angle against
    :func:`passive_response` driven by the encoder's motor angle, with the
    camera time offset as an extra unknown.  Without ``fit_inertia`` the
    link's inertia is the model's (the kinematics alone fix only k/J and
    c/J); with it, the motor equation is used as well: the full arm is
    driven by the planned torque (closed form) and both the encoder and the
    camera angles are fitted.  Standard deviations: see the module notes.

    Returns
    -------
    Identification
        ``stiffness_nm_per_rad``, ``stiffness_std``, ``damping_nm_s_per_rad``, ``damping_std``,
        (``inertia_kg_m2``, ``inertia_std``), ``camera_offset_s``,
        ``residual_rms_rad``, ``expected_noise_rad``, ``warnings`` (list of
        str), ``n_frames``, ``nominal_stiffness_nm_per_rad``, ``nominal_damping_nm_s_per_rad``; and the
        earlier keys (``k3_nm_per_rad``, ``k3_std``, ``c3_nm_s_per_rad``, ...) with the same values.

    Raises
    ------
    IdentificationError
        When the fit stops at a bound or the data do not determine a parameter.
    """

    arm = run.scenario.arm
    k0, c0 = arm.stiffness[0], max(arm.damping[0], 1e-9)
    J0 = arm.link_inertias[-1]
    noise = max(float(np.sqrt(np.mean(run.fit_residual ** 2))) / _marker_spread(run), 1e-9)
    if run.kind == "free":
        if fit_inertia:
            raise FlatarmError("a free oscillation fixes only k/J and c/J: the inertia cannot be fitted from it")
        motor = np.interp(run.markers.t, run.t_enc, run.motor_angle)
        out = identify_free_oscillation(run.markers.t, run.link_angle - motor, J0)
        out.update(nominal_stiffness_nm_per_rad=k0, nominal_damping_nm_s_per_rad=arm.damping[0])
        return _with_misfit_warning(out, noise)
    fit = _dynamic_fit if fit_inertia else _kinematic_fit
    residual, x0, scale, blocks, unit = fit(run, k0, c0, J0)
    names = (("stiffness / nominal", "damping / nominal") + (("inertia / nominal",) if fit_inertia else ())
             + ("camera_offset_s",))
    lower = np.r_[np.full(x0.size - 1, 1e-3), -1.0]
    upper = np.r_[np.full(x0.size - 1, 1e3), 1.0]
    res = optimize.least_squares(residual, x0, x_scale=scale, bounds=(lower, upper), method="trf",
                                 xtol=1e-12, ftol=1e-12, gtol=1e-12)
    if not res.success:
        raise IdentificationError(f"identification did not converge: {res.message}")
    _check_fit(res, names, lower, upper)
    std = np.sqrt(np.diag(_covariance(res.jac, res.fun, blocks, x0.size)))
    n_cam = run.markers.t.size
    out = {
        "stiffness_nm_per_rad": k0 * res.x[0], "stiffness_std": k0 * std[0],
        "damping_nm_s_per_rad": c0 * res.x[1], "damping_std": c0 * std[1],
        "camera_offset_s": float(res.x[-1]), "camera_offset_std": float(std[-1]),
        "residual_rms_rad": float(np.sqrt(np.mean(res.fun[:n_cam] ** 2))) * unit,
        "n_frames": int(n_cam), "nominal_stiffness_nm_per_rad": k0, "nominal_damping_nm_s_per_rad": arm.damping[0],
        "encoder_outliers": run.encoder_outliers, "outlier_frames": run.outlier_frames,
        "method": "output error, full arm driven by the planned torque" if fit_inertia
        else "output error, passive link driven by the encoder angle",
    }
    if fit_inertia:
        out.update(inertia_kg_m2=J0 * res.x[2], inertia_std=J0 * std[2], nominal_inertia_kg_m2=J0)
    return _with_misfit_warning(out, noise)


def _with_misfit_warning(out: dict, noise: float) -> Identification:
    """The record, with ``expected_noise_rad`` and a warning when the residual is far above that noise."""
    residual = out["residual_rms_rad"]
    warnings = () if residual <= MISFIT_FACTOR * noise else (
        f"residual {residual:.3g} rad is {residual / noise:.0f} times the camera's angle noise {noise:.3g} rad: "
        "the model does not explain this run",)
    return Identification(**out, expected_noise_rad=noise, warnings=warnings)


__all__ = ["IdentificationError", "identify_free_oscillation", "identify_run", "passive_response"]
