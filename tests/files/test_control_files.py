"""The files of ``flatarm control --out`` are a controller's whole contract (docs/control.rst): the loop re-simulated
from gains.csv, drive.csv, observer.csv and summary.json alone, by an independent integration, gives summary.json's
settle times."""

import json
import math

import numpy as np
import pytest
from scipy import integrate

from flatarm.cli import main
from flatarm.files.control_files import feedforward_derivatives, write_control_files

#: The errors of the must-show's range the re-simulation checks: both ends (the slowest settles) and the nominal arm.
ERRORS = "-0.3:0.3:3"
#: Settle times agree within this (s).  The files carry every number to 17 digits and the controller's arithmetic
#: below is the library's, operation for operation on arrays of the same layout, so its readings and commands are
#: the library's to the last bit while no reading differs; the two integrations of the arm (the library's exact
#: matrix exponential, DOP853 at rtol 1e-11 here, the feed-forward interpolated to 1e-13 N m) differ by about
#: 1e-12 rad, which changes a reading only within 1e-12 rad of a count's edge (about 1e-8 of the readings).  At the
#: last crossing the joints move at 1e-3 rad/s or more: 1e-9 s (measured over the seven errors of -30..+30 %:
#: 1e-11 s).  Any error of the law, the estimator, the delay or the saturation moves a settle time by far more.
#: Bit for bit matters: the controller alone is unstable early in the motion (while the filter's gains are large,
#: up to 1.6 a sample), so a difference of 1e-15 of its estimate at one sample changes the loop (docs/control.rst).
SETTLE_TOLERANCE_S = 1e-9
#: Probes per sample of the re-simulated motion for its settle time, before the last crossing is bisected.
PROBES = 16
#: The quintic Hermite interpolant of drive.csv's rows is the plan's torque to about max |tau^(6)| h^6 / 46080 and
#: the rounding of its degree-11 polynomials (1e-15 N m): below this on the paper arm at 1 kHz.  A cubic one (tau,
#: dtau) is 8e-10 N m off, a linear one 1e-6 N m: at 8e-10 N m the joints' speeds are 1e-8 rad/s off within 14
#: samples, enough to change an encoder reading within a run (measured), after which the loop is another.
HERMITE_TOLERANCE_NM = 1e-13


