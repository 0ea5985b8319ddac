"""Batch engine for large studies: grids of scenarios, executors, resumable NetCDF results.

A study is a base scenario and a grid of parameters (the outer product of their values).  Points are evaluated
in chunks, serially, in local processes or on a Dask cluster; finished chunks go into the result's journal (small
files beside the NetCDF result, :class:`flatarm.analysis.executors.Checkpoints`), so an interrupted study (Ctrl-C,
``kill -9``, a lost worker) resumes with ``resume=True`` and evaluates only the missing points.  A point that
fails (a numerical failure, an invalid combination) is recorded with its reason in ``status`` / ``message`` and
does not stop the study.  Every point is a pure function of the scenario and its parameters, so serial, process
and Dask runs give identical results.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..base.errors import ConfigError, FlatarmError
from ..base.io import read_toml, write_netcdf
from ..dynamics.joint_torques import joint_torque
from ..dynamics.models import motion_class
from ..files.obstacles_file import load_obstacles
from ..files.scenario_file import Scenario, load_preset, load_scenario
from ..files.schema import StudyFile, validated
from ..model.arm import Outline
from ..model.parameters import (
    LENGTH_PREFIX,
    MAX_STUDY_POINTS,
    QUANTITIES,
    canonical_output,
    canonical_study_name,
    parse_range,  # noqa: F401  (the one range parser; its earlier home)
    study_unit,
)
from .evaluate import evaluate
from .executors import (
    Checkpoints,
    OutputLock,
    WorkerLostError,
    journal_files,
    journal_folder,
    make_executor,
    pending_chunks,
    read_result,
    store_columns,
)

#: Outputs a study can ask for, with their extra dimension (None: scalar) and unit.
OUTPUTS: dict[str, tuple[str | None, str]] = {
    "swept_area_m2": (None, "m^2"),
    "swept_area_rel_error": (None, "1"),
    "equivalent_area_m2": (None, "m^2"),
    "area_reduction_pct": (None, "%"),
    "torque_cost": (None, "N^2 m^2 s"),
    "peak_torque_nm": ("motor", "N m"),
    "rms_torque_nm": ("motor", "N m"),
    "energy_j": ("motor", "J"),
    "peak_speed_rad_s": ("joint", "rad/s"),
    "final_joint_error_rad": ("joint", "rad"),
    "final_tip_error_m": (None, "m"),
    "residual_amplitude_rad": (None, "rad"),
    "max_abs_passive_rad": (None, "rad"),
    "natural_period_s": (None, "s"),
    "collision": (None, "1"),
    "min_clearance_m": (None, "m"),
    "intersection_area_m2": (None, "m^2"),
}
AREA_OUTPUTS = {"swept_area_m2", "swept_area_rel_error", "equivalent_area_m2", "area_reduction_pct"}
OBSTACLE_OUTPUTS = {"collision", "min_clearance_m", "intersection_area_m2"}
DEFAULT_OUTPUTS = ("swept_area_m2", "swept_area_rel_error", "torque_cost", "peak_torque_nm",
                   "final_joint_error_rad", "max_abs_passive_rad")
#: Parameters a study can vary, by their one name (see :mod:`flatarm.model.parameters`), with their unit;
#: ``length_<i>`` (i = 1..n) varies the joint-to-joint length a_i (m).
PARAMETERS = {q.name: q.unit for q in QUANTITIES.values() if q.study}

#: Outputs of the (natural period, tf) map of Figure 12.
MAP_OUTPUTS = ("swept_area_m2", "swept_area_rel_error", "torque_cost", "peak_torque_nm", "max_abs_passive_rad",
               "final_joint_error_rad")

STATUS_PENDING, STATUS_OK, STATUS_FAILED = 0, 1, 2


@dataclass(frozen=True)
class Study:
    """A base scenario, a parameter grid and the outputs wanted.

    Attributes
    ----------
    scenario : Scenario
    parameters : dict of str to tuple
        Name -> values; the grid is their outer product, in this order.
        Names are those of :data:`PARAMETERS` (earlier spellings such as
        ``k3``, ``T``, ``zeta``, ``c3`` are accepted and renamed).
    outputs : tuple of str
        Keys of :data:`OUTPUTS` (``max_abs_q3_rad`` is accepted and renamed).
    rtol : float
        Relative tolerance of swept areas.
    chunk_size : int
        Points of a task at first; processes grow it to 0.2 s a task, Dask to 1 s (``executors.TaskSizes``).
    name : str
    obstacles : tuple of Obstacle
    motion : str
        The motion model of every point, a name of :data:`flatarm.dynamics.models.MOTIONS`.
    joint_torques : tuple
        Nonlinear joint torques of the ODE model, ``((name, ((parameter, value), ...)), ...)``.

    Examples
    --------
    >>> from flatarm import load_preset
    >>> study = Study(load_preset("paper"), {"k3": (2e-3, 3e-3), "tf": (0.5, 0.6)}, outputs=("torque_cost",))
    >>> list(study.parameters), study.shape, study.point(3)
    (['stiffness', 'tf'], (2, 2), {'stiffness': 0.003, 'tf': 0.6})
    """

    scenario: Scenario
    parameters: dict
    outputs: tuple[str, ...] = DEFAULT_OUTPUTS
    rtol: float = 1e-4
    chunk_size: int = 16
    name: str = "study"
    obstacles: tuple = field(default=(), compare=False)
    motion: str = "closed-form"
    joint_torques: tuple = ()  # ((name, ((parameter, value), ...)), ...): hashable, in a fixed order

    def __post_init__(self) -> None:
        self._canonicalise()
        self._check_grid()
        self._check_parameter_values()
        self._check_settings()
        self._check_models()

    def _canonicalise(self) -> None:
        """Parameters and outputs under their one name, the values as plain Python objects."""
        if not self.parameters:
            raise FlatarmError("a study needs at least one parameter to vary")
        names = [canonical_study_name(k) for k in self.parameters]
        if len(set(names)) < len(names):
            raise FlatarmError(f"parameters {list(self.parameters)} name one quantity twice")
        object.__setattr__(self, "parameters", {c: _normalise(c, v) for c, v in zip(names, self.parameters.values())})
        object.__setattr__(self, "outputs", tuple(canonical_output(o) for o in self.outputs))

    def _check_grid(self) -> None:
        """Every axis has a value, the grid fits in memory, and the spring is varied one way only."""
        for key, values in self.parameters.items():
            if len(values) < 1:
                raise FlatarmError(f"parameter {key!r} needs at least one value")
        if self.size > MAX_STUDY_POINTS:  # its results live in memory (parameters.MAX_STUDY_POINTS)
            raise FlatarmError(f"the grid {' x '.join(map(str, self.shape))} = {self.size} points must be at most "
                               f"{MAX_STUDY_POINTS} (about 100 bytes a point in memory): split the study")
        if "stiffness" in self.parameters and "natural_period" in self.parameters:
            raise FlatarmError("vary stiffness or natural_period, not both")

    def _check_parameter_values(self) -> None:
        """Configurations with one angle a joint, and link lengths of links the arm has."""
        n = self.scenario.arm.n_links
        for key in ("q_start", "q_end"):
            for row in self.parameters.get(key, ()):
                if len(row) != n:
                    raise FlatarmError(f"parameter {key}: every configuration needs {n} joint angles, got {list(row)}")
        for key in self.parameters:
            if key.startswith(LENGTH_PREFIX):
                index = key[len(LENGTH_PREFIX):]
                if not index.isdigit() or not 1 <= int(index) <= n:
                    raise FlatarmError(f"parameter {key!r}: the arm has links 1..{n} (length_1 .. length_{n})")

    def _check_settings(self) -> None:
        """Known outputs, a relative tolerance in range and a positive integer chunk size."""
        unknown = [o for o in self.outputs if o not in OUTPUTS]
        if unknown:
            raise FlatarmError(f"output {unknown[0]!r} is not one of {sorted(OUTPUTS)}")
        if isinstance(self.rtol, bool) or not (isinstance(self.rtol, (int, float)) and 1e-12 <= self.rtol <= 0.1):
            raise FlatarmError(f"rtol = {self.rtol!r} must be a number in [1e-12, 0.1] (relative tolerance of "
                               "swept areas)")
        if isinstance(self.chunk_size, bool) or not isinstance(self.chunk_size, int) or self.chunk_size < 1:
            raise FlatarmError(f"chunk_size = {self.chunk_size!r} must be an integer >= 1")

    def _check_models(self) -> None:
        """The joint torques and the motion model known, and obstacles where the outputs need them."""
        joint_torque(self.scenario.arm, self.torque_spec)  # names and parameters checked now
        motion_class(self.motion, joint_torques={**self.scenario.torque_spec, **self.torque_spec},
                     gravity_m_s2=self.scenario.gravity_m_s2)  # the registry's rule, before any point runs
        if set(self.outputs) & OBSTACLE_OUTPUTS and not (self.obstacles or self.scenario.obstacles):
            raise FlatarmError("collision outputs need obstacles (in the scenario or the study file)")

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape, one axis per parameter."""
        return tuple(len(v) for v in self.parameters.values())

    @property
    def torque_spec(self) -> dict:
        """The joint torques as ``{name: {parameter: value}}``."""
        return {name: dict(params) for name, params in self.joint_torques}

    @property
    def size(self) -> int:
        """Number of grid points."""
        return int(np.prod(self.shape))

    def point(self, index: int) -> dict:
        """Parameter values of the flat grid point ``index``."""
        idx = np.unravel_index(index, self.shape)
        return {k: v[i] for (k, v), i in zip(self.parameters.items(), idx)}


