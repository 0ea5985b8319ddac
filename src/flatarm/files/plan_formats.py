"""One registry of the formats a plan is exported in (``flatarm export-plan``), and the one function that writes any
of them from a scenario: CSV, ROS 2 ``JointTrajectory`` (YAML, MCAP), a header-only C99 evaluator, a quintic cam
table."""

from __future__ import annotations

import warnings
from pathlib import Path

from ..base.errors import FlatarmError
from .c_header import write_c
from .cam_table import write_poly5
from .trajectory import JointFrame, Provenance, check_flatarm_frame, write_csv, write_mcap, write_ros2_yaml

#: Writers ``(path, plan, *, provenance, ...)`` by format name, in the order of the help.
PLAN_WRITERS = {"csv": write_csv, "ros2-yaml": write_ros2_yaml, "mcap": write_mcap, "c": write_c,
                "poly5": write_poly5}
#: Every format.
PLAN_FORMATS = tuple(PLAN_WRITERS)
#: Formats sampled at a rate (the others hold the plan at any time).
SAMPLED_FORMATS = ("csv", "ros2-yaml", "mcap")
#: The format whose segments follow the plan within a tolerance.
TOLERANCE_FORMATS = ("poly5",)


def write_plan(path: str | Path, fmt: str, scenario, plan, *, version: str, rate: float | None = None,
               tolerance: float | None = None) -> Path:
    """A scenario's plan as a trajectory file of format ``fmt``, with its provenance.

    Parameters
    ----------
    path : str or Path
        The file, written atomically.
    fmt : str
        One of :data:`PLAN_FORMATS`.
    scenario : Scenario
        Its name, arm, model file's joint frame and gravity (the torques a vertical arm needs).
    plan : Plan
        The scenario's plan.
    version : str
        flatarm's version, in the file's provenance.
    rate : float, optional
        Samples per second (Hz) of the :data:`SAMPLED_FORMATS` (each writer's default when None).
    tolerance : float, optional
        Largest position deviation (rad) of ``poly5``'s segments (its default when None).

    Returns
    -------
    Path
        The file written.

    Warns
    -----
    UserWarning
        When the scenario has nonlinear joint torques: they are not in the plan, so an arm with them will not follow
        the exported motion exactly.
    """
    if fmt not in PLAN_WRITERS:
        raise FlatarmError(f"format = {fmt!r} must be one of {PLAN_FORMATS}")
    if scenario.joint_torques:
        names = ", ".join(name for name, _ in scenario.joint_torques)
        warnings.warn(f"the scenario's joint torques ({names}) are not in the plan: an arm with them will not "
                      "follow the exported motion exactly", stacklevel=2)
    options = dict(provenance=Provenance(scenario.name, scenario.arm.name, version))
    frame = JointFrame.of(scenario.model, scenario.arm.n_links)
    if fmt in SAMPLED_FORMATS:
        options["frame"] = frame
    else:
        check_flatarm_frame(frame, fmt)
    if fmt not in TOLERANCE_FORMATS:
        options.update(gravity_m_s2=scenario.gravity_m_s2, links=scenario.arm.links)
    if rate is not None:
        options["rate"] = rate
    if tolerance is not None:
        options["tolerance"] = tolerance
    return PLAN_WRITERS[fmt](path, plan, **options)


__all__ = ["PLAN_FORMATS", "PLAN_WRITERS", "SAMPLED_FORMATS", "TOLERANCE_FORMATS", "write_plan"]
