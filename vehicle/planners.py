"""Planner names of the vehicle role. Every planner drives on the nominal AD stack; REACT
backends (``vehicle.react``: alert_brake, rule; ``vehicle.vlm``: vlm) add residual corrections while a valid hazard is
active."""
from __future__ import annotations

from .nominal import NominalStack, StackConfig

PLANNERS = ("nominal", "alert_brake", "rule", "vlm")


def make_planner(episode_msg: dict) -> NominalStack:
    """The nominal stack for an ``episode`` message (raise ValueError for an unknown planner name)."""
    name = episode_msg["planner"].get("name", "nominal")
    if name not in PLANNERS:
        raise ValueError(f"unknown planner '{name}'; available: {', '.join(PLANNERS)}")
    return NominalStack(StackConfig.from_episode(episode_msg))
