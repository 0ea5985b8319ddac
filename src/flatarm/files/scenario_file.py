"""Scenario files: a :class:`~flatarm.model.scenario.Scenario` read from TOML and written back.

A scenario file (and every shipped preset, see ``flatarm/presets/*.toml``)
has this form; every key is checked and an unknown key is an error::

    name = "paper"
    description = "..."

    [arm]
    inertias_kg_m2 = [9.8e-3, 5.3e-4, 3.5e-5]   # I_i*, eq. (1); or [[arm.links]]
    lengths_m = [0.13, 0.13, 0.08]              # a_i (last: joint to tip)
    back_lengths_m = [0.0, 0.01, 0.08]          # outline behind each joint
    n_passive = 1

    [spring]
    stiffness_nm_per_rad = 2.6e-3               # one value or one per passive joint
    damping_ratio = 0.03                        # or damping_nm_s_per_rad
    linear_range_rad = 2.5                      # optional, warn beyond it

    [motion]
    tf_s = 0.6
    start_rad = [0.0, -1.0471975511965976, 0.0] # or start_tip_m = [x, y]
    end_rad = [3.141592653589793, 0.7853981633974483, 0.0]
    smoothness = [5, 2]
    damping_model = "exact"

A feedback controller around the plan (``motion = 'closed-loop'``, ``flatarm
control``; every key optional, these are the defaults)::

    [control]
    rate_hz = 1000.0                            # at least twice the arm's highest natural frequency
    delay_samples = 1                           # computation delay, 0 to 100 samples
    encoder_counts = 16384                      # counts per revolution: one for every joint, or one per joint
    noise_rad = 0.0                             # reading noise (std, rad) and its seed
    seed = 0
    settle_tolerance_rad = 1e-3
    # decay_rate_per_s = 15.0                   # default by drive (torque 15/s, servo 20/s)
    feedforward = "continuous"                  # or "held"
    estimate_spring = true

    [control.weights]                           # optional: Bryson's rule without it
    state = [1e6, 1e6, 1e8, 1e3, 1e3, 1e5]      # on (q, dq): a diagonal or a 2n x 2n matrix
    torque = [50.0, 50.0]                       # on the motors' input: a diagonal or a square matrix

Link mass properties instead of inertias: one ``[[arm.links]]`` table per
link with ``mass_kg``, ``counterbalance_mass_kg``, ``inertia_cog_kg_m2``,
``length_m``, ``cog_distance_m``, ``counterbalance_distance_m``; and
``enforce_mass_conditions = false`` in ``[arm]`` to accept unbalanced data.
A tip target ``start_tip_m`` takes ``start_elbow = "ccw" | "cw"`` and, for a
three-motor arm, ``start_orientation_rad`` (likewise for ``end``).

Reading never plans: a motion the file cannot plan is refused when it is
planned (:func:`flatarm.plan`), naming the file's ``[motion]`` table.  A key
read into a record under its own name (or the one its table's ``RECORD``
gives, :mod:`flatarm.files.schema`) is copied both ways by ``_copied`` and
``_written``; what a file says otherwise (the arm, the ends, the joint
torques, the plane) is built here, and written back as the schema's model of
it (:func:`scenario_to_dict`, keys at their defaults left out).
"""

from __future__ import annotations

from dataclasses import fields, replace
from importlib import resources
from pathlib import Path

import numpy as np
import tomli_w

from ..base.errors import ConfigError, FlatarmError
from ..base.io import read_toml
from ..model.arm import Arm, LinkMass, Outline
from ..model.control_settings import ControlSettings
from ..model.kinematics import inverse_kinematics
from ..model.limits import Limits, MotorLine
from ..model.parameters import check_gravity
from ..model.scenario import RobustBand, Scenario, Via  # Scenario: read from here too, where it lived before
from .model_import import arm_from_table
from .obstacles_file import obstacles_from_config
from .outlines_file import outlines_from_config
from .schema import (
    ControlTable,
    LimitsTable,
    LinkTable,
    MotionTable,
    MotorTable,
    ObstacleTable,
    RobustnessTable,
    ScenarioFile,
    SpringTable,
    ViaTable,
    scenario_model,
    validated,
)

