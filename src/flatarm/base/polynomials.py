"""Rows of polynomials (ascending coefficients), evaluated, integrated and differentiated together, vectorised.

Plans, closed-form responses and figures of merit keep many polynomials in
the normalised time ``v = 2 t / tf - 1`` as rows of one array; these helpers
work on all rows at once.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np


def pad_rows(rows: Sequence[np.ndarray]) -> np.ndarray:
    """Polynomials of different lengths as rows of one array, padded with zero coefficients; (k, max length)."""
    width = max(len(r) for r in rows)
    out = np.zeros((len(rows), width))
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


#: Below this many points np.vander is faster than :func:`power_rows`' loop over powers (the same values).
_VANDER_POINTS = 32


def power_rows(u: np.ndarray, degree: int) -> np.ndarray:
    """``u ** j`` for ``j = 0..degree`` as rows, shape (degree + 1, N): the transposed Vandermonde matrix.

    Each power is the previous one times ``u``, exactly as np.vander forms them (the same values), one
    contiguous product per power: five times faster than np.vander's accumulation along its short rows.
    """
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.size < _VANDER_POINTS:
        return np.vander(u, degree + 1, increasing=True).T
    out = np.empty((degree + 1, u.size))
    out[0] = 1.0
    if degree:
        out[1] = u
    for j in range(2, degree + 1):
        np.multiply(out[j - 1], u, out=out[j])
    return out


def powers(u: np.ndarray, degree: int) -> np.ndarray:
    """Vandermonde matrix ``u[:, None] ** arange(degree + 1)``, shape (N, degree + 1) (a view of :func:`power_rows`)."""
    return power_rows(u, degree).T


def polyval_rows(coef: np.ndarray, u: np.ndarray, vander: np.ndarray | None = None) -> np.ndarray:
    """Evaluate each row of ``coef`` (k, d) at points ``u`` (N,); returns (N, k).

    One matrix product with the Vandermonde matrix (pass ``vander`` from
    :func:`powers` to share it between polynomials); on [-1, 1] the powers
    are bounded by 1, so this is as accurate as Horner's rule and vectorised.
    """
    d = coef.shape[1]
    V = powers(u, d - 1) if vander is None else vander[:, :d]
    return V @ coef.T


def polyint_rows(coef: np.ndarray, lbnd: float = -1.0) -> np.ndarray:
    """Antiderivative of every row of ``coef`` (k, d) that vanishes at ``lbnd``; returns (k, d + 1)."""
    out = np.zeros((coef.shape[0], coef.shape[1] + 1))
    out[:, 1:] = coef / np.arange(1, coef.shape[1] + 1)
    at = powers_at(float(lbnd), out.shape[1])  # np.vander's row at lbnd, made once (the same values)
    out[:, 0] = -(at @ out.T)[0]
    return out


@functools.lru_cache(maxsize=256)
def powers_at(u: float, width: int) -> np.ndarray:
    """``u ** arange(width)`` as one row (1, width), formed as :func:`powers` forms it (read-only)."""
    row = powers(np.array([u]), width - 1)
    row.flags.writeable = False
    return row


def polyval_rows_at(coef_T: np.ndarray, v: float) -> np.ndarray:
    """:func:`polyval_rows` at the one point ``v``: (1, k), from the coefficients transposed ``coef_T`` (d, k).

    The powers of v formed as :func:`powers` forms them (each the previous one times v), then the same matrix
    product: the same values, without the array handling a one-point call spends most of its time in (an
    integration asks for thousands of single times).
    """
    width = coef_T.shape[0]
    row = [1.0, v]
    for _ in range(width - 2):
        row.append(row[-1] * v)
    return np.array([row[:width]]) @ coef_T


def polyder_rows(coef: np.ndarray, order: int = 1) -> np.ndarray:
    """Derivative (in the polynomial's variable) of every row of ``coef`` (k, d); returns (k, max(d - order, 1))."""
    if order == 0:
        return coef
    d = coef.shape[1]
    if order >= d:
        return np.zeros((coef.shape[0], 1))
    return coef[:, order:] * _derivative_factors(d, order)


@functools.lru_cache(maxsize=256)
def _derivative_factors(d: int, order: int) -> np.ndarray:
    """``j (j - 1) ... (j - order + 1)`` for ``j = order .. d - 1``, made once per size (read-only)."""
    j = np.arange(order, d)
    factor = np.ones(d - order)
    for i in range(order):
        factor *= j - i
    factor.flags.writeable = False
    return factor


def trim_series(coef: np.ndarray) -> np.ndarray:
    """``coef`` (d,) without its trailing exact zeros, at least one coefficient kept (numpy.polynomial's trim)."""
    if coef.size and coef[-1] != 0:  # the usual case, without a search
        return coef
    nonzero = np.flatnonzero(coef)
    return coef[: nonzero[-1] + 1 if nonzero.size else 1]


def add_series(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of two polynomials (d_a,), (d_b,), trimmed as ``numpy.polynomial.polynomial.polyadd`` (same values).

    Direct coefficient arithmetic: numpy.polynomial's argument checks cost more than the sum on rows this short.
    """
    a, b = trim_series(a), trim_series(b)
    if a.size < b.size:
        a, b = b, a
    out = a.astype(np.result_type(a, b), copy=True)
    out[: b.size] += b
    return trim_series(out)


def mul_series(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of two polynomials, trimmed as ``numpy.polynomial.polynomial.polymul`` (same values)."""
    return trim_series(np.convolve(trim_series(a), trim_series(b)))
