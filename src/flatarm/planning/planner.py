"""A constraint-based flat planner: rest-to-rest flat outputs plus free terms, linear conditions, a quadratic cost.

Each flat output (``z``, then ``y_i = q_i`` for the first motor joints) is,
in the centred time ``v = 2 t / tf - 1``::

    f(v) = f_rest(v) + (1 - v^2)^(r + 1) * sum_j w_j P_j(v)

``f_rest`` is the rest-to-rest step of eq. (21)-(22) (exact, with
derivatives ``1..r`` zero at both ends) and the ``P_j`` are Legendre
polynomials of degree ``0..K - 1``: every choice of the free coefficients
``w`` keeps the boundary conditions exactly, so a plan with no free
coefficients *is* today's rest-to-rest plan, bit for bit, and no
ill-conditioned boundary system is ever solved (the monomial one has a
condition number near 1e7 at degree 21 and 1e9 at degree 25).  The rows of
conditions can evaluate the free terms as Chebyshev series (``series=True``)
rather than through their monomial coefficients: those of a degree-d term
reach ``(1 + sqrt 2)^d`` (1e19 at degree 50), so summing them loses every
digit, while the series' coefficients stay of the size of the term.

Every joint angle is linear in ``w``: ``theta_l = Theta_l(s) z`` on the
elastic sub-chain (``s = d/dt``, the operators made at the end of this module, once per arm),
``theta_l = y_1 + ... + y_l`` before it.  So a condition on a flat output, a
link or joint angle or a derivative of one, at any time inside the motion,
is one linear row; :meth:`FlatPlanner.solve` meets all of them and spends
what freedom remains on a quadratic cost (by default the integral of each
flat output's first non-vanishing derivative squared: the smoothest plan).
Contradictory conditions are named in the error.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as C
from numpy.polynomial import legendre as L
from numpy.polynomial import polynomial as P
from scipy import linalg

from ..base.errors import FlatarmError
from ..base.polynomials import add_series, mul_series, trim_series
from ..model.arm import Arm

#: A condition's residual beyond this (relative to its size) makes the set contradictory.
CONSISTENCY_RTOL = 1e-9


class ConditionError(FlatarmError):
    """Planning conditions that cannot all hold."""


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class Condition:
    """One linear condition ``row . w = value`` on the planner's free coefficients, named for messages."""

    row: np.ndarray
    value: float
    label: str


@dataclass(frozen=True, eq=False)
class _Output:
    """One flat output: its rest-to-rest polynomial and its free terms, monomial coefficients in v.

    ``series`` holds the same free terms as Chebyshev series in v, shape
    (K, d + 1): what the rows of conditions evaluate.
    """

    rest: np.ndarray  # (d + 1,)
    terms: np.ndarray  # (K, d + 1)
    series: np.ndarray  # (K, d + 1)


def _legendre_series(count: int) -> list[np.ndarray]:
    """Legendre polynomials ``P_0 .. P_{count-1}`` as Chebyshev series, by their three-term recurrence."""
    out = [np.array([1.0]), np.array([0.0, 1.0])][:count]
    for j in range(1, count - 1):  # (j + 1) P_{j+1} = (2 j + 1) v P_j - j P_{j-1}
        out.append(C.chebsub((2 * j + 1) * C.chebmulx(out[j]), j * out[j - 1]) / (j + 1))
    return out


@functools.lru_cache(maxsize=64)
def _free_terms(order: int, free: int) -> tuple[np.ndarray, np.ndarray]:
    """The free terms ``(1 - v^2)^(order+1) P_j(v)``, j < ``free``: monomials (free, d) and Chebyshev series (free, d).

    The same for every motion time: made once (read-only).
    """
    bump = P.polypow([1.0, 0.0, -1.0], order + 1)  # (1 - v^2)^(r+1): order + 1 zeros at each end
    width = len(bump) + free - 1 if free else 0
    terms = np.zeros((free, width))
    series = np.zeros((free, width))
    bump_series = C.poly2cheb(bump)  # degree 2 r + 2, small integers: exact enough
    for j, legendre in enumerate(_legendre_series(free)):
        term = P.polymul(bump, L.leg2poly(np.eye(free)[j]))
        terms[j, :len(term)] = term
        product = C.chebmul(bump_series, legendre)
        series[j, :len(product)] = product
    terms.flags.writeable = series.flags.writeable = False
    return terms, series


