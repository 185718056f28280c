"""Strict YAML reading for scenario files and ``--set`` values. Pure (pyyaml).

On top of PyYAML's safe loader:

* a key given twice in one mapping is an error (PyYAML keeps the last one silently);
* no base-60 numbers: ``10:20`` is the string ``"10:20"`` (a seed range), never 620;
* integers of more than ``MAX_INT_DIGITS`` digits are refused;
* at most ``MAX_ALIASES`` alias uses and ``MAX_DEPTH`` levels of nesting (no alias bombs, no
  recursion errors), and at most ``MAX_BYTES`` of text.

Every problem raises ``YamlError`` with a one-line message (and the line number where known).
"""
from __future__ import annotations

import re
from typing import Any

import yaml
from yaml.constructor import ConstructorError
from yaml.events import AliasEvent

MAX_BYTES = 1 << 20
MAX_ALIASES = 16
MAX_DEPTH = 40
MAX_INT_DIGITS = 30

# PyYAML's YAML 1.1 int and float patterns without their sexagesimal (base-60) forms
_INT = re.compile(r"^(?:[-+]?0b[0-1_]+|[-+]?0[0-7_]+|[-+]?(?:0|[1-9][0-9_]*)|[-+]?0x[0-9a-fA-F_]+)$")
_FLOAT = re.compile(r"^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?|\.[0-9][0-9_]*(?:[eE][-+][0-9]+)?"
                    r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")


class YamlError(ValueError):
    """The text is not acceptable YAML for this project (the message says why and where)."""


class StrictLoader(yaml.SafeLoader):
    """Safe loader with the limits of the module docstring."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        """Compose one node, counting alias uses and nesting depth."""
        if self.check_event(AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise YamlError(f"more than {MAX_ALIASES} aliases (*name): refused")
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise YamlError(f"nested deeper than {MAX_DEPTH} levels: refused")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        """A mapping whose keys are all different."""
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:
                raise ConstructorError("while reading a mapping", node.start_mark, "a key is not hashable",
                                       key_node.start_mark) from None
            if duplicate:
                raise ConstructorError(None, None, f"key '{str(key)[:60]}' is given twice in one mapping",
                                       key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: Any) -> Any:
        """An integer of at most MAX_INT_DIGITS digits."""
        if len(str(node.value).lstrip("+-")) > MAX_INT_DIGITS:
            raise ConstructorError(None, None, f"integer with more than {MAX_INT_DIGITS} digits", node.start_mark)
        return super().construct_yaml_int(node)


StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:int", _INT, list("-+0123456789"))
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))
StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)
StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,  # type: ignore[type-var]  # the stubs
                             StrictLoader.construct_yaml_map)  # bind the constructor type to SafeConstructor


def loads(text: str) -> Any:
    """Parse one YAML document strictly; raise YamlError with a one-line reason."""
    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise YamlError(f"larger than {MAX_BYTES} bytes: refused")
    try:
        return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - StrictLoader is a SafeLoader
    except YamlError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise YamlError(f"not valid YAML: {' '.join(str(problem).split())}{where}") from None
    except (RecursionError, ValueError, OverflowError) as exc:
        raise YamlError(f"not valid YAML: {str(exc).splitlines()[0][:120]}") from None
