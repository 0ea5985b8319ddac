"""Lower bounds on the worst residual any plan can have: valid against real plans, converged, consistent."""

import numpy as np
import pytest

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.planning.bounds import least_limit, least_worst_v

BAND = (-0.3, 0.3)


def _swing(plan):
    t = np.linspace(0.0, plan.tf, 20001)
    return float(np.abs(plan.q(t)[:, -1]).max())


@pytest.fixture(scope="module")
def residuals():
    """``residuals(key, scenario, command, band, drive)``: the command's residual (rad) on each of the bound's own
    ``BAND_SAMPLES`` perturbed arms over ``band``, by the drive's own model (``sensitivity.residual``, an integration),
    each ``key`` integrated once in the module: the rigid reference of V is the same for every plan of a drive, and
    the EI command's residuals serve both conventions."""
    from flatarm.analysis.sensitivity import perturbed_arm, residual
    from flatarm.planning.bounds import BAND_SAMPLES

    done = {}

    def get(key, scenario, command, band, drive="servo"):
        if key not in done:
            done[key] = [residual(command, perturbed_arm(scenario.arm, stiffness_error=float(e)), drive, scenario)
                         for e in np.linspace(*band, BAND_SAMPLES)]
        return done[key]

    return get


def test_the_moments_the_bound_rests_on_hold_for_the_plain_plan(paper):
    # integral q dt = 0 and integral t q dt = J delta / k for the passive joint of any rest-to-rest plan
    plan = flatarm.plan(paper)
    x, w = np.polynomial.legendre.leggauss(200)
    t, w = 0.5 * paper.tf * (x + 1), 0.5 * paper.tf * w
    q = plan.q(t)[:, 2]
    J, k = paper.arm.link_inertias[-1], paper.arm.stiffness[0]
    delta = sum(paper.q_end[:2]) - sum(paper.q_start[:2])
    assert abs(w @ q) < 1e-12
    assert w @ (t * q) == pytest.approx(J * delta / k, rel=1e-10)


@pytest.mark.parametrize("drive", ["servo", "torque"])
@pytest.mark.parametrize("kind", ["plain", "order 1", "band"])
def test_no_real_plan_beats_the_bound_at_its_own_swing(paper, kind, drive, residuals):
    from flatarm.analysis.sensitivity import rigid_motor
    from flatarm.planning.robust import RobustBand, band_robust_plan, robust_plan

    plan = {"plain": lambda: flatarm.plan(paper), "order 1": lambda: robust_plan(paper, 1, drive=drive),
            "band": lambda: band_robust_plan(paper, RobustBand(*BAND), drive=drive)[0]}[kind]()
    bound = least_worst_v(paper, BAND, swing=_swing(plan), drive=drive)
    # V on the bound's own samples, through the drive's own model of the arm: the plan's residual over the rigid
    # plan's, both integrated (sensitivity's V)
    rigid = residuals(("rigid", drive), paper, rigid_motor(paper), BAND, drive)
    worst = max(100.0 * r / ref for r, ref in zip(residuals((kind, drive), paper, plan, BAND, drive), rigid))
    assert bound <= worst * (1 + 1e-6)
    assert bound > 5.0  # and at these swings the goal's 5 % over +-30 % is out of reach


#: The EI command at two natural periods, and the frequency ratios 0.7 to 1.3 as stiffness errors.
EI_BAND = (0.7 ** 2 - 1, 1.3 ** 2 - 1)


def test_no_shaped_command_beats_the_acceleration_bound(paper, residuals):
    from flatarm.analysis.sensitivity import rigid_motor, shaped_motor

    s = paper.with_changes(tf=2 * paper.arm.natural_period)
    ei = shaped_motor(s, "ei")
    peak = float(np.abs(ei(np.linspace(0.0, s.tf, 20001), 2).sum(axis=1)).max())
    bound = least_worst_v(s, EI_BAND, accel=peak)
    rigid = residuals("rigid at 2 periods", s, rigid_motor(s), EI_BAND)  # V against the rigid plan (sensitivity's)
    v = [100.0 * r / ref for r, ref in zip(residuals("ei", s, ei, EI_BAND), rigid)]
    assert bound <= max(v) * (1 + 1e-6)
    assert bound > 5.0


def test_the_bound_converges_with_the_grid_and_its_two_forms_agree(paper):
    fine, coarse = (least_worst_v(paper, BAND, swing=2.0, cells=c) for c in (1200, 300))
    assert abs(coarse - fine) < 2e-3 * fine and fine <= coarse  # piecewise constant: from above
    for kind in ("swing", "accel"):
        limit = least_limit(paper, BAND, 5.0, kind)
        assert least_worst_v(paper, BAND, **{kind: limit}) == pytest.approx(5.0, rel=1e-4)
        assert least_worst_v(paper, BAND, **{kind: 0.5 * limit}) > 5.0


@pytest.mark.parametrize("call, message", [
    (lambda s: least_worst_v(s, BAND), "give exactly one positive limit"),
    (lambda s: least_worst_v(s, BAND, swing=1.0, accel=1.0), "give exactly one positive limit"),
    (lambda s: least_worst_v(s, BAND, swing=-1.0), "give exactly one positive limit"),
    (lambda s: least_worst_v(s, (0.1, 0.3), swing=1.0), r"band = \[0.1, 0.3\] must be stiffness errors"),
    (lambda s: least_limit(s, BAND, 5.0, "torque"), "kind = 'torque' must be one of"),
    (lambda s: least_limit(s, BAND, 0.0, "swing"), "v_pct = 0.0 must be a positive percentage"),
    (lambda s: least_worst_v(s, BAND, accel=10.0, drive="torque"), "the drive-acceleration bound is for the servo"),
])
def test_bad_bound_arguments(paper, call, message):
    with pytest.raises(FlatarmError, match=message):
        call(paper)


def test_the_step_reference_is_a_very_fast_rigid_move(paper):
    from flatarm.analysis.sensitivity import perturbed_arm, residual, rigid_motor
    from flatarm.planning.robust import reference_residuals

    fast = paper.with_changes(tf=0.002)  # a rigid move far shorter than the period: a step
    for drive in ("servo", "torque"):
        for error in (-0.4, 0.5):
            ode = residual(rigid_motor(fast), perturbed_arm(paper.arm, stiffness_error=error), drive, fast)
            assert reference_residuals(paper, [error], "step", drive)[0] == pytest.approx(ode, rel=1e-3)


def test_no_shaped_command_beats_the_bound_in_the_textbook_convention(paper, residuals):
    from flatarm.analysis.sensitivity import shaped_motor
    from flatarm.planning.bounds import BAND_SAMPLES
    from flatarm.planning.robust import reference_residuals

    s = paper.with_changes(tf=2 * paper.arm.natural_period)
    band = EI_BAND
    ei = shaped_motor(s, "ei")
    peak = float(np.abs(ei(np.linspace(0.0, s.tf, 20001), 2).sum(axis=1)).max())
    step = reference_residuals(s, np.linspace(*band, BAND_SAMPLES), "step")
    v = [100 * r / ref for r, ref in zip(residuals("ei", s, ei, band), step)]  # the EI command's, integrated
    bound = least_worst_v(s, band, accel=peak, reference="step")
    assert bound <= max(v) * (1 + 1e-6) and 5.0 < bound < 10.0  # out of reach, if narrowly (6.5 %)
    with pytest.raises(FlatarmError, match="reference = 'impulse' must be one of"):
        least_worst_v(s, band, accel=peak, reference="impulse")
