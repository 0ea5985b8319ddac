"""Robust flat plans: a residual swing insensitive to the passive spring's error, to a chosen order.

The passive joint (the last) is a damped oscillator driven by a quantity
linear in the flat output's coefficients, ``J q'' + c q' + k q = -J a(t)``:

* servo drive (motors follow the plan): ``J`` is the passive link's
  inertia and ``a`` the acceleration of the link it hangs from;
* torque drive (the planned torques open loop, motors free): ``J`` is the
  reduced inertia ``J_p J_h / (J_p + J_h)`` of the passive link and the
  link ``h`` it hangs from, and ``a = tau_h / J_h`` with ``tau_h`` the last
  motor's torque (the paper's mass conditions make the mass matrix diagonal
  in absolute angles, which is what decouples it).

Its state at tf, and so its residual swing, is
``integral_0^tf exp(lam (tf - t)) a(t) dt`` along each mode ``lam(k)``;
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

Where orders buy their band with swing and torque, :func:`band_robust_plan`
minimises the worst percentage residual vibration over a band of stiffness
errors under caps on the swing and the torques (a linear program):

>>> plan, worst = band_robust_plan(s, RobustBand(-0.075, 0.075))
>>> round(worst, 1)
5.5
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.optimize import linprog

from ..base.errors import FlatarmError
from ..base.extrema import local_extrema
from ..base.polynomials import pad_rows, polyder_rows, polyval_rows, powers
from ..model.scenario import DRIVES, REFERENCES, RobustBand, Scenario  # DRIVES, REFERENCES: re-exported here too
from .planner import FlatPlanner
from .plans import flat_planner, linearised, plan_from, plan_motion, rest_to_rest_polynomial
from .via import add_via_conditions, free_terms

#: Gauss-Legendre nodes of the moments and of the swing cost (smooth integrands: far more than enough).
QUADRATURE_NODES = 96
#: Free coefficients of z per order of robustness, beyond the two conditions it adds.
EXTRA_TERMS = 3
#: How close to its target a robust plan must end (rad): beyond, the motion time is too short for the order (its
#: swing grows so fast as tf shrinks that the flat outputs' coefficients lose the precision to end at rest).
END_TOLERANCE = 1e-9


@functools.lru_cache(maxsize=8)
def _legendre(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (an eigenvalue problem: computed once per count)."""
    x, w = np.polynomial.legendre.leggauss(count)
    x.flags.writeable = w.flags.writeable = False
    return x, w


def _nodes(tf: float, count: int = QUADRATURE_NODES) -> tuple[np.ndarray, np.ndarray]:
    x, w = _legendre(count)
    return 0.5 * tf * (x + 1.0), 0.5 * tf * w


def drive_inertia(arm, drive: str) -> float:
    """Inertia (kg m²) of the passive joint's oscillator under ``drive``: see the module's text."""
    if drive not in DRIVES:
        raise FlatarmError(f"drive = {drive!r} must be one of {DRIVES}")
    if arm.n_passive != 1:
        raise FlatarmError(f"robust plans are for one passive joint; this arm has {arm.n_passive}")
    J_p, J_h = arm.link_inertias[-1], arm.link_inertias[-2]
    return J_p if drive == "servo" else J_p * J_h / (J_p + J_h)


def drive_rows(planner: FlatPlanner, arm, t, drive: str) -> tuple[np.ndarray, np.ndarray]:
    """Rows (N, size) and constants (N,) of the oscillator's input ``a`` at times ``t`` over the free coefficients."""
    n, t = arm.n_links, np.asarray(t, dtype=float)
    # every time in one call (the rows a call per time gave, elementwise the same arithmetic: the same values)
    R, const = planner.link_row(n - 2, t, 2)  # acceleration of the link the passive one hangs from
    if drive == "torque":  # tau_h / J_h = that acceleration minus the spring's and damper's pull on it
        J_h, k, c = arm.link_inertias[-2], arm.stiffness[0], arm.damping[0]
        for order, coef in ((0, k), (1, c)):
            pr, pc = planner.joint_row(n - 1, t, order)
            R = R - coef / J_h * pr
            const = const - coef / J_h * pc
    return R, const


