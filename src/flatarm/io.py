"""Atomic file writing and small CSV helpers (the only module that writes files)."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from collections.abc import Iterator, Sequence

import numpy as np


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    A reader never sees a half-written file, and an interrupted write leaves
    the previous file (if any) intact.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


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
        Lines written first, each prefixed with ``# ``.
    """
    data = np.asarray(data, dtype=float)
    lines = [f"# {c}" for c in comments]
    lines.append(",".join(columns))
    body = "\n".join(",".join(f"{v:.12g}" for v in row) for row in data)
    return write_text(path, "\n".join(lines) + "\n" + body + ("\n" if len(data) else ""))


def read_toml(path: str | Path, *, error=None) -> dict:
    """Parse a TOML file; unreadable or invalid files raise ``error`` (default ConfigError) naming the file."""
    import tomllib

    from .errors import ConfigError

    error = error or ConfigError
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None


def read_csv_table(path: str | Path, *, what: str = "table") -> tuple[list[str], np.ndarray]:
    """Read a numeric CSV: '#' comment lines, one header row, then rows of numbers.

    Returns the column names (units in brackets stripped) and the data (N, k).
    Errors name the file, the line and the problem.
    """
    from .errors import MeasurementError

    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise MeasurementError(f"{path}: cannot read {what} ({exc.strerror})") from None
    header, rows = None, []
    for lineno, line in enumerate(lines, start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header = [c.split("[")[0].strip() for c in cells]
            continue
        if len(cells) != len(header):
            raise MeasurementError(f"{path}:{lineno}: {len(cells)} values, the header has {len(header)} columns")
        try:
            rows.append([float(c) if c.lower() not in ("", "nan") else np.nan for c in cells])
        except ValueError:
            raise MeasurementError(f"{path}:{lineno}: not a number in {s!r}") from None
    if header is None or not rows:
        raise MeasurementError(f"{path}: no header or no data rows in {what}")
    return header, np.asarray(rows, dtype=float)


def check_increasing(path, t: np.ndarray) -> None:
    """Raise MeasurementError naming the file and data row where time stops increasing."""
    from .errors import MeasurementError

    step = np.diff(t)
    if np.any(step <= 0):
        i = int(np.flatnonzero(step <= 0)[0])
        raise MeasurementError(f"{path}: time is not increasing at data row {i + 2} (t = {t[i + 1]:g} s after "
                               f"{t[i]:g} s)")


def read_joint_trajectory(path: str | Path, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """Times (N,) and joint angles (N, n) from a CSV with columns ``t, q1..qn`` (s, rad)."""
    from .errors import MeasurementError

    header, data = read_csv_table(path, what="joint trajectory")
    need = ["t"] + [f"q{i + 1}" for i in range(n_joints)]
    missing = [c for c in need if c not in header]
    if missing:
        raise MeasurementError(f"{path}: missing column(s) {', '.join(missing)}; need {', '.join(need)}")
    cols = data[:, [header.index(c) for c in need]]
    bad = np.flatnonzero(~np.all(np.isfinite(cols), axis=1))
    if bad.size:
        raise MeasurementError(f"{path}: data row {bad[0] + 1} has a missing or non-finite value")
    t = cols[:, 0]
    check_increasing(path, t)
    return t, cols[:, 1:]