PRESETS = ("paper", "prototype", "paper-table1", "paper-cell")
#: ``[spring]`` keys of the nonlinear joint torques: key -> (torque's name, its one parameter), in the order of
#: ``Scenario.joint_torques`` (see :data:`flatarm.dynamics.joint_torques.JOINT_TORQUES`).
JOINT_TORQUE_KEYS = {"coulomb_friction_nm": ("coulomb_friction", "torque_nm"),
                     "stiffening_per_rad2": ("stiffening_spring", "beta_per_rad2"),
                     "stops_rad": ("hard_stops", "stops_rad")}


def preset_path(name: str) -> Path:
    """Path of a shipped preset TOML file."""
    if name not in PRESETS:
        raise ConfigError(f"preset = {name!r} must be one of {PRESETS}")
    return Path(str(resources.files("flatarm") / "presets" / f"{name}.toml"))


def load_preset(name: str) -> Scenario:
    """Load a shipped preset: ``paper`` (Tables 1-2, eq. 20), ``prototype`` (section 6), ``paper-table1``, or
    ``paper-cell`` (the paper's arm in a work cell with a post its default motion strikes, and limits).

    Examples
    --------
    >>> s = load_preset("paper")
    >>> s.tf, s.arm.n_links, s.arm.n_passive, s.arm.stiffness
    (0.6, 3, 1, (0.0026,))
    """
    return load_scenario(preset_path(name))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; errors name the file and the key."""
    path = Path(path)
    data = read_toml(path)
    return scenario_from_dict(data, where=str(path), base_dir=path.parent)


def scenario_from_dict(data: dict, *, where: str = "<config>", base_dir: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document (see the module docstring); it plans nothing.

    The document is validated by :class:`flatarm.files.schema.ScenarioFile`; errors
    name ``where``, the table and the key (and, once it is planned, the motion's, ``where [motion]``).
    """
    base_dir = base_dir or Path.cwd()
    doc = validated(scenario_model(data), data, where=where)
    imported = _imported(doc, where, base_dir)
    arm, back = (imported.arm, [0.0] * imported.arm.n_links) if imported else _arm_from(doc, where)
    if doc.arm.outlines:
        arm = replace(arm, outlines=outlines_from_config(doc.arm.outlines, arm, back, where=f"{where} [arm.outlines]",
                                                         base_dir=base_dir))
    motion, robustness = doc.motion, doc.motion.robustness
    ends = {end: _end_from(arm, motion, end, f"{where} [motion]") for end in ("start", "end")}
    try:
        via = tuple(Via(**{**_copied(v, Via), "label": v.name or f"via {k + 1}"}) for k, v in enumerate(motion.via))
    except FlatarmError as exc:
        raise ConfigError(f"{where} [motion] via: {exc}") from None
    scenario = Scenario(
        **_copied(doc, Scenario, skip=("arm", "limits", "obstacles", "control")),  # name, description
        **_copied(doc.spring, Scenario, skip=("damping_ratio",)),  # linear_range
        **_copied(motion, Scenario, skip=("via",)),  # tf, smoothness, damping_model
        arm=arm, q_start=ends["start"], q_end=ends["end"], via=via,
        damping_ratio=_damping_ratio(doc.spring, imported),
        obstacles=obstacles_from_config(doc.obstacles, where=f"{where} [obstacles]", base_dir=base_dir),
        limits=_limits_from(doc.limits, arm, f"{where} [limits]", imported),
        robust_order=robustness.order or 0 if robustness else 0,
        robust_band=_robust_band_from(robustness, f"{where} [motion] robustness"),
        robust_drive=robustness.drive if robustness else "servo",
        joint_torques=_joint_torques_from(doc.spring, imported, where),
        gravity_m_s2=_gravity_from(doc.environment, arm, where, imported, "environment" in doc.model_fields_set),
        control=_control_from(doc.control, arm, f"{where} [control]"),
        model=imported,
    )
    return scenario.as_read_from(where)  # the motion is checked when planned: its errors then name the file


def _copied(table, record_type, *, skip=()) -> dict:
    """``{attribute: value}`` of the keys of a validated ``table`` that ``record_type`` (a dataclass) holds, under
    their own name or the one ``table.RECORD`` gives (lists as tuples), but those in ``skip``."""
    names = {f.name for f in fields(record_type)}
    pairs = ((key, table.RECORD.get(key, key)) for key in type(table).model_fields if key not in skip)
    return {attr: _frozen(getattr(table, key)) for key, attr in pairs if attr in names}