def add_robust_conditions(planner: FlatPlanner, arm, order: int, drive: str = "servo") -> None:
    """Add the moment conditions of orders 1..``order`` (real and imaginary parts) for ``drive`` to ``planner``."""
    J, k, c = drive_inertia(arm, drive), arm.stiffness[0], arm.damping[0]
    lam = complex(-c / (2 * J), np.sqrt(max(k / J - (c / (2 * J)) ** 2, 0.0)))
    t, w = _nodes(planner.tf)
    R, const = drive_rows(planner, arm, t, drive)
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
    R, const = planner.joint_row(arm.n_links - 1, np.array(t))  # every node in one call, as drive_rows
    return (R.T * w) @ R, (R.T * w) @ const


def robust_plan(scenario: Scenario, order: int, *, cost: str = "swing", drive: str = "servo"):
    """The scenario's plan, robust to the passive spring's error to ``order`` (1, 2 or 3) under ``drive``.

    Parameters
    ----------
    scenario : Scenario
        The arm, motion (with its via points) and damping model.
    order : int
        Derivatives of the residual with respect to the stiffness that vanish (1-3).
    cost : {'swing', 'smooth'}
        What the free coefficients minimise: the passive swing (default) or
        the flat outputs' smoothness.
    drive : {'servo', 'torque'}
        The drive model the residual is made insensitive for.

    Raises
    ------
    FlatarmError
        For an order outside 1-3, several passive joints, conditions the
        motion cannot meet, or an order the motion time cannot support (the
        plan would end more than ``END_TOLERANCE`` from its target).
    """
    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 3:
        raise FlatarmError(f"robustness order = {order!r} must be 1, 2 or 3")
    if cost not in ("swing", "smooth"):
        raise FlatarmError(f"cost = {cost!r} must be 'swing' or 'smooth'")
    plan = _robust_plan(scenario, order, cost, drive)
    error = _end_error(plan, scenario)
    if error > END_TOLERANCE:
        fits = [r for r in range(order - 1, 0, -1)
                if _end_error(_robust_plan(scenario, r, cost, drive), scenario) <= END_TOLERANCE]
        swing = float(np.abs(plan.q(np.linspace(0.0, scenario.tf, 2001))[:, -1]).max())
        raise FlatarmError(f"robustness order {order} needs a longer motion than tf = {scenario.tf:g} s: its plan "
                           f"would end {error:.1e} rad off its target (at most {END_TOLERANCE:g}; the passive joint "
                           f"would swing {swing:.3g} rad); " + (f"order {fits[0]} fits this tf" if fits else
                                                         "no order fits this tf"))
    return plan


def _end_error(plan, scenario: Scenario) -> float:
    return float(np.abs(plan.q([scenario.tf])[0] - np.asarray(scenario.q_end, float)).max())


def _robust_plan(scenario: Scenario, order: int, cost: str, drive: str):

    k_z, k_y = free_terms(scenario.arm, scenario.via)
    planner = flat_planner(scenario.arm, scenario.q_start, scenario.q_end, scenario.tf,
                           damping_model=scenario.damping_model, smoothness=scenario.smoothness,
                           free=(k_z + 2 * order + EXTRA_TERMS, k_y))
    add_via_conditions(planner, scenario.arm, scenario.via)
    add_robust_conditions(planner, scenario.arm, order, drive)
    return plan_from(planner, planner.solve(swing_cost(planner, scenario.arm) if cost == "swing" else None))


def rigid_residuals(arm, q_start, q_end, tf: float, stiffness_errors, drive: str = "servo") -> np.ndarray:
    """Residual (rad) of the rigid plan on arms whose spring is off by ``stiffness_errors``, under ``drive``.

    The rigid plan moves every joint on the straight line in joint space with
    the degree-5 profile of eq. (22) (the torque drive applies the torques
    that move the rigid arm so, ``M_aa q_a''``); the passive joint's state at
    tf is a convolution, so this is a quadrature (``flatarm.analysis.sensitivity.residual``
    integrates the same arms as ODEs).  Shape ``(len(stiffness_errors),)``.
    """

    J = drive_inertia(arm, drive)
    t, w = _nodes(tf, 2 * QUADRATURE_NODES)
    profile = np.polynomial.polynomial.polyval(t / tf, np.polynomial.polynomial.polyder(rest_to_rest_polynomial(2), 2))
    accel = profile / tf ** 2 * _input_step(arm, q_start, q_end, drive)
    parts = _passive_state_rows(arm, np.asarray(stiffness_errors, float), tf, t, w, J) @ accel  # (E, 2)
    return np.hypot(parts[:, 0], parts[:, 1])