def _output(rest: np.ndarray, order: int, free: int) -> _Output:
    """A flat output at rest to ``order`` at both ends with ``free`` free terms."""
    terms, series = _free_terms(int(order), int(free))
    width = max(len(rest), terms.shape[1])
    return _Output(_padded(np.asarray(rest, dtype=float), width), _padded(terms, width), _padded(series, width))


def _padded(coef: np.ndarray, width: int) -> np.ndarray:
    """``coef`` (..., d) with zero coefficients appended up to ``width``: a new array (np.pad costs 20 us here)."""
    out = np.zeros(coef.shape[:-1] + (width,))
    out[..., :coef.shape[-1]] = coef
    return out


def _derivative(coef: np.ndarray, v, order: int, half: float) -> np.ndarray:
    """``d^order/dt^order`` at v (scalar or (N,)) of each row of ``coef`` (k, d) in v, with ``t = half (v + 1)``.

    Returns shape (k,) for a scalar v, (k, N) for an array.
    """
    d = P.polyder(coef, order, scl=1.0 / half, axis=1) if order else coef
    return P.polyval(v, d.T)


def _series_derivative(series: np.ndarray, v: np.ndarray, order: int, half: float) -> np.ndarray:
    """``d^order/dt^order`` at v (N,) of each Chebyshev series row of ``series`` (k, d); shape (N, k)."""
    d = C.chebder(series, order, scl=1.0 / half, axis=1) if order else series
    return C.chebval(v, d.T).reshape(series.shape[0], -1).T


