"""Field specifications for settings dataclasses, and one reader for YAML and wire dicts alike.

A settings dataclass declares each field with ``number(...)``, ``integer(...)``, ``choice(...)``,
``flag(...)``, ``text(...)`` or ``nested(...)``: the default, the unit-bearing name, the allowed
range or choices live in one place. ``read(cls, mapping, path, problems)`` checks a mapping
against them (unknown keys, types, ranges; NaN and infinities are refused) and builds the frozen
instance; ``to_wire`` turns an instance back into a plain dict that ``read`` accepts, so a setting
travels between processes through the same code that reads it from a scenario file. Pure.
"""
from __future__ import annotations

import dataclasses
import math
import reprlib
from typing import Any

_SHOW = reprlib.Repr()
_SHOW.maxlevel, _SHOW.maxlist, _SHOW.maxdict, _SHOW.maxstring, _SHOW.maxother = 2, 4, 4, 40, 40


def _spec(default: Any, kind: str, **meta: Any) -> Any:
    if isinstance(default, (dict, list, set)):
        raise TypeError("settings defaults must be immutable")
    factory = meta.pop("factory", None)
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata={"kind": kind, **meta})
    return dataclasses.field(default=default, metadata={"kind": kind, **meta})


def number(default: float | None, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
           optional: bool = False) -> Any:
    """A finite float within ``lo..hi`` (``lo`` excluded when ``lo_open``); ``optional``: None allowed."""
    return _spec(default, "number", lo=lo, hi=hi, lo_open=lo_open, optional=optional)


def integer(default: int, *, lo: int | None = None, hi: int | None = None) -> Any:
    """An integer within ``lo..hi``."""
    return _spec(default, "integer", lo=lo, hi=hi, lo_open=False, optional=False)


def choice(default: str, choices: tuple[str, ...]) -> Any:
    """One string of ``choices``."""
    return _spec(default, "choice", choices=tuple(choices))


def text(default: str, *, allow_empty: bool = False) -> Any:
    """A string (non-empty unless ``allow_empty``)."""
    return _spec(default, "text", allow_empty=allow_empty)


def flag(default: bool) -> Any:
    """true or false."""
    return _spec(default, "flag")


def nested(cls: type) -> Any:
    """Another settings dataclass, read from a nested mapping."""
    return _spec(None, "nested", cls=cls, factory=cls)


def show(v: Any) -> str:
    """A value as an error message shows it: its repr, cut short (never a whole expanded structure)."""
    return _SHOW.repr(v)


def type_name(v: Any) -> str:
    """How a value's type reads in an error message."""
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean", int: "an integer",
            float: "a number", type(None): "nothing (null)"}.get(type(v), type(v).__name__)


def join(path: str, key: str) -> str:
    """``a.b`` from ``a`` and ``b`` (``b`` alone at the top level)."""
    return f"{path}.{key}" if path else key


def check_number(v: Any, meta: dict, where: str, problems: list[str], integer_only: bool = False) -> Any:
    """Check one number against ``lo``/``hi``/``lo_open``; append a problem and return None when bad."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer_only and not isinstance(v, int)):
        if not (integer_only and isinstance(v, float) and v.is_integer()):
            problems.append(f"{where}: expected {'an integer' if integer_only else 'a number'}, got {type_name(v)} {show(v)}")
            return None
    if not math.isfinite(v):
        problems.append(f"{where}: expected a finite number, got {show(v)}")
        return None
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (v <= lo if meta.get("lo_open") else v < lo):
        problems.append(f"{where}: expected a value {'>' if meta.get('lo_open') else '>='} {lo}, got {v}")
        return None
    if hi is not None and v > hi:
        problems.append(f"{where}: expected a value <= {hi}, got {v}")
        return None
    return int(v) if integer_only else float(v)


def _value(f: dataclasses.Field, v: Any, where: str, problems: list[str]) -> Any:
    meta = f.metadata
    kind = meta["kind"]
    if kind == "nested":
        return read(meta["cls"], v, where, problems)
    if v is None and meta.get("optional"):
        return None
    if kind == "number":
        return check_number(v, meta, where, problems)
    if kind == "integer":
        return check_number(v, meta, where, problems, integer_only=True)
    if kind == "flag":
        if not isinstance(v, bool):
            problems.append(f"{where}: expected true or false, got {type_name(v)} {show(v)}")
            return None
        return v
    if not isinstance(v, str) or (not v.strip() and not (kind == "text" and meta.get("allow_empty"))):
        problems.append(f"{where}: expected a non-empty string, got {type_name(v)} {show(v)}")
        return None
    if kind == "choice" and v not in meta["choices"]:
        problems.append(f"{where}: expected one of {', '.join(meta['choices'])}, got '{v}'")
        return None
    return v


def read(cls: type, mapping: Any, path: str, problems: list[str], extra: tuple[str, ...] = ()) -> Any:
    """Build ``cls`` from ``mapping``; every problem goes to ``problems`` as ``PATH: what was
    expected (got ...)`` and the field keeps its default. ``extra`` names keys that the caller
    reads itself (accepted here, not set)."""
    fields = {f.name: f for f in dataclasses.fields(cls) if "kind" in f.metadata}
    if not isinstance(mapping, dict):
        problems.append(f"{path or '(top level)'}: expected a mapping, got {type_name(mapping)}")
        return cls()
    values = {}
    for key, v in mapping.items():
        where = join(path, str(key))
        if key in extra:
            continue
        if key not in fields:
            allowed = ", ".join(sorted([*fields, *extra]))
            problems.append(f"{where}: unknown key; allowed keys here: {allowed}")
            continue
        before = len(problems)
        out = _value(fields[key], v, where, problems)
        if len(problems) == before:
            values[key] = out
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:  # a check across fields (__post_init__)
        problems.append(f"{path or '(top level)'}: {exc}")
        return cls()


def to_wire(obj: Any) -> dict:
    """A settings instance as a plain JSON-ready dict (nested settings as dicts)."""
    out = {}
    for f in dataclasses.fields(obj):
        if "kind" not in f.metadata:
            continue
        v = getattr(obj, f.name)
        out[f.name] = to_wire(v) if f.metadata["kind"] == "nested" else v
    return out


class SettingsError(ValueError):
    """Settings read from the wire failed validation."""


def from_wire(cls: type, data: Any, what: str) -> Any:
    """Read settings that arrived in a message; raise SettingsError naming every problem."""
    problems: list[str] = []
    obj = read(cls, data, what, problems)
    if problems:
        raise SettingsError("; ".join(problems))
    return obj
