"""Closed-form response over the whole valid range: heavy damping, soft and stiff springs, near-critical damping.

The independent reference is the exact flat plan itself: with the exact
damping model the planned joint trajectory *is* the solution of eq. (1)
under the planned torques, so the closed form (which solves the ODE) must
reproduce ``plan.q(t)`` everywhere, to round-off relative to the swing.
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy import integrate, linalg

import flatarm
from flatarm import simulate_ode
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.closed_form import ClosedFormMotion, NumericalError
from flatarm.dynamics.linear_response import polynomial_response

#: Closed form against the exact plan, relative to the passive swing (round-off of a degree-11 polynomial).
RELATIVE_TOL = 1e-9


def _motion_error(plan) -> float:
    motion = ClosedFormMotion(plan)
    t = np.linspace(0.0, plan.tf, 801)
    swing = max(np.abs(plan.q(t)).max(), 1.0)
    return float(np.abs(motion.q(t) - plan.q(t)).max() / swing)


@pytest.mark.parametrize("damping", [0.0, 3e-5, 3e-4, 5.8e-4])
def test_damping_up_to_critical(paper, damping):
    """Issue 9: c3 up to the critical damping (zeta -> 1) is right everywhere."""
    assert _motion_error(flatarm.plan(paper.with_changes(damping=damping))) < RELATIVE_TOL


@pytest.mark.parametrize("damping", [0.3, 1.0])
def test_heavy_damper_beyond_the_cli_range(paper, damping):
    """Issue 9: c3 = 0.3 ended 53.6 rad off, c3 = 1 2e7 rad off (c/k large: a slow mode at lam ~ -k/c)."""
    arm = replace(paper.arm, damping=(damping,))  # past the CLI's zeta < 1, the library still solves it
    plan = flatarm.plan(replace(paper, arm=arm, damping_ratio=None))
    motion = ClosedFormMotion(plan)
    assert np.abs(motion.q_end - plan.q_end).max() < 1e-9
    assert _motion_error(plan) < RELATIVE_TOL


@pytest.mark.parametrize("stiffness", [1e-8, 1e-6, 2.6e-3, 1.0, 1e3])
def test_soft_to_stiff_springs(paper, stiffness):
    """Issue 9: k3 = 1e-8 ended 8 rad off; the closed form now follows the plan to round-off of its swing."""
    assert _motion_error(flatarm.plan(paper.with_changes(stiffness=stiffness))) < RELATIVE_TOL


def test_soft_spring_against_ode(paper):
    plan = flatarm.plan(paper.with_changes(stiffness=1e-6))
    t = np.linspace(0.0, plan.tf, 50)
    ode = simulate_ode(plan, t)
    swing = np.abs(ode.q).max()
    assert np.abs(ClosedFormMotion(plan).q(t) - ode.q).max() < 1e-9 * swing


@pytest.mark.parametrize("eigs", [(-1e-4, -3e3), (-2.0 + 3.0j, -2.0 - 3.0j), (-5.0, -5.0 * (1 + 1e-9)),
                                  (0.0 + 1e-6j, -1e-6j)])
def test_polynomial_response_against_quadrature(eigs):
    """y' = A y + F(v) from rest: the closed form against the convolution integral by adaptive quadrature."""
    lam = np.asarray(eigs, dtype=complex)
    # a real 2x2 companion matrix with these eigenvalues: y = (x, x')
    s, p = -(lam[0] + lam[1]).real, (lam[0] * lam[1]).real
    A = np.array([[0.0, 1.0], [-p, -s]])
    F = np.array([np.zeros(6), [0.3, -1.0, 0.5, 2.0, -0.7, 0.1]])
    resp = polynomial_response(A, F, np.zeros(2))
    for v in (-0.5, 0.3, 1.0):
        ref, _ = integrate.quad_vec(lambda u, v=v: linalg.expm(A * (v - u)) @ np.polynomial.polynomial.polyval(u, F.T),
                                    -1.0, v, epsabs=1e-13, epsrel=1e-12)
        got = np.polynomial.polynomial.polyval(v, resp.Y.T) + resp.free(np.array([v + 1.0]))[0]
        assert np.abs(got - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
        assert resp.error_bound < 1e-8 * max(1.0, np.abs(ref).max())


def test_out_of_range_time_scale_is_refused(paper):
    """Issue 9: --k3 1e-300, 1e200 and --tf 1e300 gave tracebacks; the valid range is named."""
    for change in (dict(stiffness=1e-60), dict(stiffness=1e60), dict(tf=1e300)):
        with pytest.raises(FlatarmError, match=r"natural periods .* flatarm plans motions of 0.001 to 100000 periods"):
            flatarm.plan(paper.with_changes(**change))


def test_stiffness_beyond_float_range_is_refused(paper):
    for k in (1e-300, 1e200):
        with pytest.raises(FlatarmError, match=r"stiffness\[0\] = .* must be in \[1e-100, 1e\+100\] N m/rad"):
            paper.with_changes(stiffness=k)


def test_damping_coefficient_has_the_damping_ratio_range(paper):
    """Issue 9: --c3 needs the range checks of --zeta (an underdamped spring)."""
    with pytest.raises(FlatarmError, match=r"damping = \[0\.3\] N m s/rad must be in \[0, 0\.000583"):
        paper.with_changes(damping=0.3)


def test_numerical_error_is_a_flatarm_error():
    assert issubclass(NumericalError, FlatarmError)


def test_modal_back_substitution_is_the_scalar_one_for_every_mode_at_once():
    from flatarm.dynamics.linear_response import EPS, _back_substitution, _modal_back_substitution

    rng = np.random.default_rng(3)
    lam = np.array([-0.1 + 2.7j, -0.1 - 2.7j, -5.0 + 0j, 0.3 + 40j])
    g = rng.normal(size=(4, 11)) + 1j * rng.normal(size=(4, 11))
    P, bound, start = _modal_back_substitution(lam, g)
    for j, lj in enumerate(lam):
        poly, own = _back_substitution(np.array([[lj]]), g[j:j + 1])
        np.testing.assert_allclose(P[j], poly[0], rtol=1e-14)
        assert start[j] == pytest.approx(np.sum(poly[0] * (-1.0) ** np.arange(11)), rel=1e-14)
        assert bound[j] == pytest.approx(own + EPS * abs(start[j]), rel=1e-12)
        # the particular solution solves P' = lam P + g
        dP = np.append(P[j, 1:] * np.arange(1, 11), 0.0)
        np.testing.assert_allclose(dP, lj * P[j] + g[j], atol=1e-12 * np.abs(g[j]).max())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_free_part_computes_one_exponential_per_conjugate_pair(seed):
    """Issue 23: exp of a pair's second eigenvalue is the conjugate of the first's, to the bit; the free part
    (rows or columns) is then the matrix exponential's, for real and complex modes mixed."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6)) - 1.5 * np.eye(6)  # real: pairs and real eigenvalues
    resp = polynomial_response(A, rng.normal(size=(6, 4)), rng.normal(size=6))
    assert resp.modes is not None
    u = np.linspace(0.0, 2.0, 257)
    computed, twins = resp._conjugate_twins
    assert twins and len(computed) + len(twins) == 6
    np.testing.assert_array_equal(resp._exponentials(u), np.exp(np.outer(resp.eigvals, u)))
    x0 = resp.free(np.zeros(1))[0]
    reference = np.array([linalg.expm(A * ui) @ x0 for ui in u])  # expm(A u) applied to the free part at u = 0
    np.testing.assert_allclose(resp.free(u), reference, rtol=0, atol=1e-12 * np.abs(reference).max())
    np.testing.assert_array_equal(resp.free_rows(u), np.real(resp.modes @ (np.exp(np.outer(resp.eigvals, u))
                                                                          * resp.free0[:, None])))
