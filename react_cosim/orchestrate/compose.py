"""The one composition of an episode: a run's ``Configuration`` (each ego's resolved planner and
the identity that ``run.json``, a study's rows and a replay's check share) and
``compose_episode``, which wires a host ``Episode`` to a participant link. ``run``, the study
workers, replays and the checks of imported networks all build their episodes here, so a
config_hash always covers the VLM weights (issue 27) and each planner plug-in's name and version
(issue 28)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from react_cosim.report import provenance
from react_cosim.scenario import PlannerSettings, Scenario, with_overrides
from react_cosim.scenario.settings import is_plugin
from react_cosim.sim import setup
from react_cosim.sim.adapter import SumoSim
from react_cosim.sim.host import Episode
from react_cosim.sim.participants import ParticipantLink
from react_cosim.sim.staging import EpisodeOptions, EpisodePlace


def resolve_planners(scenario: Scenario, planner: str | None = None, latency_s: float | None = None,
                     vlm: dict | None = None) -> dict[str, PlannerSettings]:
    """Each ego's planner settings: the scenario's, with the run's overrides (planner name,
    latency in s, VLM options) applied and validated (``fields.SettingsError`` naming the problem)."""
    return {e.ego_id: with_overrides(e.planner, name=planner, latency_s=latency_s, vlm=vlm) for e in scenario.egos}


def model_hashes(planners: Mapping[str, PlannerSettings]) -> dict[str, str]:
    """SHA-256 of the weights (``*.safetensors``, in name order, joined by commas) of every VLM
    model the egos use, by model directory (``react_cosim.vehicle.vlm.paths.ModelError`` for a missing one)."""
    from react_cosim.vehicle.vlm.paths import resolve_model_dir, weights_sha256  # noqa: PLC0415 - VLM planners only

    out = {}
    for p in planners.values():
        if p.name == "vlm":
            d = resolve_model_dir(p.vlm.model)
            out[str(d)] = weights_sha256(Path(d))  # every weights file the model loads (.safetensors, .bin, .pt)
    return out


PLUGIN_KEY = "planner plug-in "  # the key of a plug-in's version among the identity's "models"


def plugin_versions(planners: Mapping[str, PlannerSettings]) -> dict[str, str]:
    """What identifies the code of every planner plug-in the egos use (``vehicle.plugins.version``:
    an entry point's distribution and version; for a ``module:factory`` reference the distribution
    that owns the module, else its ``__version__``, else its source file's SHA-256), by
    ``"planner plug-in <name>"``. Loads each factory (``PluginError`` naming a missing one), so a
    broken plug-in is refused before any episode starts; {} without plug-ins."""
    names = sorted({p.name for p in planners.values() if is_plugin(p.name)})
    if not names:
        return {}
    from react_cosim.vehicle import plugins  # noqa: PLC0415 - imports the plug-ins' code, only when one is used

    return {PLUGIN_KEY + n: plugins.version(n) for n in names}


@dataclass(frozen=True)
class Configuration:
    """What an episode's results depend on besides its seed: the resolved scenario, each ego's
    planner settings (by ego id), whether incidents are on, and ``identity``
    (``provenance.identity``: the resolved configuration with the VLM weights' hashes, its
    ``config_hash``, versions)."""

    scenario: Scenario
    planners: Mapping[str, PlannerSettings]
    incidents: bool
    identity: dict
    planner_name: str  # the first ego's planner: the name a run reports

    @classmethod
    def of(cls, scenario: Scenario, planners: Mapping[str, PlannerSettings], incidents: bool = True,
           models: Mapping[str, str] | None = None, requested: str | None = None) -> "Configuration":
        """The configuration of these planners; ``models``: the weights' hashes by model directory
        and the plug-ins' versions (``plugin_versions``; found here when None; a replay passes the
        recorded ones); ``requested``: the planner asked for, the name of a run without egos
        (``nominal`` when None)."""
        hashes = {**model_hashes(planners), **plugin_versions(planners)} if models is None else dict(models)
        ident = provenance.identity(scenario, dict(planners), incidents, hashes)
        egos = scenario.egos
        name = planners[egos[0].ego_id].name if egos else (requested or "nominal")
        return cls(scenario, dict(planners), incidents, ident, name)

    @property
    def config_hash(self) -> str:
        """SHA-256 over the resolved configuration, the VLM weights and the plug-ins' versions (hex)."""
        return self.identity["config_hash"]


def configure(scenario: Scenario, planner: str | None = None, *, latency_s: float | None = None,
              vlm: dict | None = None, incidents: bool = True) -> Configuration:
    """The configuration of a run or a study task: the scenario's planners with the overrides
    (planner name, latency in s, VLM options), and their identity with the VLM weights hashed."""
    return Configuration.of(scenario, resolve_planners(scenario, planner, latency_s, vlm), incidents,
                            requested=planner)


def compose_episode(config: Configuration, seed: int, link: ParticipantLink | None = None, *,
                    options: EpisodeOptions | None = None, place: EpisodePlace | None = None, progress=None,
                    make_sim=SumoSim, stages: dict | None = None) -> Episode:
    """The host episode of ``seed`` under ``config``, talking to its participants through ``link``
    (an in-process link with fresh credentials when None). ``options``: what the run asks of its
    episodes besides results (GUI, recording, BEV dumps, outputs); ``place``: the episode's
    folder, temporary folder and, for a replay, its kept route file and commands; ``progress``: a
    step callback ``cb(k, n)``; ``make_sim``: the SUMO adapter's factory (``sim.fake.FakeSim`` in
    tests); ``stages``: accumulates wall seconds per step stage (benchmarks)."""
    if link is None:
        from react_cosim.orchestrate.links import InProcessLink  # noqa: PLC0415 - builds ego and RSU agents

        link = InProcessLink(setup.credentials(config.scenario, "inproc"))
    return Episode(config.scenario, seed, link, config.planners, incidents=config.incidents,
                   options=options or EpisodeOptions(), place=place or EpisodePlace(), progress=progress,
                   make_sim=make_sim, stages=stages)
