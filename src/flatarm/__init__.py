"""flatarm: differentially flat underactuated planar arms with elastic passive joints.

Plan rest-to-rest motions through flat outputs, compute the motor torques
analytically, simulate the joint motion in closed form, measure the area the
links sweep, and run the studies of Boscariol et al.'s paper.

Quick start::

    import flatarm
    scenario = flatarm.load_preset("paper")
    plan = flatarm.plan(scenario)
    result = flatarm.simulate(plan)
    ev = flatarm.evaluate(scenario)
    print(ev.summary()["swept_area_m2"])
"""

from . import control  # noqa: F401 - the closed loop: registers the motion "closed-loop"
from .analysis.evaluate import Evaluation, equivalent_swept_area, evaluate, motion_swept_area
from .analysis.study import Study, load_study, run_study
from .base import deprecation
from .base.errors import ConfigError, FlatarmError, GeometryError, MassConditionError, MeasurementError, ReachError
from .dynamics.merit import figures_of_merit
from .dynamics.models import make_motion
from .dynamics.ode import OdeMotion
from .dynamics.simulation import ClosedFormMotion, SimulationResult, simulate, simulate_ode
from .files.scenario_file import load_preset, load_scenario
from .model.arm import Arm, LinkMass, Outline
from .model.scenario import Scenario
from .planning import plan
from .planning.plans import Plan, inverse_kinematics, plan_motion

deprecation.install()

__version__ = "0.1.0"

__all__ = [
    "Arm", "ClosedFormMotion", "ConfigError", "Evaluation", "FlatarmError", "GeometryError", "LinkMass",
    "MassConditionError", "MeasurementError", "OdeMotion", "Outline", "Plan", "ReachError", "Scenario",
    "SimulationResult", "Study", "equivalent_swept_area", "evaluate", "figures_of_merit", "inverse_kinematics",
    "load_preset", "load_scenario", "load_study", "make_motion", "motion_swept_area", "plan", "plan_motion",
    "run_study", "simulate", "simulate_ode",
]
