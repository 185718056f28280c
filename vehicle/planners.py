"""Planner registry of the vehicle role: name -> factory(episode message) -> object with ``plan``."""
from __future__ import annotations

from .nominal import NominalStack, StackConfig


def make_planner(episode_msg: dict):
    """Build the planner named in an ``episode`` message (only ``nominal`` in this release)."""
    name = episode_msg["planner"].get("name", "nominal")
    if name == "nominal":
        return NominalStack(StackConfig.from_episode(episode_msg))
    raise ValueError(f"unknown planner '{name}'; available: nominal")
