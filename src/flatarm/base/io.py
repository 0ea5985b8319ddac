"""Atomic file writing and small CSV helpers (the only module that writes files)."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
import tempfile
import tomllib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ConfigError, FlatarmError, MeasurementError, ResultFileError


@contextlib.contextmanager
def atomic_path(path: str | Path, *, keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    A reader never sees a half-written file, and an interrupted write leaves
    the previous file (if any) intact.  The file gets the permissions a plain
    ``open(path, "w")`` would give it: those of the file it replaces, or
    ``0o666`` less the umask for a new one (not ``mkstemp``'s private 0o600).
    ``keep_suffix``: the temporary name ends in ``path``'s suffix too (``.x.tmp.gif``), for writers that choose
    the format by the name (matplotlib's animation writers).
    """

    path = Path(path)
    if path.is_dir():
        raise FlatarmError(f"{path} is a directory: give a file name to write")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        suffix = ".tmp" + (path.suffix if keep_suffix else "")
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    except OSError as exc:
        raise FlatarmError(f"{path}: cannot write here ({exc.strerror or exc})") from None
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _plain_open_mode(path))  # after the write: a writer may have made the file anew
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _plain_open_mode(path: Path) -> int:
    """Permission bits ``open(path, "w")`` leaves: the existing file's, else ``0o666 & ~umask``."""

    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:  # a new file: what the umask leaves of 0o666
        umask = os.umask(0o077)  # the only way to read it; restrictive meanwhile, should another thread create a file
        os.umask(umask)
        return 0o666 & ~umask


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path: str | Path, obj) -> Path:
    """Write ``obj`` as indented JSON, atomically (see :func:`to_json`)."""
    return write_text(path, to_json(obj) + "\n")


def to_json(obj) -> str:
    """Strict JSON text of ``obj``: arrays as lists, NaN and infinities as ``null`` (JSON has neither)."""
    return json.dumps(_json_safe(obj), indent=2, allow_nan=False)


def _json_safe(obj):
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_json_safe(v) for v in (obj.tolist() if isinstance(obj, np.ndarray) else obj)]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_csv(path: str | Path, columns: Sequence[str], data: np.ndarray, *, comments: Sequence[str] = ()) -> Path:
    """Write a table atomically: ``# comment`` lines, a header row, then the rows.

    Parameters
    ----------
    columns : sequence of str
        Column names, with their unit in brackets, e.g. ``"t [s]"``.
    data : ndarray, shape (N, len(columns))
    comments : sequence of str
        Lines written first, each prefixed with ``#`` and a space.
    """
    data = np.asarray(data, dtype=float)
    lines = [f"# {c}" for c in comments]
    lines.append(",".join(columns))
    body = "\n".join(",".join(f"{v:.12g}" for v in row) for row in data)
    return write_text(path, "\n".join(lines) + "\n" + body + ("\n" if len(data) else ""))


def read_toml(path: str | Path, *, error=None) -> dict:
    """Parse a TOML file; unreadable or invalid files raise ``error`` (default ConfigError) naming the file."""


    error = error or ConfigError
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None


#: Attribute of a NetCDF file written by :func:`write_netcdf`: the SHA-256 of its contents, checked on reading.
CHECKSUM_ATTR = "flatarm_content_sha256"


def write_netcdf(ds, path: str | Path) -> Path:
    """Write an xarray Dataset to NetCDF (h5netcdf) atomically, with its content checksum (:data:`CHECKSUM_ATTR`)."""
    with atomic_path(path) as tmp:
        ds.assign_attrs({CHECKSUM_ATTR: content_checksum(ds)}).to_netcdf(tmp, engine="h5netcdf", invalid_netcdf=False)
    return Path(path)


