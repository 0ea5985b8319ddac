"""Arm model: inertias, natural frequencies (eq. 4, Table 2), damping (eq. 23), mass conditions."""

import math

import numpy as np
import pytest
from scipy import linalg

from flatarm import Arm, FlatarmError, LinkMass, MassConditionError
from flatarm.model.arm import link_inertias_from_masses, mass_condition_residuals, required_counterbalance_masses

TABLE2_INERTIAS = (9.8e-3, 5.3e-4, 3.5e-5)
LENGTHS = (0.13, 0.13, 0.08)
#: Table 1 as printed.
TABLE1 = [
    LinkMass(2.55e-2, 0.0, 4.5e-5, 0.13, 7.1e-2, 0.0),
    LinkMass(2.55e-2, 1.8e-1, 4.5e-5, 0.13, 7.1e-2, 1e-2),
    LinkMass(8.7e-3, 8.7e-3, 3.5e-5, 0.08, 0.0, 0.08),
]


def eq4_frequency(k, I1, I2, I3):
    """Eq. (4) of the paper (Hz)."""
    return math.sqrt(k * I2 / (I3 * (I2 - I3))) / (2 * math.pi)


@pytest.mark.parametrize("k, table2_hz", [(1.5e-3, 1.1), (5.0e-3, 2.0)])
def test_table2_frequencies(k, table2_hz):
    arm = Arm.from_inertias(TABLE2_INERTIAS, k, lengths=LENGTHS)
    f = arm.natural_frequencies
    assert f.shape == (1,)
    assert f[0] == pytest.approx(eq4_frequency(k, *TABLE2_INERTIAS), rel=1e-12)
    # Table 2 prints one decimal
    assert round(f[0], 1) == table2_hz


def test_frequencies_match_full_joint_space_eigenproblem():
    """Independent method: det(K - w^2 M) = 0 of eq. (2) in joint space, rigid modes dropped."""
    arm = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], lengths=[0.1] * 4)
    w2 = linalg.eigvals(arm.stiffness_matrix, arm.mass_matrix).real
    elastic = np.sort(w2[w2 > 1e-9])
    assert np.sqrt(elastic) / (2 * np.pi) == pytest.approx(arm.natural_frequencies, rel=1e-10)


def test_damping_ratio_eq23():
    arm = Arm.from_inertias(TABLE2_INERTIAS, 2.6e-3, damping_ratio=0.03, lengths=LENGTHS)
    f = eq4_frequency(2.6e-3, *TABLE2_INERTIAS)
    assert arm.damping[0] == pytest.approx(0.03 * 2.6e-3 / (math.pi * f), rel=1e-12)
    assert arm.damping_ratios[0] == pytest.approx(0.03, rel=1e-12)


def test_mass_matrix_is_eq1():
    arm = Arm.from_inertias(TABLE2_INERTIAS, 2.6e-3, lengths=LENGTHS)
    I1, I2, I3 = TABLE2_INERTIAS
    assert np.array_equal(arm.mass_matrix, [[I1, I2, I3], [I2, I2, I3], [I3, I3, I3]])


def test_period_roundtrip_eq24():
    arm = Arm.from_inertias(TABLE2_INERTIAS, 2.6e-3, lengths=LENGTHS)
    k = arm.stiffness_for_period(0.9)
    assert arm.with_spring(k).natural_period == pytest.approx(0.9, rel=1e-12)


#: One period computed two ways (an eigen solve against the closed form of eq. (24)) agrees to rounding: 1e-12 is
#: far above the ~1e-15 they differ by and far below the 3.5 % between eq. (24) and the locked-motor period.
PERIOD_RTOL = 1e-12


def test_stiffness_and_natural_period_convert_by_eq24_both_ways():
    arm = Arm.from_inertias(TABLE2_INERTIAS, 2.6e-3, lengths=LENGTHS)
    _I1, I2, I3 = TABLE2_INERTIAS
    k = np.array([1e-4, 1.5e-3, 2.6e-3, 0.5])
    eq24 = 2 * np.pi * np.sqrt(I3 * (I2 - I3) / (k * I2))
    assert arm.period_at_stiffness(k) == pytest.approx(eq24, rel=PERIOD_RTOL)  # vectorised
    assert [arm.with_spring(x).natural_period for x in k] == pytest.approx(eq24, rel=PERIOD_RTOL)
    assert [arm.stiffness_for_period(T) for T in eq24] == pytest.approx(k, rel=PERIOD_RTOL)
    assert arm.period_at_stiffness(arm.stiffness_for_period(0.9)) == pytest.approx(0.9, rel=PERIOD_RTOL)
    # several passive joints: every spring at k, the lowest mode of the joint-space eigenproblem
    four = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], lengths=[0.1] * 4)
    for x in (1e-3, 7e-3):
        assert four.period_at_stiffness(x) == pytest.approx(four.with_spring(x).natural_period, rel=PERIOD_RTOL)


def test_locked_motor_period_is_the_last_link_on_its_spring_not_eq24():
    """Motors held: ``J3 q3'' + c3 q3' + k3 q3 = 0`` (one passive joint); several: the passive rows of eq. (1)."""
    arm = Arm.from_inertias(TABLE2_INERTIAS, 2.6e-3, damping_ratio=0.03, lengths=LENGTHS)
    J3, k, c = TABLE2_INERTIAS[2], 2.6e-3, arm.damping[0]
    assert arm.locked_period == pytest.approx(2 * np.pi * math.sqrt(J3 / k), rel=PERIOD_RTOL)
    assert arm.locked_damping_ratio == pytest.approx(c / (2 * math.sqrt(k * J3)), rel=PERIOD_RTOL)
    assert arm.locked_period / arm.natural_period == pytest.approx(math.sqrt(TABLE2_INERTIAS[1] / (
        TABLE2_INERTIAS[1] - J3)), rel=PERIOD_RTOL)  # sqrt(I2* / J2): longer than eq. (24)'s
    four = Arm.from_inertias([2e-2, 4e-3, 1e-3, 2e-4], [3e-3, 1e-3], lengths=[0.1] * 4)
    w2 = linalg.eigvals(np.diag(four.stiffness), four.mass_matrix[2:, 2:]).real
    assert four.locked_period == pytest.approx(2 * np.pi / math.sqrt(w2.min()), rel=PERIOD_RTOL)


