"""Field specifications for settings and scenario-entity dataclasses, and one reader for YAML and
wire dicts alike.

A dataclass declares each field with ``number(...)``, ``integer(...)``, ``choice(...)``,
``flag(...)``, ``text(...)``, ``edge_ids(...)``, ``nested(...)`` or ``special(...)``: the default,
the unit-bearing name, the allowed range or choices live in one place. ``read(cls, mapping, path,
problems)`` checks a mapping against them (unknown keys, required keys, types, ranges; NaN and
infinities are refused) and builds the frozen instance; ``values`` does the same checks and gives
the field values, for a reader that adds what depends on other parts of the file (the network,
the other entities). ``to_wire`` turns a settings instance back into a plain dict that ``read``
accepts, so a setting travels between processes through the same code that reads it from a
scenario file.

Settings classes (``settings.py``, marked with ``@wire``) read every field from a key of its own
name, so their wire form is their record form. Scenario entities (``model.py``) may read a field
from a key of another name (``key="id"`` for ``actor_id``), convert it (``heading_deg`` in degrees
to ``heading_rad``), leave a ``special`` field to their reader (a shape no spec describes) or
carry fields without a spec that their reader derives (an RSU's ``x_m`` from ``at:``). Pure.
"""
from __future__ import annotations

import dataclasses
import math
import reprlib
import unicodedata
from collections.abc import Callable, Iterable, Mapping
from typing import Any, TypeVar

_SHOW = reprlib.Repr()
_SHOW.maxlevel, _SHOW.maxlist, _SHOW.maxdict, _SHOW.maxstring, _SHOW.maxother = 2, 4, 4, 40, 40

T = TypeVar("T")


def _spec(default: Any, kind: str, *, key: str | None = None, required: bool = False, omit_if_default: bool = False,
          **meta: Any) -> Any:
    if isinstance(default, (dict, list, set)):
        raise TypeError("field defaults must be immutable")
    factory = meta.pop("factory", None)
    meta = {"kind": kind, **meta}
    if key is not None:
        meta["key"] = key
    if required:
        meta["required"] = True
    if omit_if_default:  # recorded in the resolved scenario only when set (report.provenance, sim.replay)
        meta["omit_if_default"] = True
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def number(default: float | None, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
           optional: bool = False, key: str | None = None, required: bool = False,
           convert: Callable[[float], float] | None = None, omit_if_default: bool = False) -> Any:
    """A finite float within ``lo..hi`` (``lo`` excluded when ``lo_open``); ``optional``: None (null)
    allowed. ``convert``: applied to the value read (the limits are in the file's unit)."""
    return _spec(default, "number", lo=lo, hi=hi, lo_open=lo_open, optional=optional, key=key, required=required,
                 convert=convert, omit_if_default=omit_if_default)


def integer(default: int, *, lo: int | None = None, hi: int | None = None, strict: bool = False,
            key: str | None = None, required: bool = False) -> Any:
    """An integer within ``lo..hi``; ``strict``: a whole float (2.0) is refused as well."""
    return _spec(default, "integer", lo=lo, hi=hi, lo_open=False, optional=False, strict=strict, key=key,
                 required=required)


def choice(default: str | None, choices: tuple[str, ...] | Callable[[], tuple[str, ...]], *, key: str | None = None,
           required: bool = False, accept: Callable[[str], bool] | None = None, accept_text: str = "",
           omit_if_default: bool = False) -> Any:
    """One string of ``choices``: a tuple, or a function giving them when a value is read (names
    known only at run time, such as registered plug-ins). ``accept``: a test for further values
    beyond the list (described in errors by ``accept_text``)."""
    listed = choices if callable(choices) else tuple(choices)
    return _spec(default, "choice", choices=listed, key=key, required=required, accept=accept, accept_text=accept_text,
                 omit_if_default=omit_if_default)


def choices_of(meta: Mapping[str, Any]) -> tuple[str, ...]:
    """The choices of a ``choice`` field's spec (called when they are given by a function)."""
    listed = meta["choices"]
    return tuple(listed()) if callable(listed) else tuple(listed)


