"""Replay one episode of a run folder (``react-cosim replay DIR --seed N``; sim process).

Wrecks are staged through TraCI at run time and the egos are driven by commands each step, so a
``.sumocfg`` cannot replay an episode by itself. The replay reruns the episode through the same
host and crash engine, on the kept route file, and gives each ego the commands recorded in
``commands.csv`` instead of asking a planner; SUMO, seeded alike, then reproduces the run, its
collisions included, in libsumo or sumo-gui. Needs a run made with ``--keep-replay``.

The scenario is the resolved one that ``run.json`` records (after ``--set``), not the scenario
file read again: a run replays from any folder, and an edited scenario file changes nothing. The
record must hash to its own ``config_hash`` (a hand-edited record is refused).
"""
from __future__ import annotations

import csv
import dataclasses
import io
import json
import tempfile
import types
import typing
from dataclasses import dataclass
from pathlib import Path

from react_cosim.report import provenance
from react_cosim.report.results import episode_rows
from react_cosim.scenario import PlannerSettings, Scenario, draw, fields
from react_cosim.sim.host import Episode, episode_routes
from react_cosim.sim.outputs import RecordedCommands, ReplayError, episode_folder, read_commands, read_text
from react_cosim.sim.records import EpisodeResult


class NullLink:
    """A participant link with nobody on it: a replay asks no planner and no RSU."""

    def start_episode(self, pid: tuple[str, str], msg: dict) -> None:
        """Nothing to hand out."""

    def begin(self, seed: int) -> None:
        """Nobody to wait for."""

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float | None = None, while_waiting=None) -> dict:
        """Never called in a replay."""
        raise RuntimeError("a replay exchanges no messages")

    def end_episode(self, pid: tuple[str, str], seed: int, reason: str) -> None:
        """Nobody to tell."""


OUTCOME_COLUMNS = ("collided", "collision_time_s", "collision_with")


@dataclass
class Replay:
    """What the run recorded for the seed and what the replay gave, per ego: the ``episodes.csv``
    strings of ``collided``, ``collision_time_s`` and ``collision_with``."""

    seed: int
    recorded: dict[str, tuple[str, str, str]]
    replayed: dict[str, tuple[str, str, str]]
    result: EpisodeResult
    diverged: dict[str, int] = dataclasses.field(default_factory=dict)  # ego -> first step off the recorded commands

    def matches(self) -> bool:
        """Every ego collided (or not) at the same time with the same vehicle, as episodes.csv writes them,
        and drove the recorded commands step for step."""
        return self.recorded == self.replayed and not self.diverged


def _recorded(run_dir: Path, seed: int) -> dict[str, tuple[str, str, str]]:
    path = run_dir / "episodes.csv"
    text = read_text(path)
    try:
        rows = [r for r in csv.DictReader(io.StringIO(text, newline="")) if r.get("seed") == str(seed)]
    except csv.Error as exc:
        raise ReplayError(f"{path}: not a readable episodes.csv ({exc})") from None
    if not rows:
        raise ReplayError(f"{path}: no episode of seed {seed}")
    if any(r.get("status") != "ok" for r in rows):
        raise ReplayError(f"{path}: seed {seed} did not finish (status {rows[0].get('status')!r}); only a finished "
                          "episode can be replayed")
    try:
        return {r["ego_id"]: tuple(str(r[k]) for k in OUTCOME_COLUMNS) for r in rows}
    except KeyError as exc:
        raise ReplayError(f"{path}: lacks the column {exc}") from None


def _decode(tp, v, where: str):
    """The value of type ``tp`` (a scenario model or settings class, a tuple, an optional, a path or
    a scalar) from its ``run.json`` form; ValueError naming ``where``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if v is None and type(None) in args:
            return None
        return _decode(next(a for a in args if a is not type(None)), v, where)
    if dataclasses.is_dataclass(tp):
        if all("kind" in f.metadata for f in dataclasses.fields(tp)):  # settings: validated as on the wire
            return fields.from_wire(tp, v, where)
        return tp(**_field_values(tp, v, where))
    if origin is tuple:
        if not isinstance(v, list):
            raise ValueError(f"{where}: expected a list, got {fields.type_name(v)}")
        kinds = [args[0]] * len(v) if len(args) == 2 and args[1] is Ellipsis else list(args)
        if len(kinds) != len(v):
            raise ValueError(f"{where}: expected {len(kinds)} items, got {len(v)}")
        return tuple(_decode(k, x, f"{where}[{i}]") for i, (k, x) in enumerate(zip(kinds, v)))
    wanted = {Path: (str,), str: (str,), bool: (bool,), int: (int,), float: (int, float)}.get(tp)
    if wanted is None or not isinstance(v, wanted) or (tp is not bool and isinstance(v, bool)):
        raise ValueError(f"{where}: expected {getattr(tp, '__name__', tp)}, got {fields.type_name(v)}")
    return tp(v)


def _field_values(cls, v, where: str, skip: tuple[str, ...] = ()) -> dict:
    """The keyword arguments of model class ``cls`` from its ``run.json`` mapping: exactly its
    fields but ``skip``, each decoded."""
    if not isinstance(v, dict):
        raise ValueError(f"{where}: expected a mapping, got {fields.type_name(v)}")
    hints = typing.get_type_hints(cls)
    every = [f for f in dataclasses.fields(cls) if f.name not in skip]
    names = [f.name for f in every]
    optional = {f.name for f in every if f.metadata.get("omit_if_default")}  # recorded only when set
    if not set(names) - optional <= set(v) <= set(names):
        raise ValueError(f"{where}: expected the fields {', '.join(sorted(names))}")
    return {n: _decode(hints[n], v[n], f"{where}.{n}") for n in names if n in v}


def scenario_from_record(ident: dict, seed: int) -> Scenario:
    """The resolved scenario ``run.json`` recorded, rebuilt (ValueError naming what does not fit);
    checked against the record's own ``config_hash``."""
    resolved = ident["resolved"]
    parts = _field_values(Scenario, resolved["scenario"], "resolved.scenario", skip=("seeds", "overrides"))
    sc = Scenario(**parts, seeds=range(seed, seed + 1), overrides=tuple(str(o) for o in ident.get("overrides", [])))
    planners = {str(e): fields.from_wire(PlannerSettings, p, f"resolved.planners.{e}")
                for e, p in resolved["planners"].items()}
    again = provenance.identity(sc, planners, bool(resolved["incidents"]), dict(resolved["models"]))
    if again["config_hash"] != ident["config_hash"]:
        raise ValueError("its resolved configuration does not hash to its config_hash (was it edited?)")
    return sc


