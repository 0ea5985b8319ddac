"""Plans: :func:`plan` (a scenario's plan, :mod:`.scenario_plan`), the constraint-based flat planner
(:mod:`.planner`), plans and their torques (:mod:`.plans`), via points, robustness to the spring's error
(:mod:`.robust`), its bounds over every plan (:mod:`.bounds`) and input shapers."""

from ..base.deprecation import moved_names
from ..model.scenario import register_planner
from .plans import Plan, inverse_kinematics, plan_motion
from .scenario_plan import plan

register_planner(plan)  # what the deprecated Scenario.plan() calls: the model layer imports nothing above it

__all__ = ["Plan", "inverse_kinematics", "plan", "plan_motion"]
__getattr__ = moved_names(__name__, "flatarm.planning.plans")
