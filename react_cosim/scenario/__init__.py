"""Scenario files: schema (frozen dataclasses with units in every name), the settings of every
concern with their one set of defaults, weather/light presets, and the strict YAML loader.

Loaded in the CLI and sim processes; its settings dataclasses also travel to the ego and RSU
processes inside episode messages. May import only ``react_cosim.world``. Pure.
"""
from react_cosim.scenario.loader import *  # noqa: F401,F403
from react_cosim.scenario.loader import ScenarioError, apply_overrides, load  # noqa: F401
