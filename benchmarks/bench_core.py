"""Benchmark: plan + closed-form simulation of one paper trajectory, against python-control's flatsys.

Run:  python benchmarks/bench_core.py            (needs the 'bench' extra: pip install -e '.[bench]')
      python benchmarks/bench_core.py --against /path/to/other/src   (the first row against another checkout's
      code, interleaved: e.g. `git worktree add /tmp/before <commit>` then --against /tmp/before/src)

Prints the time per trajectory (median of repeats) of
  * flatarm: plan_motion + simulate (closed form), 1000 samples, paper arm (3 links, 2 motors), with the largest
    distance of the simulated joints from the exact plan (the exact model's plan is the solution of eq. 1);
  * the same with a new arm at every call (another stiffness: nothing made once per arm is reused, a study's
    point);
  * flatarm: the same for the single-motor prototype;
  * flatarm: the ODE path (solve_ivp, DOP853, rtol 1e-12) on the prototype, as a reference;
  * flatarm: the ODE motion with exact Coulomb friction (2e-4 N m, the stick-slip integration of issue 19) on the
    prototype over tf + 30 s, 1000 samples, with the last sample's distance from the predicted rest angle;
  * python-control: LinearFlatSystem + point_to_point + input_output_response on the prototype,
    with the final joint error each method leaves.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import flatarm
from flatarm import load_preset, simulate, simulate_ode


def timed(fn, repeat: int) -> float:
    """Median wall time of ``repeat`` calls (after one warm-up call)."""
    fn()
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


#: The first row, timed in a fresh interpreter on whichever flatarm PYTHONPATH gives (this checkout's or --against's).
PAPER_ROW = """
import statistics, time
from flatarm import load_preset, simulate
paper = load_preset("paper")
runs = []
for i in range({repeat} + 1):
    t0 = time.perf_counter()
    simulate(flatarm.plan(paper), samples=1000)
    runs.append(time.perf_counter() - t0)
print(statistics.median(runs[1:]))
"""


def paper_row_against(other_src: str, rounds: int = 7, repeat: int = 200) -> tuple[float, float]:
    """Median time of the first row here and with ``other_src``'s flatarm, alternating fresh interpreters (s)."""
    here = str(Path(flatarm.__file__).resolve().parents[1])
    times = {here: [], other_src: []}
    for _ in range(rounds):
        for src in (other_src, here):
            out = subprocess.run([sys.executable, "-c", PAPER_ROW.format(repeat=repeat)], capture_output=True,
                                 text=True, env={**os.environ, "PYTHONPATH": src}, check=True)
            times[src].append(float(out.stdout))
    return statistics.median(times[here]), statistics.median(times[other_src])


def plan_error(plan, result) -> float:
    """Largest distance of the simulated joint angles from the exact plan's over the samples (rad)."""
    return float(np.abs(result.q - plan.q(result.t)).max())


def friction_prototype(scenario, friction_nm=2e-4, t_after=30.0):
    """The prototype with exact Coulomb friction over tf + t_after: the last sample's distance from its rest angle."""
    from flatarm.dynamics.ode import OdeMotion
    from flatarm.dynamics.settling import rest_offsets

    plan = flatarm.plan(scenario)
    motion = OdeMotion(plan, joint_torques={"coulomb_friction": {"torque_nm": friction_nm}}, t_after=t_after)
    result = simulate(plan, samples=1000, t_after=t_after, motion=motion)
    return abs(result.q[-1, -1] - rest_offsets(motion, friction_nm)[0])


def python_control_prototype(scenario, samples=1000):
    """The prototype as a linear flat system in python-control: x = (q1, q2, dq1, dq2), u = tau1."""
    import control as ct
    import control.flatsys as fs

    arm = scenario.arm
    M, K, C = arm.mass_matrix, arm.stiffness_matrix, arm.damping_matrix
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((2, 1)), Minv[:, :1]])
    # single output: the flat output is the absolute angle of the passive link, q1 + q2
    sys = ct.ss(A, B, np.array([[1.0, 1.0, 0.0, 0.0]]), np.zeros((1, 1)))
    flat = fs.LinearFlatSystem(sys)
    T = np.linspace(0, scenario.tf, samples)
    x0 = np.array([*scenario.q_start, 0, 0])
    xf = np.array([*scenario.q_end, 0, 0])
    traj = fs.point_to_point(flat, T, x0, 0, xf, 0, basis=fs.PolyFamily(12))
    _, u = traj.eval(T)
    resp = ct.input_output_response(sys, T, u, x0, return_x=True)
    return resp.states[:2, -1] - np.asarray(scenario.q_end)