def reference_residuals(scenario: Scenario, errors, reference: str = "rigid", drive: str = "servo") -> np.ndarray:
    """The residual (rad) V is measured against on each perturbed arm, shape ``(len(errors),)``.

    ``rigid``: :func:`rigid_residuals`.  ``step``: the free vibration from
    the passive joint displaced by the whole move of the link it hangs from,
    ``delta``, at rest (servo drive; for the torque drive the reduced
    oscillator's, from ``delta`` times the last motor's share).
    """
    if reference not in REFERENCES:
        raise FlatarmError(f"reference = {reference!r} must be one of {REFERENCES}")
    arm = scenario.arm
    if reference == "rigid":
        return rigid_residuals(arm, scenario.q_start, scenario.q_end, scenario.tf, errors, drive)
    J, c = drive_inertia(arm, drive), arm.damping[0]
    jump = abs(_input_step(arm, scenario.q_start, scenario.q_end, drive))
    sig = c / (2 * J)
    wd = np.sqrt(arm.stiffness[0] * (1 + np.asarray(errors, float)) / J - sig ** 2)
    return jump * np.hypot(1.0, sig / wd)


def residual_curve(plan, stiffness_errors, *, drive: str = "servo", reference: str = "rigid") -> np.ndarray:
    """V (%) of ``plan`` on arms whose spring is off by ``stiffness_errors``, in closed form (a quadrature).

    The same V as :func:`flatarm.analysis.sensitivity.sensitivity` (which integrates each
    perturbed arm), in a few milliseconds: what the explorer draws.  Shape
    ``(len(stiffness_errors),)``.
    """
    arm, n_a = plan.arm, plan.arm.n_motors
    J = drive_inertia(arm, drive)
    t, w = _nodes(plan.tf, 2 * QUADRATURE_NODES)
    # the servo drive: the acceleration of the link the passive one hangs from
    a = (plan.q(t, 2)[:, :n_a].sum(axis=1) if drive == "servo"
         else plan.torque(t)[:, n_a - 1] / arm.link_inertias[-2])
    parts = _passive_state_rows(arm, np.asarray(stiffness_errors, float), plan.tf, t, w, J) @ a  # (E, 2)
    residual = np.hypot(parts[:, 0], parts[:, 1])
    return 100.0 * residual / reference_residuals(plan, stiffness_errors, reference, drive)


def _input_step(arm, q_start, q_end, drive: str) -> float:
    """The rigid move's step of the oscillator's input ``a`` (its double time integral, rad).

    Servo drive: the move of the link the passive one hangs from; torque drive: ``M_ha delta / J_h`` for the
    torques ``M_aa q_a''`` that move the rigid arm.
    """
    n_a = arm.n_motors
    delta = np.asarray(q_end[:n_a], float) - np.asarray(q_start[:n_a], float)
    if drive == "servo":
        return float(np.sum(delta))
    return float(arm.mass_matrix[n_a - 1, :n_a] @ delta / arm.link_inertias[-2])


def _passive_state_rows(arm, stiffness_error, tf: float, t, w, inertia: float | None = None) -> np.ndarray:
    """Rows (2, nodes) taking the oscillator's input at the nodes to the envelope's (cos, sin) parts at tf.

    ``inertia``: the oscillator's (default the passive link's, the servo drive's).  For an array of
    stiffness errors (E,), the rows of each, shape (E, 2, nodes).
    """
    J = arm.link_inertias[-1] if inertia is None else inertia
    c = arm.damping[0]
    k = arm.stiffness[0] * (1 + np.asarray(stiffness_error, dtype=float)[..., None, None])
    sig = c / (2 * J)
    wd = np.sqrt(k / J - sig ** 2)
    tau = tf - t
    # the passive state at tf: convolution of -a(t) with the impulse response and its derivative
    h = np.exp(-sig * tau) * np.sin(wd * tau) / wd
    dh = np.exp(-sig * tau) * (wd * np.cos(wd * tau) - sig * np.sin(wd * tau)) / wd
    q, v = -w * h, -w * dh
    return np.concatenate([q, (v + sig * q) / wd], axis=-2)


