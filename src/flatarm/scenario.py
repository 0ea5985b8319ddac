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

import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any


from .errors import ConfigError, FlatarmError
from .model import Arm, LinkMass, Outline
from .planning import DAMPING_MODELS, Plan, inverse_kinematics, plan_motion

PRESETS = ("paper", "prototype", "paper-table1")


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

    def plan(self) -> Plan:
        """Plan this scenario's motion."""
        return plan_motion(self.arm, self.q_start, self.q_end, self.tf,
                           damping_model=self.damping_model, smoothness=self.smoothness)

    def with_changes(
        self,
        *,
        stiffness: float | None = None,
        tf: float | None = None,
        damping_ratio: float | None = None,
        damping: float | None = None,
        damping_model: str | None = None,
        period: float | None = None,
    ) -> Scenario:
        """Return a copy with a new spring, motion time or damping model.

        ``period`` sets the stiffness from the natural period (eq. 24).  With a
        damping ratio (given or kept), the damper is recomputed by eq. (23).
        """
        if period is not None:
            if stiffness is not None:
                raise FlatarmError("give stiffness or period, not both")
            stiffness = self.arm.stiffness_for_period(period)
        zeta = self.damping_ratio if damping_ratio is None else damping_ratio
        arm = self.arm.with_spring(stiffness)
        if damping is not None:
            arm, zeta = arm.with_spring(damping=damping), None
        elif zeta is not None:
            arm = arm.with_spring(damping_ratio=zeta)
        out = replace(self, arm=arm, damping_ratio=zeta)
        if tf is not None:
            from .errors import check_positive

            out = replace(out, tf=check_positive("tf", tf, unit="s"))
        if damping_model is not None:
            if damping_model not in DAMPING_MODELS:
                raise FlatarmError(f"damping_model = {damping_model!r} must be one of {DAMPING_MODELS}")
            out = replace(out, damping_model=damping_model)
        return out


# ---------------------------------------------------------------------------
# TOML reading

_TOP_KEYS = {"name", "description", "arm", "spring", "motion", "obstacles"}
_ARM_KEYS = {"inertias_kg_m2", "lengths_m", "back_lengths_m", "n_passive", "links", "enforce_mass_conditions",
             "outlines"}
_LINK_KEYS = {"mass_kg", "counterbalance_mass_kg", "inertia_cog_kg_m2", "length_m", "cog_distance_m",
              "counterbalance_distance_m"}
_SPRING_KEYS = {"stiffness_nm_per_rad", "damping_ratio", "damping_nm_s_per_rad", "linear_range_rad"}
_MOTION_KEYS = {"tf_s", "start_rad", "end_rad", "start_tip_m", "end_tip_m", "start_elbow", "end_elbow",
                "start_orientation_rad", "end_orientation_rad", "smoothness", "damping_model"}
_OUTLINE_KEYS = {"link", "width_m", "polygon_m", "dxf", "layer", "chord_tolerance_m"}
_OBSTACLE_KEYS = {"polygon_m", "dxf", "layer", "name"}


class _Table:
    """A TOML table that reports missing, unknown and ill-typed keys with the file and section."""

    def __init__(self, data: dict, where: str, allowed: set[str]):
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed keys: {', '.join(sorted(allowed))}")
        self.data, self.where = data, where

    def has(self, key: str) -> bool:
        return key in self.data

    def number(self, key: str, default: Any = ..., *, positive: bool = False) -> float:
        if key not in self.data:
            if default is ...:
                raise ConfigError(f"{self.where}: missing key {key!r}")
            return default
        val = self.data[key]
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise ConfigError(f"{self.where}: {key} = {val!r} must be a finite number")
        if positive and val <= 0:
            raise ConfigError(f"{self.where}: {key} = {val!r} must be > 0")
        return float(val)

    def numbers(self, key: str, default: Any = ..., length: int | None = None) -> list[float] | Any:
        if key not in self.data:
            if default is ...:
                raise ConfigError(f"{self.where}: missing key {key!r}")
            return default
        val = self.data[key]
        vals = val if isinstance(val, list) else [val]
        if not vals or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in vals):
            raise ConfigError(f"{self.where}: {key} = {val!r} must be a finite number or a list of them")
        if length is not None and len(vals) != length:
            raise ConfigError(f"{self.where}: {key} = {val!r} needs {length} values, got {len(vals)}")
        return [float(v) for v in vals]

    def string(self, key: str, default: Any = ..., choices: tuple[str, ...] | None = None) -> str:
        if key not in self.data:
            if default is ...:
                raise ConfigError(f"{self.where}: missing key {key!r}")
            return default
        val = self.data[key]
        if not isinstance(val, str) or (choices and val not in choices):
            raise ConfigError(f"{self.where}: {key} = {val!r} must be " +
                              (f"one of {choices}" if choices else "a string"))
        return val


