"""Benchmark: flatarm's closed form against MuJoCo at equal accuracy, and what naive MuJoCo settings cost.

Run:  python benchmarks/bench_mujoco.py            (needs the 'mujoco' extra: pip install -e '.[mujoco]')

Prints, for the paper arm over [0, tf + 3 natural periods] (the replay's default span):
  * flatarm: plan + closed form (``ClosedFormMotion``) evaluated at the N times MuJoCo reports (median of repeats);
  * MuJoCo: the exported MJCF, RK4, the torques at every stage through the control callback (a table of the
    half steps, looked up), at the largest timestep (tf / integer) whose largest joint difference from the
    closed form over every step is <= 1e-9 rad (found by bisection), the stepping timed (median of repeats;
    compilation and the torque table not counted);
  * flatarm's closed form alone, given the plan (as MuJoCo is given the plan's torques);
  * the ratios (simulation against simulation, and with flatarm's planning counted) and both errors;
and the cautionary numbers of naive exports:
  * MuJoCo's default integrator (Euler, implicit damping) at its default 2 ms: the residual swing of the passive
    joint after tf (flatarm's exact plan leaves none);
  * RK4 at 1 ms with the torque set once per step (held over the step, as ``data.ctrl`` is without a callback):
    the largest joint difference over [0, tf];
  * Coulomb friction 2e-4 N m on the prototype and the paper arm, MuJoCo's default soft ``frictionloss`` against
    flatarm's settings (two-step time constant, impedance 0.9999, noslip): where the passive joint rests, as a
    share of the dead band tau_c / k, off flatarm's exact stick-slip rest angle, and its speed at the end (creep).
"""

from __future__ import annotations

import platform
import re
import statistics
import sys
import time
from dataclasses import replace

import mujoco
import numpy as np

import flatarm
from flatarm import load_preset
from flatarm.analysis.mujoco_replay import replay
from flatarm.dynamics.simulation import ClosedFormMotion
from flatarm.files.mjcf import mjcf_text

#: The accuracy both must reach (rad): the issue's replay goal.
ACCURACY_RAD = 1e-9
#: Turns of the timings (median).
REPEATS = 9


def timed(fn, repeat: int = REPEATS) -> float:
    """Median wall time of ``repeat`` calls after one warm-up call (s)."""
    fn()
    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - start)
    return statistics.median(runs)


def replay_error(scenario, steps_in_tf: int, t_after: float):
    """The replay at ``h = tf / steps_in_tf``, compared at every step: (largest difference, result)."""
    h = scenario.tf / steps_in_tf
    total = steps_in_tf + int(np.ceil(t_after / h - 1e-9))
    result = replay(scenario, t_after=t_after, timestep=h, samples=total + 1)
    return result.max_joint_difference_rad, result


def coarsest_accurate(scenario, t_after: float) -> tuple[int, float, object]:
    """The fewest steps in tf (the largest timestep) whose replay is within ACCURACY_RAD: doubling, then bisection."""
    low, high = 50, 100
    while replay_error(scenario, high, t_after)[0] > ACCURACY_RAD:
        low, high = high, 2 * high
    while high - low > 1:
        mid = (low + high) // 2
        if replay_error(scenario, mid, t_after)[0] > ACCURACY_RAD:
            low = mid
        else:
            high = mid
    error, result = replay_error(scenario, high, t_after)
    return high, error, result


def flatarm_at(scenario, t: np.ndarray) -> np.ndarray:
    """flatarm's plan and closed form at times ``t``: what the timing covers."""
    return ClosedFormMotion(flatarm.plan(scenario)).q(t)


