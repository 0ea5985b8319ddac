"""How much spring error a plan tolerates: residual swing on perturbed arms, against the rigid plan and shapers.

The residual of a motion is the envelope amplitude of the passive joints'
free vibration after tf.  On an arm whose parameters differ from the plan's
(a stiffness error changes k only; the damping coefficient c stays), the
percentage residual vibration is ``V = residual / residual of the unshaped
rigid plan`` (every joint on the straight line in joint space with the
degree-5 rest-to-rest profile of eq. (22), same tf, same drive, same
perturbed arm): the input-shaping convention.  The 5 % band is the range of
stiffness errors around 0 where ``V <= 5 %``.

Examples
--------
>>> from flatarm import load_preset, plan
>>> s = load_preset("paper")
>>> rows = sensitivity(s, {"plain": plan(s)}, [-0.02, 0.0, 0.02], drive="servo")
>>> [round(r["residual_pct"], 1) for r in rows["plain"]]
[2.5, 0.0, 2.6]
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy import integrate

from ..base.errors import FlatarmError
from ..base.extrema import max_abs
from ..dynamics.closed_form import free_vibration_amplitude
from ..dynamics.servo import PDServoMotion, PolynomialMotor, ServoMotion
from ..dynamics.simulation import ClosedFormMotion
from ..model.arm import unbalanced_links
from ..model.scenario import DRIVES, REFERENCES
from ..planning.plans import rest_to_rest_step
from ..planning.robust import reference_residuals
from ..planning.shapers import shaped_profile
from .evaluate import motion_swept_area


def perturbed_arm(arm, *, stiffness_error: float = 0.0, damping_error: float = 0.0, inertia_error: float = 0.0):
    """The arm with its springs, dampers and last link's inertia off by the relative errors (c kept under a k error)."""

    for name, e in (("stiffness_error", stiffness_error), ("damping_error", damping_error),
                    ("inertia_error", inertia_error)):
        if not (math.isfinite(e) and e > -1):
            raise FlatarmError(f"{name} = {e!r} must be a finite relative error > -1")
    out = arm.with_spring(tuple(k * (1 + stiffness_error) for k in arm.stiffness),
                          damping=tuple(c * (1 + damping_error) for c in arm.damping))
    if inertia_error:
        out = out.with_last_link_inertia(arm.link_inertias[-1] * (1 + inertia_error))
    return out


def rigid_motor(scenario):
    """``motor(t, order)``: the motors on the straight line in joint space, degree-5 profile, over the scenario's tf.

    A :class:`flatarm.dynamics.servo.PolynomialMotor`, which the PD servo solves in closed form.
    """

    n_a, step = scenario.arm.n_motors, rest_to_rest_step(2)  # in v = 2 t / tf - 1
    q0, q1 = np.asarray(scenario.q_start[:n_a], float), np.asarray(scenario.q_end[:n_a], float)
    return PolynomialMotor(q0[:, None] * np.eye(1, step.size) + (q1 - q0)[:, None] * step, scenario.tf)


def _torque_driven_residual(arm, motor, tf: float, q_start) -> float:
    """Residual of the torque-driven arm under the torques that move the rigid arm along ``motor`` (rad)."""

    n, n_a = arm.n_links, arm.n_motors
    M = arm.mass_matrix
    M_inv, Maa, K, C = np.linalg.inv(M), M[:n_a, :n_a], arm.stiffness_matrix, arm.damping_matrix

    def rhs(t, x):
        force = -C @ x[n:] - K @ x[:n]
        if t < tf:
            force[:n_a] += Maa @ motor(np.array([t]), 2)[0]
        return np.concatenate([x[n:], M_inv @ force])

    sol = integrate.solve_ivp(rhs, (0.0, tf), np.r_[np.asarray(q_start, float), np.zeros(n)], method="DOP853",
                              rtol=1e-11, atol=1e-13)
    x = sol.y[:, -1]
    return free_vibration_amplitude(arm, 0.5 * tf, np.r_[x[n_a:n], x[n + n_a:] * 0.5 * tf])