def _frozen(value):
    return tuple(_frozen(v) for v in value) if isinstance(value, list) else value


def _robust_band_from(robustness, where: str) -> RobustBand | None:
    """The band-robust plan's settings of ``[motion] robustness = {band = ...}``, or None."""
    if robustness is None or robustness.band is None:
        return None
    try:
        return RobustBand(*robustness.band, **_copied(robustness, RobustBand))
    except FlatarmError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _imported(doc, where: str, base_dir: Path):
    """The model of ``[arm] model_file`` (its arm named as the scenario), or None when the arm is given otherwise."""
    if doc.arm.model_file is None:
        return None

    imported = arm_from_table(doc.arm, doc.spring, where=where, base_dir=base_dir)
    return replace(imported, arm=replace(imported.arm, name=doc.name))


def _gravity_from(environment, arm: Arm, where: str, imported=None, given: bool = True) -> float:
    """Gravity (m/s²) of a validated ``[environment]`` table: 0 in a horizontal plane (where giving it is an error);
    without the table, a model file's gravity in its plane of motion, when it gives one."""
    if imported is not None and imported.gravity_m_s2 is not None and not given:
        if imported.gravity_m_s2 and not arm.links:
            raise ConfigError(f"{where} [arm]: the model file has gravity in the plane of motion "
                              f"({imported.gravity_m_s2:.6g} m/s^2), and link 1's centre off its link axis, which "
                              "flatarm's gravity model cannot take; add [environment] plane = 'horizontal' to ignore "
                              "it")
        return check_gravity(f"{where} [arm] model_file: gravity", imported.gravity_m_s2, ConfigError) \
            if imported.gravity_m_s2 else 0.0
    if environment.plane == "horizontal":
        if "gravity_m_s2" in environment.model_fields_set:  # gravity is normal to the plane: it does no work
            raise ConfigError(f"{where} [environment]: gravity_m_s2 = {environment.gravity_m_s2!r} does nothing in "
                              "plane = 'horizontal' (gravity is normal to it): remove it, or set plane = 'vertical'")
        return 0.0
    check_gravity(f"{where} [environment]: gravity_m_s2", environment.gravity_m_s2, ConfigError)
    if not arm.links:
        raise ConfigError(f"{where} [environment]: plane = 'vertical' needs the links' masses: give the arm as "
                          "[[arm.links]] tables (mass_kg, cog_distance_m, ...), not as inertias")
    return float(environment.gravity_m_s2)


def _control_from(table, arm: Arm, where: str) -> ControlSettings:
    """The controller's settings of a validated ``[control]`` table, their ranges checked, and against the arm: the
    rate at least twice its highest natural frequency, one encoder count or one per joint, weights of its sizes."""
    weights = None if table.weights is None else (table.weights.state, table.weights.torque)
    try:
        settings = ControlSettings(**_copied(table, ControlSettings, skip=("weights",)), weights=weights)
        settings.check(arm.n_links, arm.n_motors, float(max(arm.natural_frequencies)))
    except FlatarmError as exc:
        raise ConfigError(f"{where}: {str(exc).removeprefix('control.')}") from None
    return settings


def _control_table(settings: ControlSettings) -> dict:
    """The ``[control]`` table of the controller's settings (weights: a diagonal one as its vector)."""
    weights = None
    if settings.weights is not None:
        as_written = lambda w: (np.diag(w).tolist() if np.array_equal(w, np.diag(np.diag(w))) else w.tolist())
        weights = {"state": as_written(settings.weights[0]), "torque": as_written(settings.weights[1])}
    return _written(settings, ControlTable, skip=("weights",), weights=weights)


def _limits_from(table, arm: Arm, where: str, imported=None) -> Limits:
    """The limits of a validated ``[limits]`` table, checked against the arm's motor and joint counts; without a
    ``torque_nm``, a model file's torque limits."""
    torque = table.torque_nm if table.torque_nm is not None or imported is None else imported.torque_limits_nm
    try:
        motors = None if table.motors is None else tuple(MotorLine(**_copied(m, MotorLine)) for m in table.motors)
        limits = Limits(**_copied(table, Limits, skip=("torque_nm", "motors")), torque_nm=torque, motors=motors)
        limits.check_arm(arm)
    except FlatarmError as exc:
        raise ConfigError(f"{where}: {str(exc).removeprefix('limits: ')}") from None
    return limits


