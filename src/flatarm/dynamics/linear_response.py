"""Exact response of a linear constant-coefficient system to polynomial forcing, with a rounding bound.

The passive joints obey a first-order system ``y' = A y + F(v)`` in the
normalised time ``v`` on [-1, 1], with ``F`` a polynomial and ``y(-1) = y0``.
Its solution is a polynomial plus exponentials.  How to compute it
accurately depends on each mode's eigenvalue ``lam`` (in units of ``1/v``):

* ``|lam|`` large: the polynomial particular solution
  ``P = -sum_j g^(j) / lam^(j+1)`` (back-substitution) converges fast and
  ``y = P(v) + (c - P(-1)) exp(lam (v + 1))``;
* ``|lam|`` small (a soft spring, or the slow mode of a heavy damper, where
  ``c/k`` is large): that series has terms ``~ 1/lam^j`` which cancel
  catastrophically (the old cause of 50 rad errors at ``c3 = 0.3``).  The
  convolution ``y = int_{-1}^v exp(lam (v - s)) g(s) ds`` is expanded in
  ``lam`` instead, ``y = sum_n lam^n J^(n+1) g`` with ``J`` the integral from
  -1: an entire series whose terms shrink like ``(2 |lam|)^n / n!``.

Both are computed where they can work, each with a bound on its rounding
error (``eps`` times the l1 norm of what is summed, the powers of ``v``
being at most 1 on [-1, 1]); the smaller wins.  Near-defective systems
(critical damping, where the eigenvectors are ill-conditioned) are solved
in full space with the same two methods and the matrix exponential.  The
final bound is returned so that callers refuse a result that is off.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy import linalg

EPS = np.finfo(float).eps
#: Condition number of the eigenvector matrix above which the system is
#: treated as defective (the modal transform would lose more than ~1e-10).
MODAL_CONDITION_LIMIT = 1e6
#: Beyond this |lam| the Taylor series cannot win (its terms reach e^{2|lam|}).
TAYLOR_LAMBDA_MAX = 12.0
#: A rounding bound below this fraction of the response's scale is taken without trying the other method.
GOOD_ENOUGH = 1e-12
#: Most terms of the Taylor series.
TAYLOR_TERMS_MAX = 200


def _integral(coef: np.ndarray) -> np.ndarray:
    """Antiderivative vanishing at v = -1 of rows ``coef`` (k, d) (real or complex); (k, d + 1)."""
    out = np.zeros(coef.shape[:-1] + (coef.shape[-1] + 1,), dtype=coef.dtype)
    out[..., 1:] = coef / np.arange(1, coef.shape[-1] + 1)
    signs = (-1.0) ** np.arange(out.shape[-1])
    out[..., 0] = -np.sum(out[..., 1:] * signs[1:], axis=-1)
    return out


def _l1(coef: np.ndarray) -> np.ndarray:
    return np.sum(np.abs(coef), axis=-1)


def _taylor(A: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, float]:
    """``sum_n A^n J^(n+1) g`` for a square ``A`` (k, k) and rows ``g`` (k, d); and its rounding bound."""
    term = _integral(g)
    total = term.copy()
    spread = float(np.max(_l1(term)))
    radius = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
    for n in range(1, TAYLOR_TERMS_MAX):
        term = _integral(A @ term)
        size = float(np.max(_l1(term)))
        width = max(total.shape[-1], term.shape[-1])
        total = np.pad(total, [(0, 0)] * (total.ndim - 1) + [(0, width - total.shape[-1])])
        total = total + term
        spread += size
        if n > 2 * radius + 2 and size <= EPS * float(np.max(_l1(total))) * 1e-3:
            return total, EPS * spread * width
    return total, np.inf


def _back_substitution(A: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, float]:
    """Polynomial P (k, d) with ``P' = A P + g``, by back-substitution; and its rounding bound."""
    d = g.shape[-1]
    P = np.zeros_like(g)
    nxt = np.zeros(g.shape[0], dtype=g.dtype)
    A_inv = np.linalg.inv(A)
    gain = float(np.linalg.norm(A_inv, np.inf))
    err, total = 0.0, 0.0  # rounding of each coefficient, carried down the recursion (amplified by (k+1)/lam)
    for k in range(d - 1, -1, -1):  # (k + 1) P_{k+1} = A P_k + g_k
        rhs = (k + 1) * nxt - g[:, k]
        P[:, k] = A_inv @ rhs
        err = gain * ((k + 1) * err + 2 * EPS * float(np.max(np.abs(rhs)))) + EPS * float(np.max(np.abs(P[:, k])))
        total += err
        nxt = P[:, k]
    return P, total + EPS * d * float(np.max(_l1(P)))


