"""Zenoh key expressions, all under ``react/<run_id>/`` (see docs/protocol.md).

One key per direction keeps the messages of one ego in order:

| key | direction | message types |
|---|---|---|
| ``react/<run>/ego/<ego>/down`` | sim -> vehicle | ``episode`` (reset), ``sensor`` (one per step), ``end``, ``shutdown`` |
| ``react/<run>/ego/<ego>/up`` | vehicle -> sim | ``hello`` (process is up), ``ready``, ``alive``, ``plan`` (the reply for a step) |
| ``react/<run>/rsu/<rsu>/down`` | sim -> RSU | ``rsu_episode`` (reset), ``rsu_obs`` (one per step), ``end``, ``shutdown`` |
| ``react/<run>/rsu/<rsu>/up`` | RSU -> sim | ``hello``, ``ready``, ``alive``, ``rsu_out`` (the signed alerts of that step) |
| ``react/planner/<service>/query`` | ego -> planner service | a query (``wire.planner_wire``), answered by the queryable |
| ``react/planner/<service>/alive`` | planner service | its liveliness token, declared once it is ready |
"""
from __future__ import annotations

import re

_SAFE = re.compile(r"^[A-Za-z0-9_.\-]+$")


def _check(part: str, what: str) -> str:
    if not _SAFE.match(part or ""):
        raise ValueError(f"{what} '{part}' may only contain letters, digits, '_', '.', '-'")
    return part


def down(run_id: str, role: str, pid: str) -> str:
    """sim -> participant key (role ``ego`` or ``rsu``)."""
    if role not in ("ego", "rsu"):
        raise ValueError(f"unknown role {role}")
    return f"react/{_check(run_id, 'run id')}/{role}/{_check(pid, role + ' id')}/down"


def up(run_id: str, role: str, pid: str) -> str:
    """participant -> sim key (role ``ego`` or ``rsu``)."""
    if role not in ("ego", "rsu"):
        raise ValueError(f"unknown role {role}")
    return f"react/{_check(run_id, 'run id')}/{role}/{_check(pid, role + ' id')}/up"


def planner_query(service_id: str) -> str:
    """The planner service's queryable key."""
    return f"react/planner/{_check(service_id, 'planner service id')}/query"


def planner_alive(service_id: str) -> str:
    """The planner service's liveliness token key (declared once the service is ready)."""
    return f"react/planner/{_check(service_id, 'planner service id')}/alive"
