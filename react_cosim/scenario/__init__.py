"""Scenario files: schema (frozen dataclasses with units in every name), the settings of every
concern with their one set of defaults, weather/light presets, and the strict YAML loader.

Imported by every process: the CLI and the sim load scenario files, and the ego and RSU
processes read the settings dataclasses that their episode messages carry. May import only
``react_cosim.world``. Pure.
"""
from react_cosim.scenario.loader import ScenarioError, apply_overrides, load
from react_cosim.scenario.model import (
                                        ATTACK_KINDS,
                                        INCIDENT_TYPES,
                                        SCHEMA_VERSION,
                                        VTYPES,
                                        Actor,
                                        Attacker,
                                        Ego,
                                        Flow,
                                        Incident,
                                        Occluder,
                                        Rsu,
                                        Scenario,
                                        Trigger,
)
from react_cosim.scenario.settings import (
                                        PLANNERS,
                                        ChannelSettings,
                                        DetectionSettings,
                                        PlannerSettings,
                                        RecordSettings,
                                        SimSettings,
                                        V2xSettings,
                                        VlmSettings,
                                        with_overrides,
)

__all__ = ["ATTACK_KINDS", "INCIDENT_TYPES", "PLANNERS", "SCHEMA_VERSION", "VTYPES", "Actor", "Attacker", "ChannelSettings",
           "DetectionSettings", "Ego", "Flow", "Incident", "Occluder", "PlannerSettings", "RecordSettings", "Rsu", "Scenario",
           "ScenarioError", "SimSettings", "Trigger", "V2xSettings", "VlmSettings", "apply_overrides", "load",
           "with_overrides"]
