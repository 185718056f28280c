"""Strict reading of nested YAML data: a problem collector with typed getters, and ``--set``
overrides. Every problem is a line ``FIELD.PATH: what was expected (got ...)``. Pure.
"""
from __future__ import annotations

from typing import Any

from react_cosim.scenario import yaml_io
from react_cosim.scenario.fields import check_number, show
from react_cosim.scenario.fields import join as _join
from react_cosim.scenario.fields import type_name as _tname

MAX_OVERRIDE_CHARS = 2000


class Reader:
    """Collects problems while reading a nested mapping; ``path`` strings like ``egos[0].route``."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def err(self, path: str, msg: str) -> None:
        """Record the problem ``msg`` at ``path``."""
        self.problems.append(f"{path}: {msg}")

    def mapping(self, value: Any, path: str, required: set[str], optional: set[str]) -> dict:
        """``value`` checked to be a mapping with all ``required`` keys and no unknown ones; {} when not a mapping."""
        if not isinstance(value, dict):
            self.err(path or "(top level)", f"expected a mapping, got {_tname(value)}")
            return {}
        for k in value:
            if k not in required and k not in optional:
                allowed = ", ".join(sorted(required | optional))
                self.err(_join(path, str(k)), f"unknown key; allowed keys here: {allowed}")
        for k in sorted(required):
            if k not in value:
                self.err(_join(path, k), "required key is missing")
        return value

    def num(self, m: dict, key: str, path: str, default: Any = None, *, lo: float | None = None,
            hi: float | None = None, lo_open: bool = False, integer: bool = False) -> Any:
        """A number (an integer with ``integer``) within ``lo..hi``; the default when absent or bad."""
        if key not in m:
            return default
        meta = {"lo": lo, "hi": hi, "lo_open": lo_open}
        before = len(self.problems)
        v = m[key]
        if integer and isinstance(v, float):  # an integer field refuses 2.0 as well
            self.err(_join(path, key), f"expected an integer, got {_tname(v)} {show(v)}")
            return default
        out = check_number(v, meta, _join(path, key), self.problems, integer_only=integer)
        return default if len(self.problems) > before else out

    def string(self, m: dict, key: str, path: str, default: Any = None, choices: tuple | None = None) -> Any:
        """A non-empty string (one of ``choices`` if given); the default when absent or bad."""
        p = _join(path, key)
        if key not in m:
            return default
        v = m[key]
        if not isinstance(v, str) or not v.strip():
            self.err(p, f"expected a non-empty string, got {_tname(v)} {show(v)}")
            return default
        if choices is not None and v not in choices:
            self.err(p, f"expected one of {', '.join(choices)}, got '{v}'")
            return default
        return v

    def boolean(self, m: dict, key: str, path: str, default: bool) -> bool:
        """A true/false value; the default when absent or bad."""
        if key not in m:
            return default
        v = m[key]
        if not isinstance(v, bool):
            self.err(_join(path, key), f"expected true or false, got {_tname(v)} {show(v)}")
            return default
        return v

    def str_list(self, m: dict, key: str, path: str) -> tuple[str, ...]:
        """A non-empty list of non-empty strings (edge ids); () when absent or bad."""
        p = _join(path, key)
        if key not in m:
            return ()
        v = m[key]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
            self.err(p, f"expected a non-empty list of edge ids (strings), got {show(v)}")
            return ()
        return tuple(v)

    def items(self, m: dict, key: str, path: str) -> list:
        """The list ``m[key]``; [] when absent, null or not a list."""
        if key not in m or m[key] is None:
            return []
        v = m[key]
        if not isinstance(v, list):
            self.err(_join(path, key), f"expected a list, got {_tname(v)}")
            return []
        return v



def apply_overrides(data: Any, overrides: list[str]) -> list[str]:
    """Apply ``--set`` overrides to loaded YAML data in place; return problems.

    Three forms (values are YAML):

    - ``KEY.PATH=VALUE`` replaces or adds a value; list items by index (``rsus.0.comm_range_m=50``);
    - ``KEY.PATH+=VALUE`` appends VALUE to the list at KEY.PATH (``rsus+={id: rsu1, ...}`` adds a
      second roadside unit);
    - ``KEY.PATH-=INDEX`` removes the item at INDEX from that list (``rsus-=0``).

    Overrides apply in the order given, so a later index sees the list as earlier ones left it.
    """
    problems = []
    for item in overrides:
        if "=" not in item:
            problems.append(f"--set {item}: expected KEY.PATH=VALUE, KEY.PATH+=VALUE or KEY.PATH-=INDEX")
            continue
        key, raw = item.split("=", 1)
        key = key.strip()
        op = key[-1] if key[-1:] in ("+", "-") else "="
        if op != "=":
            key = key[:-1]
        parts = [p for p in key.split(".") if p]
        if len(item) > MAX_OVERRIDE_CHARS or len(parts) > 12:
            problems.append(f"--set {item[:60]}...: longer than {MAX_OVERRIDE_CHARS} characters or 12 key levels")
            continue
        if not parts:
            problems.append(f"--set {item}: empty key")
            continue
        try:
            value = yaml_io.loads(raw)
        except yaml_io.YamlError as exc:
            problems.append(f"--set {item}: value is {exc}")
            continue
        problem = _apply_one(data, parts, op, value)
        if problem:
            problems.append(f"--set {item}: {problem}")
    return problems


def _apply_one(data: Any, parts: list[str], op: str, value: Any) -> str | None:
    """Apply one override (``op`` '=', '+' or '-') at the key path ``parts``; a problem or None."""
    node = data
    for j, part in enumerate(parts):
        where = ".".join(parts[:j]) or "the top level"
        last = j == len(parts) - 1
        if isinstance(node, list):
            if not (part.isascii() and part.isdigit()) or int(part) >= len(node):
                return f"'{part}' is not an index of {where} (it has {len(node)} items)"
            if last and op == "=":
                node[int(part)] = value
                return None
            node = node[int(part)]
        elif isinstance(node, dict):
            if last and op == "=":
                node[part] = value
                return None
            if last and op == "+" and node.get(part) is None:
                node[part] = []  # absent or null: a new list
            if part not in node and not last:
                node[part] = {}
            if part not in node:
                return f"'{'.'.join(parts)}' does not exist"
            node = node[part]
        else:
            return f"'{where}' is not a mapping or list"
    path = ".".join(parts)
    if not isinstance(node, list):
        return f"'{path}' is not a list (+= appends to a list, -= removes a list item)"
    if op == "+":
        node.append(value)
        return None
    if not node:
        return f"-= {value!r}: '{path}' is an empty list"
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < len(node):
        return f"-= expects the index of an item of '{path}' (0 to {len(node) - 1}), got {value!r}"
    del node[value]
    return None
