"""What a result folder records about the run that made it (``run.json``, ``summary.json``).

The configuration hash covers what decides the results: the resolved scenario (after ``--set``),
every ego's planner settings, whether incidents are on, and the hash of each model file used; not
the seeds, the endpoint, the number of jobs or threads. Pure (standard library).
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import subprocess
from pathlib import Path

import react_cosim
from react_cosim.scenario import PlannerSettings, Scenario, fields


def file_sha256(path: str) -> str:
    """Hex SHA-256 of a file's bytes, cached per path, size, inode and modification time (ns): new
    bytes at the same path (a model's weights replaced) hash afresh in the same process."""
    st = os.stat(path)
    return _sha256_of(str(path), st.st_size, st.st_ino, st.st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _sha256_of(path: str, size: int, inode: int, mtime_ns: int) -> str:
    """Hex SHA-256 of the file at ``path`` (the other arguments key the cache)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the checkout this package runs from, or None (an installed copy, no git)."""
    root = Path(react_cosim.__file__).resolve().parent.parent
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() or None


def _plain(v):
    if dataclasses.is_dataclass(v):  # a field marked omit_if_default is recorded only when it is set
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)
                if not (f.metadata.get("omit_if_default") and getattr(v, f.name) == f.default)}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, range):
        return f"{v.start}:{v.stop}"
    if isinstance(v, Path):
        return str(v)
    return v


def identity(scenario: Scenario, planners: dict[str, PlannerSettings], incidents: bool,
             model_hashes: dict[str, str]) -> dict:
    """``run.json``: the resolved configuration, its hash, the overrides and the versions."""
    resolved = {k: v for k, v in _plain(scenario).items() if k not in ("seeds", "overrides")}
    config = {"scenario": resolved, "planners": {e: fields.to_wire(p) for e, p in sorted(planners.items())},
              "incidents": incidents, "models": dict(sorted(model_hashes.items()))}
    digest = hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode("utf-8")).hexdigest()
    return {"config_hash": digest, "scenario_name": scenario.name, "scenario_file": str(scenario.path),
            "overrides": list(scenario.overrides), "resolved": config, "version": react_cosim.__version__,
            "commit": git_commit()}
