
"""Benchmark: the closed loop against the open loop on the paper arm (issue 21's goals), as a table.

Run:  python benchmarks/bench_control.py [--quick] [--servo] [--servo-hz 5] [--friction] [--decay 15]

The paper preset (``load_preset("paper")``, tf = 0.6 s), torques within 0.7 and 0.3 N m, the controller at
1 kHz with one sample of delay and 16384-count encoders on all three joints (the defaults of
:class:`flatarm.control.ControlSettings`).  For each stiffness error (-30..+30 %, 7 points) and damping error
(-50..+100 %) of the real arm against the controller's model:

* closed loop: settle time to 1 mrad after tf (every joint, on the continuous motion), peak motor torques,
  tracking error max |q - q_plan| over [0, tf], swept area of the motion over [0, tf + 1 s];
* open loop beside it: the same figures for the plan's torques alone (the closed form), its settle time over
  60 s after tf.

Then (``--servo``) the servo drive with the outer loop, PD loops of ``--servo-hz`` on each motor's inertia,
against the PD servo alone; and (``--friction``) Coulomb friction of 2e-4 N m in the passive joint: the
settle time, or the offset it leaves.  Times are CPU seconds of this process.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import flatarm
from flatarm import load_preset
from flatarm.analysis.evaluate import link_outlines
from flatarm.control import ClosedLoopMotion, Controller, ControlSettings, settle_time, tracking_error
from flatarm.dynamics.ode import OdeMotion
from flatarm.dynamics.servo import PDServoMotion
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.geometry import converged_swept_area

#: The issue's torque limits (N m), motor 1 and motor 2.
LIMITS = (0.7, 0.3)
#: Stiffness errors (relative) and damping errors (relative) of the real arm.
STIFFNESS_ERRORS = (-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3)
DAMPING_ERRORS = (-0.5, 0.0, 0.5, 1.0)
#: How long the open loop is followed after tf (s): it needs about 26 s at +-30 %.
OPEN_LOOP_SPAN = 60.0
#: Coulomb friction of the passive joint (N m), and how long the loop is followed after tf with it (s).
FRICTION_NM = 2e-4
FRICTION_SPAN = 4.0


def perturbed(arm, stiffness=0.0, damping=0.0):
    """The real arm: stiffness and damping off by the given fractions."""
    return arm.with_spring((1 + stiffness) * arm.stiffness[0], damping=(1 + damping) * arm.damping[0])


#: Span of the swept area (s past tf): the motion and the swing it leaves.
AREA_SPAN = 1.0


def figures(motion, plan, span):
    """Settle time (s), peak torques (N m), tracking error (rad), swept area over [0, tf + 1 s] (m^2)."""
    t = np.linspace(0.0, plan.tf + min(span, 1.0), 40001)
    peak = np.abs(motion.motor_torque(t)).max(axis=0)
    area = converged_swept_area(lambda tt: link_outlines(plan.arm, motion.q(tt)), motion.theta, 0.0,
                                plan.tf + AREA_SPAN, rtol=1e-4).area
    return settle_time(motion, 1e-3, t_end=plan.tf + span), peak, tracking_error(motion), area


def row(label, closed, open_, plan, seconds):
    st, pk, tr, area = figures(closed, plan, 1.0)
    ost, opk, otr, oarea = figures(open_, plan, OPEN_LOOP_SPAN)
    print(f"{label:>10} | {st:6.3f} | {pk[0]:.3f} {pk[1]:.3f} | {tr:6.4f} | {1e4 * area:6.1f} | {ost:6.2f} | "
          f"{opk[0]:.3f} {opk[1]:.3f} | {otr:6.4f} | {1e4 * oarea:6.1f} | {seconds:5.1f}", flush=True)
    return st


def header(title):
    print(f"\n{title}")
    print(f"{'real arm':>10} | settle | peak tau N m | track  | cm^2   | open s | open peak    | open tr| cm^2   "
          "| run s")


def torque_drive(plan, controller, quick):
    header("torque drive: closed loop (settle s after tf, peak torques, tracking rad) | open loop (closed form)")
    worst = 0.0
    for e in STIFFNESS_ERRORS[::3] if quick else STIFFNESS_ERRORS:
        arm = perturbed(plan.arm, stiffness=e)
        t0 = time.process_time()
        closed = ClosedLoopMotion(plan, controller, arm=arm)
        worst = max(worst, row(f"k {e:+.0%}", closed, ClosedFormMotion(plan, arm=arm), plan, time.process_time() - t0))
    for e in DAMPING_ERRORS[::3] if quick else DAMPING_ERRORS:
        arm = perturbed(plan.arm, damping=e)
        t0 = time.process_time()
        closed = ClosedLoopMotion(plan, controller, arm=arm)
        worst = max(worst, row(f"c {e:+.0%}", closed, ClosedFormMotion(plan, arm=arm), plan, time.process_time() - t0))
    print(f"worst settle time: {worst:.3f} s")


def servo_gains(arm, hz: float):
    """PD gains of a servo loop of ``hz`` on each motor's own inertia, damping ratio 0.7 (N m/rad, N m s/rad)."""
    inertia = np.diag(arm.mass_matrix)[: arm.n_motors]
    omega = 2 * np.pi * hz
    return tuple(inertia * omega ** 2), tuple(1.4 * inertia * omega)


