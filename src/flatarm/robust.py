"""Robust flat plans: a residual swing insensitive to the passive spring's error, to a chosen order.

On the servo-driven arm the passive joint obeys ``J q'' + c q' + k q = -J a(t)``
with ``a`` the acceleration of the link it hangs from, which is linear in
the flat output's coefficients.  Its state at tf, and so its residual swing,
is ``integral_0^tf exp(lam (tf - t)) a(t) dt`` along each mode ``lam(k)``;
the flat plan makes it zero at the nominal ``k``.  A stiffness error changes
``lam`` (the damping coefficient ``c`` stays), and the first ``r``
derivatives of the residual with respect to ``k`` vanish when the moments

    integral_0^tf (tf - t)^j exp(lam (tf - t)) a(t) dt = 0,   j = 1 .. r,

hold: two real linear conditions per order, added to the planner.  The
planner's free coefficients left over minimise the passive swing
``integral q^2 dt`` (by default), so that robustness does not buy an absurd
swing.  One passive joint.

Examples
--------
>>> from flatarm import load_preset
>>> s = load_preset("paper")
>>> plan = robust_plan(s, order=1)
>>> bool(abs(plan.q([s.tf])[0] - s.q_end).max() < 1e-9)
True
"""

from __future__ import annotations

import numpy as np

from .errors import FlatarmError
from .flatness import FlatPlanner

#: Gauss-Legendre nodes of the moments and of the swing cost (smooth integrands: far more than enough).
QUADRATURE_NODES = 96
#: Free coefficients of z per order of robustness, beyond the two conditions it adds.
EXTRA_TERMS = 3


def _nodes(tf: float, count: int = QUADRATURE_NODES) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(count)
    return 0.5 * tf * (x + 1.0), 0.5 * tf * w


def add_robust_conditions(planner: FlatPlanner, arm, order: int) -> None:
    """Add the moment conditions of orders 1..``order`` (real and imaginary parts) to ``planner``."""
    if arm.n_passive != 1:
        raise FlatarmError(f"robust plans are for one passive joint; this arm has {arm.n_passive}")
    n = arm.n_links
    J, k, c = arm.link_inertias[-1], arm.stiffness[0], arm.damping[0]
    lam = complex(-c / (2 * J), np.sqrt(max(k / J - (c / (2 * J)) ** 2, 0.0)))
    t, w = _nodes(planner.tf)
    rows = [planner.link_row(n - 2, float(ti), 2) for ti in t]  # acceleration of the link the passive one hangs from
    R = np.array([r for r, _ in rows])
    const = np.array([cst for _, cst in rows])
    tau = planner.tf - t
    for j in range(1, order + 1):
        weight = w * tau ** j * np.exp(lam * tau)
        for part, label in ((np.real, "real"), (np.imag, "imaginary")):
            wj = part(weight)
            scale = max(float(np.abs(wj).max()), 1e-300)
            planner.add((wj @ R / scale, float(wj @ const) / scale), 0.0,
                        f"robustness order {j} ({label} part)")


def swing_cost(planner: FlatPlanner, arm) -> tuple[np.ndarray, np.ndarray]:
    """Hessian and gradient of ``integral_0^tf q_p^2 dt`` over the planner's free coefficients."""
    t, w = _nodes(planner.tf)
    rows = [planner.joint_row(arm.n_links - 1, float(ti)) for ti in t]
    R = np.array([r for r, _ in rows])
    const = np.array([cst for _, cst in rows])
    return (R.T * w) @ R, (R.T * w) @ const


def robust_plan(scenario, order: int, *, cost: str = "swing"):
    """The scenario's plan, robust to the passive spring's error to ``order`` (1, 2 or 3) on the servo-driven arm.

    Parameters
    ----------
    scenario : Scenario
        The arm, motion (with its via points) and damping model.
    order : int
        Derivatives of the residual with respect to the stiffness that vanish (1-3).
    cost : {'swing', 'smooth'}
        What the free coefficients minimise: the passive swing (default) or
        the flat outputs' smoothness.

    Raises
    ------
    FlatarmError
        For an order outside 1-3, several passive joints, or conditions the
        motion cannot meet.
    """
    from .planning import flat_planner, plan_from
    from .via import add_via_conditions, free_terms

    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 3:
        raise FlatarmError(f"robustness order = {order!r} must be 1, 2 or 3")
    if cost not in ("swing", "smooth"):
        raise FlatarmError(f"cost = {cost!r} must be 'swing' or 'smooth'")
    k_z, k_y = free_terms(scenario.arm, scenario.via)
    planner = flat_planner(scenario.arm, scenario.q_start, scenario.q_end, scenario.tf,
                           damping_model=scenario.damping_model, smoothness=scenario.smoothness,
                           free=(k_z + 2 * order + EXTRA_TERMS, k_y))
    add_via_conditions(planner, scenario.arm, scenario.via)
    add_robust_conditions(planner, scenario.arm, order)
    return plan_from(planner, planner.solve(swing_cost(planner, scenario.arm) if cost == "swing" else None))

