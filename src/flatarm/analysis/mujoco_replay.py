"""Replay a scenario in MuJoCo: its exported MJCF driven by flatarm's motor torques, against flatarm's motion.

MuJoCo is an independent engine: it builds its own mass matrix, bias forces and passive forces from the
bodies of the MJCF (:mod:`flatarm.files.mjcf`), and integrates them with RK4.  The motors get the torques
flatarm's motion applies (the plan's; in a vertical plane the gravity-compensated ones,
:func:`flatarm.dynamics.gravity.drive_torque`) through MuJoCo's control callback, which MuJoCo calls at every RK4
stage with the stage's time: the torques are tabulated at every half step (vectorised, before the run) and
the callback looks its time up, so MuJoCo sees the continuous torque, not one held over each step.

The reference is flatarm's exact motion: the closed form (``ClosedFormMotion``; in a vertical plane too, since
the mass conditions keep gravity off the passive joints and the compensated torques move the arm exactly as
planned), or with Coulomb friction the exact stick-slip motion (``make_motion(plan, 'ode', ...)``), which
MuJoCo's soft ``frictionloss`` approximates: the summary then says where each comes to rest.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from .. import planning
from ..base.errors import FlatarmError, check_nonnegative
from ..dynamics.gravity import VerticalMotion, drive_torque
from ..dynamics.models import make_motion
from ..dynamics.simulation import ClosedFormMotion
from ..files.mjcf import FRICTION_SOLIMP, default_timestep, friction_solref, mjcf_text
from ..model.arm import unbalanced_links

#: Time replayed past tf unless given: this many natural periods (the residual's settling, as ``animate``)...
SETTLE_PERIODS = 3.0
#: ...but no more than this many motion times.
SETTLE_MAX_TF = 4.0
#: Most MuJoCo steps a replay may take (about 10 s of MuJoCo at 20 us a step): beyond, a shorter t_after or a
#: larger timestep.
MAX_STEPS = 500_000
#: Most comparison samples.
MAX_SAMPLES = 1_000_000
#: Comparison samples unless given.
DEFAULT_SAMPLES = 2001
#: Tolerances of the vertical motion's integration when it is the reference (no closed form): a hundredth of
#: its defaults, so that it is not what limits the replay's 1e-9 rad.
VERTICAL_RTOL, VERTICAL_ATOL = 1e-12, 1e-14
#: Drives a replay takes: the torque-driven arm (a servo drive needs a position loop MuJoCo is not given).
DRIVES = ("torque",)


@dataclass(frozen=True, eq=False)  # holds arrays
class ReplayResult:
    """One scenario replayed in MuJoCo and compared with flatarm.

    Attributes
    ----------
    scenario : str
        The scenario's name.
    t : ndarray (N,)
        Comparison times over ``[0, tf + t_after]``, each on a MuJoCo step (s).
    q_flatarm, q_mujoco : ndarray (N, n)
        Joint angles of flatarm's motion and of MuJoCo at ``t`` (rad).
    dq_flatarm_end, dq_mujoco_end : ndarray (n,)
        Joint velocities at the last time (rad/s).
    reference : str
        flatarm's motion: ``closed-form`` or ``ode`` (exact stick-slip).
    timestep, steps : float, int
        MuJoCo's RK4 timestep (s) and steps taken.
    mujoco_options : dict
        MuJoCo's other settings as compiled (gravity, the friction constraint's), and how the torques are given.
    mujoco_wall_s, mujoco_compile_s, flatarm_wall_s : float
        Wall times (s): MuJoCo's stepping with the torque table, its model compilation, and flatarm's plan
        plus its motion evaluated at ``t``.
    tf, dead_band_rad, rest_flatarm_rad : float, tuple or None
        Motion time (s); with Coulomb friction the passive joints' dead band ``tau_c / k`` (rad) and flatarm's
        exact rest angles (rad).
    ctrl_clamped : bool
        Whether MuJoCo's ``ctrlrange`` (the torque limit) clipped a torque the motion applies.
    """

    scenario: str
    t: np.ndarray
    q_flatarm: np.ndarray
    q_mujoco: np.ndarray
    dq_flatarm_end: np.ndarray
    dq_mujoco_end: np.ndarray
    n_motors: int
    reference: str
    timestep: float
    steps: int
    mujoco_options: dict
    mujoco_wall_s: float
    mujoco_compile_s: float
    flatarm_wall_s: float
    tf: float
    dead_band_rad: tuple | None = None
    rest_flatarm_rad: tuple | None = None
    ctrl_clamped: bool = False

    @property
    def max_joint_difference_rad(self) -> float:
        """Largest ``|q_mujoco - q_flatarm|`` over every joint and comparison time (rad)."""
        return float(np.max(np.abs(self.q_mujoco - self.q_flatarm)))

    def summary(self) -> dict:
        """Plain numbers (the keys of ``flatarm replay --json``)."""
        n_a = self.n_motors
        out = {
            "scenario": self.scenario,
            "engine": "mujoco",
            "reference": self.reference,
            "tf_s": self.tf,
            "t_end_s": float(self.t[-1]),
            "samples": int(self.t.size),
            "max_joint_difference_rad": self.max_joint_difference_rad,
            "final_passive_q_flatarm_rad": self.q_flatarm[-1, n_a:].tolist(),
            "final_passive_q_mujoco_rad": self.q_mujoco[-1, n_a:].tolist(),
            "final_passive_dq_flatarm_rad_s": self.dq_flatarm_end[n_a:].tolist(),
            "final_passive_dq_mujoco_rad_s": self.dq_mujoco_end[n_a:].tolist(),
            "mujoco_integrator": "RK4",
            "mujoco_timestep_s": self.timestep,
            "mujoco_steps": self.steps,
            "mujoco_options": self.mujoco_options,
            "mujoco_wall_s": self.mujoco_wall_s,
            "mujoco_compile_s": self.mujoco_compile_s,
            "flatarm_wall_s": self.flatarm_wall_s,
            "speed_ratio": self.mujoco_wall_s / self.flatarm_wall_s if self.flatarm_wall_s > 0 else None,
            "ctrl_clamped": self.ctrl_clamped,
        }
        if self.dead_band_rad is not None:
            band = np.asarray(self.dead_band_rad)
            off = self.q_mujoco[-1, n_a:] - np.asarray(self.rest_flatarm_rad)
            out.update(dead_band_rad=list(self.dead_band_rad), rest_flatarm_rad=list(self.rest_flatarm_rad),
                       rest_difference_share_of_dead_band=(np.abs(off) / band).tolist())
        return out


def _import_mujoco():
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        raise FlatarmError("the MuJoCo replay needs the mujoco package: pip install 'flatarm[mujoco]'") from None
    return mujoco, rollout


def _checked_scenario(scenario, drive: str) -> float:
    """The scenario's Coulomb friction (N m, 0 if none), after refusing what the replay cannot honour."""

    if drive not in DRIVES:
        raise FlatarmError(f"drive = {drive!r}: the MuJoCo replay drives the motors with torques ({DRIVES}); a servo "
                           "drive's position loop is not part of the exported model")
    spec = scenario.torque_spec
    other = sorted(set(spec) - {"coulomb_friction"})
    if other:
        raise FlatarmError(f"joint torques {other} cannot be replayed in MuJoCo (its joints have linear springs and "
                           "Coulomb friction only): remove them from the scenario")
    friction = spec.get("coulomb_friction", {})
    if friction.get("smoothing_rad_s"):
        raise FlatarmError(f"coulomb_friction.smoothing_rad_s = {friction['smoothing_rad_s']!r}: the replay compares "
                           "MuJoCo's frictionloss with flatarm's exact stick-slip; give no smoothing")
    arm = scenario.arm
    if scenario.gravity_m_s2 and unbalanced_links(arm.links):
        bad = [i + 1 for i in unbalanced_links(arm.links)]
        raise FlatarmError(f"links {bad} of {arm.name!r} break the flatness mass conditions: in a vertical plane the "
                           "MJCF would hold their balanced equivalent, another arm under gravity; balance the links")
    return float(friction.get("torque_nm", 0.0))


