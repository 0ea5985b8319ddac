"""What leaves flatarm for a real arm: every torque file, replayed on an independent model of the vertical arm.

The replay does not use flatarm's dynamics: the balanced arm's equations are
written here from its links alone.  Under the mass conditions the kinetic
energy is diagonal in the absolute angles, ``J_i = I_Gi + m_i d_i^2 + mc_i c_i^2
+ (mass beyond link i) a_i^2``, and gravity's potential depends on theta_1
only, ``V = g sin(theta_1) (m_1 d_1 - mc_1 c_1 + (mass beyond link 1) a_1)``.
The torques of each file are interpolated linearly between its rows, as a
drive does, and integrated by fixed-step RK4 on the file's own clock (so the
interpolation is exact within each step, as MuJoCo's per-stage control).
"""

from __future__ import annotations

import numpy as np
import pytest

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.cli import main
from flatarm.files.scenario_file import load_scenario

from ..dynamics.test_gravity import _vertical_toml

#: End error allowed of a replayed 10 kHz file (rad): the issue's bound.  Linear interpolation of the torques
#: leaves about h^2 / 8 |tau''| of torque error per step, which integrates to ~1e-8 rad at h = 1e-4 s.
REPLAY_ATOL = 1e-6
#: How long the replay holds the last row after the file ends (s): the arm must stay on target.
HOLD_S = 0.5
#: A simulation's time series records the torques' exact values, not rows for interpolation: linear interpolation
#: of them misses h^3/12 tau'' of impulse per step, 3e-6 rad at tf on this arm at 10 kHz and 7e-6 rad after the hold
#: (it scales as h^2: 7e-7 and 1.8e-6 at 20 kHz).  The drive files correct for it (REPLAY_ATOL).
SAMPLES_REPLAY_ATOL = 1e-5


def _independent_model(links, g: float):
    """Constant joint-space mass matrix (n, n) and the gravity torque on joint 1, from the links alone."""
    beyond = np.cumsum([x.mass + x.counterbalance_mass for x in links][::-1])[::-1]
    beyond = np.r_[beyond[1:], 0.0]
    J = np.array([x.inertia_cog + x.mass * x.cog_distance ** 2 + x.counterbalance_mass * x.counterbalance_distance ** 2
                  + b * x.length ** 2 for x, b in zip(links, beyond)])
    moments = np.array([x.mass * x.cog_distance - x.counterbalance_mass * x.counterbalance_distance + b * x.length
                        for x, b in zip(links, beyond)])
    assert np.abs(moments[1:]).max() < 1e-12  # the mass conditions: links 2.. load no joint
    T = np.tril(np.ones((len(links), len(links))))  # theta = T q
    return T.T @ np.diag(J) @ T, lambda q: g * moments[0] * np.cos(q[0])


def _replay(links, arm, g, q_start, t, tau) -> np.ndarray:
    """Joint angles (n,) after RK4 of the arm driven by torques ``tau`` (N, n_a) at times ``t`` (N,), then held."""
    return _replay_files(links, arm, g, q_start, [(t, tau)])[0]


