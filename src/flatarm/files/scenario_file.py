"""Scenarios: an arm, a motion and the planning options, read from TOML.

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

Link mass properties instead of inertias: one ``[[arm.links]]`` table per
link with ``mass_kg``, ``counterbalance_mass_kg``, ``inertia_cog_kg_m2``,
``length_m``, ``cog_distance_m``, ``counterbalance_distance_m``; and
``enforce_mass_conditions = false`` in ``[arm]`` to accept unbalanced data.
A tip target ``start_tip_m`` takes ``start_elbow = "ccw" | "cw"`` and, for a
three-motor arm, ``start_orientation_rad`` (likewise for ``end``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path


from ..base.errors import ConfigError, FlatarmError
from .obstacles_file import obstacles_from_config
from .outlines_file import outlines_from_config
from ..model.arm import Arm, LinkMass, Outline
from ..planning.plans import DAMPING_MODELS, Plan, inverse_kinematics, plan_motion
from ..planning.robust import DRIVES, RobustBand, band_robust_plan, robust_plan
from ..model.limits import Limits, MotorLine
from ..model.parameters import check_gravity
from .schema import scenario_model, validated
from ..planning.via import Via

PRESETS = ("paper", "prototype", "paper-table1", "paper-cell")


@dataclass(frozen=True)
class Scenario:
    """An arm, a rest-to-rest motion and how to plan it.

    Attributes
    ----------
    arm : Arm
    q_start, q_end : tuple of float
        Joint angles at rest (rad).
    tf : float
        Motion time (s).
    damping_ratio : float or None
        When set, the damper follows the spring by eq. (23) whenever the
        stiffness changes (the paper's studies keep zeta = 0.03).
    damping_model : {'exact', 'paper'}
    smoothness : (int, int)
    linear_range : float or None
        Spring's linear range (rad).
    obstacles : tuple
        Obstacle polygons in the work cell, each a tuple of (x, y) (m).
    via : tuple of Via
        Points passed through without stopping (``[[motion.via]]``).
    limits : Limits
        Torque, DC motor line, speed, passive range and clearance limits (``[limits]``).
    robust_order : int
        Order of robustness to the passive spring's error (0: the plain flat plan; ``[motion] robustness``).
    robust_band : RobustBand or None
        The band-robust plan's stiffness errors and caps instead (``[motion] robustness = {band = ...}``).
    robust_drive : {'servo', 'torque'}
        The drive model the robust plan is made for (``[motion] robustness = {..., drive = ...}``).
    gravity_m_s2 : float
        Gravity along -y in a vertical plane (``[environment] plane = "vertical"``); 0 in a horizontal one.
        Needs an arm built from its links' masses (``[[arm.links]]``).
    joint_torques : tuple
        Nonlinear passive joint torques (``[spring] coulomb_friction_nm``, ``stiffening_per_rad2``, ``stops_rad``).
    model : ImportedModel or None
        What ``[arm] model_file`` says beyond the arm (:class:`flatarm.files.chain.ImportedModel`): the robot's
        joint names and how its angles relate to flatarm's, for files that go back to that robot.
    """

    name: str
    description: str
    arm: Arm
    q_start: tuple[float, ...]
    q_end: tuple[float, ...]
    tf: float
    damping_ratio: float | None = 0.03
    damping_model: str = "exact"
    smoothness: tuple[int, int] = (5, 2)
    linear_range: float | None = None
    obstacles: tuple = field(default=(), compare=False)
    via: tuple[Via, ...] = ()
    limits: Limits = Limits()
    robust_order: int = 0
    robust_band: RobustBand | None = None
    robust_drive: str = "servo"
    joint_torques: tuple = ()  # ((name, ((parameter, value), ...)), ...): hashable, in a fixed order
    gravity_m_s2: float = 0.0  # > 0: a vertical plane, gravity along -y ([environment])
    model: object = field(default=None, compare=False)  # the ImportedModel of [arm] model_file: its joints' names, frames

    def plan(self) -> Plan:
        """Plan this scenario's motion (through its via points; robust to the spring's error if asked)."""
        if self.robust_order:
            return robust_plan(self, self.robust_order, drive=self.robust_drive)
        if self.robust_band:
            return band_robust_plan(self, self.robust_band, drive=self.robust_drive)[0]
        return plan_motion(self.arm, self.q_start, self.q_end, self.tf, damping_model=self.damping_model,
                           smoothness=self.smoothness, via=self.via)

    @property
    def torque_spec(self) -> dict:
        """The nonlinear joint torques as ``{name: {parameter: value}}`` (see :mod:`flatarm.dynamics.motions`)."""
        return {name: dict(params) for name, params in self.joint_torques}

    @property
    def plan_label(self) -> str:
        """What :meth:`plan` plans, in words (for legends and summaries)."""
        drive = "" if self.robust_drive == "servo" else f" ({self.robust_drive} drive)"
        if self.robust_order:
            return f"robust flat plan, order {self.robust_order}{drive}"
        if self.robust_band:
            return f"band-robust flat plan, {self.robust_band.low:+.0%} to {self.robust_band.high:+.0%}{drive}"
        return "flat plan"

    def with_robustness(self, order: int = 0, band: RobustBand | None = None, drive: str | None = None) -> Scenario:
        """A copy planned plainly (the defaults), robust to ``order`` (1-3) or band-robust over ``band``, for
        ``drive`` (default: the scenario's)."""
        if isinstance(order, bool) or not isinstance(order, int) or not 0 <= order <= 3 or (order and band):
            raise FlatarmError(f"robustness order = {order!r} must be 0-3, and 0 with a band (got band {band!r})")
        drive = self.robust_drive if drive is None else drive
        if drive not in DRIVES:
            raise FlatarmError(f"robustness drive = {drive!r} must be one of {DRIVES}")
        return replace(self, robust_order=order, robust_band=band, robust_drive=drive)

    def with_changes(
        self,
        *,
        stiffness: float | None = None,
        tf: float | None = None,
        damping_ratio: float | None = None,
        damping: float | None = None,
        damping_model: str | None = None,
        natural_period: float | None = None,
        period: float | None = None,
    ) -> Scenario:
        """Return a copy with a new spring, motion time or damping model.

        ``natural_period`` (s; ``period`` is its earlier name) sets the
        stiffness from the natural period (eq. 24).  With a damping ratio
        (given or kept), the damper is recomputed by eq. (23).

        Examples
        --------
        >>> s = load_preset("paper").with_changes(natural_period=0.8, tf=0.5)
        >>> round(s.arm.natural_period, 12), s.tf
        (0.8, 0.5)
        """
        if period is not None and natural_period is not None:
            raise FlatarmError("give natural_period or period (its earlier name), not both")
        natural_period = period if natural_period is None else natural_period
        if damping is not None and damping_ratio is not None:
            raise FlatarmError("give damping_ratio (--damping-ratio, --zeta) or damping (--damping-coefficient, --c3), "
                               "not both")
        if natural_period is not None:
            if stiffness is not None:
                raise FlatarmError("give stiffness or natural_period, not both")
            stiffness = self.arm.stiffness_for_period(natural_period)
        zeta = self.damping_ratio if damping_ratio is None else damping_ratio
        arm = self.arm.with_spring(stiffness)
        if damping is not None:
            arm, zeta = arm.with_spring(damping=damping), None
        elif zeta is not None:
            arm = arm.with_spring(damping_ratio=zeta)
        out = replace(self, arm=arm, damping_ratio=zeta)
        if tf is not None:
            from ..base.errors import check_positive

            out = replace(out, tf=check_positive("tf", tf, unit="s"))
        if damping_model is not None:
            if damping_model not in DAMPING_MODELS:
                raise FlatarmError(f"damping_model = {damping_model!r} must be one of {DAMPING_MODELS}")
            out = replace(out, damping_model=damping_model)
        return out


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
    from ..base.io import read_toml

    path = Path(path)
    data = read_toml(path)
    return scenario_from_dict(data, where=str(path), base_dir=path.parent)


def scenario_from_dict(data: dict, *, where: str = "<config>", base_dir: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document (see the module docstring).

    The document is validated by :class:`flatarm.files.schema.ScenarioFile`; errors
    name ``where``, the table and the key.
    """
    base_dir = base_dir or Path.cwd()
    doc = validated(scenario_model(data), data, where=where)
    imported = _imported(doc, where, base_dir)
    arm, back = (imported.arm, [0.0] * imported.arm.n_links) if imported else _arm_from(doc, where)
    if doc.arm.outlines:
        arm = replace(arm, outlines=outlines_from_config(doc.arm.outlines, arm, back, where=f"{where} [arm.outlines]",
                                                         base_dir=base_dir))
    motion = doc.motion
    ends = {end: _end_from(arm, motion, end, f"{where} [motion]") for end in ("start", "end")}
    scenario = Scenario(
        name=doc.name, description=doc.description, arm=arm, q_start=ends["start"], q_end=ends["end"],
        tf=motion.tf_s, damping_ratio=_damping_ratio(doc.spring, imported), damping_model=motion.damping_model,
        smoothness=tuple(motion.smoothness), linear_range=doc.spring.linear_range_rad,
        obstacles=obstacles_from_config(doc.obstacles, where=f"{where} [obstacles]", base_dir=base_dir),
        via=tuple(Via(v.t_s, q=v.q_rad, dq=v.dq_rad_s, tip=v.tip_m, elbow=v.elbow, orientation=v.orientation_rad,
                      label=v.name or f"via {k + 1}") for k, v in enumerate(motion.via)),
        limits=_limits_from(doc.limits, arm, f"{where} [limits]", imported),
        robust_order=motion.robustness.order or 0 if motion.robustness else 0,
        robust_band=_robust_band_from(motion.robustness, f"{where} [motion] robustness"),
        robust_drive=motion.robustness.drive if motion.robustness else "servo",
        joint_torques=_joint_torques_from(doc.spring, imported, where),
        gravity_m_s2=_gravity_from(doc.environment, arm, where, imported, "environment" in doc.model_fields_set),
        model=imported,
    )
    try:
        scenario.plan()  # validate the motion now, so errors name the file
    except ConfigError:
        raise
    except FlatarmError as exc:
        raise ConfigError(f"{where} [motion]: {exc}") from None
    return scenario


def _robust_band_from(robustness, where: str) -> RobustBand | None:
    """The band-robust plan's settings of ``[motion] robustness = {band = ...}``, or None."""
    if robustness is None or robustness.band is None:
        return None
    try:
        return RobustBand(*robustness.band, swing_factor=robustness.swing_factor,
                          torque_factor=robustness.torque_factor, accel_cap=robustness.accel_cap_rad_s2,
                          reference=robustness.reference)
    except FlatarmError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _imported(doc, where: str, base_dir: Path):
    """The model of ``[arm] model_file`` (its arm named as the scenario), or None when the arm is given otherwise."""
    if doc.arm.model_file is None:
        return None
    from .model_import import arm_from_table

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


def _limits_from(table, arm: Arm, where: str, imported=None) -> Limits:
    """The limits of a validated ``[limits]`` table, checked against the arm's motor and joint counts; without a
    ``torque_nm``, a model file's torque limits."""
    torque = table.torque_nm if table.torque_nm is not None or imported is None else imported.torque_limits_nm
    try:
        motors = None if table.motors is None else tuple(MotorLine(**m.model_dump()) for m in table.motors)
        limits = Limits(torque_nm=torque, speed_rad_s=table.speed_rad_s, motors=motors,
                        passive_range_rad=table.passive_range_rad, clearance_m=table.clearance_m)
        limits.check_arm(arm)
    except FlatarmError as exc:
        raise ConfigError(f"{where}: {str(exc).removeprefix('limits: ')}") from None
    return limits


def _joint_torques_from(spring, imported=None, where: str = "") -> tuple:
    """The ``[spring]`` table's nonlinear torques, as ``Scenario.joint_torques`` (without its Coulomb friction, a
    model file's: one value for every passive joint)."""
    out, friction = [], spring.coulomb_friction_nm
    if friction is None and imported is not None and imported.coulomb_friction_nm:
        if len(set(imported.coulomb_friction_nm)) > 1:
            raise ConfigError(f"{where} [arm]: the model file's passive joints have the Coulomb friction "
                              f"{list(imported.coulomb_friction_nm)} N m; flatarm's is one value for all: give "
                              "[spring] coulomb_friction_nm")
        friction = imported.coulomb_friction_nm[0]
    if friction:
        out.append(("coulomb_friction", (("torque_nm", friction),)))
    if spring.stiffening_per_rad2:
        out.append(("stiffening_spring", (("beta_per_rad2", spring.stiffening_per_rad2),)))
    if spring.stops_rad:
        out.append(("hard_stops", (("stops_rad", spring.stops_rad),)))
    return tuple(out)


def _damping_ratio(spring, imported=None) -> float | None:
    """The damping ratio to keep (None when damping coefficients are given, or a model file's; else 0)."""
    if spring.damping_nm_s_per_rad is not None or (imported is not None and spring.damping_ratio is None):
        return None
    return 0.0 if spring.damping_ratio is None else spring.damping_ratio


def _arm_from(doc, where: str) -> tuple[Arm, list[float]]:
    """The arm of a validated scenario document, and the outline lengths behind each joint (m)."""
    spring, table = doc.spring, doc.arm
    stiffness, damping, zeta = spring.stiffness_nm_per_rad, spring.damping_nm_s_per_rad, _damping_ratio(spring)
    try:
        if table.links is not None:
            links = [LinkMass(t.mass_kg, t.counterbalance_mass_kg, t.inertia_cog_kg_m2, t.length_m, t.cog_distance_m,
                              t.counterbalance_distance_m) for t in table.links]
            arm = Arm.from_links(links, stiffness, damping=damping, damping_ratio=zeta,
                                 enforce_mass_conditions=table.enforce_mass_conditions, name=doc.name)
            return arm, [link.counterbalance_distance for link in links]
        n = len(table.inertias_kg_m2)
        back = table.back_lengths_m or [0.0] * n
        n_passive = table.n_passive or len(stiffness)
        if n_passive > 1 and len(stiffness) == 1:
            stiffness = stiffness * n_passive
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

    The arm is written by its inertias ``I_i*`` (by its links' masses when built from them, as gravity needs
    them); outlines that are not the
    plain segment of their link are written as ``[[arm.outlines]]`` polygons.
    """
    arm = scenario.arm
    back = [o.back for o in arm.outlines]
    doc = {"name": scenario.name, "description": scenario.description,
           "arm": {"inertias_kg_m2": list(arm.inertias), "lengths_m": list(arm.lengths), "back_lengths_m": back,
                   "n_passive": arm.n_passive},
           "spring": {"stiffness_nm_per_rad": list(arm.stiffness)},
           "motion": {"tf_s": scenario.tf, "start_rad": list(scenario.q_start), "end_rad": list(scenario.q_end),
                      "smoothness": list(scenario.smoothness), "damping_model": scenario.damping_model}}
    if scenario.damping_ratio is not None:
        doc["spring"]["damping_ratio"] = scenario.damping_ratio
    else:
        doc["spring"]["damping_nm_s_per_rad"] = list(arm.damping)
    if scenario.linear_range is not None:
        doc["spring"]["linear_range_rad"] = scenario.linear_range
    shaped = [{"link": i + 1, "polygon_m": [list(p) for p in o.points]} for i, (o, b, a)
              in enumerate(zip(arm.outlines, back, arm.lengths)) if o != Outline.segment(b, a)]
    if shaped:
        doc["arm"]["outlines"] = shaped
    if scenario.via:
        doc["motion"]["via"] = [_via_to_dict(v) for v in scenario.via]
    if scenario.robust_order:
        doc["motion"]["robustness"] = {"order": scenario.robust_order}
    elif scenario.robust_band:
        b = scenario.robust_band
        doc["motion"]["robustness"] = {"band": [b.low, b.high], "swing_factor": b.swing_factor,
                                       "torque_factor": b.torque_factor}
        if b.accel_cap is not None:
            doc["motion"]["robustness"]["accel_cap_rad_s2"] = b.accel_cap
        if b.reference != "rigid":
            doc["motion"]["robustness"]["reference"] = b.reference
    if "robustness" in doc["motion"] and scenario.robust_drive != "servo":
        doc["motion"]["robustness"]["drive"] = scenario.robust_drive
    keys = {"coulomb_friction": "coulomb_friction_nm", "stiffening_spring": "stiffening_per_rad2",
            "hard_stops": "stops_rad"}
    for name, params in scenario.joint_torques:
        doc["spring"][keys[name]] = params[0][1]
    if arm.links:  # the masses gravity needs (the inertias follow from them)
        doc["arm"] = {**{k: v for k, v in doc["arm"].items() if k == "outlines"}, "enforce_mass_conditions": False,
                      "links": [
            {"mass_kg": x.mass, "counterbalance_mass_kg": x.counterbalance_mass, "inertia_cog_kg_m2": x.inertia_cog,
             "length_m": x.length, "cog_distance_m": x.cog_distance,
             "counterbalance_distance_m": x.counterbalance_distance} for x in arm.links]}
    if scenario.gravity_m_s2:
        doc["environment"] = {"plane": "vertical", "gravity_m_s2": scenario.gravity_m_s2}
    limits = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(scenario.limits).items() if v is not None}
    if "motors" in limits:
        limits["motors"] = [asdict(m) for m in scenario.limits.motors]
    if limits:
        doc["limits"] = limits
    if scenario.obstacles:
        doc["obstacles"] = [{"name": o.name, "polygon_m": [list(p) for p in o.polygon]} for o in scenario.obstacles]
    return doc


def _via_to_dict(via: Via) -> dict:
    """A ``[[motion.via]]`` table of a via point."""
    out = {"t_s": via.t, "name": via.label}
    out.update({"q_rad": list(via.q)} if via.q is not None else {"tip_m": list(via.tip), "elbow": via.elbow})
    if via.dq is not None:
        out["dq_rad_s"] = list(via.dq)
    if via.orientation is not None:
        out["orientation_rad"] = via.orientation
    return out


def scenario_to_toml(scenario: Scenario) -> str:
    """A scenario file (TOML text) that :func:`load_scenario` reads back into an equal scenario."""
    import tomli_w

    return tomli_w.dumps(scenario_to_dict(scenario))


__all__ = ["Scenario", "PRESETS", "load_preset", "load_scenario", "scenario_from_dict", "scenario_to_dict",
           "scenario_to_toml", "preset_path", "Outline"]
