"""Where the packaged scenarios and networks are, in a source checkout and after ``pip install``.

``scenarios/`` and ``sumo_networks/`` install as the package data ``react_cosim.scenarios`` and
``react_cosim.sumo_networks`` (see pyproject.toml), so the same lookup works from any folder.
Pure: the standard library only.
"""
from __future__ import annotations

import difflib
import importlib.resources
from pathlib import Path

DEFAULT_SCENARIO_NAME = "highway_truck_hides_rear_end_on_curve"


def scenarios_dir() -> Path:
    """The folder holding the packaged ``*.yaml`` scenario files."""
    return Path(str(importlib.resources.files("react_cosim.scenarios")))


def studies_dir() -> Path:
    """The folder holding the packaged ``*.yaml`` study files (``studies/`` in a checkout)."""
    return Path(str(importlib.resources.files("react_cosim.studies")))


def resolve_study(name_or_path: str | Path) -> Path:
    """A study file from a path, or from the name of a packaged study; else unchanged."""
    p = Path(name_or_path)
    if p.is_file() or p.parent != Path(".") or p.is_absolute():
        return p
    packaged = studies_dir() / (p.name if p.suffix == ".yaml" else f"{p.name}.yaml")
    return packaged if packaged.is_file() else p


def scenario_paths() -> list[Path]:
    """Every packaged scenario file, sorted by name."""
    return sorted(scenarios_dir().glob("*.yaml"))


def resolve(name_or_path: str | Path) -> Path:
    """A scenario file from a path, or from the name of a packaged scenario (with or without
    ``.yaml``). A path that exists wins; an unknown name is returned unchanged, so that the
    loader reports it as ``file not found``."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    if p.parent == Path(".") and not p.is_absolute():
        packaged = scenarios_dir() / (p.name if p.suffix == ".yaml" else f"{p.name}.yaml")
        if packaged.is_file():
            return packaged
    return p


def name_hint(name_or_path: str | Path, max_names: int = 3) -> str | None:
    """For a scenario name that is neither a file nor a packaged scenario: a hint naming up to
    ``max_names`` packaged names closest to it and ``react-cosim list``; None for a path that exists
    or for one with folders in it (a path typed by hand is reported as it is)."""
    p = Path(name_or_path)
    if p.exists() or p.parent != Path(".") or p.is_absolute():
        return None
    stem = p.name[:-5] if p.name.endswith(".yaml") else p.name
    names = [q.stem for q in scenario_paths()]
    close = difflib.get_close_matches(stem, names, n=max_names, cutoff=0.5)
    if len(stem) >= 4:  # a part of a name ("highway"), not two letters that occur anywhere
        close += [n for n in names if stem in n and n not in close][:max(0, max_names - len(close))]
    listing = "'react-cosim list' shows the packaged scenarios"
    if not close:
        return f"no packaged scenario of that name; {listing}"
    return f"did you mean {' or '.join(close)}? ({listing})"