def test_table1_violates_mass_conditions_and_names_the_counterbalance():
    with pytest.raises(MassConditionError, match=r"link 2.*needs 0\.294"):
        Arm.from_links(TABLE1, 2.6e-3)
    need = required_counterbalance_masses(TABLE1)
    # link 3: its own centre of mass is on its joint (a_G3 = 0) so it needs none
    assert need[2] == 0.0
    # link 2: (m2 a_G2 + m3 a2) / a_c2 with link 3 corrected
    assert need[1] == pytest.approx((2.55e-2 * 7.1e-2 + 8.7e-3 * 0.13) / 1e-2, rel=1e-12)


def test_balanced_links_agree_with_inertias():
    """Both ways of building the model give the same frequencies where they agree."""
    need = required_counterbalance_masses(TABLE1)
    balanced = [LinkMass(L.mass, float(c), L.inertia_cog, L.length, L.cog_distance, L.counterbalance_distance)
                for L, c in zip(TABLE1, need)]
    assert np.max(np.abs(mass_condition_residuals(balanced)[1:])) < 1e-15
    arm_links = Arm.from_links(balanced, 1.5e-3)
    J = link_inertias_from_masses(balanced)
    arm_inertias = Arm.from_inertias(np.cumsum(J[::-1])[::-1], 1.5e-3, lengths=LENGTHS)
    assert arm_links.natural_frequencies == pytest.approx(arm_inertias.natural_frequencies, rel=1e-14)
    # J_3 = I_G3 + m_c3 a_c3^2 (here m_c3 = 0, a_G3 = 0): Table 2's I3* = 3.5e-5
    assert arm_links.inertias[2] == pytest.approx(3.5e-5, rel=1e-12)


def test_table1_inertias_differ_from_table2():
    arm = Arm.from_links(TABLE1, 2.6e-3, enforce_mass_conditions=False)
    assert arm.inertias[2] == pytest.approx(3.5e-5 + 8.7e-3 * 0.08 ** 2, rel=1e-12)
    assert arm.inertias[0] == pytest.approx(4.516841e-3, rel=1e-6)  # Table 2: 9.8e-3


@pytest.mark.parametrize("kwargs, match", [
    (dict(inertias=[9.8e-3, 5.3e-4, 3.5e-5], stiffness=0.0), "stiffness"),
    (dict(inertias=[9.8e-3, 5.3e-4, 3.5e-5], stiffness=float("nan")), "stiffness"),
    (dict(inertias=[9.8e-3, 3.5e-5, 3.5e-5], stiffness=1e-3), r"I_2\*.*must be > .*I_3\*"),
    (dict(inertias=[9.8e-3, 5.3e-4, -1.0], stiffness=1e-3), "inertias"),
    (dict(inertias=[9.8e-3, 5.3e-4, 3.5e-5], stiffness=[1e-3, 1e-3, 1e-3]), "n_passive"),
])
def test_bad_arm_input(kwargs, match):
    with pytest.raises(FlatarmError, match=match):
        Arm.from_inertias(kwargs["inertias"], kwargs["stiffness"], lengths=LENGTHS)


def test_bad_damping_ratio():
    arm = Arm.from_inertias(TABLE2_INERTIAS, 2.6e-3, lengths=LENGTHS)
    with pytest.raises(FlatarmError, match=r"damping_ratio = 1\.5 must be in \[0, 1\)"):
        arm.with_spring(damping_ratio=1.5)


def test_modes_are_solved_once_per_arm(monkeypatch):
    """Issue 23: a plan and its simulation asked for the natural frequencies three times, each an eigenproblem.

    The frozen arm keeps them (read-only); a changed arm (``replace``, ``with_spring``) solves its own.
    """
    import flatarm.model.arm as model

    calls = []
    eigh = model.linalg.eigh
    monkeypatch.setattr(model.linalg, "eigh", lambda *a, **k: calls.append(1) or eigh(*a, **k))
    arm = Arm.from_inertias(TABLE2_INERTIAS, 2.6e-3, damping_ratio=0.03, lengths=LENGTHS)
    calls.clear()
    first = arm.natural_frequencies
    assert (arm.natural_period, arm.damping_ratios[0]) == (1 / first[0], pytest.approx(0.03, rel=1e-12))
    assert len(calls) == 1
    assert arm.locked_period == arm.locked_period and len(calls) == 2
    with pytest.raises(ValueError, match="read-only"):
        arm._modes()[0][0] = 1.0
    ratios = arm.damping_ratios
    ratios[0] = 9.0  # a copy: the arm's own stay
    assert arm.damping_ratios[0] == pytest.approx(0.03, rel=1e-12)
    stiffer = arm.with_spring(4 * 2.6e-3)
    assert stiffer.natural_frequencies[0] == pytest.approx(2 * first[0], rel=1e-12)  # f ~ sqrt(k)
    assert stiffer == Arm.from_inertias(TABLE2_INERTIAS, 4 * 2.6e-3, damping=arm.damping, lengths=LENGTHS)
    assert "_modes_cache" not in repr(arm)
