"""Field specifications of the wire messages, beside the settings' own (``scenario.fields``).

A message dataclass (``wire.messages``) declares each field with a spec: the settings' kinds
(``number``, ``integer``, ``text``, ``flag``, with ``REQUIRED`` as their default) for scalars, and the
wire's kinds below for what only messages hold: settings dataclasses (``settings``), named rows
(``rows``, ``row``), a state mapping with required keys (``state``), waypoints, the plan's
statistics, raw DENM bytes (``alerts``) and plain JSON lists and objects. ``check(field, value,
where)`` validates one received value against its spec and returns it (raising ``SpecError``
with a one-line reason); the codec derives everything from these specs. Pure.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

from react_cosim.scenario import fields
from react_cosim.wire import rows

REQUIRED: Any = dataclasses.MISSING
"""The default of a field every message of its type must carry."""


class SpecError(ValueError):
    """A received value does not match its field's spec."""


def _wire(kind: str, default: Any = REQUIRED, **meta: Any) -> Any:
    return dataclasses.field(default=default, metadata={"kind": kind, **meta})


def settings(cls: type, *, optional: bool = False) -> Any:
    """A settings dataclass (``fields.to_wire`` on the way out, ``fields.from_wire`` in); with
    ``optional``, None is allowed and is the default."""
    return _wire("settings", None if optional else REQUIRED, cls=cls, optional=optional)


def entity(cls: type, *, skip: tuple[str, ...] = ()) -> Any:
    """A scenario entity (``scenario.model``, e.g. ``Rsu``) by its field names, without the fields
    in ``skip`` (they arrive as their defaults). Its file form differs (file keys such as ``id``,
    units such as ``heading_deg``), so it is not read with ``fields.from_wire``: each value is
    checked against its field's kind and, where the field converts no unit, its limits."""
    return _wire("entity", cls=cls, skip=skip)


def entity_to_json(obj: Any, skip: tuple[str, ...]) -> dict[str, Any]:
    """An entity's wire form: field name -> value, nested settings as ``fields.to_wire`` dicts."""
    return {f.name: fields.to_wire(getattr(obj, f.name)) if f.metadata.get("kind") == "nested" else getattr(obj, f.name)
            for f in dataclasses.fields(obj) if f.name not in skip}


def row_list(schema: dict[str, tuple[type, ...]]) -> Any:
    """A list of named rows of ``schema`` (``wire.rows``)."""
    return _wire("rows", schema=schema)


def row(schema: dict[str, tuple[type, ...]], *, optional_key: bool = False) -> Any:
    """One named row of ``schema`` or None; ``optional_key``: may be absent (reads as None)."""
    return _wire("row", None if optional_key else REQUIRED, schema=schema)


def state(required_keys: tuple[str, ...]) -> Any:
    """A JSON object that holds at least ``required_keys``."""
    return _wire("state", required=required_keys)


def json_list() -> Any:
    """A JSON array (its rows are checked where they are read)."""
    return _wire("list")


def json_object(*, optional: bool = False) -> Any:
    """A JSON object (or None with ``optional``, then also the default)."""
    return _wire("object", None if optional else REQUIRED, optional=optional)


def opt_text() -> Any:
    """A string or None."""
    return _wire("opt_text")


def waypoints() -> Any:
    """1..200 rows ``[t_s, x_m, y_m, speed_mps]`` of finite numbers, times rising, speeds >= 0."""
    return _wire("waypoints")


def v2x_stats() -> Any:
    """``plan.v2x`` (``rows.check_v2x_stats``)."""
    return _wire("v2x_stats")


def react_stats() -> Any:
    """``plan.react`` (``rows.check_react_stats``)."""
    return _wire("react_stats")


def alerts() -> Any:
    """A tuple of DENM payloads, raw bytes each (carried after the frame's header)."""
    return _wire("alerts")


def check_waypoints(wps: Any) -> None:
    """Waypoints: 1..200 rows of 4 finite numbers ``[t_s, x_m, y_m, speed_mps]`` with rising time."""
    if not isinstance(wps, list) or not 1 <= len(wps) <= 200:
        raise SpecError(f"plan has {len(wps) if isinstance(wps, list) else 'no list of'} waypoints, expected 1..200")
    last_t = -math.inf
    for r in wps:
        if not isinstance(r, list) or len(r) != 4:
            raise SpecError("each waypoint must be [t_s, x_m, y_m, speed_mps]")
        for v in r:
            t = type(v)
            if (t is float or t is int) and math.isfinite(v):
                continue  # the common case (bool and subclasses go on below)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SpecError("waypoint values must be finite numbers")
        if r[0] <= last_t:
            raise SpecError("waypoint times must increase")
        if r[3] < 0:
            raise SpecError("waypoint speed must be >= 0")
        last_t = r[0]


