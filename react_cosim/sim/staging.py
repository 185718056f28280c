"""Staging one episode (sim process): the route file of the seed, SUMO started with the scenario's
options (and the episode's outputs), the crash engine and the observer built (``build_world``),
and every participant handed its episode message (``start_participants``). Also the grouped options an ``Episode`` takes.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from react_cosim.scenario import PlannerSettings, RecordSettings, Scenario
from react_cosim.scenario import conditions as conditions_mod
from react_cosim.sim import sumotools
from react_cosim.sim.adapter import save_configuration, sumo_options
from react_cosim.sim.crash_engine import CrashEngine
from react_cosim.sim.demand import VTYPE_PARAMS
from react_cosim.sim.observe import Observer
from react_cosim.sim.outputs import OutputOptions, RecordedCommands, sumo_output_options
from react_cosim.sim.participants import ParticipantLink
from react_cosim.sim.setup import episode_message, route_offsets, routes_xml, rsu_episode_message
from react_cosim.world import network
from react_cosim.world.seeds import rng_for


@dataclass(frozen=True)
class EpisodeOptions:
    """What a run asks of each of its episodes besides results: the SUMO GUI, training samples
    (``record``), BEV dumps (``dump_dir``, every ``dump_every`` REACT queries) and the episode's
    files (``outputs``: SUMO outputs, replay files, trace, video)."""

    gui: bool = False
    record: RecordSettings | None = None
    dump_dir: str | None = None
    dump_every: int = 5
    outputs: OutputOptions = field(default_factory=OutputOptions)

    def __post_init__(self) -> None:
        if self.dump_every < 1:
            raise ValueError(f"dump_every {self.dump_every}: expected 1 or more")


@dataclass(frozen=True)
class EpisodePlace:
    """Where one episode's files are and how its egos are driven: ``folder`` (DIR/episodes/<seed>,
    needed when outputs are on), ``tmp_root`` (where its route file is made; the system's temporary
    folder when None), and for a replay the kept ``routes_file`` and the recorded ``replay``
    commands (the egos are driven by them; no planner is asked)."""

    folder: Path | None = None
    tmp_root: Path | None = None
    routes_file: Path | None = None
    replay: RecordedCommands | None = None


@dataclass
class Staged:
    """A staged episode: the SUMO adapter, the crash engine, the observer, and the actors whose
    lane changes are still to be switched off (by id: whether they may change lanes)."""

    sim: object
    crash: CrashEngine
    observer: Observer
    actor_lc: dict[str, bool]


def episode_routes(sc: Scenario, seed: int, tmp_dir: Path) -> str:
    """The route file of one episode (flows, actors, egos and, with ``demand.random_trips``, the
    trips drawn for the seed, made in ``tmp_dir``): the same text for the same scenario and seed."""
    trips = []
    if sc.random_trips is not None:
        rt = sc.random_trips
        trips = sumotools.random_trips(Path(sc.network), tmp_dir, seed=int(rng_for(seed, "random_trips").integers(2**31 - 1)),
                                       vehicles_per_hour=rt.vehicles_per_hour, begin_s=rt.begin_s, end_s=rt.end_s,
                                       min_distance_m=rt.min_distance_m, fringe_factor=rt.fringe_factor, prefix="rt.")
    return routes_xml(sc, seed, conditions_mod.get(sc.conditions), trips)


def _routes(sc: Scenario, seed: int, opts: EpisodeOptions, place: EpisodePlace, tmp_dir: Path) -> Path:
    """The episode's route file: the kept one (replay), else made for the seed (into its folder when
    replay files are kept), with the run's SUMO configuration saved beside it then."""
    if place.routes_file is not None:
        return place.routes_file
    keep = opts.outputs.keep_replay
    if keep and place.folder is None:
        raise ValueError("episode outputs need the episode's folder")
    routes = (place.folder if keep and place.folder is not None else tmp_dir) / "episode.rou.xml"
    routes.write_text(episode_routes(sc, seed, tmp_dir), encoding="utf-8")
    if keep and place.folder is not None:  # the run's own SUMO options, without its output files
        save_configuration(sumo_options(Path(sc.network).resolve(), sc.step_length_s, seed,
                                        [Path(sc.buildings).resolve()] if sc.buildings else None, routes.resolve()),
                           place.folder / "replay.sumocfg")
    return routes


def _start_sumo(sc: Scenario, seed: int, opts: EpisodeOptions, place: EpisodePlace, tmp_dir: Path, make_sim):
    """The SUMO adapter of the episode, started (its traffic lights' programs set)."""
    ego_ids = [e.ego_id for e in sc.egos]
    add = [sc.buildings] if (sc.buildings and opts.gui) else None
    options_extra: list[str] = []
    if opts.outputs.any():
        if place.folder is None:
            raise ValueError("episode outputs need the episode's folder")
        place.folder.mkdir(parents=True, exist_ok=True)
        options_extra = sumo_output_options(place.folder, opts.outputs.sumo, ego_ids)
    routes = _routes(sc, seed, opts, place, tmp_dir)
    dims = {name: (params[0], params[1]) for name, params in VTYPE_PARAMS.items()}
    sim = make_sim(sumo_options(sc.network, sc.step_length_s, seed, add, routes) + options_extra, opts.gui, dims)
    for tls_id, program in sc.tls_programs:
        sim.set_tls_program(tls_id, program)
    return sim


def start_participants(link: ParticipantLink, sc: Scenario, seed: int, planners: Mapping[str, PlannerSettings],
                        opts: EpisodeOptions, folder: Path | None) -> None:
    """Hand every RSU and every ego its episode message, then wait until all are ready."""
    for r in sc.rsus:
        link.start_episode(("rsu", r.rsu_id), rsu_episode_message(sc, r, seed))
    for e in sc.egos:
        fmt = opts.outputs.video
        video = {"path": str((folder / f"{e.ego_id}.{fmt}").resolve()), "format": fmt} if fmt and folder else None
        link.start_episode(("ego", e.ego_id), episode_message(sc, e, seed, planners[e.ego_id],
                                                              opts.dump_dir, opts.record, opts.dump_every, video))
    link.begin(seed)


def build_world(sc: Scenario, seed: int, incidents: bool, opts: EpisodeOptions, place: EpisodePlace, tmp_dir: Path,
                make_sim, on_sim=None) -> Staged:
    """Stage the world of the episode of ``seed`` (``sc`` already drawn for it): SUMO, the crash
    engine, the observer. ``on_sim(sim)`` gets the adapter as soon as it runs (so that the caller
    can close it whatever fails next)."""
    sim = _start_sumo(sc, seed, opts, place, tmp_dir, make_sim)
    if on_sim is not None:
        on_sim(sim)
    actor_lc = {a.actor_id: a.lane_changes for a in sc.actors}
    crash = CrashEngine(sim, sc, rng_for(seed, "incidents"), enabled=incidents)
    offsets = {e.ego_id: route_offsets(sc, e.route) for e in sc.egos}
    cond = conditions_mod.get(sc.conditions)
    observer = Observer(sim, seed, cond.sensing_range_m, network.building_grid(sc.buildings), offsets)
    return Staged(sim, crash, observer, actor_lc)
