"""The planner registry of the ego role: one ``Backend`` protocol, one factory per planner name.

Every planner drives on the nominal AD stack (``react_cosim.vehicle.nominal``); a REACT backend adds residual
corrections while a valid hazard is active. The names are ``react_cosim.scenario.settings.PLANNERS``
(the one list); each registers here once, and a name that is not in that list, or registered
twice, is refused. ``vlm`` imports torch and transformers only when it is built. A plug-in (a
registered entry point or a ``module:factory`` reference) is loaded by ``react_cosim.vehicle.plugins``.
"""
from __future__ import annotations

from typing import Callable, Protocol

from react_cosim.scenario.settings import PLANNERS, PlannerSettings, is_plugin
from react_cosim.vehicle import plugins
from react_cosim.vehicle.nominal import NominalStack, StackConfig
from react_cosim.vehicle.react import prompt
from react_cosim.vehicle.react.backends import AlertBrake, QueryState, RulePlanner
from react_cosim.vehicle.react.bound import BoundPlanner
from react_cosim.vehicle.react.rtf import M_RESIDUALS
from react_cosim.wire.messages import EgoEpisode


class Backend(Protocol):
    """A REACT backend: M ego-frame residuals ``(dx, dy)`` (m) for the nominal plan's positions at
    0.5 s steps, or None to keep the nominal plan."""

    name: str
    latency_s: float       # default latency in sim time (s) when the settings give none
    needs_bev: bool        # whether ``QueryState.bev_pair`` must be rendered for it
    format_failures: int   # answers it could not use so far (fell back to the nominal plan)

    def residuals(self, ctx: prompt.Context, state: QueryState) -> list[tuple[float, float]] | None:
        """The residuals for one query."""


BackendFactory = Callable[[PlannerSettings], "Backend | None"]
_REGISTRY: dict[str, BackendFactory] = {}


def register(name: str, factory: BackendFactory) -> None:
    """Register the factory of planner ``name`` (one of PLANNERS, once)."""
    if name not in PLANNERS:
        raise ValueError(f"planner '{name}' is not one of {', '.join(PLANNERS)}")
    if name in _REGISTRY:
        raise ValueError(f"planner '{name}' is registered already")
    _REGISTRY[name] = factory


def registered() -> tuple[str, ...]:
    """The registered planner names, in registration order."""
    return tuple(_REGISTRY)


def make_backend(settings: PlannerSettings) -> Backend | None:
    """The REACT backend of these settings (None for ``nominal``); ValueError for an unknown name
    (``plugins.PluginError`` for a plug-in that cannot be loaded or built)."""
    if settings.name not in _REGISTRY and is_plugin(settings.name):
        return plugins.make_backend(settings, M_RESIDUALS)
    if settings.name not in _REGISTRY:
        raise ValueError(f"unknown planner '{settings.name}'; available: {', '.join(_REGISTRY)}")
    return _REGISTRY[settings.name](settings)


def make_stack(episode_msg: EgoEpisode, settings: PlannerSettings) -> NominalStack:
    """The nominal AD stack for an ``episode`` message."""
    return NominalStack(StackConfig.from_episode(episode_msg, settings))


def _vlm(settings: PlannerSettings) -> Backend:
    from react_cosim.vehicle.vlm.backend import VlmPlanner  # noqa: PLC0415 - torch only for the VLM planner

    return VlmPlanner(settings.vlm, M_RESIDUALS)


register("nominal", lambda s: None)
register("alert_brake", lambda s: AlertBrake())
register("rule", lambda s: RulePlanner())
register("vlm", _vlm)
register("alert_oracle", lambda s: BoundPlanner("alert_oracle"))
register("oracle", lambda s: BoundPlanner("oracle"))
