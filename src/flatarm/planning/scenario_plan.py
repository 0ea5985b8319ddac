"""Planning a scenario: :func:`plan`, the one place that chooses the planner a :class:`~flatarm.model.scenario.Scenario`
asks for (the plain flat plan through its via points, a robust plan of an order, or the band-robust plan).

Examples
--------
>>> from flatarm import load_preset
>>> s = load_preset("paper")
>>> p = plan(s)
>>> p.tf, bool(abs(p.q([s.tf])[0] - s.q_end).max() < 1e-9)
(0.6, True)
>>> plan(s.with_robustness(order=1)).arm == s.arm
True
"""

from __future__ import annotations

from ..base.errors import ConfigError, FlatarmError
from ..model.scenario import Scenario
from .plans import Plan, plan_motion
from .robust import band_robust_plan, robust_plan


def plan(scenario: Scenario) -> Plan:
    """Plan a scenario's motion: through its via points, robust to the spring's error if it asks.

    Parameters
    ----------
    scenario : Scenario
        The arm, the motion and how to plan it: ``robust_order`` > 0 plans robust to that order
        (:func:`~flatarm.planning.robust.robust_plan`), a ``robust_band`` the band-robust plan
        (:func:`~flatarm.planning.robust.band_robust_plan`), else the plain flat plan
        (:func:`~flatarm.planning.plans.plan_motion`); the robust ones for ``robust_drive``.

    Returns
    -------
    Plan

    Raises
    ------
    FlatarmError
        When the motion cannot be planned (a via point out of reach, too short a motion for the order, ...).  For
        a scenario exactly as read from its file (:attr:`~flatarm.model.scenario.Scenario.source_file`), a
        :class:`~flatarm.base.errors.ConfigError` naming the file and its ``[motion]`` table.
    """
    try:
        if scenario.robust_order:
            return robust_plan(scenario, scenario.robust_order, drive=scenario.robust_drive)
        if scenario.robust_band:
            return band_robust_plan(scenario, scenario.robust_band, drive=scenario.robust_drive)[0]
        return plan_motion(scenario.arm, scenario.q_start, scenario.q_end, scenario.tf,
                           damping_model=scenario.damping_model, smoothness=scenario.smoothness, via=scenario.via)
    except ConfigError:
        raise
    except FlatarmError as exc:
        where = scenario.source_file
        if not where:
            raise
        raise ConfigError(f"{where} [motion]: {exc}") from None


__all__ = ["plan"]