def read_netcdf(path: str | Path):
    """A NetCDF file read fully into memory (and closed), its content checksum verified and dropped.

    Raises
    ------
    ResultFileError
        When the file is missing, or unreadable or damaged (bytes changed, truncated, not NetCDF): the
        message names the file and says to move it away, for it is never overwritten.
    """
    import xarray as xr


    path = Path(path)
    if not path.exists():
        raise ResultFileError(f"{path}: no such result file")
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
        stored = ds.attrs.pop(CHECKSUM_ATTR, None)  # files of earlier versions have none
        problem = None if stored in (None, content_checksum(ds)) else "its contents do not match their checksum"
    except Exception as exc:
        problem = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
    if problem:
        raise ResultFileError(f"{path} is damaged or not a flatarm result ({problem}); it was left untouched: move it "
                              f"away (mv {path} {path}.damaged) or write to another file (--out)")
    return ds


def content_checksum(ds) -> str:
    """SHA-256 (hex) of a Dataset's variables: names, dimensions and values as they read back from NetCDF.

    Numbers are hashed as float64 (a variable may read back in another width) with every NaN alike, strings
    as text, so that a file read back has the checksum of the Dataset written.
    """

    digest = hashlib.sha256()
    for name in sorted(map(str, ds.variables)):
        values = np.asarray(ds.variables[name].values)
        digest.update(f"{name}{ds.variables[name].dims}{values.shape}".encode())
        if values.dtype.kind in "biuf":
            numbers = values.astype(np.float64)
            digest.update(np.where(np.isnan(numbers), np.nan, numbers).tobytes())
        else:  # strings (and anything else) as text
            digest.update("\0".join(map(str, values.reshape(-1))).encode())
    return digest.hexdigest()


#: Units a CSV header may give in brackets: the quantity and the factor to SI (s, rad, m; counts and px as is).
UNITS = {"s": ("time", 1.0), "ms": ("time", 1e-3), "rad": ("angle", 1.0), "deg": ("angle", np.pi / 180),
         "counts": ("counts", 1.0), "px": ("pixels", 1.0), "m": ("length", 1.0), "mm": ("length", 1e-3),
         "rad/s": ("angular velocity", 1.0), "deg/s": ("angular velocity", np.pi / 180), "N m": ("torque", 1.0),
         "A": ("current", 1.0)}
#: Largest magnitude of a value of each quantity (SI): beyond, a value is corrupt, not measured.
VALUE_LIMITS = {"time": 1e7, "angle": 1e4, "counts": 1e15, "pixels": 1e7, "length": 1e4, "angular velocity": 1e8,
                "torque": 1e12, "current": 1e12}


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class CsvTable:
    """A numeric CSV table with units, read and checked (see :func:`read_csv_table`).

    Attributes
    ----------
    path : Path
    names : list of str
        Column names, units stripped.
    units : list of str or None
        Each column's unit from its ``[...]``; None where the header gives none.
    data : ndarray (N, k)
        Values as written (NaN for empty cells).
    lines : ndarray (N,)
        File line number of each row, for messages.
    """

    path: Path
    names: list
    units: list
    data: np.ndarray
    lines: np.ndarray

    def has(self, name: str) -> bool:
        """Whether the table has a column ``name``."""
        return name in self.names

    def column(self, name: str, kind: str, default_unit: str, *, finite: bool = True) -> np.ndarray:
        """Column ``name`` (N,) in SI units, checked to be a ``kind`` quantity within :data:`VALUE_LIMITS`.

        A column without a unit is read in ``default_unit``.
        """

        i = self.names.index(name)
        unit = self.units[i] or default_unit
        if UNITS[unit][0] != kind:
            allowed = ", ".join(u for u, (k, _) in UNITS.items() if k == kind)
            raise MeasurementError(f"{self.path}: column {name!r} is in [{unit}], which is not a {kind} unit; "
                                   f"use one of {allowed}")
        values = self.data[:, i] * UNITS[unit][1]
        bad = ~np.isfinite(values) if finite else np.zeros(values.shape, bool)
        bad |= np.abs(np.nan_to_num(values)) > VALUE_LIMITS[kind]
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            raise MeasurementError(f"{self.path}:{self.lines[j]}: {name} = {float(self.data[j, i])!r} {unit} "
                                   f"must be finite and within +-{VALUE_LIMITS[kind] / UNITS[unit][1]:g} {unit}")
        return values

    def check_increasing(self, t: np.ndarray) -> None:
        """Raise :class:`MeasurementError` naming the file and line where time stops increasing."""

        step = np.diff(t)
        if np.any(step <= 0):
            i = int(np.flatnonzero(step <= 0)[0])
            raise MeasurementError(f"{self.path}:{self.lines[i + 1]}: time is not increasing (t = {t[i + 1]:g} s "
                                   f"after {t[i]:g} s)")


