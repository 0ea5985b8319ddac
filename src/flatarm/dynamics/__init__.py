"""Motions: the exact linear response, ODE, stick-slip, servo and vertical-plane models, and figures of merit.

The Motion contract is :mod:`flatarm.dynamics.base`; :mod:`flatarm.dynamics.models` is the one registry of motion
models and :func:`~flatarm.dynamics.models.make_motion` the one place that chooses among them.
"""

from ..base.deprecation import moved_names
from .simulation import ClosedFormMotion, SimulationResult, SpringRangeWarning, simulate, simulate_ode

__all__ = ["ClosedFormMotion", "SimulationResult", "SpringRangeWarning", "simulate", "simulate_ode"]

#: The homes of the names the old module ``flatarm.dynamics`` (now a package) had, in the order they are looked in.
_OLD_HOMES = [moved_names(__name__, home) for home in ("flatarm.dynamics.simulation", "flatarm.dynamics.base",
                                                        "flatarm.dynamics.closed_form")]


def __getattr__(name: str):
    for serve in _OLD_HOMES:
        try:
            return serve(name)
        except AttributeError:
            continue
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