def preset_path(name: str) -> Path:
    """Path of a shipped preset TOML file."""
    if name not in PRESETS:
        raise ConfigError(f"preset = {name!r} must be one of {PRESETS}")
    return Path(str(resources.files("flatarm") / "presets" / f"{name}.toml"))


def load_preset(name: str) -> Scenario:
    """Load a shipped preset: ``paper`` (Tables 1-2, eq. 20), ``prototype`` (section 6) or ``paper-table1``."""
    return load_scenario(preset_path(name))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; errors name the file and the key."""
    from .io import read_toml

    path = Path(path)
    data = read_toml(path)
    try:
        return scenario_from_dict(data, where=str(path), base_dir=path.parent)
    except ConfigError:
        raise
    except FlatarmError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def scenario_from_dict(data: dict, *, where: str = "<config>", base_dir: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document (see the module docstring)."""
    base_dir = base_dir or Path.cwd()
    top = _Table(data, where, _TOP_KEYS)
    for section in ("arm", "spring", "motion"):
        if not isinstance(data.get(section), dict):
            raise ConfigError(f"{where}: missing table [{section}]")
    arm_t = _Table(data["arm"], f"{where} [arm]", _ARM_KEYS)
    spring_t = _Table(data["spring"], f"{where} [spring]", _SPRING_KEYS)
    motion_t = _Table(data["motion"], f"{where} [motion]", _MOTION_KEYS)

    stiffness = spring_t.numbers("stiffness_nm_per_rad")
    if spring_t.has("damping_ratio") and spring_t.has("damping_nm_s_per_rad"):
        raise ConfigError(f"{spring_t.where}: give damping_ratio or damping_nm_s_per_rad, not both")
    zeta = spring_t.number("damping_ratio", None)
    damping = spring_t.numbers("damping_nm_s_per_rad", None)
    if zeta is None and damping is None:
        zeta = 0.0

    if arm_t.has("links"):
        if arm_t.has("inertias_kg_m2") or arm_t.has("lengths_m"):
            raise ConfigError(f"{arm_t.where}: give inertias_kg_m2 + lengths_m or [[arm.links]], not both")
        links = []
        for i, raw in enumerate(data["arm"]["links"]):
            lt = _Table(raw, f"{where} [[arm.links]] #{i + 1}", _LINK_KEYS)
            links.append(LinkMass(lt.number("mass_kg"), lt.number("counterbalance_mass_kg", 0.0),
                                  lt.number("inertia_cog_kg_m2"), lt.number("length_m"),
                                  lt.number("cog_distance_m"), lt.number("counterbalance_distance_m", 0.0)))
        enforce = data["arm"].get("enforce_mass_conditions", True)
        if not isinstance(enforce, bool):
            raise ConfigError(f"{arm_t.where}: enforce_mass_conditions = {enforce!r} must be true or false")
        arm = Arm.from_links(links, stiffness, damping=damping, damping_ratio=zeta,
                             enforce_mass_conditions=enforce, name=top.string("name", "arm"))
        lengths = list(arm.lengths)
        back = [link.counterbalance_distance for link in links]
    else:
        inertias = arm_t.numbers("inertias_kg_m2")
        n = len(inertias)
        if not isinstance(data["arm"]["inertias_kg_m2"], list) or n < 2:
            raise ConfigError(f"{arm_t.where}: inertias_kg_m2 = {data['arm']['inertias_kg_m2']!r} must list I_i* "
                              "for at least 2 links")
        lengths = arm_t.numbers("lengths_m", length=n)
        back = arm_t.numbers("back_lengths_m", [0.0] * n, length=n)
        n_passive = arm_t.data.get("n_passive", len(stiffness))
        if not isinstance(n_passive, int) or isinstance(n_passive, bool):
            raise ConfigError(f"{arm_t.where}: n_passive = {n_passive!r} must be an integer")
        if n_passive > 1 and len(stiffness) == 1:
            stiffness = stiffness * n_passive
        arm = Arm.from_inertias(inertias, stiffness, damping=damping, damping_ratio=zeta, lengths=lengths,
                                back_lengths=back, n_passive=n_passive, name=top.string("name", "arm"))
    if arm_t.has("outlines"):
        from .geometry.outlines import outlines_from_config

        arm = replace(arm, outlines=outlines_from_config(data["arm"]["outlines"], arm, back,
                                                         where=f"{where} [[arm.outlines]]", base_dir=base_dir))

    ends = {}
    for end in ("start", "end"):
        if motion_t.has(f"{end}_rad") == motion_t.has(f"{end}_tip_m"):
            raise ConfigError(f"{motion_t.where}: give exactly one of {end}_rad and {end}_tip_m")
        if motion_t.has(f"{end}_rad"):
            ends[end] = motion_t.numbers(f"{end}_rad", length=arm.n_links)
        else:
            tip = motion_t.numbers(f"{end}_tip_m", length=2)
            ends[end] = inverse_kinematics(arm, tip, elbow=motion_t.string(f"{end}_elbow", "ccw", ("ccw", "cw")),
                                           orientation=motion_t.number(f"{end}_orientation_rad", None)).tolist()
    smooth = motion_t.data.get("smoothness", [5, 2])
    if not (isinstance(smooth, list) and len(smooth) == 2 and all(isinstance(s, int) and not isinstance(s, bool)
                                                                 for s in smooth)):
        raise ConfigError(f"{motion_t.where}: smoothness = {smooth!r} must be two integers")
    obstacles: tuple = ()
    if "obstacles" in data:
        from .geometry.obstacles import obstacles_from_config

        obstacles = obstacles_from_config(data["obstacles"], where=f"{where} [[obstacles]]", base_dir=base_dir)
    scenario = Scenario(
        name=top.string("name", "scenario"),
        description=top.string("description", ""),
        arm=arm,
        q_start=tuple(ends["start"]),
        q_end=tuple(ends["end"]),
        tf=motion_t.number("tf_s", positive=True),
        damping_ratio=zeta,
        damping_model=motion_t.string("damping_model", "exact", DAMPING_MODELS),
        smoothness=tuple(smooth),
        linear_range=spring_t.number("linear_range_rad", None, positive=True),
        obstacles=obstacles,
    )
    scenario.plan()  # validate the motion now, so errors name the file
    return scenario


def scenario_to_dict(scenario: Scenario) -> dict:
    """The TOML document (as a dict) that :func:`scenario_from_dict` reads back into ``scenario``.

    The arm is written by its inertias ``I_i*``; outlines that are not the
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
    if scenario.obstacles:
        doc["obstacles"] = [{"name": o.name, "polygon_m": [list(p) for p in o.polygon]} for o in scenario.obstacles]
    return doc


def scenario_to_toml(scenario: Scenario) -> str:
    """A scenario file (TOML text) that :func:`load_scenario` reads back into an equal scenario."""
    import tomli_w

    return tomli_w.dumps(scenario_to_dict(scenario))


__all__ = ["Scenario", "PRESETS", "load_preset", "load_scenario", "scenario_from_dict", "scenario_to_dict",
           "scenario_to_toml", "preset_path", "Outline"]