#: Stiffness errors the band LP holds V at, directions of the amplitude polygon, and the caps' first samples.
BAND_POINTS, POLYGON_SIDES, CAP_SAMPLES = 13, 24, 199
#: Free terms (of z, of the motor output) the band LP spends: more gain little (5.86 % -> 5.40 % worst V over
#: +-8 %) and cost the monomial coefficients their precision (an end error of 3e-9 rad at (16, 6)).
BAND_TERMS = (10, 4)
#: How far (relative) a continuous peak may exceed its cap (on samples alone the paper preset's torque ended 0.2 %
#: over, issue 19); solves before the band LP gives up (the presets need 6 to 8); probes the peaks are found from.
CAP_TOLERANCE, CAP_ROUNDS, CAP_PROBES = 1e-9, 25, 2049
#: Peaks within this fraction of their cap get rows too, at these offsets (probe steps) both sides: the next peak
#: moves an unknown distance, geometric offsets bound its bulge at any (rows at the peaks alone took 11 to 14
#: solves); HiGHS's default feasibility, 1e-7, would cross a cap (each row of size 1) by over ``CAP_TOLERANCE``.
CAP_NEAR, CAP_OFFSETS, LP_FEASIBILITY = 0.1, 2.0 * 4.0 ** -np.arange(6), 1e-10


def _residual_rows(planner, arm, errors, reference, drive: str):
    """Rows ``G w + g`` (per error, per polygon side) bounding V = residual / reference under ``drive``."""
    t, w = _nodes(planner.tf, 160)
    R, const = drive_rows(planner, arm, t, drive)
    J = drive_inertia(arm, drive)
    sides = np.linspace(0.0, 2 * np.pi, POLYGON_SIDES, endpoint=False)
    directions = np.column_stack([np.cos(sides), np.sin(sides)])
    parts = directions @ _passive_state_rows(arm, np.asarray(errors, float), planner.tf, t, w, J)  # (E, sides, N)
    parts = parts / np.asarray(reference, float)[:, None, None]
    return (parts @ R).reshape(-1, R.shape[1]), (parts @ const).reshape(-1)


#: :func:`band_robust_plan`'s band: RobustBand's defaults (a frozen record, so one instance serves every call).
DEFAULT_BAND = RobustBand()