def _table(path):
    """``(names, rows)`` of a CSV written by flatarm: '#' comments, a header ``name [unit]``, numbers."""
    lines = [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
    names = [cell.split(" [")[0] for cell in lines[0].split(",")]
    return names, np.loadtxt(lines[1:], delimiter=",", ndmin=2)


def _columns(names, rows, prefix):
    """The columns whose names start with ``prefix``, in C order (a matrix product sums in the order its layout
    gives: C order is the one the controller's own arrays have, so the arithmetic is the same to the last bit)."""
    return np.ascontiguousarray(rows[:, [i for i, name in enumerate(names) if name.startswith(prefix)]])


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """``flatarm control --out`` run in-process; its two PNG figures are not drawn here (two thirds of the command's
    time: this module reads the four files, and tests/cli/test_control.py checks the figures are written)."""
    from flatarm import drawing
    from flatarm.drawing import closed_loop

    out = tmp_path_factory.mktemp("control")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(closed_loop, "settle_time_figure", lambda *args, **kwargs: None)
        patch.setattr(closed_loop, "settling_figure", lambda *args, **kwargs: None)
        patch.setattr(drawing, "save_figure", lambda *args, **kwargs: [])
        assert main(["control", "--preset", "paper", "--torque-limit", "0.7,0.3", f"--stiffness-error={ERRORS}",
                     "--no-area", "--json", "--out", str(out / "run")]) == 0
    assert sorted(p.name for p in (out / "run").iterdir()) == ["drive.csv", "gains.csv", "observer.csv", "summary.json"]
    return out / "run"


def _hermite(drive, m, t, tf):
    """The feed-forward (N, m) at times t from drive.csv's rows: the quintic Hermite interpolant of tau, dtau and
    d2tau at the two rows around t; from the first row at or after tf on, that row's value (the plan at rest)."""
    times, h = drive[:, 0], drive[1, 0] - drive[0, 0]
    rest = int(np.searchsorted(times, tf - 1e-9 * h))
    tau, rate, curvature = (drive[:, 1 + i * m:1 + (i + 1) * m] for i in range(3))
    k = np.minimum(np.floor(t / h + 1e-9).astype(int), len(times) - 2)
    s = np.clip((t - times[k]) / h, 0.0, 1.0)[:, None]
    basis = (1 - 10 * s**3 + 15 * s**4 - 6 * s**5, s - 6 * s**3 + 8 * s**4 - 3 * s**5,
             (s**2 - 3 * s**3 + 3 * s**4 - s**5) / 2, 10 * s**3 - 15 * s**4 + 6 * s**5, -4 * s**3 + 7 * s**4 - 3 * s**5,
             (s**3 - 2 * s**4 + s**5) / 2)
    ends = (tau[k], h * rate[k], h**2 * curvature[k], tau[k + 1], h * rate[k + 1], h**2 * curvature[k + 1])
    value = sum(b * e for b, e in zip(basis, ends, strict=True))
    return np.where((t >= times[rest])[:, None], tau[rest], value)


def _segment(drive, m, k, tf):
    """The six end values (6, m) of segment k's quintic Hermite interpolant (constant from the row at tf on)."""
    h, times = drive[1, 0] - drive[0, 0], drive[:, 0]
    rest = int(np.searchsorted(times, tf - 1e-9 * h))
    tau, rate, curvature = (drive[:, 1 + i * m:1 + (i + 1) * m] for i in range(3))
    if k >= rest:
        return np.vstack([tau[rest], np.zeros((2, m)), tau[rest], np.zeros((2, m))])
    return np.vstack([tau[k], h * rate[k], h**2 * curvature[k], tau[k + 1], h * rate[k + 1], h**2 * curvature[k + 1]])


def _resimulate(folder, real_arm):
    """The loop of the files on ``real_arm``, integrated sample by sample; its settle time (s after tf)."""
    summary = json.loads((folder / "summary.json").read_text())
    c = summary["controller"]
    gains, drive, observer = (_table(folder / f"{name}.csv") for name in ("gains", "drive", "observer"))
    drive = drive[1]
    n, m = real_arm.n_links, real_arm.n_motors
    p, S, d, h = n - m, c["estimator_size"], c["delay_samples"], c["period_s"]
    at = lambda rows, k: rows[min(k, len(rows) - 1)]
    K = _columns(*gains, "k_").reshape(-1, m, 2 * n + d * m)
    F, B, L = (_columns(*observer, f"{x}_").reshape(len(observer[1]), S, -1) for x in ("F", "B", "L"))
    P, o = _columns(*observer, "P_").reshape(-1, 2 * n, p), _columns(*observer, "o_")
    ff_low, ff_high = drive[:, 1 + 3 * m:1 + 4 * m], drive[:, 1 + 4 * m:1 + 5 * m]
    q_plan = drive[:, 1 + 5 * m:1 + 5 * m + n]
    step, limit = 2 * np.pi / np.array(c["encoder_counts"]), np.array(c["torque_limit_nm"])
    low, high = np.array(c["spring_bounds"])
    tf, samples = summary["tf_s"], math.ceil((summary["tf_s"] + summary["t_after_s"]) / h - 1e-9)
    M_inv, minus_Kq, Cq = np.linalg.inv(real_arm.mass_matrix), -real_arm.stiffness_matrix, real_arm.damping_matrix
    x, s, flight, pieces = np.r_[q_plan[0], np.zeros(n)], np.zeros(S), np.zeros((d, m)), []
    for k in range(samples):
        y = np.round(x[:n] / step) * step  # the encoders, rounded to the nearest count
        s = s + at(L, k) @ (y - at(q_plan, k) - s[:n])  # the update
        s[3 * n:] = np.clip(s[3 * n:], low, high)
        command = -at(K, k) @ np.r_[s[:2 * n], flight.reshape(-1)]  # the law on (e, inputs in flight)
        j = k + d  # the sample the command will be applied in: saturated against its feed-forward there
        command = np.clip(command, -limit - at(ff_low, j), limit - at(ff_high, j))
        u, flight = (flight[0], np.vstack([flight[1:], command])) if d else (command, flight)
        dk, dc = s[3 * n:3 * n + p], s[3 * n + p:]
        s_next = at(F, k) @ s + at(B, k) @ u  # the prediction, the held drift and the spring errors' own term
        s_next[:2 * n] += at(o, k) - at(P, k) @ (s[n - p:n] * dk + s[2 * n - p:2 * n] * dc)
        s = s_next

        ends = _segment(drive, m, k, tf)

        def rhs(t, state, u=u, ends=ends, t0=k * h):
            z = float((t - t0) / h)  # the quintic Hermite basis of the segment (in Python floats: cheaper)
            basis = np.array([1 - 10 * z**3 + 15 * z**4 - 6 * z**5, z - 6 * z**3 + 8 * z**4 - 3 * z**5,
                              (z**2 - 3 * z**3 + 3 * z**4 - z**5) / 2, 10 * z**3 - 15 * z**4 + 6 * z**5,
                              -4 * z**3 + 7 * z**4 - 3 * z**5, (z**3 - 2 * z**4 + z**5) / 2])
            force = minus_Kq @ state[:n] - Cq @ state[n:]
            force[:m] += np.minimum(np.maximum(basis @ ends + u, -limit), limit)  # clipped at the limit
            return np.concatenate([state[n:], M_inv @ force])

        after = k >= round(tf / h)  # the settle time looks at the samples from tf on: only theirs need a dense output
        sol = integrate.solve_ivp(rhs, (k * h, (k + 1) * h), x, method="DOP853", rtol=1e-11, atol=1e-13,
                                  dense_output=after)  # (the steps, and so x, are the same either way)
        pieces.append(sol.sol if after else None)
        x = sol.y[:, -1]
    return _settle_time(pieces, h, tf, q_plan[-1], summary["settle_tolerance_rad"])


def _settle_time(pieces, h, tf, target, tolerance):
    """The last time after tf any joint is outside the tolerance: probed PROBES times a sample, then bisected."""
    first = round(tf / h)
    grid = np.linspace(0.0, 1.0, PROBES + 1)[:-1]
    worst = lambda k, t: np.max(np.abs(pieces[k](t)[: len(target)] - target[:, None]), axis=0) - tolerance
    last = None
    for k in range(len(pieces) - 1, first - 1, -1):
        outside = np.flatnonzero(worst(k, (k + grid) * h) > 0)
        if outside.size:
            last = (k, outside[-1])
            break
    if last is None:
        return 0.0
    k, i = last
    lo, hi = (k + grid[i]) * h, (k + (grid[i + 1] if i + 1 < PROBES else 1.0)) * h
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if worst(k, np.array([mid]))[0] > 0 else (lo, mid)
    return hi - tf


def test_the_files_alone_reproduce_the_settle_times(written, paper):
    summary = json.loads((written / "summary.json").read_text())
    assert summary["within_torque_limit"] and max(summary["settle_time_s"]) <= 0.3
    for error, settle in zip(summary["stiffness_error"], summary["settle_time_s"], strict=True):
        arm = paper.arm.with_spring((1 + error) * paper.arm.stiffness[0])
        assert _resimulate(written, arm) == pytest.approx(settle, abs=SETTLE_TOLERANCE_S), error


def test_drive_rows_interpolate_to_the_plans_torque(written, paper):
    from flatarm import plan

    planned = plan(paper)
    names, drive = _table(written / "drive.csv")
    assert names == ["t", "tau1", "tau2", "dtau1", "dtau2", "d2tau1", "d2tau2", "tau_low1", "tau_low2", "tau_high1",
                     "tau_high2", "q1", "q2", "q3", "dq1", "dq2", "dq3"]
    t = np.linspace(0.0, planned.tf, 7919)  # between the rows
    quintic = _hermite(drive, 2, t, planned.tf)
    linear = np.column_stack([np.interp(t, drive[:, 0], drive[:, i]) for i in (1, 2)])
    assert np.abs(quintic - planned.torque(t)).max() < HERMITE_TOLERANCE_NM
    assert np.abs(linear - planned.torque(t)).max() > 1e6 * HERMITE_TOLERANCE_NM  # the rates are what make it exact
    np.testing.assert_array_equal(drive[:, 11:14], planned.q(drive[:, 0]))
    np.testing.assert_array_equal(drive[:, 14:], planned.q(drive[:, 0], 1))
    probes = drive[:-1, :1] + 1e-3 * np.linspace(0.0, 1.0, 9)  # the saturation's bounds: the torque over each sample
    over = _hermite(drive, 2, probes.reshape(-1), planned.tf).reshape(len(probes), 9, 2)
    np.testing.assert_allclose(drive[:-1, 7:9], over.min(axis=1), rtol=0, atol=HERMITE_TOLERANCE_NM)
    np.testing.assert_allclose(drive[:-1, 9:11], over.max(axis=1), rtol=0, atol=HERMITE_TOLERANCE_NM)


def test_gains_have_one_row_per_sample_and_their_units(written):
    header = next(line for line in (written / "gains.csv").read_text().splitlines() if not line.startswith("#"))
    cells = header.split(",")
    assert cells[:3] == ["t [s]", "k_1_1 [N m/rad]", "k_1_2 [N m/rad]"] and cells[4] == "k_1_4 [N m s/rad]"
    assert cells[7:10] == ["k_1_7 [1]", "k_1_8 [1]", "k_2_1 [N m/rad]"] and len(cells) == 1 + 2 * 8
    rows = _table(written / "gains.csv")[1]
    np.testing.assert_array_equal(rows[:, 0], np.arange(602) * 1e-3)  # to tf, and the rest after it


def test_feedforward_rates_are_the_plans_from_inside_the_motion(paper):
    from flatarm import plan
    from flatarm.control import Controller

    planned = plan(paper)
    t = np.array([0.0, 0.1234, planned.tf, planned.tf + 1e-3])
    _tau, rate, curvature = feedforward_derivatives(Controller(planned), t)
    for order, value in ((1, rate), (2, curvature)):  # from the right at 0, from the left at tf, 0 at rest after
        np.testing.assert_array_equal(value, np.vstack([planned.torque(t[:3], order), np.zeros((1, 2))]))


#: Central differences of step 1e-5 s check the stencil's rates of gravity's part: their truncation and rounding
#: are about 1e-9 N m/s (first) and 1e-5 N m/s^2 (second, rounding eps |tau| / step^2) on torques of 0.1 N m.
CHECK_STEP_S, RATE_ATOL, CURVATURE_ATOL = 1e-5, 1e-7, 1e-4


def test_feedforward_rates_in_a_vertical_plane_include_gravitys(vertical_paper):
    from flatarm import plan
    from flatarm.control import Controller

    planned = plan(vertical_paper)
    controller = Controller(planned, gravity_m_s2=vertical_paper.gravity_m_s2)
    ff, d = controller.feedforward, CHECK_STEP_S
    t = np.array([0.05, 0.3, 0.55])
    _tau, rate, curvature = feedforward_derivatives(controller, t)
    np.testing.assert_allclose(rate, (ff(t + d) - ff(t - d)) / (2 * d), rtol=0, atol=RATE_ATOL)
    np.testing.assert_allclose(curvature, (ff(t + d) - 2 * ff(t) + ff(t - d)) / d**2, rtol=0, atol=CURVATURE_ATOL)
    assert np.abs(rate - planned.torque(t, 1)).max() > 1e3 * RATE_ATOL  # gravity's part is there, and checked


def test_writing_makes_the_four_files_atomically(tmp_path, paper):
    from flatarm import plan
    from flatarm.control import Controller

    paths = write_control_files(tmp_path / "new", Controller(plan(paper)), {"a": 1})
    assert sorted(p.name for p in paths.values()) == ["drive.csv", "gains.csv", "observer.csv", "summary.json"]
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == sorted(p.name for p in paths.values())