class FlatPlanner:
    """Conditions on a rest-to-rest plan's flat outputs over ``[0, tf]``, and their solution.

    Parameters
    ----------
    tf : float
        Motion time (s).
    operators : list of ndarray
        ``Theta_l(s)`` (ascending powers of s) of the links of the elastic sub-chain.
    rests : list of ndarray
        Rest-to-rest polynomial of each flat output, ``z`` first (coefficients in v).
    orders : list of int
        Derivatives vanishing at both ends, per flat output.
    free : list of int
        Free terms per flat output (0: the rest-to-rest plan itself).
    """

    def __init__(self, tf: float, operators, rests, orders, free):
        self.tf, self.half = float(tf), 0.5 * float(tf)
        self.operators = [np.asarray(op, dtype=float) for op in operators]
        self.orders = [int(k) for k in orders]
        self.outputs = [_output(r, k, f) for r, k, f in zip(rests, self.orders, free)]
        self.sizes = [o.terms.shape[0] for o in self.outputs]
        self.size = int(sum(self.sizes))
        self.conditions: list[Condition] = []

    # ----------------------------------------------------------------- rows
    def _v(self, t):
        """Centred times ``v`` of ``t`` (a float, or an array (N,) of them), all inside the motion."""
        number = isinstance(t, (int, float, np.integer, np.floating)) and not isinstance(t, bool)
        array = isinstance(t, np.ndarray) and t.ndim == 1 and t.dtype.kind in "iuf"
        times = np.asarray(t, dtype=float) if number or array else np.array(np.nan)
        if not (np.all(np.isfinite(times)) and np.all((times > 0.0) & (times < self.tf))):
            raise ConditionError(f"t = {t!r} s must be inside the motion, in (0, tf = {self.tf:g}) s")
        return 2.0 * float(times) / self.tf - 1.0 if number else 2.0 * times / self.tf - 1.0

    def output_row(self, output: int, t, order: int = 0, *, series: bool = False) -> tuple[np.ndarray, float]:
        """Row over w and constant of flat output ``output`` (0: z) or a time derivative of it at ``t`` (s).

        ``t`` a float gives a row (size,) and a float; an array (N,) gives rows (N, size) and constants (N,).
        By default the free terms are evaluated from their monomial coefficients, the plan's own representation
        (a condition then holds on the plan as stored); ``series=True`` evaluates their Chebyshev series
        instead, right to round-off at any degree (the monomials lose every digit past degree 40 or so).
        """
        v, o = self._v(t), self.outputs[output]
        start = sum(self.sizes[:output])
        rows = np.zeros((np.size(v), self.size))
        if o.terms.size:
            rows[:, start:start + self.sizes[output]] = (
                _series_derivative(o.series, np.atleast_1d(v), order, self.half) if series
                else np.atleast_2d(_derivative(o.terms, v, order, self.half).T))
        const = _derivative(o.rest[None, :], v, order, self.half)[0]
        return (rows[0], float(const)) if np.ndim(v) == 0 else (rows, const)

    def link_row(self, link: int, t, order: int = 0, *, series: bool = False) -> tuple[np.ndarray, float]:
        """Row and constant of the absolute angle of ``link`` (0-based) or its time derivative at ``t`` (s).

        ``t`` and ``series`` as in :meth:`output_row`.
        """
        first_elastic = len(self.outputs) - 1
        if link >= first_elastic:
            row, const = np.zeros(self.size), 0.0
            for r, a in enumerate(self.operators[link - first_elastic]):
                if a:
                    rr, cc = self.output_row(0, t, order + r, series=series)
                    row, const = row + a * rr, const + a * cc
            return row, const
        parts = [self.output_row(i + 1, t, order, series=series) for i in range(link + 1)]
        return sum(p[0] for p in parts), sum(p[1] for p in parts)

    def joint_row(self, joint: int, t, order: int = 0, *, series: bool = False) -> tuple[np.ndarray, float]:
        """Row and constant of joint angle ``q_joint`` (0-based) or its time derivative at ``t`` (s).

        ``t`` and ``series`` as in :meth:`output_row`.
        """
        row, const = self.link_row(joint, t, order, series=series)
        if joint:
            prev_row, prev_const = self.link_row(joint - 1, t, order, series=series)
            row, const = row - prev_row, const - prev_const
        return row, const

    def add(self, row_and_constant: tuple[np.ndarray, float], value: float, label: str) -> None:
        """Require ``row . w + constant = value`` (a row from the ``*_row`` methods), named ``label``."""
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ConditionError(f"{label}: value {value!r} must be a finite number")
        row, const = row_and_constant
        self.conditions.append(Condition(np.asarray(row, dtype=float), float(value) - const, label))

    # ---------------------------------------------------------------- solve
    def default_cost(self) -> tuple[np.ndarray, np.ndarray]:
        """Hessian and gradient of the sum over flat outputs of ``int (d^(r+1) f / dt^(r+1))^2 dv``."""
        H, g = np.zeros((self.size, self.size)), np.zeros(self.size)
        start = 0
        for o, r, k in zip(self.outputs, self.orders, self.sizes):
            if k:
                D = np.array([P.polyder(row, r + 1) for row in np.vstack([o.rest[None, :], o.terms])])
                gram = np.array([[P.polyval(1, P.polyint(P.polymul(a, b), lbnd=-1)) for b in D] for a in D])
                H[start:start + k, start:start + k] = gram[1:, 1:]
                g[start:start + k] = gram[0, 1:]
            start += k
        return H, g

    def solve(self, cost=None) -> np.ndarray:
        """Free coefficients w (size,) meeting every condition and minimising ``w' H w + 2 g' w`` otherwise.

        Parameters
        ----------
        cost : (H, g), optional
            The quadratic cost; default: :meth:`default_cost`.

        Raises
        ------
        ConditionError
            Naming conditions that contradict each other.
        """

        if self.size == 0:
            if self.conditions:
                raise ConditionError(f"{self.conditions[0].label!r}: the plan has no free coefficients; raise "
                                     "the polynomials' degree")
            return np.zeros(0)
        A = np.array([c.row for c in self.conditions]).reshape(-1, self.size)
        b = np.array([c.value for c in self.conditions])
        scale = np.maximum(np.abs(A).max(axis=1, initial=0.0), 1e-300)
        A, b = A / scale[:, None], b / scale
        w = linalg.lstsq(A, b)[0] if len(b) else np.zeros(self.size)
        if len(b) and np.any(np.abs(A @ w - b) > CONSISTENCY_RTOL * (1 + np.abs(b))):
            raise ConditionError(self._conflict(A, b))
        N = linalg.null_space(A) if len(b) else np.eye(self.size)
        if N.size:
            H, g = self.default_cost() if cost is None else cost
            w = w + N @ np.linalg.lstsq(N.T @ H @ N, -N.T @ (H @ w + g), rcond=None)[0]
        return w

    def _conflict(self, A: np.ndarray, b: np.ndarray) -> str:
        """A message naming the first condition that contradicts those before it."""

        for k in range(1, len(b) + 1):
            w = linalg.lstsq(A[:k], b[:k])[0]
            if abs(A[k - 1] @ w - b[k - 1]) > CONSISTENCY_RTOL * (1 + abs(b[k - 1])):
                before = ", ".join(repr(c.label) for c in self.conditions[max(0, k - 4):k - 1]) or "the boundaries"
                return (f"the conditions cannot all hold: {self.conditions[k - 1].label!r} contradicts {before}; "
                        "drop one, move it in time, or give the plan more free coefficients (degree)")
        return "the conditions cannot all hold"  # pragma: no cover

    def polynomials(self, w: np.ndarray) -> list[np.ndarray]:
        """Each flat output's coefficients in v (``z`` first) for the free coefficients ``w``."""
        out, start = [], 0
        for o, k in zip(self.outputs, self.sizes):
            out.append(o.rest + (w[start:start + k] @ o.terms if k else 0.0))
            start += k
        return out


