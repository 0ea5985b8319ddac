"""The C99 header compiles with the system compiler, warnings as errors, and evaluates the plan as Python does."""

import shutil
import subprocess

import numpy as np
import pytest

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.gravity import drive_torque, gravity_torque
from flatarm.files.c_header import c_source, gravity_moments, write_c
from flatarm.files.trajectory import Provenance

from .plan_scenarios import SCENARIOS, scenario_named

CC = shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler 'cc' on PATH: the C export is compiled where one "
                                                 "exists (the CI has one)")
#: What the compiler must accept: C99, every warning an error.
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]
#: C against Python, relative.
RTOL = 1e-12
#: Absolute floor of a value near zero, per polynomial: two evaluations on [-1, 1] (Horner's in C, a Vandermonde
#: product in numpy) each round within ``gamma_2d * sum |c_k|`` (d the degree, gamma_k = k eps / (1 - k eps)),
#: so they agree within twice that; a velocity crossing zero has no relative accuracy to compare.
FLOOR_FACTOR = 4.0

PROVENANCE = Provenance("a scenario */ with a comment end", "an arm", "9.9.9")

DRIVER = r"""
#include <stdio.h>
#include "plan.h"
#include "plan.h" /* twice: the include guard */

int main(void)
{
    static const double times[] = {TIMES};
    double q[FLATARM_N_JOINTS], dq[FLATARM_N_JOINTS], ddq[FLATARM_N_JOINTS], tau[FLATARM_N_MOTORS];
    int k, i;
    printf("%d %d %a %a\n", FLATARM_N_JOINTS, FLATARM_N_MOTORS, FLATARM_TF, FLATARM_GRAVITY);
    for (k = 0; k < (int)(sizeof times / sizeof times[0]); ++k) {
        flatarm_plan_eval(times[k], q, dq, ddq, tau);
        for (i = 0; i < FLATARM_N_JOINTS; ++i) printf("%a %a %a ", q[i], dq[i], ddq[i]);
        for (i = 0; i < FLATARM_N_MOTORS; ++i) printf("%a ", tau[i]);
        printf("\n");
    }
    return 0;
}
"""
#: A second translation unit including the header: header-only means no symbol is defined twice at link time.
OTHER_UNIT = '#include "plan.h"\nvoid other(double t, double *q, double *dq, double *ddq, double *tau)\n' \
             "{\n    flatarm_plan_eval(t, q, dq, ddq, tau);\n}\n"


def _times(tf: float) -> np.ndarray:
    """Before, at and after the motion, and inside it at random and at the ends' neighbours."""
    inside = np.random.default_rng(7).uniform(0.0, tf, 60)
    return np.concatenate([[-1.0, -1e-9, 0.0, 1e-12, np.nextafter(tf, 0.0), tf, np.nextafter(tf, 1.0), tf + 1e-9,
                            5 * tf], inside])


def _literal(t: float) -> str:
    return "(0.0 / 0.0)" if np.isnan(t) else float(t).hex()


def _run(tmp_path, source: str, times: np.ndarray, gravity: bool):
    (tmp_path / "plan.h").write_text(source)
    (tmp_path / "driver.c").write_text(DRIVER.replace("TIMES", ", ".join(_literal(t) for t in times)))
    (tmp_path / "other.c").write_text(OTHER_UNIT)
    cmd = [CC, *CFLAGS, "driver.c", "other.c", "-o", "driver"] + (["-lm"] if gravity else [])
    build = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120, check=False)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(tmp_path / "driver")], capture_output=True, text=True, timeout=60, check=True)
    head, *rows = run.stdout.splitlines()
    return head.split(), np.array([[float.fromhex(x) for x in row.split()] for row in rows])


def _floor(coef: np.ndarray) -> np.ndarray:
    """The rounding floor of each row of polynomial coefficients (k, d): see :data:`FLOOR_FACTOR`."""
    eps = np.finfo(float).eps
    return FLOOR_FACTOR * 2 * coef.shape[1] * eps * np.abs(coef).sum(axis=1)


