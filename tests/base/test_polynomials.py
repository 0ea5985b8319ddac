"""Rows of polynomials: the direct coefficient arithmetic against numpy.polynomial, the powers against np.vander.

Issue 23: numpy.polynomial's argument checks (``as_series``) cost more than the arithmetic on rows of a dozen
coefficients, so planning uses these helpers; they must give numpy.polynomial's values and lengths exactly
(its trimming of trailing zeros decides how many derivatives of z a plan needs).
"""

import numpy as np
import pytest
from numpy.polynomial import polynomial as P
from numpy.polynomial import polyutils

from flatarm.base.polynomials import add_series, mul_series, power_rows, powers, trim_series

#: Series with trailing zeros, exact zeros inside, a zero polynomial and a constant: what trimming must keep.
SERIES = [np.array([1.0]), np.array([0.0]), np.array([0.0, 0.0]), np.array([1.0, 0.0, 0.0]),
          np.array([0.0, 2.5, 0.0, -1e-300]), np.array([3.0, -1.0, 0.5, 0.0]), np.array([-0.0, 0.0, 7.0])]


def _random_series(rng, count=40):
    return [rng.normal(size=rng.integers(1, 14)) * 10.0 ** rng.integers(-8, 8) for _ in range(count)]


def test_trim_is_numpy_polynomials_trim():
    for c in SERIES:
        np.testing.assert_array_equal(trim_series(c), polyutils.trimseq(c))


@pytest.mark.parametrize("seed", [0, 1])
def test_add_and_mul_are_numpy_polynomials_to_the_bit(seed):
    """The same values and the same lengths (trailing zeros trimmed as numpy.polynomial trims them)."""
    rows = SERIES + _random_series(np.random.default_rng(seed))
    for a in rows:
        for b in rows[:12]:
            np.testing.assert_array_equal(add_series(a, b), P.polyadd(a, b))
            np.testing.assert_array_equal(add_series(a, -b), P.polysub(a, b))
            np.testing.assert_array_equal(mul_series(a, b), P.polymul(a, b))


def test_cancelling_top_coefficients_are_trimmed():
    np.testing.assert_array_equal(add_series(np.array([1.0, 2.0, 3.0]), np.array([0.0, 1.0, -3.0])), [1.0, 3.0])


@pytest.mark.parametrize("points", [1, 5, 31, 32, 1000])
@pytest.mark.parametrize("degree", [0, 1, 2, 11, 25])
def test_powers_are_np_vander_to_the_bit(points, degree):
    """Each power is the previous one times u, as np.vander forms them, on both sides of the size threshold."""
    u = np.linspace(-1.0, 1.0, points) * 0.999
    vander = np.vander(u, degree + 1, increasing=True)
    np.testing.assert_array_equal(powers(u, degree), vander)
    np.testing.assert_array_equal(power_rows(u, degree), vander.T)