def choice_problem(meta: Mapping[str, Any], v: str) -> str | None:
    """What is wrong with ``v`` for a ``choice`` field's spec (``expected one of ...``), or None."""
    accept = meta.get("accept")
    if accept is not None and accept(v):  # first: it may spare computing the choices
        return None
    names = choices_of(meta)
    if v in names:
        return None
    extra = f" or {meta['accept_text']}" if meta.get("accept_text") else ""
    return f"expected one of {', '.join(names)}{extra}"


def text(default: str | None, *, allow_empty: bool = False, key: str | None = None, required: bool = False) -> Any:
    """A string (non-empty unless ``allow_empty``)."""
    return _spec(default, "text", allow_empty=allow_empty, key=key, required=required)


def flag(default: bool, *, key: str | None = None) -> Any:
    """true or false."""
    return _spec(default, "flag", key=key)


def edge_ids(*, required: bool = False, key: str | None = None) -> Any:
    """A non-empty list of edge ids (non-empty strings), kept as a tuple; () when absent."""
    return _spec((), "edges", key=key, required=required)


def nested(cls: type) -> Any:
    """Another settings dataclass, read from a nested mapping."""
    return _spec(None, "nested", cls=cls, factory=cls)


def special(default: Any, *, key: str | None = None, required: bool = False, omit_if_default: bool = False) -> Any:
    """A key whose shape no spec above describes (a range, a list of lanes, a sub-entity read
    against the network): accepted here with its default, read by the entity's own reader."""
    return _spec(default, "special", key=key, required=required, omit_if_default=omit_if_default)


def wire(cls: type[T]) -> type[T]:
    """Mark a settings dataclass whose every field has a spec read from a key of its own name: its
    record and wire form is ``to_wire``'s, read back with ``from_wire``."""
    cls.__fields_wire__ = True  # type: ignore[attr-defined]
    return cls


def is_wire(cls: Any) -> bool:
    """Whether ``cls`` is a settings class marked with ``@wire``."""
    return bool(getattr(cls, "__fields_wire__", False))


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