def _normalise(key: str, values) -> tuple:
    """Parameter values as plain Python objects (so that fingerprints and coordinates are stable).

    Raises
    ------
    FlatarmError
        If a value is not of the parameter's kind: a damping model's name,
        a row of joint angles, or a finite number.
    """
    values = tuple(values)
    try:
        if key == "damping_model":
            choices = QUANTITIES[key].choices
            if not all(isinstance(v, str) and v in choices for v in values):
                raise ValueError(f"must be names among {choices}")
            return values
        if key in ("q_start", "q_end"):
            rows = tuple(tuple(_finite_number(x) for x in row) for row in values)
            return rows
        return tuple(_finite_number(v) for v in values)
    except (TypeError, ValueError) as exc:
        what = exc if isinstance(exc, ValueError) and str(exc).startswith("must") else (
            "must be rows of joint angles (rad)" if key in ("q_start", "q_end") else "must be finite numbers")
        raise FlatarmError(f"parameter {key} = {list(values)!r} {what}") from None


def _finite_number(value) -> float:
    if isinstance(value, (bool, str)) or not np.isfinite(float(value)):
        raise TypeError(value)
    return float(value)


def scenario_at(base: Scenario, params: dict) -> Scenario:
    """The base scenario with one grid point's parameters applied."""
    s = base
    if "q_start" in params or "q_end" in params:
        s = replace(s, q_start=tuple(params.get("q_start", s.q_start)), q_end=tuple(params.get("q_end", s.q_end)))
    lengths = {int(k[len(LENGTH_PREFIX):]): v for k, v in params.items() if k.startswith(LENGTH_PREFIX)}
    if lengths:

        arm = s.arm
        new_lengths = list(arm.lengths)
        outlines = list(arm.outlines)
        for i, a in lengths.items():
            if not 1 <= i <= arm.n_links:
                raise FlatarmError(f"parameter length_{i}: the arm has links 1..{arm.n_links}")
            new_lengths[i - 1] = float(a)
            if outlines[i - 1].is_segment:
                outlines[i - 1] = Outline.segment(outlines[i - 1].back, float(a))
        s = replace(s, arm=replace(arm, lengths=tuple(new_lengths), outlines=tuple(outlines)))
    return s.with_changes(stiffness=params.get("stiffness"), natural_period=params.get("natural_period"),
                          tf=params.get("tf"), damping_ratio=params.get("damping_ratio"), damping=params.get("damping"),
                          damping_model=params.get("damping_model"))