def equal_accuracy(scenario) -> dict:
    """flatarm against MuJoCo at the largest timestep that reaches ACCURACY_RAD, on one scenario.

    The two are timed in turn, REPEATS times (flatarm's time the median of 20 calls each turn), so that a load on
    the machine weighs on both alike; the medians of wall time and of process (CPU) time are reported.
    """
    t_after = min(3.0 * scenario.arm.natural_period, 4.0 * scenario.tf)
    steps_in_tf, error, result = coarsest_accurate(scenario, t_after)
    h = scenario.tf / steps_in_tf
    wall = {"mujoco": [], "flatarm": [], "simulation": []}
    cpu = {"mujoco": [], "flatarm": [], "simulation": []}
    plan = flatarm.plan(scenario)  # what both engines are given: MuJoCo its torques, flatarm the plan itself
    flatarm_at(scenario, result.t)
    for _ in range(REPEATS):
        start, start_cpu = time.perf_counter(), time.process_time()
        again = replay(scenario, t_after=t_after, timestep=h, samples=result.t.size)
        # the replay's own stepping time, and its share of the CPU time of the whole call
        wall["mujoco"].append(again.mujoco_wall_s)
        whole, whole_cpu = time.perf_counter() - start, time.process_time() - start_cpu
        cpu["mujoco"].append(whole_cpu * again.mujoco_wall_s / whole)
        start, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(20):
            flatarm_at(scenario, result.t)
        wall["flatarm"].append((time.perf_counter() - start) / 20)
        cpu["flatarm"].append((time.process_time() - start_cpu) / 20)
        start, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(20):
            ClosedFormMotion(plan).q(result.t)
        wall["simulation"].append((time.perf_counter() - start) / 20)
        cpu["simulation"].append((time.process_time() - start_cpu) / 20)
    med = {key: statistics.median(values) for key, values in wall.items()}
    med_cpu = {key: statistics.median(values) for key, values in cpu.items()}
    return dict(t_end=float(result.t[-1]), h=h, steps=result.steps, samples=result.t.size, mujoco_error=error,
                flatarm_error=float(ClosedFormMotion(flatarm.plan(scenario)).error_bound), mujoco_s=med["mujoco"],
                flatarm_s=med["flatarm"], ratio=med["mujoco"] / med["flatarm"],
                cpu_ratio=med_cpu["mujoco"] / med_cpu["flatarm"], simulation_s=med["simulation"],
                simulation_ratio=med["mujoco"] / med["simulation"],
                simulation_cpu_ratio=med_cpu["mujoco"] / med_cpu["simulation"])


def step_loop(model, plan, steps: int, torque_at):
    """Step ``model`` from rest at the plan's start: ``torque_at(d) -> ctrl`` at every callback (or None: held)."""
    data = mujoco.MjData(model)
    data.qpos[:] = plan.q_start
    q = np.empty((steps, model.nq))
    held = torque_at is None
    if not held:
        mujoco.set_mjcb_control(lambda m, d: d.ctrl.__setitem__(slice(None), torque_at(d)))
    try:
        for k in range(steps):
            if held:
                data.ctrl[:] = plan.torque(np.array([data.time]))[0]
            mujoco.mj_step(model, data)
            q[k] = data.qpos
    finally:
        mujoco.set_mjcb_control(None)
    return q, data


def default_euler(scenario, t_after: float) -> dict:
    """MuJoCo's default integrator and timestep: the passive joint's residual swing after tf."""
    plan = flatarm.plan(scenario)
    text = mjcf_text(scenario.arm).replace('integrator="RK4" timestep=', 'integrator="Euler" timestep=')
    text = re.sub(r'timestep="[^"]*"', 'timestep="0.002"', text)
    model = mujoco.MjModel.from_xml_string(text)
    steps = round((plan.tf + t_after) / 0.002)
    q, _ = step_loop(model, plan, steps, lambda d: plan.torque(np.array([d.time]))[0])
    t = np.arange(1, steps + 1) * 0.002
    after = t > plan.tf
    exact = ClosedFormMotion(plan).q(t)
    return dict(swing=float(np.abs(q[after, -1]).max()), exact_swing=float(np.abs(exact[after, -1]).max()),
                max_difference=float(np.abs(q - exact).max()))


def held_torques(scenario, h: float = 1e-3) -> dict:
    """RK4 at ``h`` with the torque set once per step: the largest joint difference over [0, tf]."""
    plan = flatarm.plan(scenario)
    model = mujoco.MjModel.from_xml_string(mjcf_text(scenario.arm, timestep=h))
    steps = round(plan.tf / h)
    q, _ = step_loop(model, plan, steps, None)
    exact = ClosedFormMotion(plan).q(np.arange(1, steps + 1) * h)
    return dict(max_difference=float(np.abs(q - exact).max()))


