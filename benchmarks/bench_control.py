"""Benchmark: the closed loop against the open loop on the paper arm (issue 21's goals), as a table.

Run:  python benchmarks/bench_control.py [--quick] [--servo-kp 2 0.2] [--servo-kd 0.1 0.01] [--friction]

The paper preset (``load_preset("paper")``, tf = 0.6 s), torques within 0.7 and 0.3 N m, the controller at
1 kHz with one sample of delay and 16384-count encoders on all three joints (the defaults of
:class:`flatarm.control.ControlSettings`).  For each stiffness error (-30..+30 %, 7 points) and damping error
(-50..+100 %) of the real arm against the controller's model:

* closed loop: settle time to 1 mrad after tf (every joint, on the continuous motion), peak motor torques,
  tracking error max |q - q_plan| over [0, tf], swept area of the motion over [0, tf + 1 s];
* open loop beside it: the same figures for the plan's torques alone (the closed form), its settle time over
  60 s after tf.

Then the servo drive with the outer loop (PD gains ``--servo-kp``/``--servo-kd``), and Coulomb friction of
2e-4 N m in the passive joint (``--friction``: the settle time, or the offset it leaves).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from flatarm import load_preset
from flatarm.control import ClosedLoopMotion, Controller, ControlSettings, settle_time, tracking_error
from flatarm.dynamics.servo import PDServoMotion
from flatarm.dynamics.simulation import ClosedFormMotion

#: The issue's torque limits (N m), motor 1 and motor 2.
LIMITS = (0.7, 0.3)
#: Stiffness errors (relative) and damping errors (relative) of the real arm.
STIFFNESS_ERRORS = (-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3)
DAMPING_ERRORS = (-0.5, 0.0, 0.5, 1.0)
#: How long the open loop is followed after tf (s): it needs about 26 s at +-30 %.
OPEN_LOOP_SPAN = 60.0
#: Coulomb friction of the passive joint (N m).
FRICTION_NM = 2e-4


def perturbed(arm, stiffness=0.0, damping=0.0):
    """The real arm: stiffness and damping off by the given fractions."""
    return arm.with_spring((1 + stiffness) * arm.stiffness[0], damping=(1 + damping) * arm.damping[0])


def figures(motion, plan, span):
    """Settle time (s), peak torques (N m), tracking error (rad) of a motion."""
    t = np.linspace(0.0, plan.tf + min(span, 1.0), 40001)
    peak = np.abs(motion.motor_torque(t)).max(axis=0)
    return settle_time(motion, 1e-3, t_end=plan.tf + span), peak, tracking_error(motion)


def row(label, closed, open_, plan, seconds):
    st, pk, tr = figures(closed, plan, 1.0)
    ost, opk, otr = figures(open_, plan, OPEN_LOOP_SPAN)
    print(f"{label:>14} | {st:7.3f} | {pk[0]:.3f} {pk[1]:.3f} | {tr:7.4f} | {ost:7.2f} | {opk[0]:.3f} {opk[1]:.3f} | "
          f"{otr:7.4f} | {seconds:5.1f}", flush=True)
    return st


def header(title):
    print(f"\n{title}")
    print(f"{'real arm':>14} | settle  | peak tau N m | track   | open st | open peak    | open tr | run s")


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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="three stiffness and two damping errors only")
    p.add_argument("--decay", type=float, default=None, help="decay_rate_per_s of the controller")
    p.add_argument("--servo", action="store_true", help="also the servo drive with the outer loop")
    p.add_argument("--servo-kp", type=float, nargs=2, default=(2.0, 0.2))
    p.add_argument("--servo-kd", type=float, nargs=2, default=(0.1, 0.01))
    p.add_argument("--friction", action="store_true", help="also Coulomb friction in the passive joint")
    args = p.parse_args(argv)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.1f}; python {platform.python_version()}")
    plan = load_preset("paper").plan()
    settings = ControlSettings() if args.decay is None else ControlSettings(decay_rate_per_s=args.decay)
    controller = Controller(plan, settings, limits=LIMITS)
    torque_drive(plan, controller, args.quick)


if __name__ == "__main__":
    main()
