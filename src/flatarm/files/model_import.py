"""One entry point to every model-file reader, and a scenario's ``[arm] model_file``.

``read_model_file`` picks the reader by the file's suffix (:data:`READERS`); :func:`arm_from_table` reads the
``model_file`` of a validated ``[arm]`` table, with the scenario's ``[spring]`` overrides, and checks that the
scenario's ``[[arm.outlines]]`` only give the links the file has no outline for.
"""

from __future__ import annotations

from pathlib import Path

from ..base.errors import ConfigError
from .chain import ImportedModel
from .mjcf_reader import read_mjcf
from .sdf_reader import read_sdf
from .urdf import read_urdf

#: Model-file suffixes and the format each is read as.
READERS = {".urdf": "URDF", ".xml": "MJCF", ".mjcf": "MJCF", ".sdf": "SDF"}


def read_model_file(path, *, passive_joints=None, stiffness=None, damping=None,
                    damping_ratio: float | None = None) -> ImportedModel:
    """flatarm's arm of a URDF (``.urdf``), MJCF (``.xml``, ``.mjcf``) or SDF (``.sdf``) file.

    The arguments are :func:`flatarm.files.chain.build_model`'s; see :mod:`flatarm.files.chain` for what is
    accepted and refused.
    """
    path = Path(path)
    fmt = READERS.get(path.suffix.lower())
    if fmt is None:
        raise ConfigError(f"model_file = {str(path)!r}: the suffix must be one of {sorted(READERS)} (URDF, MJCF, SDF)")
    if not path.is_file():
        raise ConfigError(f"model_file = {str(path)!r}: no such file")
    options = dict(passive_joints=passive_joints, stiffness=stiffness, damping=damping, damping_ratio=damping_ratio)
    if fmt == "URDF":

        return read_urdf(path, **options)
    if fmt == "SDF":

        return read_sdf(path, **options)

    return read_mjcf(path, **options)


def arm_from_table(table, spring, *, where: str, base_dir: Path) -> ImportedModel:
    """The model of a validated ``[arm]`` table with a ``model_file`` (relative to ``base_dir``).

    ``[spring]`` overrides the file: its ``stiffness_nm_per_rad``, and its ``damping_ratio`` (on the stiffness
    used) or ``damping_nm_s_per_rad``.
    """
    path = Path(table.model_file)
    path = path if path.is_absolute() else Path(base_dir) / path
    try:
        imported = read_model_file(path, passive_joints=table.passive_joints, stiffness=spring.stiffness_nm_per_rad,
                                   damping=spring.damping_nm_s_per_rad, damping_ratio=spring.damping_ratio)
    except ConfigError as exc:
        text = str(exc)
        raise ConfigError(text if text.startswith(str(path)) else f"{where} [arm]: {text}") from None
    for k, item in enumerate(table.outlines):
        source = imported.outline_sources[item.link - 1] if item.link <= imported.arm.n_links else "none"
        if source != "none":
            what = "flatarm" if source == "flatarm" else "its " + source
            raise ConfigError(f"{where} [arm.outlines] #{k + 1}: link = {item.link}: the model file gives that "
                              f"link's outline ({what} outline); remove this table")
    return imported
