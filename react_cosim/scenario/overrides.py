"""``--set`` overrides applied to a scenario file's YAML data before it is validated. Every problem
is a line ``--set ITEM: what is wrong``. Pure.
"""
from __future__ import annotations

from typing import Any

from react_cosim.scenario import yaml_io

MAX_OVERRIDE_CHARS = 2000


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