def band_robust_plan(scenario: Scenario, band: RobustBand = DEFAULT_BAND, *, drive: str = "servo", terms=BAND_TERMS):
    """The plan whose worst percentage residual vibration V over a band of stiffness errors is least.

    Where :func:`robust_plan` makes derivatives of the residual vanish at the
    nominal spring (and so buys its band with swing and torque), this one
    minimises ``max V`` over ``BAND_POINTS`` stiffness errors spread over the
    band, a linear program (HiGHS) over the planner's free coefficients: V is linear
    in them through the passive state at tf (V against the rigid plan or the step,
    as ``band.reference`` says), its envelope amplitude bounded by a ``POLYGON_SIDES``-sided
    polygon (within 1 %), and the passive swing, the motor torques and (when given) the
    motors' accelerations capped as ``band`` says, on the continuous motion: factors of the
    plain plan's continuous peaks, held at ``CAP_SAMPLES`` times, then at each solution's
    peaks until none exceeds its cap by more than ``CAP_TOLERANCE``.  The plan ends
    exactly at rest on the nominal arm, which either drive moves as planned.

    Parameters
    ----------
    scenario : Scenario
        The arm, motion (with its via points) and damping model.
    band : RobustBand
        The stiffness errors and the caps.
    drive : {'servo', 'torque'}
        The drive model V is minimised for.

    Returns
    -------
    plan : Plan
    worst_pct : float
        The linear program's worst V over the band (%); check it on a
        finer grid with :func:`flatarm.analysis.sensitivity.sensitivity`.

    Raises
    ------
    FlatarmError
        For several passive joints or a failed program (caps the motion cannot meet).
    """

    arm = scenario.arm
    if arm.n_passive != 1:
        raise FlatarmError(f"robust plans are for one passive joint; this arm has {arm.n_passive}")
    plain = plan_motion(arm, scenario.q_start, scenario.q_end, scenario.tf, damping_model=scenario.damping_model,
                        smoothness=scenario.smoothness, via=scenario.via)
    k_z, k_y = free_terms(arm, scenario.via)
    planner = flat_planner(arm, scenario.q_start, scenario.q_end, scenario.tf, damping_model=scenario.damping_model,
                           smoothness=scenario.smoothness, free=(k_z + terms[0], k_y + terms[1]))
    add_via_conditions(planner, arm, scenario.via)
    errors = np.linspace(band.low, band.high, BAND_POINTS)
    reference = reference_residuals(scenario, errors, band.reference, drive)
    G_v, g_v = _residual_rows(planner, arm, errors, reference, drive)
    w, worst = _capped_program(planner, G_v, g_v, _Caps(plain, planner, band))
    plan = plan_from(planner, w)
    if _end_error(plan, scenario) > END_TOLERANCE:
        raise FlatarmError(f"the band-robust plan would end {_end_error(plan, scenario):.1e} rad off its target (at "
                           f"most {END_TOLERANCE:g}): its {terms} free terms are too many for tf = {scenario.tf:g} s")
    return plan, 100.0 * worst


def _capped_program(planner, G_v, g_v, caps: _Caps) -> tuple[np.ndarray, float]:
    """Free coefficients (size,) and worst V (a fraction) of the least worst V with ``caps`` held continuously.

    Rows at ``CAP_SAMPLES`` times, then at and around each solution's peaks near or over a cap, solved again
    (an exchange method) until no continuous peak exceeds its cap by over ``CAP_TOLERANCE``: no margin is lost.
    """

    v = np.repeat(np.linspace(-1.0, 1.0, CAP_SAMPLES + 2)[1:-1], caps.caps.size)
    G, g = caps.rows(v, np.tile(np.arange(caps.caps.size), CAP_SAMPLES))
    A_c, b_c = np.vstack([G, -G]), np.concatenate([1.0 - g, 1.0 + g])
    offsets = np.r_[0.0, CAP_OFFSETS, -CAP_OFFSETS] * 2.0 / (CAP_PROBES - 1)
    for _ in range(CAP_ROUNDS):
        w, worst = _band_program(planner, G_v, g_v, A_c, b_c)
        v, cols, values = _turns(caps.polynomials(plan_from(planner, w)))
        excess = float(np.abs(values).max()) - 1.0
        if excess <= CAP_TOLERANCE:
            return w, worst
        near = np.abs(values) > 1.0 - CAP_NEAR
        sign = np.repeat(np.sign(values[near]), offsets.size)
        G, g = caps.rows(np.clip(v[near][:, None] + offsets, -1.0, 1.0).reshape(-1),
                         np.repeat(cols[near], offsets.size))
        A_c, b_c = np.vstack([A_c, sign[:, None] * G]), np.concatenate([b_c, 1.0 - sign * g])
    raise FlatarmError(f"the band-robust plan's caps did not converge in {CAP_ROUNDS} programs: a peak stays "
                       f"{excess:.1e} of its cap over it; raise swing_factor or torque_factor")


def _band_program(planner, G_v, g_v, A_c, b_c) -> tuple[np.ndarray, float]:
    """Least ``V`` with ``G_v w + g_v <= V`` and ``A_c w <= b_c`` under the planner's conditions (HiGHS)."""

    size = planner.size
    scale = np.maximum(np.abs(np.vstack([G_v, A_c])).max(axis=0), 1e-300)  # columns of unit size, for HiGHS
    A_ub = np.vstack([np.hstack([G_v / scale, -np.ones((len(g_v), 1))]),
                      np.hstack([A_c / scale, np.zeros((len(b_c), 1))])])
    eq = planner.conditions
    res = linprog(np.r_[np.zeros(size), 1.0], A_ub=A_ub, b_ub=np.concatenate([-g_v, b_c]),
                  A_eq=np.array([np.r_[c.row / scale, 0.0] for c in eq]) if eq else None,
                  b_eq=np.array([c.value for c in eq]) if eq else None,
                  bounds=[(None, None)] * size + [(0, None)], method="highs",
                  options={"primal_feasibility_tolerance": LP_FEASIBILITY})
    if res.status != 0:
        raise FlatarmError(f"the band-robust plan's linear program failed: {res.message}")
    return res.x[:size] / scale, float(res.x[-1])