def check_number(v: Any, meta: Mapping[str, Any], where: str, problems: list[str], integer_only: bool = False) -> Any:
    """Check one number against ``lo``/``hi``/``lo_open``; append a problem and return None when bad."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer_only and not isinstance(v, int)):
        if not (integer_only and isinstance(v, float) and v.is_integer() and not meta.get("strict")):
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


def _text(meta: Mapping[str, Any], v: Any, where: str, problems: list[str]) -> Any:
    kind = meta["kind"]
    empty_ok = kind == "text" and meta.get("allow_empty")
    if not isinstance(v, str) or (not v.strip() and not empty_ok):
        problems.append(f"{where}: expected {'a' if empty_ok else 'a non-empty'} string, got {type_name(v)} {show(v)}")
        return None
    if any(unicodedata.category(c) == "Cc" and c not in "\n\r\t" for c in v):  # SUMO's XML refuses them in an id
        problems.append(f"{where}: expected text without control characters, got {show(v)}")
        return None
    problem = choice_problem(meta, v) if kind == "choice" else None
    if problem:
        problems.append(f"{where}: {problem}, got '{v}'")
        return None
    return v


def _value(f: dataclasses.Field[Any], v: Any, where: str, problems: list[str]) -> Any:
    meta = f.metadata
    kind = meta["kind"]
    if kind == "nested":
        return read(meta["cls"], v, where, problems)
    if v is None and meta.get("optional"):
        return None
    if kind == "number":
        out = check_number(v, meta, where, problems)
        return meta["convert"](out) if out is not None and meta.get("convert") else out
    if kind == "integer":
        return check_number(v, meta, where, problems, integer_only=True)
    if kind == "flag":
        if not isinstance(v, bool):
            problems.append(f"{where}: expected true or false, got {type_name(v)} {show(v)}")
            return None
        return v
    if kind == "edges":
        if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
            problems.append(f"{where}: expected a non-empty list of edge ids (strings), got {show(v)}")
            return None
        return tuple(v)
    return _text(meta, v, where, problems)


def key_of(f: dataclasses.Field[Any]) -> str:
    """The file key a field is read from (its own name unless its spec says ``key=``)."""
    return str(f.metadata.get("key", f.name))


def specs(cls: type) -> dict[str, dataclasses.Field[Any]]:
    """The fields of ``cls`` that carry a spec, by the file key each is read from."""
    return {key_of(f): f for f in dataclasses.fields(cls) if "kind" in f.metadata}


def default(cls: type, name: str) -> Any:
    """The declared default of field ``name`` of ``cls`` (its factory's value for a nested one)."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def check(cls: type, name: str, v: Any, where: str, problems: list[str]) -> Any:
    """``v`` read with the spec of ``cls``'s field ``name`` (for a value inside a ``special``
    shape, such as one lane of a list); the field's default, and a problem, when bad."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    before = len(problems)
    out = _value(f, v, where, problems)
    return default(cls, name) if len(problems) > before else out


def values(cls: type, mapping: Any, path: str, problems: list[str], *, extra: Iterable[str] = (),
           only: Iterable[str] | None = None, required: Iterable[str] | None = None,
           defaults: Mapping[str, Any] | None = None) -> dict[str, Any] | None:
    """The values of ``cls``'s spec fields read from ``mapping`` (by field name; None and a
    problem when ``mapping`` is not a mapping). A missing, bad or ``special`` key gives the
    default: ``defaults[name]`` where given (a default that depends on the file, such as the
    scenario's duration), else the declared one. Problems read ``PATH: what was expected (got
    ...)``. ``extra``: further keys the caller reads itself; ``only``: the field names this form
    of the entity accepts (default: all); ``required``: the keys that must be present (default:
    the fields declared ``required``), extra keys among them."""
    fields = specs(cls)
    if only is not None:
        keep = set(only)
        fields = {k: f for k, f in fields.items() if f.name in keep}
    extra = tuple(extra)
    if not isinstance(mapping, dict):
        problems.append(f"{path or '(top level)'}: expected a mapping, got {type_name(mapping)}")
        return None
    out = {f.name: (defaults or {}).get(f.name, default(cls, f.name)) for f in fields.values()}
    for key, v in mapping.items():
        if key in extra:
            continue
        if key not in fields:
            allowed = ", ".join(sorted([*fields, *extra]))
            problems.append(f"{join(path, str(key))}: unknown key; allowed keys here: {allowed}")
            continue
        f = fields[key]
        if f.metadata["kind"] == "special":
            continue
        before = len(problems)
        value = _value(f, v, join(path, str(key)), problems)
        if len(problems) == before:
            out[f.name] = value
    must = required if required is not None else [k for k, f in fields.items() if f.metadata.get("required")]
    for key in sorted(must):
        if key not in mapping:
            problems.append(f"{join(path, key)}: required key is missing")
    return out


def read(cls: type[T], mapping: Any, path: str, problems: list[str], extra: tuple[str, ...] = ()) -> T:
    """Build ``cls`` from ``mapping``; every problem goes to ``problems`` as ``PATH: what was
    expected (got ...)`` and the field keeps its default. ``extra`` names keys that the caller
    reads itself (accepted here, not set)."""
    got = values(cls, mapping, path, problems, extra=extra)
    if got is None:
        return cls()
    try:
        return cls(**got)
    except (TypeError, ValueError) as exc:  # a check across fields (__post_init__)
        problems.append(f"{path or '(top level)'}: {exc}")
        return cls()


def items(mapping: Mapping[str, Any], key: str, path: str, problems: list[str]) -> list[Any]:
    """The list ``mapping[key]``; [] when absent, null or not a list (a problem then)."""
    v = mapping.get(key)
    if v is None:
        return []
    if not isinstance(v, list):
        problems.append(f"{join(path, key)}: expected a list, got {type_name(v)}")
        return []
    return v


def to_wire(obj: Any) -> dict[str, Any]:
    """A settings instance (a ``@wire`` class) as a plain JSON-ready dict (nested settings as dicts)."""
    out = {}
    for f in dataclasses.fields(obj):
        if "kind" not in f.metadata:
            continue
        v = getattr(obj, f.name)
        out[f.name] = to_wire(v) if f.metadata["kind"] == "nested" else v
    return out


class SettingsError(ValueError):
    """Settings read from the wire failed validation."""


def from_wire(cls: type[T], data: Any, what: str) -> T:
    """Read settings that arrived in a message; raise SettingsError naming every problem."""
    problems: list[str] = []
    obj = read(cls, data, what, problems)
    if problems:
        raise SettingsError("; ".join(problems))
    return obj