def main(repeat: int = 200, against: str | None = None) -> None:
    paper, proto = load_preset("paper"), load_preset("prototype")
    print(f"flatarm {flatarm.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}, {platform.processor() or 'cpu'}; load average {os.getloadavg()[0]:.2f}")
    rows = []
    t_paper = timed(lambda: simulate(flatarm.plan(paper), samples=1000), repeat)
    plan = flatarm.plan(paper)
    result = simulate(plan, samples=1000)
    rows.append(("flatarm closed form, paper arm (3 links), 1000 samples", t_paper,
                 np.abs(result.final_joint_error).max(), plan_error(plan, result)))
    arms = iter([paper.with_changes(stiffness=k) for k in np.geomspace(1.6e-3, 4.9e-3, repeat + 1)])
    t_cold = timed(lambda: simulate(flatarm.plan(next(arms)), samples=1000), repeat)
    cold = flatarm.plan(paper.with_changes(stiffness=4.9e-3))
    rows.append(("  the same, a new arm at every call (k from 1.6e-3 to 4.9e-3 N m/rad)", t_cold,
                 np.abs(simulate(cold, samples=1000).final_joint_error).max(),
                 plan_error(cold, simulate(cold, samples=1000))))
    t_proto = timed(lambda: simulate(flatarm.plan(proto), samples=1000), repeat)
    plan = flatarm.plan(proto)
    result = simulate(plan, samples=1000)
    rows.append(("flatarm closed form, prototype (2 links), 1000 samples", t_proto,
                 np.abs(result.final_joint_error).max(), plan_error(plan, result)))
    t_ode = timed(lambda: simulate_ode(flatarm.plan(proto), samples=1000), max(3, repeat // 10))
    ode = simulate_ode(plan, samples=1000)
    rows.append(("flatarm ODE path (solve_ivp DOP853, rtol 1e-12), prototype", t_ode,
                 np.abs(ode.final_joint_error).max(), plan_error(plan, ode)))
    t_friction = timed(lambda: friction_prototype(proto), max(3, repeat // 10))
    rows.append(("flatarm exact Coulomb friction 2e-4 N m (stick-slip), prototype, tf + 30 s", t_friction,
                 friction_prototype(proto), None))
    try:
        err = python_control_prototype(proto)
        t_ct = timed(lambda: python_control_prototype(proto), 3)
        rows.append(("python-control flatsys (point_to_point + input_output_response), prototype", t_ct,
                     np.abs(err).max(), None))
    except ImportError:
        t_ct = None
        print("python-control not installed: pip install -e '.[bench]'")
    print(f"{'case':<80} {'time/trajectory':>16} {'final |error| (rad)':>20} {'max |q - plan q| (rad)':>23}")
    for name, t, e, off in rows:
        print(f"{name:<80} {t * 1e3:>13.3f} ms {e:>20.2e} {'-' if off is None else f'{off:.2e}':>23}")
    if t_ct is not None:
        print(f"ratio python-control / flatarm closed form (prototype): {t_ct / t_proto:.0f}x")
    print(f"ratio ODE path / closed form (prototype): {t_ode / t_proto:.0f}x")
    if against:
        here, other = paper_row_against(against, repeat=repeat)
        print(f"paper arm row, interleaved fresh interpreters: this checkout {here * 1e3:.3f} ms, {against} "
              f"{other * 1e3:.3f} ms: {other / here:.2f}x (load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="SRC", help="another checkout's src directory, timed interleaved")
    parser.add_argument("--repeat", type=int, default=200, help="calls per timing (median)")
    args = parser.parse_args()
    main(args.repeat, args.against)