class _Caps:
    """The band plan's capped quantities, each over its cap, as polynomials in v linear in the free coefficients.

    Passive angles (cap ``swing_factor`` x the plain plan's continuous peak), motor torques (``torque_factor`` x its
    continuous peak) and, with ``accel_cap``, the motors' accelerations."""

    def __init__(self, plain, planner, band: RobustBand):

        n_a, n_p, self.accel = plain.arm.n_motors, plain.arm.n_passive, band.accel_cap is not None
        self.caps, self.width = np.ones(n_p + n_a + (n_a if self.accel else 0)), 1
        _, cols, values = _turns(self.polynomials(plain))
        peak = np.array([np.abs(values[cols == i]).max() for i in range(self.caps.size)])  # the ends are in each
        self.caps = np.repeat([band.swing_factor * peak[:n_p].max(), band.torque_factor * peak[n_p:n_p + n_a].max(),
                               band.accel_cap or 1.0], [n_p, n_a, n_a if self.accel else 0])
        self.width = self.polynomials(plan_from(planner, np.ones(planner.size))).shape[1]  # every free term's
        base, G = linearised(planner, lambda p: self.polynomials(p).reshape(-1))
        self.base, self.G = base.reshape(self.caps.size, -1), G.reshape(self.caps.size, self.width, -1)

    def polynomials(self, plan) -> np.ndarray:
        """Each capped quantity of ``plan`` over its cap, coefficients in v (at least ``width``), shape (Q, d)."""

        n_a = plan.arm.n_motors
        rows = [*plan.q_poly()[n_a:], *plan.torque_poly(), *(plan.q_poly(2)[:n_a] if self.accel else [])]
        return pad_rows([*rows, np.zeros(self.width)])[:-1] / self.caps[:, None]

    def rows(self, v, cols) -> tuple[np.ndarray, np.ndarray]:
        """Rows (N, size) and constants (N,) of quantity ``cols[i]`` at normalised time ``v[i]``, both shape (N,)."""

        V = powers(v, self.width - 1)  # (N, d)
        return np.einsum("nd,nds->ns", V, self.G[cols]), np.einsum("nd,nd->n", V, self.base[cols])


def _turns(coef: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where (v), in which row and what value each polynomial row (Q, d) has at its turns in [-1, 1] and its ends."""

    (count, d), u = coef.shape, np.linspace(-1.0, 1.0, CAP_PROBES)
    y = polyval_rows(coef, u)
    vertex, cols, values = local_extrema(lambda x: polyval_rows(coef, x), u, y)
    slope, bend = (np.pad(polyder_rows(coef, k), ((0, 0), (0, k)))[cols] for k in (1, 2))
    at = lambda rows, x: np.einsum("nd,nd->n", powers(x, d - 1), rows)  # row i at x[i]
    v = vertex
    with np.errstate(divide="ignore", invalid="ignore"):  # a flat turn's nan is not ``better`` below
        for _ in range(2):  # Newton on the slope: the parabola's vertex is off by up to 1e-7 of a cap here
            v = np.clip(v - at(slope, v) / at(bend, v), -1.0, 1.0)
    polished = at(coef[cols], v)
    better = np.abs(polished) >= np.abs(values)  # else Newton wandered off: the parabola's vertex
    ends, end_cols = np.repeat([0, CAP_PROBES - 1], count), np.tile(np.arange(count), 2)
    return (np.r_[np.where(better, v, vertex), u[ends]], np.r_[cols, end_cols],
            np.r_[np.where(better, polished, values), y[ends, end_cols]])
