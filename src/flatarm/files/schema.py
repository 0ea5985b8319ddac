"""One schema (pydantic v2) for every file a user writes, and one error formatter.

Scenario, obstacles, study, run and calibration files are validated here
before anything is built from them: unknown keys are refused, numbers must
be finite TOML numbers (not strings, not booleans), and cross-key rules
("exactly one of") are checked.  Every failure becomes one line naming the
file, the key path, the value and what is allowed (:func:`validated`)::

    arm.toml [spring]: damping_ratio = 1.5 must be < 1
    arm.toml [spring]: unknown key 'stifness_nm_per_rad' (did you mean 'stiffness_nm_per_rad'?)

An unknown key comes first (a misspelt key leaves the one it meant missing),
with the closest allowed key, or the allowed keys when none is close.

A scenario table read into a record (a :class:`~flatarm.model.scenario.Via`, a
:class:`~flatarm.model.limits.Limits`, the :class:`~flatarm.model.scenario.Scenario` itself...) names in
``RECORD`` each key whose attribute there is spelt otherwise; a key spelt as its attribute needs no entry, so a
new key is a field here and one in the record (:mod:`flatarm.files.scenario_file` copies both ways).

The models only check the form; ranges that need the physics (a stiffness
in :data:`flatarm.model.parameters.SPRING_RANGE`, a reachable tip target) are
checked where the objects are built, with the same ``file [table]`` prefix.

Examples
--------
>>> validated(SpringTable, {"stiffness_nm_per_rad": "soft"}, where="arm.toml", table="spring")
Traceback (most recent call last):
...
flatarm.base.errors.ConfigError: arm.toml [spring]: stiffness_nm_per_rad item 1 = 'soft' must be a number
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..model.control_settings import FEEDFORWARDS, ControlSettings
from ..model.parameters import DAMPING_MODELS, MAX_STUDY_POINTS, STANDARD_GRAVITY_M_S2
from ..model.scenario import DRIVES, REFERENCES
from .schema_errors import format_error, validated  # noqa: F401 (the one formatter, importable from here too)

Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[Finite, Field(gt=0)]
NonNegative = Annotated[Finite, Field(ge=0)]
Point = Annotated[list[Finite], Field(min_length=2, max_length=2)]


def _as_list(value):
    return value if isinstance(value, list) else [value]


#: One number or a list of them (one per passive joint): read as a non-empty list.
Numbers = Annotated[list[Finite], BeforeValidator(_as_list), Field(min_length=1)]


class Table(BaseModel):
    """A TOML table: unknown keys refused, types strict, values frozen."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
    #: Key -> the attribute of the record the table is read into, where it is spelt otherwise.
    RECORD: ClassVar[dict[str, str]] = {}


def _exactly_one(table: BaseModel, *keys: str) -> None:
    given = [k for k in keys if getattr(table, k) is not None]
    if len(given) != 1:
        raise ValueError(f"give exactly one of {', '.join(keys)}" + (f" (got {', '.join(given)})" if given else ""))


# ---------------------------------------------------------------------------
# scenario files


class LinkTable(Table):
    """``[[arm.links]]``: one link's mass properties (kg, kg m^2, m), a :class:`~flatarm.model.arm.LinkMass`."""

    RECORD: ClassVar[dict[str, str]] = {
        "mass_kg": "mass", "counterbalance_mass_kg": "counterbalance_mass", "inertia_cog_kg_m2": "inertia_cog",
        "length_m": "length", "cog_distance_m": "cog_distance", "counterbalance_distance_m": "counterbalance_distance"}

    mass_kg: NonNegative
    counterbalance_mass_kg: NonNegative = 0.0
    inertia_cog_kg_m2: NonNegative
    length_m: Positive
    cog_distance_m: Finite
    counterbalance_distance_m: NonNegative = 0.0


class ShapeTable(Table):
    """A shape given as a polygon (m) or by the closed outlines of a DXF file (a layer, a chord tolerance)."""

    SHAPES: ClassVar[tuple[str, ...]] = ("polygon_m", "dxf")
    polygon_m: Annotated[list[Point], Field(min_length=3)] | None = None
    dxf: str | None = None
    layer: str | None = None
    chord_tolerance_m: Positive | None = None

    @model_validator(mode="after")
    def _one_shape(self):
        _exactly_one(self, *self.SHAPES)
        return self


