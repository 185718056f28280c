"""Planner plug-ins, found by name without loading anything. Pure (standard library only).

A distribution registers a planner in the entry-point group ``react_cosim.planners``
(``[project.entry-points."react_cosim.planners"] my_planner = "my_pkg.planner:make"``); its name
is then a planner name like the built-in ones, in scenario files, on the command line and in
study files. A planner may also be named by a reference ``module:factory`` (``my_pkg.planner:make``),
but only on the command line and in study files: a scenario file naming one is refused by the
scenario reader (``parts.read_ego``), since it would run code from a shared file.

Here the names are only read (``importlib.metadata.entry_points``: the installed metadata, no
import of the plug-in's code); the ego role loads the factory (``react_cosim.vehicle.plugins``).
A plug-in whose name is a built-in planner's, is declared by two distributions, or is not a plain
name is refused (left out, with the reason in ``Found.problems``; ``react-cosim --help`` lists them).
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from importlib import metadata

GROUP = "react_cosim.planners"
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]{0,63}")
_DOTTED = r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*"
_REFERENCE = re.compile(rf"({_DOTTED}):({_DOTTED})")


@dataclass(frozen=True)
class Plugin:
    """A registered planner plug-in: its entry-point ``name``, the ``value`` it points at
    (``module:factory``) and the ``distribution`` and ``version`` that declare it."""

    name: str
    value: str
    distribution: str
    version: str

    def describe(self) -> str:
        """``name (distribution version)``, as ``--help`` lists it."""
        return f"{self.name} ({self.distribution} {self.version})"


@dataclass(frozen=True)
class Found:
    """The usable plug-ins (by name, in name order) and the refused ones' reasons."""

    plugins: tuple[Plugin, ...]
    problems: tuple[str, ...]

    def get(self, name: str) -> Plugin | None:
        """The plug-in registered as ``name``, or None."""
        return next((p for p in self.plugins if p.name == name), None)

    def names(self) -> tuple[str, ...]:
        """The usable plug-ins' names."""
        return tuple(p.name for p in self.plugins)


def is_reference(name: str) -> bool:
    """Whether ``name`` is a ``module:factory`` reference (dotted module, ``:``, dotted attribute)."""
    return isinstance(name, str) and _REFERENCE.fullmatch(name) is not None


def split_reference(name: str) -> tuple[str, str]:
    """``(module, attribute path)`` of a ``module:factory`` reference (ValueError for anything else)."""
    m = _REFERENCE.fullmatch(name)
    if m is None:
        raise ValueError(f"{name!r}: expected module:factory (a dotted module name, ':', a dotted attribute name)")
    return m.group(1), m.group(2)


@functools.lru_cache(maxsize=1)
def _declared() -> tuple[Plugin, ...]:
    """Every entry point of ``GROUP`` in the installed metadata (read once per process)."""
    out = []
    for ep in metadata.entry_points(group=GROUP):
        dist = getattr(ep, "dist", None)
        name = str(dist.metadata["Name"] or "") if dist is not None else ""
        out.append(Plugin(ep.name, ep.value, name or "unknown distribution", str(dist.version) if dist else "unknown"))
    return tuple(sorted(out, key=lambda p: (p.name, p.distribution)))


def refresh() -> None:
    """Forget the entry points read so far (the next ``discover`` reads the metadata again)."""
    _declared.cache_clear()


def discover(builtin: tuple[str, ...]) -> Found:
    """The plug-ins registered in ``GROUP``, the refused ones left out with their reason: a name
    that is one of ``builtin`` (a plug-in cannot shadow a built-in planner), that two distributions
    declare, that is not a plain name (letters, digits, ``_ . -``; no ``:``), or whose value is not
    ``module:factory``."""
    declared = _declared()
    counts: dict[str, list[Plugin]] = {}
    for p in declared:
        counts.setdefault(p.name, []).append(p)
    ok, problems = [], []
    for name, group in counts.items():
        who = ", ".join(f"{p.distribution} {p.version}" for p in group)
        if name in builtin:
            problems.append(f"planner plug-in '{name}' ({who}) refused: '{name}' is a built-in planner; "
                            "rename its entry point")
        elif len(group) > 1:
            problems.append(f"planner plug-in '{name}' refused: declared by {len(group)} distributions ({who}); "
                            "uninstall one, or name the one you mean as --planner module:factory")
        elif not _NAME.fullmatch(name):
            problems.append(f"planner plug-in {name!r} ({who}) refused: expected a plain name (letters, digits, "
                            "'_', '.', '-'; at most 64 characters)")
        elif not is_reference(group[0].value.replace(" ", "")):
            problems.append(f"planner plug-in '{name}' ({who}) refused: its entry point {group[0].value!r} is not "
                            "module:factory")
        else:
            ok.append(group[0])
    return Found(tuple(ok), tuple(problems))


def names(builtin: tuple[str, ...]) -> tuple[str, ...]:
    """``builtin`` followed by the usable plug-ins' names (in name order)."""
    return tuple(builtin) + discover(builtin).names()


def is_plugin(name: str, builtin: tuple[str, ...]) -> bool:
    """Whether ``name`` is a registered plug-in's name or a ``module:factory`` reference (not a built-in)."""
    return name not in builtin and (is_reference(name) or discover(builtin).get(name) is not None)


def help_text(builtin: tuple[str, ...]) -> str:
    """One line for ``--help``: the plug-ins found (with distribution and version) and those refused."""
    found = discover(builtin)
    text = ("planner plug-ins found (entry points " + GROUP + "): "
            + (", ".join(p.describe() for p in found.plugins) if found.plugins else "none"))
    if found.problems:
        text += "; " + "; ".join(found.problems)
    return text