def evaluate_point(study: Study, index: int) -> tuple[dict, int, str]:
    """Outputs, status and message of one grid point; failures are caught and reported."""

    try:
        scenario = scenario_at(study.scenario, study.point(index))
        need_area = bool(set(study.outputs) & AREA_OUTPUTS)
        obstacles = (study.obstacles or scenario.obstacles) if set(study.outputs) & OBSTACLE_OUTPUTS else ()
        # every output is of the continuous motion (its end state, figures of merit, areas), none of the output
        # samples: two (the ends) serve, and only the outputs asked for are computed
        with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
            summary = evaluate(scenario, samples=2, area=need_area, rtol=study.rtol, obstacles=obstacles,
                               equivalent=bool({"equivalent_area_m2", "area_reduction_pct"} & set(study.outputs)),
                               motion=study.motion, joint_torques=study.torque_spec).summary(keys=set(study.outputs))
        return {k: summary[k] for k in study.outputs}, STATUS_OK, ""
    except Exception as exc:
        return {}, STATUS_FAILED, f"{type(exc).__name__}: {exc}"


def evaluate_chunk(study: Study, indices: Sequence[int]) -> dict:
    """Evaluate several grid points (one task of an executor), as columns: ``index`` (n,) int64 flat grid indices,
    ``status`` (n,) int8, ``message`` (n,) str, every output (n,) or (n, motors or joints) float64, NaN where a
    point failed: a few bytes a point to send back and store at once
    (:func:`flatarm.analysis.executors.store_columns`)."""
    indices = np.asarray(indices, dtype=np.int64).reshape(-1)
    results = [evaluate_point(study, int(i)) for i in indices]
    columns = {"index": indices, "status": np.array([r[1] for r in results], dtype=np.int8),
               "message": np.array([r[2] for r in results], dtype=str)}
    for name in study.outputs:
        column = np.full((len(indices), *_output_shape(study, name)), np.nan)
        for row, (outputs, _, _) in zip(column.reshape(len(indices), -1), results):
            if name in outputs:
                row[:] = np.asarray(outputs[name], dtype=float).reshape(-1)
        columns[name] = column
    return columns