def _grid(scenario, plan, t_after, samples, timestep) -> tuple[float, int, np.ndarray, float]:
    """``(t_after, steps, sample steps (N,), timestep)`` of a replay.

    tf falls on a step (the torques' kink there, where they switch off, would cost RK4 its order otherwise):
    the timestep is ``tf / ceil(tf / h)`` for the asked ``h``, and ``t_after`` is rounded up to whole steps.
    The samples are the steps nearest to ``samples`` evenly spaced times.
    """

    arm, tf = scenario.arm, scenario.tf
    if t_after is None:
        t_after = min(SETTLE_PERIODS * arm.natural_period, SETTLE_MAX_TF * tf)
    t_after = check_nonnegative("t_after", t_after, unit="s")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 2 <= samples <= MAX_SAMPLES:
        raise FlatarmError(f"samples = {samples!r} must be an integer in [2, {MAX_SAMPLES}]")
    h = default_timestep(arm, plan) if timestep is None else float(timestep)
    if not (math.isfinite(h) and 0 < h <= 0.1):
        raise FlatarmError(f"timestep = {timestep!r} s must be in (0, 0.1] s")
    during = math.ceil(tf / h - 1e-9)
    h = tf / during
    steps = during + math.ceil(t_after / h - 1e-9)
    if steps > MAX_STEPS:
        shorter = f"a t_after below {MAX_STEPS * h - tf:.4g} s or " if MAX_STEPS * h > tf else ""
        raise FlatarmError(f"the replay needs {steps} MuJoCo steps of {h:.3g} s over {tf + t_after:.4g} s (at most "
                           f"{MAX_STEPS}): {shorter}a larger timestep")
    at = np.unique(np.round(np.linspace(0, steps, samples)).astype(int))
    return steps * h - tf, steps, at, h