# ------------------------------------------------------------ the operators Theta_l(s)

#: Remainder allowed when dividing operator polynomials that must divide exactly.
_DIVISION_RTOL = 1e-9


def exact_operators(arm: Arm) -> list[np.ndarray]:
    """Operator polynomials ``Theta_l(s)`` (ascending powers of s) of links n-m..n, exact damping.

    Normalised so that ``Theta_l(0) = 1``: at rest every link of the elastic
    sub-chain points along ``z``.
    """
    J = arm.link_inertias
    n, m = arm.n_links, arm.n_passive
    k = np.asarray(arm.stiffness)
    c = np.asarray(arm.damping)
    theta = np.array([1.0])
    for kj, cj in zip(k, c):
        theta = mul_series(theta, np.array([1.0, cj / kj]))
    thetas = [theta]
    torque = J[n - 1] * _times_s2(theta)  # tau_n = J_n s^2 theta_n
    for j in range(n - 1, n - m - 1, -1):  # passive joint index (0-based) j, between links j-1 and j
        kj, cj = k[j - (n - m)], c[j - (n - m)]
        q_j = -_divide_linear(torque, kj, cj)
        theta = add_series(thetas[0], -q_j)  # theta_{j-1} = theta_j - q_j
        thetas.insert(0, theta)
        torque = add_series(torque, J[j - 1] * _times_s2(theta))
    return thetas


def _times_s2(operator: np.ndarray) -> np.ndarray:
    """``s^2 operator(s)`` (ascending coefficients), as numpy.polynomial's ``polymulx`` twice (same values)."""
    operator = trim_series(operator)
    if operator.size == 1 and operator[0] == 0:
        return operator
    return np.concatenate([operator[:1] * 0, operator[:1] * 0, operator])