#: Tolerances of the servo-driven integration of the residual.  High-degree plans (the band LP's, degree 27)
#: carry rounding noise of about 1e-9 in their monomial coefficients: tighter tolerances only chase it.
SERVO_TOLERANCES = (1e-9, 1e-11)


def check_drive(drive: str) -> str:
    """``drive`` if it is one of :data:`~flatarm.model.scenario.DRIVES`; the closed loop (a motion, not a drive of the
    open-loop plan these studies examine) is refused with where it is studied."""
    if drive in DRIVES:
        return drive
    where = ("; the closed loop over arm errors is flatarm control --stiffness-error A:B:N "
             "(flatarm.analysis.closed_loop_study)") if drive == "closed-loop" else ""
    raise FlatarmError(f"drive = {drive!r} must be one of {DRIVES}: the open loop's drives{where}")


def residual(command, arm, drive: str, scenario=None, servo_gains=None) -> float:
    """Residual swing (rad) of a plan, or of a motor trajectory ``motor(t, order)``, on ``arm`` under ``drive``.

    ``servo_gains``: finite PD gains ``(kp, kd)`` of the servo drive (:class:`flatarm.dynamics.servo.PDServoMotion`).
    """

    if drive not in DRIVES:
        raise FlatarmError(f"drive = {drive!r} must be one of {DRIVES}")
    if servo_gains is not None:
        if drive != "servo":
            raise FlatarmError("servo gains go with drive = 'servo'")
        kp, kd = servo_gains
        if callable(command):
            return PDServoMotion(arm=arm, motor=command, tf=scenario.tf, q_start=scenario.q_start, kp=kp, kd=kd,
                                 ).residual_amplitude
        return PDServoMotion(command, arm=arm, kp=kp, kd=kd).residual_amplitude
    if callable(command):  # a motor trajectory of the scenario's duration
        if drive == "servo":
            return ServoMotion(arm=arm, motor=command, tf=scenario.tf, q_start=scenario.q_start,
                               rtol=SERVO_TOLERANCES[0], atol=SERVO_TOLERANCES[1]).residual_amplitude
        return _torque_driven_residual(arm, command, scenario.tf, scenario.q_start)
    if drive == "servo":
        return ServoMotion(command, arm=arm, rtol=SERVO_TOLERANCES[0], atol=SERVO_TOLERANCES[1]).residual_amplitude
    return ClosedFormMotion(command, arm=arm).residual_amplitude


#: The longest a robustness study may run (s): beyond it the command refuses, with the range, rather than run for
#: minutes (the CLI's ``--stiffness-error``, ``--damping-error``, ``--inertia-error``).
STUDY_BUDGET_S = 60.0
#: About how long one residual takes (s; measured on the 2-core machine the tests run on, shared): a closed form (a
#: plan on the torque drive; a plan or a polynomial command under a PD servo with kp > 0), one integration of the
#: perturbed arm (the ideal servo; the torque drive of a polynomial command), an input-shaped command's integration
#: (its profile sums a copy per impulse: 0.47-0.54 s measured), and a PD servo's integration of one (1-6 s, at most
#: :data:`flatarm.dynamics.servo.PD_MAX_EVALUATIONS` evaluations).
RESIDUAL_SECONDS = {"closed form": 0.01, "integrated": 0.15, "shaped": 0.6, "integrated, PD servo": 2.0}
#: About how long the swept area of one drawn arm's motion takes (s; 0.036-0.065 s measured, as above).
AREA_SECONDS = 0.07


def residual_seconds(command, drive: str, servo_gains=None) -> float:
    """About how long :func:`residual` takes for ``command`` under ``drive`` (s): its :data:`RESIDUAL_SECONDS`."""

    polynomial = not callable(command) or isinstance(command, PolynomialMotor)
    if servo_gains is not None and drive == "servo":
        closed = polynomial and bool(np.all(np.asarray(servo_gains[0], dtype=float) > 0))
        return RESIDUAL_SECONDS["closed form" if closed else "integrated, PD servo"]
    if not callable(command) and drive == "torque":
        return RESIDUAL_SECONDS["closed form"]
    return RESIDUAL_SECONDS["integrated" if polynomial else "shaped"]