def _check_inputs(sc: Scenario, run_dir: Path) -> None:
    """The network, buildings and key files the record names must still be there."""
    for what, path in [("network", sc.network), ("buildings", sc.buildings),
                       *((f"rsus.{r.rsu_id}.key_file", r.key_file) for r in sc.rsus)]:
        if path is not None and not Path(path).is_file():
            raise ReplayError(f"{path}: missing (the {what} that {run_dir}/run.json records); a replay needs the "
                              "files the run used")


def prepare(run_dir: Path, seed: int, gui: bool = False, progress=None) -> tuple[Episode, dict]:
    """The replay episode of ``seed`` and what the run recorded (ReplayError with the file named)."""
    run_dir = Path(run_dir)
    text = read_text(run_dir / "run.json", " (is this a run folder?)")
    try:
        ident = json.loads(text)
        resolved = ident["resolved"]
        planners = {str(e): fields.from_wire(PlannerSettings, p, f"run.json planners.{e}")
                    for e, p in resolved["planners"].items()}
        incidents = bool(resolved["incidents"])
        sc = scenario_from_record(ident, seed)
    except (ValueError, KeyError, TypeError, AttributeError, RecursionError) as exc:  # JSON, settings and shape errors
        raise ReplayError(f"{run_dir}/run.json: not a run record this version reads ({exc})") from None
    _check_inputs(sc, run_dir)
    recorded = _recorded(run_dir, seed)
    folder = episode_folder(run_dir, seed)
    routes = folder / "episode.rou.xml"
    if not routes.exists():
        raise ReplayError(f"{routes}: missing (was the run made with --keep-replay?)")
    _check_routes(routes, sc, seed)
    path = folder / "commands.csv"
    commands = RecordedCommands(read_commands(path, {e.ego_id for e in sc.egos}), path)
    ep = Episode(sc, seed, NullLink(), planners=planners, incidents=incidents, gui=gui, progress=progress,
                 replay=commands, routes_file=routes)
    return ep, recorded


def _check_routes(routes: Path, sc: Scenario, seed: int) -> None:
    """The kept route file must be the one the run's scenario and seed give (the vehicles staged
    from it are the run's): ReplayError naming the first line that differs."""
    kept = read_text(routes).splitlines()
    drawn_sc = draw.for_seed(sc, seed)[0]  # as the episode stages it: region incidents drawn, egos rerouted
    with tempfile.TemporaryDirectory(prefix="react_cosim_replay_") as tmp:
        try:
            again = episode_routes(drawn_sc, seed, Path(tmp)).splitlines()
        except Exception as exc:  # randomTrips / duarouter of a random-trips scenario
            raise ReplayError(f"the route file of seed {seed} cannot be made again: {' '.join(str(exc).split())[:200]}") from None
    if kept != again:
        n = next((i for i, (a, b) in enumerate(zip(kept, again)) if a != b), min(len(kept), len(again)))
        raise ReplayError(f"{routes}, line {n + 1}: differs from the route file the run's scenario and seed give "
                          "(edited, or from another run): the vehicles staged would not be the run's")


def replay(run_dir: Path, seed: int, gui: bool = False, progress=None) -> Replay:
    """Rerun ``seed`` of the run in ``run_dir`` from its kept files and compare the collisions."""
    ep, recorded = prepare(run_dir, seed, gui, progress)
    try:
        result = ep.run()
    except ReplayError:
        raise
    except Exception as exc:  # SUMO refusing a recorded command, for one
        raise ReplayError(f"the replay of seed {seed} stopped: {' '.join(str(exc).split())[:300] or type(exc).__name__}") from None
    if result.status != "ok":
        raise ReplayError(f"the replay of seed {seed} failed: {result.message}")
    diverged = ep.replay.finish()
    replayed = {r["ego_id"]: tuple(str(r[k]) for k in OUTCOME_COLUMNS) for r in episode_rows(result)}
    return Replay(seed, recorded, replayed, result, diverged)
