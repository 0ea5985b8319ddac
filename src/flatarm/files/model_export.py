"""The model-file writers by format: ``flatarm export-model --format mjcf|urdf|sdf``.

Every writer has the signature of :func:`flatarm.files.mjcf.write_model`:
``write_model(path, arm, *, limits=None, gravity_m_s2=0.0, joint_torques=(), timestep=None, provenance="")``
and writes atomically; a format may ignore the options it has no element for (``timestep`` outside MJCF).
"""

from __future__ import annotations

from pathlib import Path

from ..base.errors import FlatarmError
from ..planning import plan
from . import mjcf, sdf, urdf

#: The writer of each format, in the order ``--format`` lists them.
WRITERS = {"mjcf": mjcf.write_model, "urdf": urdf.write_model, "sdf": sdf.write_model}
#: Model formats by name.
MODEL_FORMATS = tuple(WRITERS)


def write_model(path: str | Path, fmt: str, arm, **options) -> Path:
    """Write ``arm`` to ``path`` in format ``fmt`` (one of :data:`MODEL_FORMATS`); ``options`` as the writer's.

    Returns
    -------
    Path
        The file written.
    """
    if fmt not in WRITERS:
        raise FlatarmError(f"format = {fmt!r} must be one of {MODEL_FORMATS}")
    return WRITERS[fmt](path, arm, **options)


def write_scenario_model(path: str | Path, fmt: str, scenario) -> Path:
    """Write a scenario's arm with its limits, gravity and joint torques; in MJCF with the RK4 timestep its plan
    needs (:func:`flatarm.files.mjcf.default_timestep`)."""
    options = dict(limits=scenario.limits, gravity_m_s2=scenario.gravity_m_s2, joint_torques=scenario.joint_torques,
                   provenance=scenario.name)
    if fmt == "mjcf":
        options["timestep"] = mjcf.default_timestep(scenario.arm, plan(scenario))
    return write_model(path, fmt, scenario.arm, **options)


__all__ = ["MODEL_FORMATS", "WRITERS", "write_model", "write_scenario_model"]