def _reference(plan, scenario, friction: float, t_after: float):
    """flatarm's motion: the closed form, or the exact stick-slip motion with Coulomb friction.

    In a vertical plane gravity loads joint 1 alone, through ``theta_1 = q_1``, whose equation
    ``J_1 theta_1'' = tau_1 - G_1 - tau_2`` holds no passive joint when joint 2 has a motor: the torques
    compensated along the plan then move the arm exactly as the closed form does.  With one motor the spring
    of joint 2 enters it, so a plan that does not end exactly (the paper's damping model) gets the vertical
    motion's own (:class:`flatarm.dynamics.gravity.VerticalMotion`).
    """

    one_motor_inexact = plan.arm.n_motors == 1 and plan.damping_model != "exact"
    if not friction and not (scenario.gravity_m_s2 and one_motor_inexact):
        return ClosedFormMotion(plan)
    if scenario.gravity_m_s2:

        return VerticalMotion(plan, g=scenario.gravity_m_s2, joint_torques=scenario.torque_spec or None,
                              t_after=t_after, rtol=VERTICAL_RTOL, atol=VERTICAL_ATOL)
    return make_motion(plan, "ode", joint_torques=scenario.torque_spec, t_after=t_after)


def _torque_table(plan, scenario, h: float, steps: int) -> np.ndarray:
    """The motors' torques at every half step up to just past tf (the last row: the constant torque after tf)."""

    count = min(2 * steps, math.ceil(2.0 * plan.tf / h) + 1) + 1
    return np.ascontiguousarray(drive_torque(plan, g=scenario.gravity_m_s2)(np.arange(count) * (0.5 * h)))


def _run_mujoco(mujoco, rollout, model, q_start, table: np.ndarray, h: float, steps: int) -> np.ndarray:
    """MuJoCo's states (steps, 1 + nq + nv + ...) from rest at ``q_start``, the torques looked up at every stage."""
    data = mujoco.MjData(model)
    data.qpos[:] = q_start
    state0 = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    per_time, last = 2.0 / h, len(table) - 1

    def control(m, d):  # MuJoCo calls it at every RK4 stage, d.time the stage's time (a multiple of h / 2)
        d.ctrl[:] = table[min(int(d.time * per_time + 0.5), last)]

    mujoco.set_mjcb_control(control)
    try:
        states, _ = rollout.rollout(model, data, state0, nstep=steps)
    finally:
        mujoco.set_mjcb_control(None)
    return np.vstack([state0[None, :], states[0]])