def _modal_back_substitution(lam: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_back_substitution` of every scalar mode at once: ``P_j' = lam_j P_j + g_j``.

    Parameters
    ----------
    lam : ndarray (k,) complex
        Non-zero eigenvalues.
    g : ndarray (k, d) complex
        Modal forcing, coefficients in v.

    Returns
    -------
    P : ndarray (k, d) complex
    bound : ndarray (k,)
        Each mode's rounding bound, as :func:`_back_substitution` gives it, plus that of its value at v = -1.
    start : ndarray (k,) complex
        ``P_j(-1)``.
    """
    k, d = g.shape
    rows, totals, eps = [], [], float(EPS)
    # Python complex scalars: a few modes of a dozen coefficients, where each numpy call costs more than its
    # arithmetic (the same operations as the matrix path, in the same order)
    inverses = np.linalg.inv(lam.reshape(-1, 1, 1)).reshape(-1).tolist()  # as the matrix path has them, bit for bit
    for inv, row in zip(inverses, g.tolist()):
        gain, nxt, err, summed, out = abs(inv), 0j, 0.0, 0.0, [0j] * d
        for j in range(d - 1, -1, -1):  # (j + 1) P_{j+1} = lam P_j + g_j
            rhs = (j + 1) * nxt - row[j]
            nxt = out[j] = inv * rhs
            err = gain * ((j + 1) * err + 2 * eps * abs(rhs)) + eps * abs(nxt)
            summed += err
        rows.append(out)
        totals.append(summed)
    P = np.array(rows, dtype=complex).reshape(k, d)
    start = np.sum(P * _alternating_signs(d), axis=1)
    return P, np.array(totals) + EPS * d * _l1(P) + EPS * np.abs(start), start


@functools.lru_cache(maxsize=64)
def _alternating_signs(d: int) -> np.ndarray:
    """``(-1) ** j`` for ``j < d`` (read-only): a polynomial's value at v = -1 is its coefficients times these."""
    signs = (-1.0) ** np.arange(d)
    signs.flags.writeable = False
    return signs


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class PolynomialResponse:
    """``y(v) = Y(v) + free(v)`` on [-1, 1]: a real polynomial part and a free (exponential) part.

    Attributes
    ----------
    A : ndarray (k, k)
    Y : ndarray (k, d)
        Polynomial part, coefficients in v.
    eigvals : ndarray (k,) complex
    modes, modes_inv : ndarray (k, k) complex or None
        Eigenvectors, None when the system is near-defective (matrix exponential used).
    free0 : ndarray (k,)
        Coefficients of the free part: modal (with ``modes``) or the state at v = -1.
    error_bound : float
        Bound on the rounding error of ``y`` anywhere on [-1, 1] (same unit as y).
    """

    A: np.ndarray
    Y: np.ndarray
    eigvals: np.ndarray
    modes: np.ndarray | None
    modes_inv: np.ndarray | None
    free0: np.ndarray
    error_bound: float

    def free(self, u: np.ndarray, start: np.ndarray | None = None) -> np.ndarray:
        """``expm(A u) x`` for every u (N,), shape (N, k); ``x`` is ``start`` (a state) or the free part."""
        if self.modes is not None:
            coeff = self.free0 if start is None else self.modes_inv @ start
            return np.real((self._exponentials(u).T * coeff) @ self.modes.T)
        x = self.free0 if start is None else start
        return np.einsum("nij,j->ni", linalg.expm(u[:, None, None] * self.A), x)

    def free_rows(self, u: np.ndarray) -> np.ndarray:
        """The free part at every u (N,) as rows, shape (k, N): :meth:`free` transposed, without the transposes."""
        if self.modes is None:
            return self.free(u).T
        return np.real(self.modes @ (self._exponentials(u) * self.free0[:, None]))

    def _exponentials(self, u: np.ndarray) -> np.ndarray:
        """``exp(lam_j u)`` for every mode and u (N,), shape (k, N) complex.

        A real ``A``'s complex eigenvalues come in exactly conjugate pairs (LAPACK returns them so, side by
        side); ``exp`` of the second of a pair is the conjugate of the first's, bit for bit, so only the first
        is computed: half the complex exponentials, the dearest step of a sample.
        """
        lam, (computed, twins) = self.eigvals, self._conjugate_twins
        if not twins or np.size(u) < 16:  # a few points: the indexing below costs more than the exponentials
            return np.exp(lam[:, None] * u)
        out = np.empty((lam.size, np.size(u)), dtype=complex)
        if len(twins) * 2 == lam.size:  # pairs only, side by side (LAPACK's order): strided rows, no fancy indexing
            np.exp(lam[::2, None] * u, out=out[::2])
            np.conjugate(out[::2], out=out[1::2])
            return out
        out[computed] = np.exp(lam[computed, None] * u)
        out[twins] = np.conj(out[[j - 1 for j in twins]])
        return out

    @functools.cached_property
    def _conjugate_twins(self) -> tuple[list[int], list[int]]:
        """Modes whose exponentials are computed, and the second of each conjugate pair (its conjugate's follows)."""
        lam = self.eigvals.tolist()
        twins = [j for j in range(1, len(lam)) if lam[j].imag < 0 and lam[j] == lam[j - 1].conjugate()]
        return [j for j in range(len(lam)) if j not in twins], twins


#: Eigen-decompositions of the system matrices solved recently, by their bytes (bounded: cleared when full).
_EIGEN: dict = {}
_EIGEN_MAX = 256


def _eigen(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``A``'s eigenvalues (k,), eigenvectors (k, k) and their inverse, None when near-defective; read-only.

    Made once per matrix: every plan of a scenario (the same arm and motion time) has the same ``A``.
    """
    key = (A.shape, A.tobytes())
    known = _EIGEN.get(key)  # one lookup: safe if another thread clears the cache meanwhile
    if known is None:
        lam, V = np.linalg.eig(A)
        singular = np.linalg.svd(V, compute_uv=False)  # np.linalg.cond(V), without its wrapper's cost
        modal = singular[-1] > 0 and singular[0] / singular[-1] <= MODAL_CONDITION_LIMIT
        V_inv = np.linalg.inv(V) if modal else None
        for x in (lam, V) + ((V_inv,) if modal else ()):
            x.flags.writeable = False
        if len(_EIGEN) >= _EIGEN_MAX:
            _EIGEN.clear()
        _EIGEN[key] = known = lam, V, V_inv
    return known


def _modal_response(A: np.ndarray, F: np.ndarray, y0: np.ndarray, lam: np.ndarray, V: np.ndarray,
                    V_inv: np.ndarray) -> PolynomialResponse:
    """:func:`polynomial_response` of a diagonalisable ``A = V diag(lam) V^-1``: each mode by the better method."""
    g = V_inv @ F.astype(complex)
    nonzero = np.abs(lam) > 0
    everywhere = bool(nonzero.all())
    back = (_modal_back_substitution(lam, g) if everywhere else
            _modal_back_substitution(lam[nonzero], g[nonzero]) if nonzero.any() else None)
    # |y| <= 2 ||g||_1 on [-1, 1] (Re lam <= 0): a bound far below that needs no other method
    good_enough = GOOD_ENOUGH * 2.0 * np.abs(g).sum(axis=1)
    if everywhere and np.all(back[1] <= good_enough):  # what the loop below would choose
        modal, bounds, free = back[0], back[1], -back[2]
    else:
        modal, bounds, free = _choose_per_mode(lam, g, nonzero, back, good_enough)
    scale = float(np.abs(V).sum(axis=1).max())  # how a modal error reaches each coordinate, at most
    Y = np.real(V @ modal)
    free = free + V_inv @ y0
    bound = float(bounds.max()) * scale if bounds.size else 0.0  # max(scale_i b) = b max(scale_i), rounding monotone
    return PolynomialResponse(A, Y, lam, V, V_inv, free, bound)


def _choose_per_mode(lam, g, nonzero, back, good_enough) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each mode's particular solution (k, d) by the method with the smaller rounding bound (k,); its free part (k,)."""
    polys, free, bounds = [], np.zeros(lam.size, dtype=complex), np.zeros(lam.size)
    back_index = np.cumsum(nonzero) - 1
    for j, lj in enumerate(lam.tolist()):
        options = []
        if nonzero[j]:
            i = back_index[j]
            options.append((back[0][i], float(back[1][i]), -back[2][i]))
        if abs(lj) <= TAYLOR_LAMBDA_MAX and not (options and options[0][1] <= good_enough[j]):
            poly, bound = _taylor(np.array([[lj]]), g[j:j + 1])
            options.append((poly[0], bound, 0.0))
        poly, bounds[j], free[j] = min(options, key=lambda o: o[1])
        polys.append(poly)
    modal = np.zeros((lam.size, max(p.size for p in polys)), dtype=complex)
    for j, poly in enumerate(polys):
        modal[j, :poly.size] = poly
    return modal, bounds, free


def polynomial_response(A: np.ndarray, F: np.ndarray, y0: np.ndarray) -> PolynomialResponse:
    """Solve ``y' = A y + F(v)``, ``y(-1) = y0``, for a polynomial ``F`` (k, d) in v.

    Returns
    -------
    PolynomialResponse
        With a bound on its rounding error; see the module notes.
    """
    lam, V, V_inv = _eigen(A)
    if V_inv is not None:
        return _modal_response(A, F, y0, lam, V, V_inv)
    options = []
    if float(np.max(np.abs(lam))) <= TAYLOR_LAMBDA_MAX:
        poly, bound = _taylor(A, F.astype(float))
        options.append((poly, bound, np.zeros(A.shape[0])))
    poly, bound = _back_substitution(A, F.astype(float))
    start = poly @ (-1.0) ** np.arange(poly.shape[-1])
    options.append((poly, bound + EPS * float(np.max(np.abs(start))), -start))
    Y, bound, free = min(options, key=lambda o: o[1])
    return PolynomialResponse(A, Y, lam, None, None, free + y0, float(bound))


__all__ = ["MODAL_CONDITION_LIMIT", "PolynomialResponse", "polynomial_response"]
