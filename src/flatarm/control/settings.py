"""The controller's settings, served from the control layer: the record lives in :mod:`flatarm.model.control_settings`.

The record is plain (numbers, checked where it is built), so the scenario
record (:class:`flatarm.model.scenario.Scenario`, its ``[control]`` table)
holds it in the model layer; what needs the arm's drive (the rate against its
highest natural frequency) is checked by :meth:`ControlSettings.check` when a
:class:`flatarm.control.Controller` is built.
"""

from __future__ import annotations

from ..model.control_settings import (
    DEFAULT_DECAY_RATES,
    FEEDFORWARDS,
    ControlSettings,
    ControlSettingsError,
)

__all__ = ["DEFAULT_DECAY_RATES", "FEEDFORWARDS", "ControlSettings", "ControlSettingsError"]