def _joint_torques_from(spring, imported=None, where: str = "") -> tuple:
    """The ``[spring]`` table's nonlinear torques, as ``Scenario.joint_torques`` (without its Coulomb friction, a
    model file's: one value for every passive joint)."""
    friction = spring.coulomb_friction_nm
    if friction is None and imported is not None and imported.coulomb_friction_nm:
        if len(set(imported.coulomb_friction_nm)) > 1:
            raise ConfigError(f"{where} [arm]: the model file's passive joints have the Coulomb friction "
                              f"{list(imported.coulomb_friction_nm)} N m; flatarm's is one value for all: give "
                              "[spring] coulomb_friction_nm")
        friction = imported.coulomb_friction_nm[0]
    values = {**{key: getattr(spring, key) for key in JOINT_TORQUE_KEYS}, "coulomb_friction_nm": friction}
    return tuple((name, ((parameter, values[key]),)) for key, (name, parameter) in JOINT_TORQUE_KEYS.items()
                 if values[key])


def _damping_ratio(spring, imported=None) -> float | None:
    """The damping ratio to keep (None when damping coefficients are given, or a model file's; else 0)."""
    if spring.damping_nm_s_per_rad is not None or (imported is not None and spring.damping_ratio is None):
        return None
    return 0.0 if spring.damping_ratio is None else spring.damping_ratio


def _arm_from(doc, where: str) -> tuple[Arm, list[float]]:
    """The arm of a validated scenario document, and the outline lengths behind each joint (m)."""
    spring, table = doc.spring, doc.arm
    stiffness, damping, zeta = spring.stiffness_nm_per_rad, spring.damping_nm_s_per_rad, _damping_ratio(spring)
    n_passive = table.n_passive or len(stiffness)
    if n_passive > 1 and len(stiffness) == 1:
        stiffness = stiffness * n_passive
    try:
        if table.links is not None:  # outlines behind the joints: to the counterweights unless back_lengths_m says
            links = [LinkMass(**_copied(t, LinkMass)) for t in table.links]
            back = table.back_lengths_m or [link.counterbalance_distance for link in links]
            arm = Arm.from_links(links, stiffness, damping=damping, damping_ratio=zeta, name=doc.name,
                                 outlines=[Outline.segment(b, link.length) for b, link in zip(back, links)],
                                 enforce_mass_conditions=table.enforce_mass_conditions)
            if arm.n_passive != n_passive:
                raise ConfigError(f"{where} [arm]: n_passive = {n_passive} needs one stiffness_nm_per_rad or "
                                  f"{n_passive}, got {len(stiffness)}")
            return arm, back
        back = table.back_lengths_m or [0.0] * len(table.inertias_kg_m2)
        arm = Arm.from_inertias(table.inertias_kg_m2, stiffness, damping=damping, damping_ratio=zeta,
                                lengths=table.lengths_m, back_lengths=back, n_passive=n_passive, name=doc.name)
        return arm, back
    except ConfigError:
        raise
    except FlatarmError as exc:
        raise ConfigError(f"{where} [arm]: {exc}") from None


def _end_from(arm: Arm, motion, end: str, where: str) -> tuple[float, ...]:
    """Joint angles of the motion's start or end: given, or by inverse kinematics of a tip target."""
    angles = getattr(motion, f"{end}_rad")
    if angles is not None:
        if len(angles) != arm.n_links:
            raise ConfigError(f"{where}: {end}_rad = {angles} needs {arm.n_links} values (one per joint)")
        return tuple(angles)
    try:
        q = inverse_kinematics(arm, getattr(motion, f"{end}_tip_m"), elbow=getattr(motion, f"{end}_elbow"),
                               orientation=getattr(motion, f"{end}_orientation_rad"))
    except FlatarmError as exc:
        raise ConfigError(f"{where}: {end}_tip_m: {exc}") from None
    return tuple(q.tolist())