def friction_rest(scenario, friction_nm: float, t_after: float, soft: bool) -> dict:
    """Coulomb friction: MuJoCo's rest angle off flatarm's exact one, as a share of the dead band, and its creep."""
    scenario = replace(scenario, joint_torques=(("coulomb_friction", (("torque_nm", friction_nm),)),))
    if not soft:
        s = replay(scenario, t_after=t_after, samples=2).summary()
        return dict(share=s["rest_difference_share_of_dead_band"][0], speed=s["final_passive_dq_mujoco_rad_s"][0],
                    h=s["mujoco_timestep_s"])
    from flatarm.dynamics.models import make_motion
    from flatarm.dynamics.settling import rest_offsets
    from flatarm.files.mjcf import default_timestep

    plan = flatarm.plan(scenario)
    h = plan.tf / np.ceil(plan.tf / default_timestep(scenario.arm, plan))
    text = mjcf_text(scenario.arm, timestep=h, joint_torques=scenario.joint_torques)
    text = re.sub(r"  <default>.*</default>\n", "", text).replace(' noslip_iterations="10"', "")
    model = mujoco.MjModel.from_xml_string(text)
    steps = round((plan.tf + t_after) / h)
    table = plan.torque(np.arange(2 * steps + 2) * (0.5 * h))
    q, data = step_loop(model, plan, steps, lambda d: table[int(d.time * 2.0 / h + 0.5)])
    rest = rest_offsets(make_motion(plan, "ode", joint_torques=scenario.torque_spec, t_after=t_after), friction_nm)
    band = friction_nm / scenario.arm.stiffness[-1]
    return dict(share=float(abs(q[-1, -1] - rest[0]) / band), speed=float(data.qvel[-1]), h=h)


def main() -> int:
    paper, prototype = load_preset("paper"), load_preset("prototype")
    print(f"python {platform.python_version()}, numpy {np.__version__}, mujoco {mujoco.__version__}, "
          f"{platform.machine()}")
    r = equal_accuracy(paper)
    print(f"\npaper arm over 0-{r['t_end']:.4g} s, accuracy {ACCURACY_RAD:g} rad:")
    print(f"  MuJoCo RK4, torques at every stage: h = {r['h']:.4g} s ({r['steps']} steps), "
          f"max joint difference {r['mujoco_error']:.3g} rad, {r['mujoco_s'] * 1e3:.1f} ms")
    print(f"  flatarm plan + closed form at the same {r['samples']} times: {r['flatarm_s'] * 1e3:.2f} ms "
          f"(rounding bound {r['flatarm_error']:.2g} rad)")
    print(f"  flatarm closed form given the plan (as MuJoCo is given its torques): {r['simulation_s'] * 1e3:.2f} ms")
    print(f"  simulation against simulation: flatarm is {r['simulation_ratio']:.1f}x faster in wall time, "
          f"{r['simulation_cpu_ratio']:.1f}x in CPU time (goal >= 30x)")
    print(f"  with flatarm's planning counted too (MuJoCo's model compilation not): {r['ratio']:.1f}x in wall time, "
          f"{r['cpu_ratio']:.1f}x in CPU time")
    t_after = min(3.0 * paper.arm.natural_period, 4.0 * paper.tf)
    e = default_euler(paper, t_after)
    print(f"\nMuJoCo's default Euler at 2 ms: residual swing of q3 after tf {e['swing']:.3g} rad (flatarm "
          f"{e['exact_swing']:.2g}), max joint difference {e['max_difference']:.3g} rad")
    print(f"torques held over each 1 ms RK4 step: max joint difference over [0, tf] "
          f"{held_torques(paper)['max_difference']:.3g} rad")
    for name, scenario in (("prototype", prototype), ("paper", paper)):
        for soft in (True, False):
            f = friction_rest(scenario, 2e-4, 10.0, soft)
            label = "MuJoCo's default soft frictionloss" if soft else "flatarm's MJCF (hard, noslip)"
            print(f"Coulomb friction 2e-4 N m, {name}, {label}, RK4 at {f['h']:.3g} s: rest angle off by "
                  f"{100 * f['share']:.3g} % of the dead band, passive speed at tf + 10 s {f['speed']:.2g} rad/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