def replay(scenario, *, t_after: float | None = None, samples: int = DEFAULT_SAMPLES, timestep: float | None = None,
           drive: str = "torque") -> ReplayResult:
    """Replay ``scenario`` in MuJoCo with flatarm's motor torques and compare with flatarm's motion.

    Parameters
    ----------
    scenario : Scenario
    t_after : float, optional
        Time replayed past tf (s); default :data:`SETTLE_PERIODS` natural periods, at most
        :data:`SETTLE_MAX_TF` tf.
    samples : int
        Comparison times over ``[0, tf + t_after]``: the MuJoCo steps nearest to as many evenly spaced times.
    timestep : float, optional
        MuJoCo's RK4 timestep (s), at most (it is shortened so that tf falls on a step, and ``t_after`` is
        rounded up to whole steps); default :func:`flatarm.files.mjcf.default_timestep`.
    drive : {'torque'}
        How the motors are driven.

    Returns
    -------
    ReplayResult
    """

    mujoco, rollout = _import_mujoco()
    friction = _checked_scenario(scenario, drive)
    arm, plan = scenario.arm, planning.plan(scenario)
    t_after, steps, at, h = _grid(scenario, plan, t_after, samples, timestep)
    text = mjcf_text(arm, limits=scenario.limits, gravity_m_s2=scenario.gravity_m_s2,
                     joint_torques=scenario.joint_torques, timestep=h, provenance=scenario.name)
    table = _torque_table(plan, scenario, h, steps)
    previous = mujoco.get_mjcb_control()  # MuJoCo's callbacks are global: a caller's is set back afterwards
    mujoco.set_mjcb_control(None)  # the compiler runs the model forward: no other callback then
    try:
        start = time.perf_counter()
        model = mujoco.MjModel.from_xml_string(text)
        compile_s = time.perf_counter() - start
        start = time.perf_counter()
        states = _run_mujoco(mujoco, rollout, model, plan.q_start, table, h, steps)[at]
        mujoco_s = time.perf_counter() - start
    finally:
        mujoco.set_mjcb_control(previous)
    nq = model.nq
    t, q_mujoco, dq_mujoco = states[:, 0], states[:, 1:1 + nq], states[:, 1 + nq:1 + nq + model.nv]
    start = time.perf_counter()  # flatarm's time: the plan anew, its motion, evaluated at MuJoCo's times
    reference = _reference(planning.plan(scenario), scenario, friction, t_after)
    q_flatarm, dq_flatarm = reference.state(t)
    flatarm_s = time.perf_counter() - start
    options = {"gravity": model.opt.gravity.tolist(), "torque_at": "every RK4 stage (control callback)"}
    dead_band = rest = None
    if friction:

        options.update(frictionloss_nm=friction, solreffriction=list(friction_solref(h)),
                       solimpfriction=list(FRICTION_SOLIMP), noslip_iterations=int(model.opt.noslip_iterations))
        dead_band = tuple(friction / k for k in arm.stiffness)
        # the motion's own answer: the exact stick-slip decay's rest angle on the torque-driven horizontal arm;
        # under gravity (no closed form) where the exact motion is at its end
        rest = tuple(np.asarray(reference.final_passive_offset(), dtype=float).tolist())
    return ReplayResult(scenario=scenario.name, t=t, q_flatarm=q_flatarm, q_mujoco=q_mujoco,
                        dq_flatarm_end=dq_flatarm[-1], dq_mujoco_end=dq_mujoco[-1], n_motors=arm.n_motors,
                        reference=reference.method, timestep=h, steps=steps, mujoco_options=options,
                        mujoco_wall_s=mujoco_s, mujoco_compile_s=compile_s, flatarm_wall_s=flatarm_s, tf=plan.tf,
                        dead_band_rad=dead_band, rest_flatarm_rad=rest,
                        ctrl_clamped=_clamped(scenario, table))


def _clamped(scenario, table: np.ndarray) -> bool:
    """Whether the torque limit (MuJoCo's ``ctrlrange``) clips a torque of the table, with a warning if so."""
    limit = scenario.limits.torque_nm
    if limit is None:
        return False
    over = np.abs(table) > np.asarray(limit)
    if over.any():

        warnings.warn(f"the motion's torques reach {np.abs(table).max():.4g} N m, beyond [limits] torque_nm = "
                      f"{list(limit)}: MuJoCo's ctrlrange clips them, so it does not replay the plan", stacklevel=3)
    return bool(over.any())


__all__ = ["ReplayResult", "replay"]