def _replay_files(links, arm, g, q_start, files) -> list[np.ndarray]:
    """:func:`_replay` of each ``(t, tau)`` of ``files`` (one clock step for all): the files side by side, a row of
    the state each, every one stepped as alone and read at its own end (its last row, then the hold)."""
    M, gravity = _independent_model(links, g)
    M_inv_t, n = np.linalg.inv(M).T, len(links)
    n_a = files[0][1].shape[1]
    stiffness, damping = np.r_[np.zeros(n_a), arm.stiffness], np.r_[np.zeros(n_a), arm.damping]  # K, C: diagonal
    h = float(files[0][0][1] - files[0][0][0])
    steps = []  # per file: the steps to its end (its rows and the hold)
    for t, _tau in files:
        assert np.allclose(np.diff(t), h, rtol=1e-9, atol=1e-12)
        steps.append(len(t) + round(HOLD_S / h) - 1)
    tau = np.stack([np.vstack([tau, np.repeat(tau[-1:], max(steps) + 1 - len(tau), axis=0)])  # held, to the last
                    for _t, tau in files], axis=1)  # (steps + 1, files, n_a)

    def rhs(x, u):
        q, dq = x[:, :n], x[:, n:]
        force = -stiffness * q - damping * dq
        force[:, :n_a] += u
        force[:, 0] -= gravity(q.T)
        return np.concatenate([dq, force @ M_inv_t], axis=1)

    x = np.tile(np.concatenate([q_start, np.zeros(n)]), (len(files), 1))
    ends = [None] * len(files)
    for k in range(max(steps)):
        mid = 0.5 * (tau[k] + tau[k + 1])
        k1 = rhs(x, tau[k])
        k2 = rhs(x + 0.5 * h * k1, mid)
        k3 = rhs(x + 0.5 * h * k2, mid)
        k4 = rhs(x + h * k3, tau[k + 1])
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        for i in np.flatnonzero(np.asarray(steps) == k + 1):
            ends[i] = x[i, :n].copy()
    return ends