def error_budget(scenario, commands: dict, *, drive: str = "servo", servo_gains=None,
                 reference: str = "rigid") -> tuple[int, float]:
    """Most errors a :func:`sensitivity` study of ``commands`` may take within :data:`STUDY_BUDGET_S`, and the seconds
    each takes (every command's residual, and the rigid reference's with ``reference = 'rigid'``)."""
    each = sum(residual_seconds(c, drive, servo_gains) for c in commands.values())
    if reference == "rigid":
        each += residual_seconds(rigid_motor(scenario), drive, servo_gains)
    return max(1, int(STUDY_BUDGET_S // each)), each


def check_horizontal(scenario) -> None:
    """Refuse a vertical-plane arm off its mass conditions: the perturbed arms here are the horizontal model's."""

    bad = unbalanced_links(scenario.arm.links) if scenario.gravity_m_s2 else []
    if bad:
        raise FlatarmError(f"robustness in a vertical plane needs the mass conditions (gravity then loads the first "
                           f"motor only); link(s) {', '.join(str(i + 1) for i in bad)} break them: balance them or "
                           "use plane = 'horizontal'")


#: Parameters a sensitivity study perturbs, each as a relative error of :func:`perturbed_arm`.
PARAMETERS = ("stiffness", "damping", "inertia")


def sensitivity(scenario, commands: dict, errors, *, drive: str = "servo", parameter: str = "stiffness",
                servo_gains=None, reference: str = "rigid") -> dict:
    """Residual and V of each command (a plan or a motor trajectory) over relative errors of one parameter.

    Parameters
    ----------
    errors : sequence of float
        Relative errors of ``parameter`` (``stiffness``: k only; ``damping``:
        c; ``inertia``: the last link's), each > -1.
    servo_gains : (kp, kd), optional
        Finite PD gains of the servo drive (default: ideal tracking).
    reference : {'rigid', 'step'}
        V against the rigid plan on the same perturbed arm (integrated like the
        commands), or against the step (the textbooks' convention,
        :func:`flatarm.planning.robust.reference_residuals`).

    Returns
    -------
    dict
        name -> list of ``{"<parameter>_error", "residual_amplitude_rad", "residual_pct"}``.
    """

    check_drive(drive)
    if parameter not in PARAMETERS:
        raise FlatarmError(f"parameter = {parameter!r} must be one of {PARAMETERS}")
    if reference not in REFERENCES:
        raise FlatarmError(f"reference = {reference!r} must be one of {REFERENCES}")
    check_horizontal(scenario)
    if servo_gains is not None and scenario.gravity_m_s2:  # the PD drive's feed-forward and loop are horizontal ones
        raise FlatarmError(f"servo gains = {tuple(servo_gains)!r} with gravity_m_s2 = {scenario.gravity_m_s2!r}: "
                           "finite servo gains are modelled in a horizontal plane only (the vertical arm's servo "
                           "tracks ideally)")
    rigid = rigid_motor(scenario)
    key = f"{parameter}_error"
    out = {name: [] for name in commands}
    for e in errors:
        arm = perturbed_arm(scenario.arm, **{key: float(e)})
        if reference == "rigid":
            ref = residual(rigid, arm, drive, scenario, servo_gains)
        else:  # the step's residual on this perturbed arm
            ref = float(reference_residuals(replace(scenario, arm=arm), [0.0], "step", drive)[0])
        for name, command in commands.items():
            r = residual(command, arm, drive, scenario, servo_gains)
            out[name].append({key: float(e), "residual_amplitude_rad": r,
                              "residual_pct": 100.0 * r / ref if ref > 0 else math.nan})
    return out


def band(rows: list[dict], tol_pct: float = 5.0) -> list[float] | None:
    """The errors ``[low, high]`` around 0 where V stays within ``tol_pct`` (linear between grid points).

    ``rows`` as :func:`sensitivity` gives them, for any one parameter.  None
    when V exceeds the tolerance at the nominal arm; an edge at the grid's
    end means the band reaches at least that far.
    """
    key = next(k for k in rows[0] if k.endswith("_error"))
    e = np.array([r[key] for r in rows])
    v = np.array([r["residual_pct"] for r in rows])
    order = np.argsort(e)
    e, v = e[order], v[order]
    i0 = int(np.argmin(np.abs(e)))
    if not v[i0] <= tol_pct:
        return None

    def edge(step):
        i = i0
        while 0 <= i + step < len(e) and v[i + step] <= tol_pct:
            i += step
        if not 0 <= i + step < len(e):
            return float(e[i])
        j = i + step  # v[i] <= tol < v[j]
        return float(e[i] + (tol_pct - v[i]) / (v[j] - v[i]) * (e[j] - e[i]))

    return [edge(-1), edge(1)]


def residual_curves(rows: dict) -> dict[str, list[float]]:
    """V (%) of each command over its errors, ``{name: [residual_pct, ...]}``: what the sensitivity figure draws."""
    return {name: [r["residual_pct"] for r in command_rows] for name, command_rows in rows.items()}


def sensitivity_summary(rows: dict, main: str, plan, *, drive: str = "servo", servo_gains=None,
                        reference: str = "rigid", others: dict | None = None) -> dict:
    """The summary of a sensitivity study (``flatarm robustness``): the examined plan's residuals, V and band, its
    peak torques and passive swing, and the band of every command it is compared with.

    Parameters
    ----------
    rows : dict
        :func:`sensitivity` over the stiffness errors: command name -> rows.
    main : str
        The command examined (a key of ``rows``); the others are compared with it.
    plan : Plan
        Its plan: the peak torques and the passive swing are its continuous maxima over ``[0, tf]``.
    drive, servo_gains, reference
        As :func:`sensitivity` was given them (reported).
    others : dict, optional
        Parameter (``damping``, ``inertia``) -> :func:`sensitivity` rows of ``main`` over its errors.

    Returns
    -------
    dict
        ``plan``, ``drive``, ``servo_gains``, ``reference``, ``stiffness_error``, ``residual_amplitude_rad``,
        ``residual_pct``, ``band_5pct``, ``peak_torque_nm`` (per motor, N m), ``max_passive_rad`` (rad),
        ``compared`` (name -> ``band_5pct``, ``residual_pct``) and one entry per parameter of ``others``
        (``<parameter>_error``, ``residual_amplitude_rad``, ``residual_pct``, ``band_5pct``).
    """
    examined = rows[main]
    n_motors = plan.arm.n_motors
    summary = {"plan": main, "drive": drive, "servo_gains": servo_gains, "reference": reference,
               "stiffness_error": [r["stiffness_error"] for r in examined],
               "residual_amplitude_rad": [r["residual_amplitude_rad"] for r in examined],
               "residual_pct": [r["residual_pct"] for r in examined], "band_5pct": band(examined),
               "peak_torque_nm": max_abs(plan.torque, 0.0, plan.tf).tolist(),
               "max_passive_rad": float(max_abs(lambda t: plan.q(t)[:, n_motors:], 0.0, plan.tf).max()),
               "compared": {name: {"band_5pct": band(r), "residual_pct": [x["residual_pct"] for x in r]}
                            for name, r in rows.items() if name != main}}
    for parameter, r in (others or {}).items():
        key = f"{parameter}_error"
        summary[parameter] = {key: [x[key] for x in r],
                              "residual_amplitude_rad": [x["residual_amplitude_rad"] for x in r],
                              "residual_pct": [x["residual_pct"] for x in r], "band_5pct": band(r)}
    return summary


def shaped_motor(scenario, shaper: str):
    """The rigid straight-line command shaped by ``shaper`` for the nominal arm's lowest mode with the motors held.

    Tuned to :attr:`flatarm.model.arm.Arm.locked_period` (the servo drive's passive mode), not to the natural period
    of eq. (24) (motors free).
    """

    arm = scenario.arm
    profile = shaped_profile(shaper, 2 * math.pi / arm.locked_period, arm.locked_damping_ratio, scenario.tf)
    n_a = arm.n_motors
    q0, q1 = np.asarray(scenario.q_start[:n_a], float), np.asarray(scenario.q_end[:n_a], float)

    def motor(t, order=0):
        return (q0 if order == 0 else 0.0) + profile(t, order)[:, None] * (q1 - q0)

    return motor


def _arm_samples(uncertainty, samples: int):
    """Relative errors (samples, 3): stiffness, damping, inertia, drawn as ``uncertainty`` says."""
    rng = np.random.default_rng(uncertainty.seed)
    sigma = np.array([uncertainty.stiffness_rel, uncertainty.damping_rel, uncertainty.inertia_rel])
    if uncertainty.distribution == "normal":
        draws = rng.normal(0.0, 1.0, (samples, 3)) * sigma
    else:  # uniform with the same standard deviation
        draws = rng.uniform(-1.0, 1.0, (samples, 3)) * sigma * math.sqrt(3.0)
    return np.clip(draws, -0.9, None)


def check_samples(samples: int, *, drive: str = "servo", area: bool = True, budget_s: float = STUDY_BUDGET_S) -> None:
    """Refuse a :func:`monte_carlo` count of arms beyond what ``budget_s`` (s) allows (one at least)."""
    each = RESIDUAL_SECONDS["integrated" if drive == "servo" else "closed form"] + (AREA_SECONDS if area else 0.0)
    limit = max(int(budget_s // each), 1)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= limit:
        raise FlatarmError(f"--monte-carlo = {samples!r} must be an integer in [1, {limit}] (arms drawn; each takes "
                           f"about {each:.2g} s here, within the {budget_s:.0f} s the study has left of its "
                           f"{STUDY_BUDGET_S:g} s budget)")


def monte_carlo(scenario, plan, uncertainty, samples: int, *, drive: str = "servo", area: bool = True,
                budget_s: float = STUDY_BUDGET_S) -> dict:
    """Distributions over perturbed arms: residual swing, final joint error, swept-area change.

    Parameters
    ----------
    uncertainty : flatarm.files.schema.UncertaintyTable
        Standard deviations of the relative stiffness, damping and inertia errors.
    samples : int
        Arms drawn: 1 to as many as ``budget_s`` (s) allows, at :data:`RESIDUAL_SECONDS` (and :data:`AREA_SECONDS`)
        each.

    Returns
    -------
    dict
        ``residual_p50_rad``, ``residual_p95_rad``, ``final_error_p95_rad`` (the largest joint error at tf;
        on the servo-driven arm the passive joints'), ``peak_torque_p95_nm`` (per motor: on the servo-driven
        arm the torques its drive delivers, on the torque-driven one the plan's), ``swept_area_p95_m2`` and
        ``swept_area_change_p95_pct``
        (with ``area``), the ``samples`` and the raw ``residual_rad`` list.
    """

    check_drive(drive)
    check_samples(samples, drive=drive, area=area, budget_s=budget_s)
    check_horizontal(scenario)
    nominal_area = motion_swept_area(scenario.arm, ClosedFormMotion(plan)).area if area else math.nan
    residuals, errors, areas, torques = [], [], [], []
    planned_peak = max_abs(plan.torque, 0.0, plan.tf)  # the torque drive applies the plan's torques on any arm
    for ek, ec, ej in _arm_samples(uncertainty, samples):
        arm = perturbed_arm(scenario.arm, stiffness_error=ek, damping_error=ec, inertia_error=ej)
        motion = ServoMotion(plan, arm=arm) if drive == "servo" else ClosedFormMotion(plan, arm=arm)
        residuals.append(motion.residual_amplitude)
        torques.append(max_abs(motion.motor_torque, 0.0, plan.tf) if drive == "servo" else planned_peak)
        errors.append(float(np.max(np.abs(motion.q_end - plan.q_end))))
        if area:
            areas.append(motion_swept_area(arm, motion).area)
    out = {"samples": samples, "residual_p50_rad": float(np.percentile(residuals, 50)),
           "residual_p95_rad": float(np.percentile(residuals, 95)),
           "final_error_p95_rad": float(np.percentile(errors, 95)),
           "peak_torque_p95_nm": np.percentile(np.array(torques), 95, axis=0).tolist(), "residual_rad": residuals}
    if area:
        change = 100.0 * (np.asarray(areas) / nominal_area - 1.0)
        out.update(swept_area_p95_m2=float(np.percentile(areas, 95)),
                   swept_area_change_p95_pct=float(np.percentile(np.abs(change), 95)))
    return out
