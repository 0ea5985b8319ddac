"""Plans: the constraint-based flat planner (:mod:`.planner`), plans and their torques (:mod:`.plans`), via points,
robustness to the spring's error (:mod:`.robust`), its bounds over every plan (:mod:`.bounds`) and input shapers."""

from ..base.deprecation import moved_names
from .plans import Plan, inverse_kinematics, plan_motion

__all__ = ["Plan", "inverse_kinematics", "plan_motion"]
__getattr__ = moved_names(__name__, "flatarm.planning.plans")