def _csv_header(path: Path, lineno: int, cells: list[str], line: str) -> tuple[list[str], list[str | None]]:
    """Column names and units (None where a column has none) of a header row ``name [unit], ...``."""
    header, units = [], []
    for c in cells:
        name, _, rest = c.partition("[")
        unit = rest.rstrip("]").strip() if rest else None
        if unit is not None and unit not in UNITS:
            raise MeasurementError(f"{path}:{lineno}: column {c!r}: unknown unit {unit!r}; known units: "
                                   f"{', '.join(UNITS)}")
        header.append(name.strip())
        units.append(unit)
    if len(set(header)) < len(header):
        raise MeasurementError(f"{path}:{lineno}: a column name appears twice in {line!r}")
    return header, units


def read_csv_table(path: str | Path, *, what: str = "table") -> CsvTable:
    """Read a numeric CSV: '#' comment lines, one header row ``name [unit]``, then rows of numbers.

    Units in brackets must be one of :data:`UNITS`.  Errors name the file,
    the line and the problem.
    """

    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise MeasurementError(f"{path}: cannot read {what} ({getattr(exc, 'strerror', None) or exc})") from None
    header, units, rows, numbers = None, None, [], []
    for lineno, line in enumerate(lines, start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header, units = _csv_header(path, lineno, cells, s)
            continue
        if len(cells) != len(header):
            raise MeasurementError(f"{path}:{lineno}: {len(cells)} values, the header has {len(header)} columns")
        try:
            rows.append([float(c) if c.lower() not in ("", "nan") else np.nan for c in cells])
        except ValueError:
            raise MeasurementError(f"{path}:{lineno}: not a number in {s!r}") from None
        numbers.append(lineno)
    if header is None or not rows:
        raise MeasurementError(f"{path}: no header or no data rows in {what}")
    return CsvTable(path, header, units, np.asarray(rows, dtype=float), np.asarray(numbers))


def read_joint_trajectory(path: str | Path, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """Times (N,) (s) and joint angles (N, n) (rad) from a CSV with columns ``t, q1..qn``.

    Units in brackets are honoured (``t [ms]``, ``q1 [deg]``); a ``q``
    column beyond the arm's joints is an error, not silently dropped.
    """

    table = read_csv_table(path, what="joint trajectory")
    need = ["t"] + [f"q{i + 1}" for i in range(n_joints)]
    missing = [c for c in need if not table.has(c)]
    if missing:
        raise MeasurementError(f"{path}: missing column(s) {', '.join(missing)}; need {', '.join(need)}")
    extra = [c for c in table.names if c.startswith("q") and c[1:].isdigit() and c not in need]
    if extra:
        raise MeasurementError(f"{path}: column(s) {', '.join(extra)} but the arm has {n_joints} joints "
                               f"(q1..q{n_joints})")
    t = table.column("t", "time", "s")
    table.check_increasing(t)
    q = np.column_stack([table.column(c, "angle", "rad") for c in need[1:]])
    if t.size < 2:
        raise MeasurementError(f"{path}: a joint trajectory needs at least 2 rows, got {t.size}")
    return t, q