def _torque_columns(path):
    """Times (N,) and the ``tau`` columns (N, n_a) of a flatarm CSV (``#`` comments, one header row)."""
    rows = [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
    columns = [c.strip() for c in rows[0].split(",")]
    data = np.array([[float(x) for x in line.split(",")] for line in rows[1:]])
    picks = [i for i, c in enumerate(columns) if c.startswith("tau")]
    assert columns[0] == "t [s]" and picks
    return data[:, 0], data[:, picks]


@pytest.fixture(scope="module")
def vertical(balanced, tmp_path_factory):
    links, _ = balanced
    folder = tmp_path_factory.mktemp("vertical")
    path = _vertical_toml(links, folder, extra="")
    return links, load_scenario(path), path, folder


def test_export_every_torque_file_drives_an_independent_vertical_arm_onto_its_target(vertical):
    links, s, path, folder = vertical
    arm, g = s.arm, s.gravity_m_s2
    files = {}
    assert main(["export-torques", "--config", str(path), "--rate", "10000", "--out", str(folder / "drive.csv")]) == 0
    files["export-torques"] = (folder / "drive.csv", REPLAY_ATOL)
    argv = ["simulate", "--config", str(path), "--samples", "6001", "--no-area", "--out", str(folder / "sim")]
    assert main(argv) == 0
    files["timeseries.csv"] = (folder / "sim" / "timeseries.csv", SAMPLES_REPLAY_ATOL)
    assert main(["min-time", "--config", str(path), "--torque-limit", "2,1", "--out", str(folder / "mt")]) == 0
    files["min-time drive.csv"] = (folder / "mt" / "drive.csv", REPLAY_ATOL)
    series = [_torque_columns(csv) for csv, _atol in files.values()]
    for name, (t, _tau) in zip(files, series):
        assert np.allclose(np.diff(t), 1e-4, rtol=1e-9), name  # the 10 kHz the issue bounds the replay at
    ends = _replay_files(links, arm, g, np.asarray(s.q_start, float), series)  # the three side by side, each alone
    for (name, (_csv, atol)), q in zip(files.items(), ends):
        assert np.abs(q - np.asarray(s.q_end)).max() <= atol, (name, q - np.asarray(s.q_end))


def test_export_time_series_records_the_torques_the_vertical_arm_needs(vertical):
    links, s, path, folder = vertical
    assert main(["simulate", "--config", str(path), "--samples", "601", "--no-area", "--t-after", "0.2",
                 "--out", str(folder / "sim601")]) == 0
    t, tau = _torque_columns(folder / "sim601" / "timeseries.csv")
    M, gravity = _independent_model(links, s.gravity_m_s2)
    plan = flatarm.plan(s)
    q, ddq = plan.q(t), plan.q(t, 2)  # the motion is the plan's: the mass conditions hold
    needed = (ddq @ M.T)[:, :2] + (q @ np.diag(np.r_[0.0, 0.0, s.arm.stiffness]).T)[:, :2]
    needed[:, 0] += [gravity(x) for x in q]
    needed += (plan.q(t, 1) @ np.diag(np.r_[0.0, 0.0, s.arm.damping]).T)[:, :2]
    assert tau == pytest.approx(needed, abs=1e-9)  # 12 digits written; inverse dynamics of the independent model


def test_export_of_horizontal_torques_would_leave_the_vertical_arm_far_off(vertical):
    """The replay can fail: the plan's torques without gravity's end radians off (what export-torques wrote)."""
    links, s, _, _ = vertical
    plan = flatarm.plan(s)
    t = np.arange(0, round(plan.tf * 1e4) + 1) / 1e4
    q = _replay(links, s.arm, s.gravity_m_s2, np.asarray(s.q_start, float), t, plan.torque(t))
    assert np.abs(q - np.asarray(s.q_end)).max() > 1.0


def test_export_torques_holds_the_arm_at_t_0_against_gravity(vertical):
    links, s, path, folder = vertical
    assert main(["export-torques", "--config", str(path), "--rate", "1000", "--out", str(folder / "d1.csv")]) == 0
    _t, tau = _torque_columns(folder / "d1.csv")
    _, gravity = _independent_model(links, s.gravity_m_s2)
    hold = gravity(np.asarray(s.q_start, float))  # the plan starts at rest; the row is for linear interpolation:
    assert tau[0, 0] == pytest.approx(hold, abs=2e-5)  # h^2/12 tau''(0+) = 1e-5 N m off the torque at 1 kHz
    assert tau[0, 0] > 0.3  # the 0.332 N m, where the horizontal file wrote 0


# ---------------------------------------------------------------------------
# issue 20: the outputs draw and write a view the analysis layer made; they compute nothing and mutate nothing

#: The segment of least clearance joins the links and an obstacle at the time of least clearance: its length is
#: that clearance, the same shapely distance, equal to rounding (m).
CLEARANCE_ATOL = 1e-12


def test_design_outputs_write_the_view_and_leave_the_design_untouched(tmp_path):
    import json

    from flatarm.analysis.design import Design
    from flatarm.analysis.evaluate import evaluate
    from flatarm.analysis.frames import design_view
    from flatarm.drawing.outputs import write_design_outputs
    from flatarm.files.scenario_file import load_preset

    cell = load_preset("paper-cell")
    ev = evaluate(cell, equivalent=False)
    ratio = cell.tf / cell.arm.natural_period
    front = [{"ratio_tf_over_period": ratio, "min_clearance_m": ev.collision.min_clearance, "shortest_tf_s": cell.tf}]
    design = Design(cell, {"ratio_tf_over_period": ratio, "feasible": False}, ev, (), cell.tf, front)
    view = design_view(design, ev)
    segment = np.asarray(view.clearance_segment)
    assert np.hypot(*(segment[1] - segment[0])) == pytest.approx(ev.collision.min_clearance, abs=CLEARANCE_ATOL)
    assert [r.tolist() for r in view.default_rings] == [r.tolist() for r in ev.area.region.rings]
    before = dict(design.summary)
    files = write_design_outputs(view, tmp_path)
    assert design.summary == before  # the writer used to add its file names to the design's own summary
    assert json.loads((tmp_path / "design.json").read_text()) == {
        **before, "design_file": str(tmp_path / "design.toml"), "drive_file": str(tmp_path / "drive.csv")}
    assert {p.name for p in files} >= {"design.toml", "drive.csv", "design.png", "front.csv", "front.png"}
    with pytest.raises(FlatarmError, match="written from a DesignView record, not Design: make it with "
                                           r"flatarm.analysis.frames.design_view\(design, default_evaluation\)"):
        write_design_outputs(design, tmp_path)
