"""Moved: the motion seam is now :mod:`flatarm.dynamics.base` (the Motion contract),
:mod:`~flatarm.dynamics.joint_torques`, :mod:`~flatarm.dynamics.ode` and :mod:`~flatarm.dynamics.models` (the
registry and ``make_motion``).

Every name this module had is served from its new home with a :class:`DeprecationWarning`, for one release.
"""

from ..base.deprecation import moved_names

#: Where each name of the old module lives now.
_HOMES = {
    **dict.fromkeys(("Motion", "MOTION_OPTIONS", "FullStateMethods"), "flatarm.dynamics.base"),
    **dict.fromkeys(("DEFAULT_SMOOTHING_RAD_S", "JOINT_TORQUES", "STOP_STIFFNESS_FACTOR", "coulomb_friction",
                     "coulomb_parameters", "exact_friction", "hard_stops", "joint_torque", "stiffening_spring"),
                    "flatarm.dynamics.joint_torques"),
    **dict.fromkeys(("OdeMotion", "MAX_RHS_CALLS"), "flatarm.dynamics.ode"),
    **dict.fromkeys(("ClosedFormMotion", "free_vibration_amplitude"), "flatarm.dynamics.closed_form"),
    **dict.fromkeys(("MOTION_MODELS", "make_motion"), "flatarm.dynamics.models"),
}


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return moved_names(__name__, _HOMES[name])(name)
