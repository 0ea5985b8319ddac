"""Motions: the exact linear response, ODE, stick-slip, servo and vertical-plane models, and figures of merit."""

from ..base.deprecation import moved_names
from .simulation import ClosedFormMotion, SimulationResult, SpringRangeWarning, simulate, simulate_ode

__all__ = ["ClosedFormMotion", "SimulationResult", "SpringRangeWarning", "simulate", "simulate_ode"]
__getattr__ = moved_names(__name__, "flatarm.dynamics.simulation")
