"""The options of one run (``orchestrate.run.run``), frozen and checked when made: what to run
(scenario, seeds, planner overrides), what to write (folder, mode, outputs) and how the
participants are reached (``Topology``). Pure."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from react_cosim.report.outdir import MODES
from react_cosim.scenario import RecordSettings, Scenario
from react_cosim.sim.outputs import OutputOptions
from react_cosim.sim.staging import EpisodeOptions
from react_cosim.wire.endpoints import TlsFiles


@dataclass(frozen=True)
class Topology:
    """How the sim reaches its participants: ``in_process`` (called directly, no messaging), or
    over Zenoh on ``endpoint`` (a free loopback port when None), the roles ``spawn``-ed here as
    processes or started elsewhere (their credentials then written to ``secrets_dir``);
    ``run_id`` names the run's keys; ``allow_remote`` permits a non-loopback endpoint, ``tls``
    its certificates."""

    in_process: bool = False
    endpoint: str | None = None
    spawn: bool = True
    run_id: str = "react"
    allow_remote: bool = False
    secrets_dir: str | None = None
    tls: TlsFiles | None = None

    def __post_init__(self) -> None:
        if not self.in_process and not self.spawn and not self.secrets_dir:
            raise ValueError("participants started elsewhere need a folder for their credentials (--secrets-dir)")


IN_PROCESS = Topology(in_process=True)


@dataclass(frozen=True)
class RunOptions:
    """One run: ``scenario`` over ``seeds``, results into ``out_dir``.

    ``planner`` overrides every ego's planner (nominal, alert_brake, rule, vlm, ...; None: the
    scenario's), ``latency_s`` its latency (s), ``vlm`` its VLM options (``VlmSettings`` field
    names); ``incidents`` off runs the scenario without its incidents. ``record`` makes the egos
    write training samples (``learn.dataset``); ``dump_bev`` a folder for BEV images every
    ``dump_every`` REACT queries; ``outputs`` SUMO's outputs, replay files, traces and videos per
    episode; ``gui`` runs sumo-gui. ``mode`` (``new``, ``overwrite``, ``resume``: see
    ``report.outdir``) says what to do with results already in ``out_dir``, whose subfolders
    ``keep_subdirs`` survive an overwrite. ``quiet``: no status lines."""

    scenario: Scenario
    seeds: range
    out_dir: Path
    planner: str | None = None
    latency_s: float | None = None
    vlm: Mapping | None = None
    incidents: bool = True
    record: RecordSettings | None = None
    dump_bev: str | None = None
    dump_every: int = 5
    outputs: OutputOptions = field(default_factory=OutputOptions)
    gui: bool = False
    mode: str = "new"
    keep_subdirs: tuple[str, ...] = ()
    quiet: bool = False
    topology: Topology = IN_PROCESS

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode {self.mode!r}: expected one of {', '.join(MODES)}")
        if self.dump_every < 1:
            raise ValueError(f"dump_every {self.dump_every}: expected 1 or more REACT queries")
        if not isinstance(self.seeds, range):
            raise ValueError(f"seeds: expected a range, got {type(self.seeds).__name__}")
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "keep_subdirs", tuple(self.keep_subdirs))

    def episode_options(self) -> EpisodeOptions:
        """What every episode of the run is asked for besides its results."""
        return EpisodeOptions(gui=self.gui, record=self.record, dump_every=self.dump_every, outputs=self.outputs,
                              dump_dir=str(Path(self.dump_bev).resolve()) if self.dump_bev else None)