def servo_drive(plan, gains, settings, quick):
    header(f"servo drive (PD kp = {np.round(gains[0], 3).tolist()}, kd = {np.round(gains[1], 4).tolist()}), outer "
           "loop on the set-points | open loop: the PD servo alone")
    controller = Controller(plan, settings, drive="servo", servo_gains=gains, limits=LIMITS)
    worst = 0.0
    cases = [("k", e) for e in (STIFFNESS_ERRORS[::3] if quick else STIFFNESS_ERRORS)]
    cases += [("c", e) for e in (DAMPING_ERRORS[::3] if quick else DAMPING_ERRORS)]
    for kind, e in cases:
        arm = perturbed(plan.arm, **{"stiffness" if kind == "k" else "damping": e})
        t0 = time.process_time()
        closed = ClosedLoopMotion(plan, controller, arm=arm)
        open_ = PDServoMotion(plan, kp=gains[0], kd=gains[1], arm=arm, t_after=OPEN_LOOP_SPAN)
        worst = max(worst, row(f"{kind} {e:+.0%}", closed, open_, plan, time.process_time() - t0))
    print(f"worst settle time: {worst:.3f} s")


def friction(plan, settings):
    print(f"\nCoulomb friction {FRICTION_NM:g} N m in the passive joint (exact stick-slip between samples), "
          "torque drive")
    controller = Controller(plan, settings, limits=LIMITS)
    spec = {"coulomb_friction": {"torque_nm": FRICTION_NM}}
    t0 = time.process_time()
    closed = ClosedLoopMotion(plan, controller, joint_torques=spec, t_after=FRICTION_SPAN)
    seconds = time.process_time() - t0
    open_ = OdeMotion(plan, joint_torques=spec, t_after=OPEN_LOOP_SPAN)
    band = FRICTION_NM / plan.arm.stiffness[0]
    for name, motion, span in (("closed", closed, FRICTION_SPAN), ("open", open_, OPEN_LOOP_SPAN)):
        end = plan.tf + span
        print(f"{name:>7}: settle {settle_time(motion, 1e-3, t_end=end):.3f} s (to {span:g} s after tf)")
        for after in (0.5, 1.0, 2.0, span):
            t = plan.tf + after - np.linspace(0.0, min(0.5, after), 501)  # the last half second before
            worst = np.abs(motion.q(t) - plan.q_end).max(axis=0)
            print(f"         largest |q - q_end| over [{after - min(0.5, after):g}, {after:g}] s after tf: "
                  f"{np.round(worst, 5).tolist()} rad")
    print(f"the spring holds a stuck passive joint anywhere within +-tau_c / k = {band:.4f} rad of its rest; "
          f"run {seconds:.1f} s")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="three stiffness and two damping errors only")
    p.add_argument("--decay", type=float, default=None, help="decay_rate_per_s of the controller")
    p.add_argument("--servo", action="store_true", help="also the servo drive with the outer loop")
    p.add_argument("--servo-hz", type=float, default=5.0, help="bandwidth of the servo's PD loops (Hz)")
    p.add_argument("--friction", action="store_true", help="also Coulomb friction in the passive joint")
    args = p.parse_args(argv)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.1f}; python {platform.python_version()}")
    plan = flatarm.plan(load_preset("paper"))
    settings = ControlSettings() if args.decay is None else ControlSettings(decay_rate_per_s=args.decay)
    controller = Controller(plan, settings, limits=LIMITS)
    torque_drive(plan, controller, args.quick)
    if args.servo:
        servo_drive(plan, servo_gains(plan.arm, args.servo_hz), settings, args.quick)
    if args.friction:
        friction(plan, settings)


if __name__ == "__main__":
    main()
