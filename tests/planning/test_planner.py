"""The operators ``Theta_l(s)`` of the elastic sub-chain: direct arithmetic against numpy.polynomial, made once per arm.

The reference is the straightforward construction (numpy.polynomial throughout, as planning made the
operators before issue 23): the same recursion, so the operators must agree to the bit.
"""

from dataclasses import replace

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from flatarm import Arm
from flatarm.planning.planner import apply_operator, exact_operators, operators_of, paper_operators


def reference_operators(arm, damping_model="exact"):
    """``Theta_l(s)`` of links n-m..n with numpy.polynomial: the recursion of the exact model, or eq. (14)-(17)."""
    J, n, m = arm.link_inertias, arm.n_links, arm.n_passive
    k, c = np.asarray(arm.stiffness), np.asarray(arm.damping)
    if damping_model == "paper":
        return [P.polysub([1.0], -(J[-1] / k[0]) * np.array([0.0, 0.0, 1.0, -c[0] / k[0]])), np.array([1.0])]
    theta = np.array([1.0])
    for kj, cj in zip(k, c):
        theta = P.polymul(theta, [1.0, cj / kj])
    thetas = [theta]
    torque = J[n - 1] * P.polymulx(P.polymulx(theta))
    for j in range(n - 1, n - m - 1, -1):
        kj, cj = k[j - (n - m)], c[j - (n - m)]
        q_j = -_reference_divide(torque, kj, cj)
        thetas.insert(0, P.polysub(thetas[0], q_j))
        torque = P.polyadd(torque, J[j - 1] * P.polymulx(P.polymulx(thetas[0])))
    return thetas


def _reference_divide(num, k, c):
    """``num(s) / (k + c s)``, lowest power first (numpy.polynomial's polydiv divides by c, from the top)."""
    if c == 0:
        return num / k
    q, prev = np.zeros(len(num) - 1), 0.0
    for i in range(len(q)):
        prev = q[i] = (num[i] - c * prev) / k
    return q


def reference_apply(operator, z, half):
    """``operator(s) z`` in v (``s = d/dv / half``) with numpy.polynomial."""
    out, deriv = np.zeros(1), z
    for r, a in enumerate(operator):
        if r:
            deriv = P.polyder(deriv) / half
        out = P.polyadd(out, a * deriv)
    return out


ARMS = {
    "paper-like": Arm.from_inertias([1.2e-2, 1.4e-3, 2.6e-4], 2.6e-3, damping_ratio=0.03, lengths=[0.2, 0.15, 0.12]),
    "undamped": Arm.from_inertias([1.2e-2, 1.4e-3, 2.6e-4], 2.6e-3, lengths=[0.2, 0.15, 0.12]),
    "two passive": Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], damping_ratio=0.05, lengths=[0.1] * 4),
    "two passive, undamped": Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], lengths=[0.1] * 4),
}


@pytest.mark.parametrize("name", ARMS)
def test_exact_operators_are_the_numpy_polynomial_ones(name):
    """The same coefficients and lengths: an undamped arm's operators are shorter (fewer derivatives of z)."""
    ours, reference = exact_operators(ARMS[name]), reference_operators(ARMS[name])
    assert len(ours) == len(reference)
    for a, b in zip(ours, reference):
        np.testing.assert_array_equal(a, b)


def test_paper_operators_are_eq14_17():
    arm = ARMS["paper-like"]
    for a, b in zip(paper_operators(arm), reference_operators(arm, "paper")):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", ARMS)
def test_applied_operator_is_the_numpy_polynomial_one(name):
    z = np.random.default_rng(2).normal(size=12)
    for op in exact_operators(ARMS[name]):
        np.testing.assert_array_equal(apply_operator(op, z, 0.3), reference_apply(op, z, 0.3))
    np.testing.assert_array_equal(apply_operator(np.array([1.0, 0.5]), np.zeros(6), 0.3), [0.0])  # trimmed


def test_operators_are_made_once_per_arm_and_read_only():
    """Issue 23: every plan of an arm rebuilt its operators; now an equal arm's are reused, and cannot be changed."""
    arm = ARMS["two passive"]
    first, again = operators_of(arm, "exact"), operators_of(replace(arm, name="the same numbers"), "exact")
    assert all(a is b for a, b in zip(first, again))
    assert not first[0].flags.writeable
    other = operators_of(arm.with_spring(damping_ratio=0.02), "exact")
    assert not np.array_equal(other[0], first[0])