#: Operators of the arms planned recently, keyed by the numbers they depend on (bounded: cleared when full).
_OPERATORS: dict = {}
_OPERATORS_MAX = 256


def operators_of(arm: Arm, damping_model: str) -> list[np.ndarray]:
    """:func:`exact_operators` or :func:`paper_operators` of ``arm``, made once per arm (read-only arrays).

    They depend on the inertias, springs and dampers only; a study plans the same arm many times.
    """
    key = (arm.inertias, arm.n_passive, arm.stiffness, arm.damping, damping_model)
    operators = _OPERATORS.get(key)  # one lookup: safe if another thread clears the cache meanwhile
    if operators is None:
        operators = exact_operators(arm) if damping_model == "exact" else paper_operators(arm)
        for op in operators:
            op.flags.writeable = False
        if len(_OPERATORS) >= _OPERATORS_MAX:
            _OPERATORS.clear()
        _OPERATORS[key] = operators
    return list(operators)


def _divide_linear(num: np.ndarray, k: float, c: float) -> np.ndarray:
    """Exact quotient of ``num(s) / (k + c s)`` (ascending coefficients), known to divide.

    Divided from the lowest power up (a power series in ``c/k``), which is
    stable for the small ``c/k`` of real dampers, unlike long division from
    the top, which divides by ``c``.
    """
    if c == 0:
        return num / k
    q = np.zeros(len(num) - 1)
    prev = 0.0
    for i in range(len(q)):
        prev = q[i] = (num[i] - c * prev) / k
    remainder = num[-1] - c * prev
    if abs(remainder) > _DIVISION_RTOL * np.max(np.abs(num)):
        raise FlatarmError("internal: operator division left a remainder")  # pragma: no cover
    return q


def paper_operators(arm: Arm) -> list[np.ndarray]:
    """Operator polynomials of links n-1, n with the Taylor damping model, eq. (14)-(17)."""
    if arm.n_passive != 1:
        raise FlatarmError(f"damping_model = 'paper' needs one passive joint, the arm has {arm.n_passive}; use 'exact'")
    J_n = arm.link_inertias[-1]
    k, c = arm.stiffness[0], arm.damping[0]
    q_n = -(J_n / k) * np.array([0.0, 0.0, 1.0, -c / k])
    return [add_series(np.array([1.0]), -q_n), np.array([1.0])]


def apply_operator(operator: np.ndarray, z: np.ndarray, half: float) -> np.ndarray:
    """Coefficients in v of ``operator(s) z`` where s = d/dt = (1/half) d/dv, ``half = tf / 2``."""
    return apply_operators([operator], z, half)[0]


def apply_operators(operators, z: np.ndarray, half: float) -> list[np.ndarray]:
    """:func:`apply_operator` of each operator, the time derivatives of ``z`` made once for all of them.

    In Python floats: a dozen coefficients and a few terms, where each numpy call costs more than its arithmetic;
    the operations of numpy.polynomial's polyder (``j c_j``), the division by ``half`` and the sums, in its order.
    """
    derivatives = [np.asarray(z, dtype=float).tolist()]
    for _ in range(1, max((len(op) for op in operators), default=1)):
        d = derivatives[-1]
        derivatives.append([j * d[j] / half for j in range(1, len(d))])
    out = []
    for operator in operators:
        total = [0.0] * max(len(z), 1)
        for a, deriv in zip(np.asarray(operator, dtype=float).tolist(), derivatives):
            for j, c in enumerate(deriv):
                total[j] += a * c
        out.append(trim_series(np.array(total)))
    return out


__all__ = ["Condition", "ConditionError", "FlatPlanner", "apply_operator", "apply_operators", "exact_operators",
           "operators_of", "paper_operators"]