class OutlineTable(ShapeTable):
    """``[[arm.outlines]]``: a link's outline: a bar of a width, a polygon in the link frame, or a DXF shape."""

    SHAPES: ClassVar[tuple[str, ...]] = ("width_m", "polygon_m", "dxf")
    link: Annotated[int, Field(ge=1)]
    width_m: Positive | None = None


class ArmTable(Table):
    """``[arm]``: inertias ``I_i*`` with lengths, or ``[[arm.links]]``, or a ``model_file`` (URDF, MJCF, SDF,
    relative to the scenario file) with its ``passive_joints``; outlines (segments reaching ``back_lengths_m``
    behind the joints, with links by default to their counterweights)."""

    inertias_kg_m2: Annotated[list[Finite], Field(min_length=2)] | None = None
    lengths_m: list[Finite] | None = None
    back_lengths_m: list[Finite] | None = None
    n_passive: Annotated[int, Field(ge=1)] | None = None
    links: Annotated[list[LinkTable], Field(min_length=2)] | None = None
    enforce_mass_conditions: bool = True
    outlines: list[OutlineTable] = []
    model_file: Annotated[str, Field(min_length=1)] | None = None
    passive_joints: Annotated[list[Annotated[str, Field(min_length=1)]], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one_form(self):
        if self.model_file is not None:  # the file gives the arm: any other form of it would be ignored
            given = [k for k in ("inertias_kg_m2", "lengths_m", "back_lengths_m", "n_passive", "links",
                                 "enforce_mass_conditions") if k in self.model_fields_set]
            if given:
                raise ValueError(f"model_file = {self.model_file!r} gives the arm: remove {', '.join(given)}")
            return self
        if self.passive_joints is not None:
            raise ValueError("passive_joints names the passive joints of a model_file: give model_file too")
        if (self.links is None) == (self.inertias_kg_m2 is None):
            raise ValueError("give inertias_kg_m2 + lengths_m or [[arm.links]], not both and not neither")
        if self.inertias_kg_m2 is not None:
            self._per_link(len(self.inertias_kg_m2))
        elif self.lengths_m is not None:
            raise ValueError("give inertias_kg_m2 + lengths_m or [[arm.links]], not both")
        elif self.back_lengths_m is not None and len(self.back_lengths_m) != len(self.links):
            raise ValueError(f"back_lengths_m = {self.back_lengths_m} needs {len(self.links)} values (one per link), "
                             f"got {len(self.back_lengths_m)}")
        return self

    def _per_link(self, n: int) -> None:
        """With inertias: lengths_m given, and it and back_lengths_m one value per link (n)."""
        for key in ("lengths_m", "back_lengths_m"):
            values = getattr(self, key)
            if values is None and key == "lengths_m":
                raise ValueError("lengths_m is needed with inertias_kg_m2")
            if values is not None and len(values) != n:
                raise ValueError(f"{key} = {values} needs {n} values (one per link), got {len(values)}")


class SpringTable(Table):
    """``[spring]``: stiffness and a damping ratio or coefficients, one value or one per passive joint."""

    RECORD: ClassVar[dict[str, str]] = {"linear_range_rad": "linear_range"}  # of the Scenario

    stiffness_nm_per_rad: Numbers
    damping_ratio: Annotated[Finite, Field(ge=0, lt=1)] | None = None
    damping_nm_s_per_rad: Numbers | None = None
    linear_range_rad: Positive | None = None
    coulomb_friction_nm: NonNegative | None = None
    stiffening_per_rad2: Finite | None = None
    stops_rad: Positive | None = None

    @model_validator(mode="after")
    def _one_damping(self):
        if self.damping_ratio is not None and self.damping_nm_s_per_rad is not None:
            raise ValueError("give damping_ratio or damping_nm_s_per_rad, not both")
        return self


class ModelSpringTable(SpringTable):
    """``[spring]`` beside ``[arm] model_file``: optional, and so is its stiffness (the file gives the springs;
    what is given here overrides them)."""

    stiffness_nm_per_rad: Numbers | None = None


class ViaTable(Table):
    """``[[motion.via]]``: a point passed without stopping: joint angles (all, or the motors') or a tip position
    (a :class:`~flatarm.model.scenario.Via`)."""

    RECORD: ClassVar[dict[str, str]] = {"t_s": "t", "q_rad": "q", "dq_rad_s": "dq", "tip_m": "tip",
                                        "orientation_rad": "orientation", "name": "label"}

    t_s: Positive
    q_rad: Annotated[list[Finite], Field(min_length=1)] | None = None
    dq_rad_s: Annotated[list[Finite], Field(min_length=1)] | None = None
    tip_m: Point | None = None
    elbow: Literal["ccw", "cw"] = "ccw"
    orientation_rad: Finite | None = None
    name: str = ""

    @model_validator(mode="after")
    def _one_target(self):
        _exactly_one(self, "q_rad", "tip_m")
        return self


class MotorTable(Table):
    """One ``[limits] motors`` entry: a DC motor's torque-speed line at its shaft and its gear (N m, rad/s, 1)."""

    stall_torque_nm: Positive
    no_load_speed_rad_s: Positive
    gear_ratio: Positive


class LimitsTable(Table):
    """``[limits]``: motor torques, DC motor lines (one per motor), joint speeds, passive range (one value or one per
    motor / joint), clearance."""

    torque_nm: Annotated[list[Positive], BeforeValidator(_as_list), Field(min_length=1)] | None = None
    motors: Annotated[list[MotorTable], Field(min_length=1)] | None = None
    speed_rad_s: Annotated[list[Positive], BeforeValidator(_as_list), Field(min_length=1)] | None = None
    passive_range_rad: Annotated[list[Positive], BeforeValidator(_as_list), Field(min_length=1)] | None = None
    clearance_m: NonNegative | None = None


class RobustnessTable(Table):
    """``[motion] robustness``: a plan robust to the passive spring's error.

    ``{order = r}`` (the scenario's ``robust_order``) makes the residual's first r derivatives vanish
    (:func:`flatarm.planning.robust.robust_plan`);
    ``drive`` (``"servo"`` or ``"torque"``) says for which drive model;
    ``{band = [low, high]}`` minimises the worst V over those stiffness errors, the swing and the torques
    capped at ``swing_factor`` and ``torque_factor`` times the plain plan's and, if given, the motors'
    accelerations at ``accel_cap_rad_s2``, V against the rigid plan or the step (``reference``)
    (:func:`flatarm.planning.robust.band_robust_plan`): a :class:`~flatarm.model.scenario.RobustBand`.
    """

    RECORD: ClassVar[dict[str, str]] = {"accel_cap_rad_s2": "accel_cap"}  # of the RobustBand

    order: Annotated[int, Field(ge=1, le=3)] | None = None
    band: Annotated[list[Finite], Field(min_length=2, max_length=2)] | None = None
    swing_factor: Positive = 1.0
    torque_factor: Positive = 1.5
    accel_cap_rad_s2: Positive | None = None
    reference: Literal[REFERENCES] = "rigid"
    drive: Literal[DRIVES] = "servo"

    @model_validator(mode="after")
    def _one_kind(self):
        _exactly_one(self, "order", "band")
        if self.order is not None and (self.swing_factor, self.torque_factor, self.accel_cap_rad_s2,
                                       self.reference) != (1.0, 1.5, None, "rigid"):
            raise ValueError("swing_factor, torque_factor, accel_cap_rad_s2 and reference go with band, not with order")
        return self


class MotionTable(Table):
    """``[motion]``: motion time, start and end (joint angles or tip targets), smoothness, damping model."""

    RECORD: ClassVar[dict[str, str]] = {"tf_s": "tf"}  # of the Scenario

    tf_s: Positive
    start_rad: list[Finite] | None = None
    end_rad: list[Finite] | None = None
    start_tip_m: Point | None = None
    end_tip_m: Point | None = None
    start_elbow: Literal["ccw", "cw"] = "ccw"
    end_elbow: Literal["ccw", "cw"] = "ccw"
    start_orientation_rad: Finite | None = None
    end_orientation_rad: Finite | None = None
    smoothness: Annotated[list[Annotated[int, Field(ge=1)]], Field(min_length=2, max_length=2)] = [5, 2]
    damping_model: Literal[DAMPING_MODELS] = "exact"
    via: list[ViaTable] = []
    robustness: RobustnessTable | None = None

    @model_validator(mode="after")
    def _ends(self):
        for end in ("start", "end"):
            _exactly_one(self, f"{end}_rad", f"{end}_tip_m")
        return self


class ObstacleTable(ShapeTable):
    """``[[obstacles]]``: a polygon (m) or the closed outlines of a DXF file (each an
    :class:`~flatarm.geometry.obstacles.Obstacle`)."""

    RECORD: ClassVar[dict[str, str]] = {"polygon_m": "polygon"}

    name: str | None = None


class EnvironmentTable(Table):
    """``[environment]``: the plane the arm moves in; in a vertical one, gravity along -y (m/s²; its range,
    :data:`~flatarm.model.parameters.GRAVITY_RANGE`, is checked where the scenario is built)."""

    plane: Literal["horizontal", "vertical"] = "horizontal"
    gravity_m_s2: Positive = STANDARD_GRAVITY_M_S2


#: The controller's defaults: the schema's are the record's (:class:`~flatarm.model.control_settings.ControlSettings`).
_CONTROL = ControlSettings()
#: A weight: a vector (its diagonal) or a square matrix, rows as lists.
Weight = Annotated[list[Finite], Field(min_length=1)] | Annotated[list[Annotated[list[Finite], Field(min_length=1)]],
                                                                  Field(min_length=1)]


class ControlWeightsTable(Table):
    """``[control.weights]``: the LQR weights, ``state`` on ``x = (q, dq)`` (2n) and ``torque`` on the motors' input
    (one per motor; for the servo drive's outer loop on its set-point corrections), each a vector (the diagonal) or
    a square matrix; both, or the table left out for Bryson's rule."""

    state: Weight
    torque: Weight


class ControlTable(Table):
    """``[control]``: the feedback controller around the plan (a
    :class:`~flatarm.model.control_settings.ControlSettings`): its rate (Hz), computation delay (samples),
    encoders (counts per revolution, one for every joint or one per joint), reading noise (rad) and its seed, the
    settle tolerance (rad), the regulator's prescribed decay rate (1/s; default by drive), the feed-forward, whether
    the estimator learns the spring, and the weights.  Only the form is checked here; the ranges where the record
    is built, the rate against the arm's natural frequencies where the scenario is."""

    rate_hz: Finite = _CONTROL.rate_hz
    delay_samples: int = _CONTROL.delay_samples
    encoder_counts: int | Annotated[list[int], Field(min_length=1)] = _CONTROL.encoder_counts
    noise_rad: Finite = _CONTROL.noise_rad
    seed: int = _CONTROL.seed
    settle_tolerance_rad: Finite = _CONTROL.settle_tolerance_rad
    decay_rate_per_s: Finite | None = _CONTROL.decay_rate_per_s
    feedforward: Literal[FEEDFORWARDS] = _CONTROL.feedforward
    estimate_spring: bool = _CONTROL.estimate_spring
    weights: ControlWeightsTable | None = None


class ScenarioFile(Table):
    """A scenario file (see :mod:`flatarm.files.scenario_file`)."""

    name: str = "scenario"
    description: str = ""
    arm: ArmTable
    spring: SpringTable
    motion: MotionTable
    limits: LimitsTable = LimitsTable()
    environment: EnvironmentTable = EnvironmentTable()
    control: ControlTable = ControlTable()
    obstacles: list[ObstacleTable] = []


class ModelScenarioFile(ScenarioFile):
    """A scenario file whose ``[arm]`` is a ``model_file``: its ``[spring]`` table only overrides the file's."""

    spring: ModelSpringTable = ModelSpringTable()


def scenario_model(data) -> type[ScenarioFile]:
    """The model that validates a parsed scenario document: :class:`ModelScenarioFile` when its arm is a model file."""
    arm = data.get("arm") if isinstance(data, dict) else None
    return ModelScenarioFile if isinstance(arm, dict) and "model_file" in arm else ScenarioFile


class ObstaclesFile(Table):
    """An obstacles file: only ``[[obstacles]]`` tables."""

    obstacles: Annotated[list[ObstacleTable], Field(min_length=1)]


# ---------------------------------------------------------------------------
# study files


class GridRange(Table):
    """``{start, stop, num}``: ``num`` evenly spaced values."""

    start: Finite
    stop: Finite
    num: Annotated[int, Field(ge=1, le=MAX_STUDY_POINTS)]


class StudyTable(Table):
    """``[study]``: the base scenario, outputs, tolerance, chunking, obstacles."""

    name: str | None = None
    scenario: str = "paper"
    outputs: list[str] | None = None
    rtol: Finite = 1e-4
    chunk_size: Annotated[int, Field(ge=1)] = 16
    obstacles: str | None = None


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def grid_values(key: str, raw) -> tuple:
    """The values of one ``[parameters]`` entry: a list (numbers, names, or joint-angle rows) or a range."""
    if isinstance(raw, dict):
        grid = GridRange.model_validate(raw)
        return tuple(float(x) for x in np.linspace(grid.start, grid.stop, grid.num))
    if not isinstance(raw, list) or not raw:
        raise ValueError(f"{key} = {raw!r} must be a non-empty list or {{start, stop, num}}")
    if all(isinstance(x, str) for x in raw):
        return tuple(raw)
    if all(isinstance(x, list) for x in raw):
        if not all(row and all(_finite(v) for v in row) for row in raw):
            raise ValueError(f"{key} = {raw!r}: every row must hold finite numbers")
        return tuple(tuple(float(v) for v in row) for row in raw)
    if not all(_finite(x) for x in raw):
        raise ValueError(f"{key} = {raw!r} must hold finite numbers (or names, or rows of joint angles)")
    return tuple(float(x) for x in raw)


class StudyFile(Table):
    """A study file (see :func:`flatarm.analysis.study.load_study`); ``parameters`` read as name -> tuple of values."""

    study: StudyTable = StudyTable()
    parameters: Annotated[dict[str, Any], Field(min_length=1)]

    @field_validator("parameters")
    @classmethod
    def _grids(cls, parameters: dict) -> dict:
        out = {}
        for key, raw in parameters.items():
            try:
                out[key] = grid_values(key, raw)
            except ValidationError as exc:
                raise ValueError(f"{key}: {format_error(exc, GridRange, where='').lstrip(': ')}") from None
        return out


# ---------------------------------------------------------------------------
# bench files


class RunSection(Table):
    """``[run]`` of ``run.toml``: the files of a measured run and what it was."""

    scenario: str = "arm.toml"
    encoder: str = "encoder.csv"
    markers: str = "markers.csv"
    calibration: str | None = None
    tf_s: Positive | None = None
    note: str = ""
    kind: Literal["driven", "free"] = "driven"


class EncoderSection(Table):
    """``[encoder]``: counts per revolution (with a counts column) and the angle offset (rad)."""

    counts_per_rev: Positive | None = None
    angle_offset_rad: Finite = 0.0


class MarkersSection(Table):
    """``[markers]``: the link carrying the three markers (1-based) and their positions in its frame (m)."""

    link: Annotated[int, Field(ge=1)] | None = None
    positions_link_m: Annotated[list[Point], Field(min_length=3, max_length=3)]


class TimingSection(Table):
    """``[timing]``: how the camera's clock is aligned to the trigger's."""

    align: Literal["xcorr", "trigger"] = "xcorr"
    camera_offset_s: Finite = 0.0


class RunFile(Table):
    """``run.toml`` (see :mod:`flatarm.bench.runs`)."""

    run: RunSection = RunSection()
    encoder: EncoderSection = EncoderSection()
    markers: MarkersSection
    timing: TimingSection = TimingSection()


class CameraSection(Table):
    """``[camera]``: a scale, origin and rotation, or a homography (mm)."""

    mm_per_px: Annotated[Finite, Field(gt=0, lt=1e6)] | None = None
    origin_px: Point = [0.0, 0.0]
    rotation_deg: Finite = 0.0
    y_down: bool = True
    homography: Annotated[list[Annotated[list[Finite], Field(min_length=3, max_length=3)]],
                          Field(min_length=3, max_length=3)] | None = None

    @model_validator(mode="after")
    def _one_form(self):
        _exactly_one(self, "mm_per_px", "homography")
        return self


class CalibrationFile(Table):
    """``calibration.toml`` (see :mod:`flatarm.bench.camera`)."""

    camera: CameraSection


class UncertaintyTable(Table):
    """``[uncertainty]``: standard deviations of the real arm's relative errors, and the sampling."""

    stiffness_rel: NonNegative = 0.0
    damping_rel: NonNegative = 0.0
    inertia_rel: NonNegative = 0.0
    distribution: Literal["normal", "uniform"] = "normal"
    seed: Annotated[int, Field(ge=0)] = 0


class UncertaintyFile(Table):
    """An uncertainty file for ``flatarm robustness --monte-carlo`` (see
    :func:`flatarm.analysis.sensitivity.monte_carlo`)."""

    uncertainty: UncertaintyTable
