"""What ``flatarm min-time`` and ``flatarm experiment identify`` write: a designed or identified scenario as a scenario
file, the drive profile of the shortest motion, and its summary.

Writers only: the records come from the analysis and bench layers; every file is written atomically
(:mod:`flatarm.base.io`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..base.io import write_json, write_text
from .drive_profile import write_drive_profile
from .scenario_file import scenario_to_toml

#: Files of ``flatarm min-time --out``: the drive profile, the summary and (degree 0) the scenario file.
MIN_TIME_FILES = {"drive": "drive.csv", "summary": "min_time.json", "design": "design.toml"}


def write_scenario_file(path: str | Path, scenario) -> Path:
    """``scenario`` as a scenario file (TOML) that :func:`flatarm.files.scenario_file.load_scenario` reads back equal.

    Returns
    -------
    Path
        The file written (atomically).
    """
    return write_text(path, scenario_to_toml(scenario))


def write_min_time_files(out: str | Path, scenario, result, summary: dict, *, extra_terms: int = 0) -> dict:
    """``drive.csv``, ``min_time.json`` and, for the scenario's own polynomial, ``design.toml`` into ``out``.

    Parameters
    ----------
    out : str or Path
        The folder (made if missing).
    scenario : Scenario
        The scenario searched.
    result : flatarm.analysis.min_time.MinTime
        Its shortest motion: ``tf``, ``stiffness`` (N m/rad) and ``plan``.
    summary : dict
        ``result.summary()`` and what the command adds; not changed.
    extra_terms : int
        Free coefficients per flat output of the plan: only with 0 is the plan the scenario's own polynomial, which
        a scenario file (``design.toml``: the scenario at the shortest tf and its stiffness) reproduces.

    Returns
    -------
    dict
        ``summary`` with ``drive_file`` (and ``design_file``): the paths written, as strings; also what
        ``min_time.json`` holds.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = dict(summary)
    summary["drive_file"] = str(write_drive_profile(out / MIN_TIME_FILES["drive"], scenario, result.plan)[0])
    if extra_terms == 0:
        design = scenario.with_changes(tf=result.tf, stiffness=result.stiffness)
        summary["design_file"] = str(write_scenario_file(out / MIN_TIME_FILES["design"], design))
    write_json(out / MIN_TIME_FILES["summary"], summary)
    return summary


def write_identified_scenario(path: str | Path, scenario, fit, source: str | Path) -> Path:
    """A run's scenario with the identified spring and damper (and inertia) as a scenario file, to re-plan with.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    fit : flatarm.bench.records.Identification
        ``stiffness_nm_per_rad``, ``damping_nm_s_per_rad`` and (with ``--fit-inertia``) ``inertia_kg_m2``.
    source : str or Path
        The run folder, named in the file's description.

    Returns
    -------
    Path
        The file written (atomically).
    """
    arm = scenario.arm.with_spring(fit.stiffness_nm_per_rad, damping=fit.damping_nm_s_per_rad)
    if fit.inertia_kg_m2 is not None:
        arm = arm.with_last_link_inertia(fit.inertia_kg_m2)
    identified = replace(scenario, arm=arm, damping_ratio=None, name=f"{scenario.name}-identified",
                         description=f"{scenario.description} Spring and damper identified from {source}.")
    return write_scenario_file(path, identified)


__all__ = ["MIN_TIME_FILES", "write_identified_scenario", "write_min_time_files", "write_scenario_file"]