def scenario_to_dict(scenario: Scenario) -> dict:
    """The TOML document (as a dict) that :func:`scenario_from_dict` reads back into ``scenario``.

    The document is the schema's model of the scenario (:class:`flatarm.files.schema.ScenarioFile`, checked as
    a file is) with the keys at their defaults left out.  The arm is written by its inertias ``I_i*`` (by its
    links' masses when built from them, as gravity needs them); outlines that are not the plain segment of their
    link as ``[[arm.outlines]]`` polygons; tip targets as the joint angles they were solved into.
    """
    s, arm = scenario, scenario.arm
    spring = {"stiffness_nm_per_rad": arm.stiffness, **_written(s, SpringTable, skip=("damping_ratio",)),
              **{key: dict(s.joint_torques).get(name, ((None, None),))[0][1]
                 for key, (name, _) in JOINT_TORQUE_KEYS.items()}}
    spring.update({"damping_ratio": s.damping_ratio} if s.damping_ratio is not None
                  else {"damping_nm_s_per_rad": arm.damping})
    motion = {**_written(s, MotionTable, skip=("via",)), "start_rad": s.q_start, "end_rad": s.q_end,
              "via": [_written(v, ViaTable) for v in s.via], "robustness": _robustness_table(s)}
    doc = {**_written(s, ScenarioFile, skip=("arm", "limits", "obstacles", "control")), "arm": _arm_table(arm),
           "spring": spring, "motion": motion,
           "limits": _written(s.limits, LimitsTable, motors=[_written(m, MotorTable) for m in s.limits.motors or ()]),
           "environment": {"plane": "vertical", "gravity_m_s2": s.gravity_m_s2} if s.gravity_m_s2 else {},
           "control": _control_table(s.control),
           "obstacles": [_written(o, ObstacleTable) for o in s.obstacles]}
    return validated(ScenarioFile, _listed(doc), where=f"scenario {s.name!r}").model_dump(exclude_defaults=True)


def _written(record, model, *, skip=(), **given) -> dict:
    """``{key: value}`` of the keys of ``model`` (a schema table) that ``record`` (a dataclass) holds, under their
    own name or the one ``model.RECORD`` gives, but those in ``skip``; then ``given``; None and empty values left
    out (the schema's defaults)."""
    names = {f.name for f in fields(record)}
    pairs = ((key, model.RECORD.get(key, key)) for key in model.model_fields if key not in skip)
    out = {key: getattr(record, attr) for key, attr in pairs if attr in names} | given
    return {key: value for key, value in out.items() if value is not None and value != [] and value != {}}


def _listed(value):
    """``value`` with its tuples as lists, as the schema (and TOML) has them."""
    if isinstance(value, dict):
        return {k: _listed(v) for k, v in value.items() if v is not None}
    return [_listed(v) for v in value] if isinstance(value, (list, tuple)) else value


def _robustness_table(s: Scenario) -> dict | None:
    """The ``[motion] robustness`` table of a scenario, or None for the plain flat plan."""
    if s.robust_order:
        return {"order": s.robust_order, "drive": s.robust_drive}
    if s.robust_band:
        return {"band": [s.robust_band.low, s.robust_band.high], **_written(s.robust_band, RobustnessTable),
                "drive": s.robust_drive}
    return None


def _arm_table(arm: Arm) -> dict:
    """The ``[arm]`` table of an arm: its inertias and lengths, or its links' masses; its shaped outlines."""
    back = [o.back for o in arm.outlines]
    shaped = [{"link": i + 1, "polygon_m": o.points} for i, (o, b, a) in enumerate(zip(arm.outlines, back, arm.lengths))
              if o != Outline.segment(b, a)]
    if arm.links:  # the masses gravity needs (the inertias follow from them)
        counterweights = [x.counterbalance_distance for x in arm.links]
        return {"links": [_written(x, LinkTable) for x in arm.links], "enforce_mass_conditions": False,
                "back_lengths_m": None if back == counterweights else back, "outlines": shaped}
    return {"inertias_kg_m2": arm.inertias, "lengths_m": arm.lengths, "back_lengths_m": back,
            "n_passive": arm.n_passive, "outlines": shaped}


def scenario_to_toml(scenario: Scenario) -> str:
    """A scenario file (TOML text) that :func:`load_scenario` reads back into an equal scenario."""
    return tomli_w.dumps(scenario_to_dict(scenario))


__all__ = ["JOINT_TORQUE_KEYS", "PRESETS", "Outline", "Scenario", "load_preset", "load_scenario", "preset_path",
           "scenario_from_dict", "scenario_to_dict", "scenario_to_toml"]