def _scalar(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    meta, kind = f.metadata, f.metadata["kind"]
    if kind in ("number", "integer"):
        if v is None and meta.get("optional"):
            return None
        problems: list[str] = []
        out = fields.check_number(v, dict(meta), where, problems, integer_only=kind == "integer")
        if problems:
            raise SpecError(problems[0])
        return out if kind == "integer" else v  # a number keeps its exact value and type
    if kind == "flag":
        if not isinstance(v, bool):
            raise SpecError(f"{where}: expected true or false, got {fields.type_name(v)}")
        return v
    if not isinstance(v, str) or (not v and not meta.get("allow_empty")):
        raise SpecError(f"{where}: expected a non-empty string, got {fields.type_name(v)}")
    problem = fields.choice_problem(meta, v) if kind == "choice" else None
    if problem:
        raise SpecError(f"{where}: {problem}, got {fields.show(v)}")
    return v


def _settings(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    if v is None and f.metadata["optional"]:
        return None
    try:
        return fields.from_wire(f.metadata["cls"], v, where)
    except fields.SettingsError as exc:
        raise SpecError(str(exc)) from None


def _entity_value(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    """One field of an entity: nested settings read with ``fields.from_wire``; numbers finite
    (within the limits unless the field converts a unit); text a non-empty string."""
    kind = f.metadata.get("kind")
    if kind == "nested":
        try:
            return fields.from_wire(f.metadata["cls"], v, where)
        except fields.SettingsError as exc:
            raise SpecError(str(exc)) from None
    if kind == "text":
        if not isinstance(v, str) or not v:
            raise SpecError(f"{where}: expected a non-empty string, got {fields.type_name(v)}")
        return v
    problems: list[str] = []
    limits = {} if kind not in ("number", "integer") or f.metadata.get("convert") else dict(f.metadata)
    out = fields.check_number(v, limits, where, problems, integer_only=kind == "integer")
    if problems:
        raise SpecError(problems[0])
    return out if kind == "integer" else v


def _entity(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    cls, skip = f.metadata["cls"], f.metadata["skip"]
    wanted = [g for g in dataclasses.fields(cls) if g.name not in skip]
    if not isinstance(v, dict) or set(v) != {g.name for g in wanted}:
        raise SpecError(f"{where}: expected an object with the keys {', '.join(g.name for g in wanted)}")
    return cls(**{g.name: _entity_value(g, v[g.name], f"{where}.{g.name}") for g in wanted})


def _rows(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    try:
        rows.check_rows(v, f.metadata["schema"], where)
    except rows.RowError as exc:
        raise SpecError(str(exc)) from None
    return v


def _row(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    if v is None:
        return None
    _rows(f, [v], where)
    return v


def _state(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    if not isinstance(v, dict):
        raise SpecError(f"{where}: expected an object, got {fields.type_name(v)}")
    for k in f.metadata["required"]:
        if k not in v:
            raise SpecError(f"{where} lacks '{k}'")
    return v


def _typed(types: tuple[type, ...], what: str) -> Callable[[dataclasses.Field[Any], Any, str], Any]:
    def check(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
        if not isinstance(v, types) and not (v is None and f.metadata.get("optional")):
            raise SpecError(f"{where}: expected {what}, got {fields.type_name(v)}")
        return v
    return check


def _stats(fn: Callable[[Any], None]) -> Callable[[dataclasses.Field[Any], Any, str], Any]:
    def check(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
        try:
            fn(v)
        except (rows.RowError, SpecError) as exc:
            raise SpecError(str(exc)) from None
        return v
    return check


def _alerts(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    if not isinstance(v, tuple) or not all(isinstance(a, bytes) for a in v):
        raise SpecError(f"{where}: expected a tuple of DENM payloads (bytes)")
    return v


def _opt_text(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    if v is not None and not isinstance(v, str):
        raise SpecError(f"{where}: expected a string or null, got {fields.type_name(v)}")
    return v


_CHECKS: dict[str, Callable[[dataclasses.Field[Any], Any, str], Any]] = {
    "number": _scalar, "integer": _scalar, "flag": _scalar, "text": _scalar, "choice": _scalar,
    "settings": _settings, "entity": _entity, "rows": _rows, "row": _row, "state": _state,
    "list": _typed((list,), "a list"), "object": _typed((dict,), "an object"), "opt_text": _opt_text,
    "waypoints": _stats(check_waypoints), "v2x_stats": _stats(rows.check_v2x_stats),
    "react_stats": _stats(rows.check_react_stats), "alerts": _alerts,
}


def check(f: dataclasses.Field[Any], v: Any, where: str) -> Any:
    """The received value ``v`` of field ``f`` (``where`` names it in errors), checked against its
    spec; SpecError with a one-line reason when it does not fit."""
    return _CHECKS[f.metadata["kind"]](f, v, where)


def to_json(f: dataclasses.Field[Any], v: Any) -> Any:
    """The JSON form of a field's value (settings as dicts; ``alerts`` are carried apart)."""
    if f.metadata["kind"] == "settings" and v is not None:
        return fields.to_wire(v)
    if f.metadata["kind"] == "entity":
        return entity_to_json(v, f.metadata["skip"])
    return v