def _output_shape(study: Study, name: str) -> tuple[int, ...]:
    """The shape of one point's value of output ``name``: () or (motors,) or (joints,)."""
    dim, arm = OUTPUTS[name][0], study.scenario.arm
    return () if dim is None else ({"motor": arm.n_motors, "joint": arm.n_links}[dim],)


# ---------------------------------------------------------------------------
# result dataset


def _coord_values(key: str, values: tuple):
    if key in ("q_start", "q_end"):
        return np.arange(len(values))
    if key == "damping_model":
        return np.array(values, dtype=object).astype(str)
    return np.asarray(values, dtype=float)


def empty_dataset(study: Study):
    """A result Dataset with every output NaN, ``status`` pending, ``message`` empty."""
    import xarray as xr

    dims = list(study.parameters)
    coords = {k: _coord_values(k, v) for k, v in study.parameters.items()}
    data_vars = {}
    for name in study.outputs:
        dim, unit = OUTPUTS[name]
        data_vars[name] = (dims + ([dim] if dim else []), np.full(study.shape + _output_shape(study, name), np.nan),
                           {"units": unit})
    data_vars["status"] = (dims, np.zeros(study.shape, dtype=np.int8),
                           {"flag_values": "0 pending, 1 ok, 2 failed"})
    data_vars["message"] = (dims, np.full(study.shape, "", dtype=object))
    for key in ("q_start", "q_end"):
        if key in study.parameters:
            data_vars[f"{key}_rad"] = ((key, "joint"), np.asarray(study.parameters[key], dtype=float), {"units": "rad"})
    ds = xr.Dataset(data_vars, coords=coords)
    for k in dims:
        if study_unit(k):
            ds[k].attrs["units"] = study_unit(k)
    if "natural_period" in study.parameters and study.scenario.arm.n_passive == 1:
        periods = study.parameters["natural_period"]
        ds = ds.assign_coords(stiffness=("natural_period",
                                         [study.scenario.arm.stiffness_for_period(T) for T in periods]))
        ds["stiffness"].attrs["units"] = QUANTITIES["stiffness"].unit
    ds.attrs.update(
        title=f"flatarm study {study.name}",
        scenario=study.scenario.name,
        damping_model=study.scenario.damping_model,
        area_rtol=study.rtol,
        conventions="dimensions are the study parameters; outputs named as `flatarm simulate --json`",
    )
    return ds


def write_dataset(ds, path: str | Path) -> Path:
    """Write a Dataset to NetCDF (h5netcdf) atomically, with its content checksum.

    See :func:`flatarm.base.io.write_netcdf`.
    """

    return write_netcdf(ds, path)


def load_dataset(path: str | Path):
    """Load a NetCDF result fully into memory (the file is closed afterwards), with the points of its journal.

    A running or interrupted study's result is its last snapshot and the journal files written since
    (:class:`flatarm.analysis.executors.Checkpoints`); both are read.

    Raises
    ------
    ResultFileError
        The file is missing or damaged (:func:`flatarm.base.io.read_netcdf`), or a journal file is
        (:func:`flatarm.analysis.executors.read_journal`); it is left as it is.
    """

    return read_result(path)


