"""The schema's one error formatter: a pydantic error as one line naming file, table, key, value and what is allowed.

Every file :mod:`flatarm.files.schema` validates goes through :func:`validated`;
:func:`format_error` makes the line (an unknown key first, with the closest
allowed key).  Both stay importable from :mod:`flatarm.files.schema`.

Examples
--------
>>> from flatarm.files.schema import SpringTable
>>> validated(SpringTable, {"stiffness_nm_per_rad": 1e-3, "dampng_ratio": 0.1}, where="arm.toml", table="spring")
Traceback (most recent call last):
...
flatarm.base.errors.ConfigError: arm.toml [spring]: unknown key 'dampng_ratio' (did you mean 'damping_ratio'?)
"""

from __future__ import annotations

import difflib
from typing import Any, get_args

from pydantic import BaseModel, ValidationError

from ..base.errors import ConfigError

_MESSAGES = {
    "float_type": "must be a number", "float_parsing": "must be a number", "finite_number": "must be a finite number",
    "int_type": "must be an integer", "int_from_float": "must be an integer", "bool_type": "must be true or false",
    "string_type": "must be a string", "list_type": "must be a list", "dict_type": "must be a table",
    "model_type": "must be a table", "model_attributes_type": "must be a table",
}


def _where(loc: tuple, where: str, table: str | None, whole: bool = False) -> tuple[str, str]:
    """The ``file [table #i]`` prefix and the key (``key`` or ``key item i``) of an error location.

    With ``whole``, the location is a table (a rule over its keys), not a key.
    """
    names = [i for i, p in enumerate(loc) if isinstance(p, str)]
    last = len(loc) if whole or not names else names[-1]
    head, tail = loc[:last], loc[last:]
    label = table or ""
    for part in head:
        label += f" #{part + 1}" if isinstance(part, int) else ("." if label else "") + part
    prefix = where + (f" [{label}]" if label else "")
    key = ""
    if tail:
        items = [str(p + 1) for p in tail[1:]]
        key = str(tail[0]) + (f" item {'.'.join(items)}" if items else "")
    return prefix, key


def _allowed(model: type[BaseModel], loc: tuple) -> list[str]:
    """Keys allowed at ``loc`` (a path of field names and indices) in ``model``."""
    for part in (p for p in loc if isinstance(p, str)):
        field = model.model_fields.get(part)
        nested = [t for t in _model_types(field.annotation)] if field else []
        if not nested:
            return []
        model = nested[0]
    return sorted(model.model_fields)


def _model_types(annotation) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in get_args(annotation) for m in _model_types(arg)]


def format_error(exc: ValidationError, model: type[BaseModel], *, where: str, table: str | None = None) -> str:
    """One line for the first error of ``exc``: file, key path, value, what is allowed."""
    errors = exc.errors(include_url=False)
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])  # a typo first: it explains the rest
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and ("[" in p or p in ("str", "float", "int"))))
    kind = err["type"]
    prefix, key = _where(loc, where, table, whole=kind == "value_error")
    if kind == "extra_forbidden":
        allowed = _allowed(model, loc[:-1])
        close = difflib.get_close_matches(key, allowed, n=1)
        return f"{prefix}: unknown key {key!r}" + (f" (did you mean {close[0]!r}?)" if close else
                                                   f"; allowed keys: {', '.join(allowed)}")
    if kind == "missing":
        return f"{prefix}: missing key {key!r}" if key else f"{prefix}: missing"
    ctx = err.get("ctx", {})
    if kind == "value_error":
        return f"{prefix}: {ctx.get('error', err['msg'])}"
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
    if kind in bounds:
        what = f"must be {bounds[kind]} {next(iter(ctx.values()))}"
    elif kind == "literal_error":
        what = f"must be one of {ctx.get('expected')}"
    elif kind in ("too_short", "too_long"):
        bound = "at least" if kind == "too_short" else "at most"
        what = f"needs {bound} {ctx.get('min_length', ctx.get('max_length'))} values"
    else:
        what = _MESSAGES.get(kind, err["msg"][0].lower() + err["msg"][1:])
    return f"{prefix}: {key} = {err['input']!r} {what}" if key else f"{prefix}: {err['input']!r} {what}"


def validated(model: type[BaseModel], data: Any, *, where: str, table: str | None = None, error=ConfigError):
    """``data`` validated by ``model``; a failure raises ``error`` with :func:`format_error`'s line.

    Parameters
    ----------
    where : str
        The file (or ``<config>``) the data came from.
    table : str, optional
        The TOML table ``data`` is, when it is not the whole file.
    error : type
        The exception to raise (:class:`~flatarm.base.errors.ConfigError`, or
        :class:`~flatarm.base.errors.MeasurementError` for bench files).
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error(format_error(exc, model, where=where, table=table)) from None


__all__ = ["format_error", "validated"]
