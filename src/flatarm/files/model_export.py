"""The model-file writers by format: ``flatarm export-model --format mjcf|urdf|sdf``.

Every writer has the signature of :func:`flatarm.files.mjcf.write_model`:
``write_model(path, arm, *, limits=None, gravity_m_s2=0.0, joint_torques=(), timestep=None, provenance="")``
and writes atomically; a format may ignore the options it has no element for (``timestep`` outside MJCF).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from ..errors import FlatarmError

#: Model formats by name, in the order ``--format`` lists them.
MODEL_FORMATS = ("mjcf", "urdf", "sdf")
#: The module of :mod:`flatarm.files` that writes each format built so far.
WRITERS = {"mjcf": "mjcf"}


def write_model(path: str | Path, fmt: str, arm, **options) -> Path:
    """Write ``arm`` to ``path`` in format ``fmt`` (one of :data:`MODEL_FORMATS`); ``options`` as the writer's.

    Returns
    -------
    Path
        The file written.
    """
    if fmt not in MODEL_FORMATS:
        raise FlatarmError(f"format = {fmt!r} must be one of {MODEL_FORMATS}")
    if fmt not in WRITERS:
        raise FlatarmError(f"format = {fmt!r}: the {fmt.upper()} writer is not built yet; use one of "
                           f"{tuple(WRITERS)}")
    module = importlib.import_module(f"{__package__}.{WRITERS[fmt]}")
    return module.write_model(path, arm, **options)


def write_scenario_model(path: str | Path, fmt: str, scenario) -> Path:
    """Write a scenario's arm with its limits, gravity and joint torques; in MJCF with the RK4 timestep its plan
    needs (:func:`flatarm.files.mjcf.default_timestep`)."""
    options = dict(limits=scenario.limits, gravity_m_s2=scenario.gravity_m_s2, joint_torques=scenario.joint_torques,
                   provenance=scenario.name)
    if fmt == "mjcf":
        from .mjcf import default_timestep

        options["timestep"] = default_timestep(scenario.arm, scenario.plan())
    return write_model(path, fmt, scenario.arm, **options)


__all__ = ["MODEL_FORMATS", "WRITERS", "write_model", "write_scenario_model"]