@needs_cc
@pytest.mark.parametrize("name", SCENARIOS)
def test_the_header_compiles_and_evaluates_as_python(name, request, tmp_path):
    scenario = scenario_named(name, request)
    plan = flatarm.plan(scenario)
    g = scenario.gravity_m_s2
    source = c_source(plan, provenance=PROVENANCE, gravity_m_s2=g, links=scenario.arm.links)
    t = _times(plan.tf)
    head, out = _run(tmp_path, source, t, bool(g))
    n, n_a = plan.arm.n_links, plan.arm.n_motors
    assert [int(head[0]), int(head[1])] == [n, n_a]
    assert float.fromhex(head[2]) == plan.tf and float.fromhex(head[3]) == g  # exact constants
    got = out[:, : 3 * n].reshape(len(t), n, 3)
    for order in range(3):
        want = plan.q(t, order)
        floor = _floor(plan.q_poly(order))
        assert np.all(np.abs(got[:, :, order] - want) <= RTOL * np.abs(want) + floor), order
    # the torques the drive needs: Python's drive torque (gravity included); before t = 0 the start pose's
    # holding torque (flatarm.dynamics.gravity.compensated_torque holds the *end* pose there, which is wrong)
    tau = drive_torque(plan, g=g, links=scenario.arm.links)(t)
    tau[t < 0] = gravity_torque(scenario.arm.links, plan.q_start[None, :], g)[0, :n_a] if g else 0.0
    floor = _floor(plan.torque_poly())
    if g:
        floor = floor + FLOOR_FACTOR * 2 * n * np.finfo(float).eps * np.abs(gravity_moments(plan, g)).sum()
    assert np.all(np.abs(out[:, 3 * n:] - tau) <= RTOL * np.abs(tau) + floor)
    before, after = t < 0, t > plan.tf  # exactly the rest state outside
    assert np.all(got[before, :, 0] == plan.q_start) and np.all(got[after, :, 0] == plan.q_end)
    assert np.all(got[before | after, :, 1:] == 0.0)
    if not g:
        assert np.all(out[before | after, 3 * n:] == 0.0)


@needs_cc
def test_a_nan_time_gives_nan(paper, tmp_path):
    _, out = _run(tmp_path, c_source(flatarm.plan(paper), provenance=PROVENANCE), np.array([np.nan]), False)
    assert np.all(np.isnan(out))


def test_gravity_moments_give_gravitys_joint_torques(vertical_paper):
    """``sum_{j >= i} moment_j cos(theta_j)`` is flatarm.dynamics.gravity's torque at any configuration."""
    plan = flatarm.plan(vertical_paper)
    moments = gravity_moments(plan, vertical_paper.gravity_m_s2)
    q = np.random.default_rng(3).uniform(-3, 3, (20, plan.arm.n_links))
    link = moments * np.cos(np.cumsum(q, axis=1))
    mine = np.cumsum(link[:, ::-1], axis=1)[:, ::-1]
    want = gravity_torque(vertical_paper.arm.links, q, vertical_paper.gravity_m_s2)
    np.testing.assert_allclose(mine, want, rtol=0, atol=1e-15 * np.abs(want).max())


def test_the_header_names_its_provenance_and_escapes_comment_ends(paper, tmp_path):
    text = write_c(tmp_path / "plan.h", flatarm.plan(paper), provenance=PROVENANCE).read_text()
    first = text.splitlines()[0]
    assert first.startswith("/* flatarm 9.9.9; scenario a scenario * / with a comment end; model an arm;")
    assert text.count("*/") == text.count("/*")  # the scenario's '*/' cannot close the comment early
    assert "#include <math.h>" not in text  # a horizontal plane needs no libm


def test_the_paper_damping_model_is_refused(paper, tmp_path):
    with pytest.raises(FlatarmError, match="damping_model = 'paper'"):
        write_c(tmp_path / "plan.h", flatarm.plan(paper.with_changes(damping_model="paper")), provenance=PROVENANCE)
    assert not (tmp_path / "plan.h").exists()


def test_a_vertical_plane_needs_the_links_masses(paper, vertical_paper):
    with pytest.raises(FlatarmError, match="needs the masses of the arm's 3 links"):
        c_source(flatarm.plan(paper), provenance=PROVENANCE, gravity_m_s2=9.81)