def run_study(
    study: Study,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
    write_every: float = 1.0,
):
    """Evaluate every grid point of ``study`` and write the Dataset to ``out`` (NetCDF).

    Parameters
    ----------
    out : path
        Result file (NetCDF); finished chunks go into its journal at most every
        ``write_every`` seconds, so an interruption loses at most the chunks of
        those seconds; it is rewritten whole at the start, now and then, and at the end.
    workers : int, optional
        1 for serial, more for local processes (default: all cores), or the
        number of local Dask workers with ``scheduler='local'``.
    scheduler : str, optional
        A Dask scheduler address, or ``'local'`` to start a ``LocalCluster``.
    resume : bool
        Continue the study in ``out``: points already done are kept and not
        evaluated again.  Without it an existing ``out`` is an error.
    progress : callable, optional
        ``progress(n_new_done, n_total_todo)`` after every chunk.

    Returns
    -------
    xarray.Dataset

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from flatarm import load_preset
    >>> study = Study(load_preset("paper"), {"tf": (0.5, 0.6)}, outputs=("torque_cost",))
    >>> ds = run_study(study, pathlib.Path(tempfile.mkdtemp()) / "tf.nc", workers=1)
    >>> ds.torque_cost.dims, bool((ds.status == STATUS_OK).all()), bool(ds.torque_cost[0] > ds.torque_cost[1])
    (('tf',), True, True)
    """
    out = Path(out)
    with OutputLock(out):
        if (out.exists() or journal_files(out)) and not resume:
            raise FlatarmError(f"{out} exists: pass resume=True (--resume) to continue it, or choose another file")
        if not out.exists() and journal_files(out):
            raise FlatarmError(f"{out} is gone but its journal {journal_folder(out)} is not: put the result back, "
                               "or move the journal away to start again")
        ds = empty_dataset(study)
        if resume and out.exists():
            old = load_dataset(out)
            if old.attrs.get("study_fingerprint") != fingerprint(study):
                raise FlatarmError(f"{out} holds a different study (its parameters, outputs, scenario or obstacles "
                                   "differ)")
            ds = old
        ds.attrs["study_fingerprint"] = fingerprint(study)
        _evaluate_pending(study, ds, out, make_executor(workers, scheduler), progress, write_every)
    return ds


def _evaluate_pending(study: Study, ds, out: Path, executor, progress, write_every: float) -> None:
    """Evaluate the points of ``ds`` still pending, journaling them as chunks finish and writing ``out`` whole at the
    start (a resumed study's file and journal merged), now and then (:class:`flatarm.analysis.executors.Checkpoints`),
    and at the end."""
    status = ds["status"].values.reshape(-1)
    todo = int((status == STATUS_PENDING).sum())
    checkpoints, sizes = Checkpoints(ds, out, write_dataset, write_every), executor.task_sizes(study.chunk_size, todo)
    try:
        checkpoints.snapshot()
        for columns in executor.map_chunks(evaluate_chunk, study, pending_chunks(status, sizes)):
            store_columns(ds, columns)
            checkpoints.add(columns)
            if progress is not None:
                progress(len(columns["index"]), todo)
    except WorkerLostError as exc:
        done = int((ds["status"].values != STATUS_PENDING).sum())
        raise WorkerLostError(f"{exc}; the {done} of {study.size} points finished are kept in {out}; resume the "
                              "study to evaluate the rest") from None
    finally:
        checkpoints.snapshot()
        executor.close()


def fingerprint(study: Study) -> str:
    """A hash of everything that changes a study's results, by content (to refuse resuming a different one).

    The scenario's full description (arm, outlines, motion, smoothness,
    damping, obstacles), the study's obstacles, the grid, the outputs and
    the area tolerance; floats by their exact ``repr``.
    """

    text = repr((sorted((k, tuple(map(repr, v))) for k, v in study.parameters.items()), study.outputs,
                 repr(study.rtol), repr(study.scenario), repr(study.obstacles), study.motion,
                 repr(study.joint_torques)))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------
# study files


def load_study(path: str | Path) -> Study:
    """Read a study TOML file.

    Form::

        [study]
        name = "stiffness-time"
        scenario = "paper"            # a preset name, or a scenario TOML path (relative to this file)
        outputs = ["swept_area_m2", "torque_cost", "peak_torque_nm"]
        rtol = 1e-4
        chunk_size = 16
        obstacles = "cell.toml"       # optional

        [parameters]
        tf = {start = 0.4, stop = 0.8, num = 9}
        stiffness = [1.5e-3, 2.6e-3, 5.0e-3]   # or k3 (the earlier name)
        damping_model = ["exact", "paper"]
        q_end = [[3.14159, 0.785, 0.0], [2.5, 0.5, 0.0]]
        length_3 = [0.06, 0.08, 0.10]
    """

    path = Path(path)
    doc = validated(StudyFile, read_toml(path), where=str(path))
    meta = doc.study
    scenario = (load_scenario(path.parent / meta.scenario) if meta.scenario.endswith(".toml")
                else load_preset(meta.scenario))
    obstacles = ()
    if meta.obstacles is not None:

        obstacles = load_obstacles(path.parent / meta.obstacles)
    try:
        return Study(scenario=scenario, parameters=dict(doc.parameters), outputs=tuple(meta.outputs or DEFAULT_OUTPUTS),
                     rtol=meta.rtol, chunk_size=meta.chunk_size, name=meta.name or path.stem, obstacles=obstacles)
    except FlatarmError as exc:
        raise ConfigError(f"{path}: {exc}") from None
