"""Versioned YAML scenario files (``version: 1``): schema, strict loading and validation.

Every problem is reported as ``FILE: FIELD.PATH: what was expected (got ...)``. Unknown keys,
wrong types, missing files and impossible values (negative times, lanes the edge lacks, routes
whose edges are not connected, positions past the edge end) are all errors. Paths in a
scenario are relative to the scenario file. Pure module: pyyaml and the standard library.

See ``docs/scenario.md`` for the field reference.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import conditions as conditions_mod
from . import geometry, netinfo
from .channel import LOSS_MODELS, ChannelSpec
from .seeds import parse_seed_range

SCHEMA_VERSION = 1
INCIDENT_TYPES = ("stalled_vehicle", "rear_end", "side_impact", "pileup")
VTYPES = ("passenger", "van", "truck")
PLANNERS = ("nominal", "alert_brake", "rule", "vlm")
ATTACK_KINDS = ("forged", "unknown_key", "replayed", "stale", "out_of_area", "malformed")


class ScenarioError(Exception):
    """A scenario file is invalid. ``problems`` holds one line per error."""

    def __init__(self, file: str, problems: list[str]):
        self.file = file
        self.problems = problems
        super().__init__("\n".join(f"{file}: {p}" for p in problems))


# ---------------------------------------------------------------------------------------------
# dataclasses (frozen; all units in names)


@dataclass(frozen=True)
class Flow:
    flow_id: str
    route: tuple[str, ...]
    vehicles_per_hour: float
    vtype: str
    begin_s: float
    end_s: float
    depart_lane: str


@dataclass(frozen=True)
class Actor:
    actor_id: str
    vtype: str
    route: tuple[str, ...]
    depart_s: float
    depart_lane: int
    depart_pos_m: float
    depart_speed_mps: float
    lane_changes: bool


@dataclass(frozen=True)
class PlannerSettings:
    name: str = "nominal"
    desired_speed_mps: float | None = None
    time_headway_s: float = 1.5
    min_gap_m: float = 2.5
    max_accel_mps2: float = 2.0
    comfort_decel_mps2: float = 3.0
    horizon_s: float = 3.0
    latency_s: float | None = None  # REACT backend latency in sim time; None: the backend's default
    vlm: dict = field(default_factory=dict)  # VLM backend options (model, dtype, attn, prompt, ...)


@dataclass(frozen=True)
class Ego:
    ego_id: str
    route: tuple[str, ...]
    depart_s: float
    depart_lane: int
    depart_pos_m: float
    depart_speed_mps: float
    planner: PlannerSettings


@dataclass(frozen=True)
class Trigger:
    """Either at ``time_s`` or when ``ego`` is ``distance_m`` (along its route) from the incident."""

    time_s: float | None = None
    ego: str | None = None
    distance_m: float | None = None


@dataclass(frozen=True)
class Occluder:
    """A scripted actor that hides the incident and swerves to ``to_lane`` at the last moment."""

    actor: str
    swerve_distance_m: float
    to_lane: int


@dataclass(frozen=True)
class Incident:
    incident_id: str
    type: str
    trigger: Trigger
    edge: str
    lane: int
    pos_m: float
    duration_s: float
    lanes: tuple[int, ...] = ()
    vehicles_per_lane: int = 2
    occluder: Occluder | None = None
    victim: str | None = None
    striker_route: tuple[str, ...] = ()
    striker_lane: int = 0
    striker_depart_pos_m: float = 0.0
    pull_out_ahead_m: float = 9.0


@dataclass(frozen=True)
class Detection:
    stationary_delay_s: float = 2.0
    delay_s: float = 0.0
    miss_prob: float = 0.0
    false_alarm_per_min: float = 0.0
    conflict_ttc_s: float = 0.0


@dataclass(frozen=True)
class Rsu:
    """A roadside unit: map position of its antenna, sensing and radio reach, alert settings."""

    rsu_id: str
    station_id: int
    x_m: float
    y_m: float
    height_m: float
    heading_rad: float
    sensing_radius_m: float
    comm_range_m: float
    detection: Detection
    repeat_interval_s: float
    validity_s: float
    relevance_distance_m: float
    key_file: Path | None


@dataclass(frozen=True)
class V2xSettings:
    """Alert validation in the ego (see vehicle/v2x.py) and which RSU keys it trusts."""

    max_age_s: float = 1.0
    delta_t_s: float = 5.0
    lookahead_m: float = 400.0
    trusted: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Attacker:
    """A rogue transmitter sending forged, replayed, stale, out-of-area and malformed alerts."""

    attacker_id: str
    x_m: float
    y_m: float
    comm_range_m: float
    rate_hz: float
    kinds: tuple[str, ...]
    start_s: float


@dataclass(frozen=True)
class SimSettings:
    reply_timeout_s: float = 5.0
    startup_timeout_s: float = 60.0
    stop_when_egos_done: bool = True


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    description: str
    network: Path
    buildings: Path | None
    duration_s: float
    step_length_s: float
    seeds: range
    conditions: str
    flows: tuple[Flow, ...]
    actors: tuple[Actor, ...]
    egos: tuple[Ego, ...]
    incidents: tuple[Incident, ...]
    sim: SimSettings = field(default_factory=SimSettings)
    rsus: tuple[Rsu, ...] = ()
    channel: ChannelSpec = field(default_factory=ChannelSpec)
    v2x: V2xSettings = field(default_factory=V2xSettings)
    attackers: tuple[Attacker, ...] = ()

    @property
    def family(self) -> str:
        """Network family folder name (intersection / highway / downtown / other)."""
        return self.network.parent.name

    @property
    def steps(self) -> int:
        return int(round(self.duration_s / self.step_length_s))


# ---------------------------------------------------------------------------------------------
# strict reader


class _Reader:
    """Collects problems while reading a nested mapping; ``path`` strings like ``egos[0].route``."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def err(self, path: str, msg: str) -> None:
        self.problems.append(f"{path}: {msg}")

    def mapping(self, value: Any, path: str, required: set[str], optional: set[str]) -> dict:
        if not isinstance(value, dict):
            self.err(path or "(top level)", f"expected a mapping, got {_tname(value)}")
            return {}
        for k in value:
            if k not in required and k not in optional:
                allowed = ", ".join(sorted(required | optional))
                self.err(_join(path, str(k)), f"unknown key; allowed keys here: {allowed}")
        for k in sorted(required):
            if k not in value:
                self.err(_join(path, k), "required key is missing")
        return value

    def num(self, m: dict, key: str, path: str, default: Any = None, *, lo: float | None = None,
            hi: float | None = None, lo_open: bool = False, integer: bool = False) -> Any:
        p = _join(path, key)
        if key not in m:
            return default
        v = m[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            self.err(p, f"expected {'an integer' if integer else 'a number'}, got {_tname(v)} {v!r}")
            return default
        if lo is not None and (v <= lo if lo_open else v < lo):
            self.err(p, f"expected a value {'>' if lo_open else '>='} {lo}, got {v}")
            return default
        if hi is not None and v > hi:
            self.err(p, f"expected a value <= {hi}, got {v}")
            return default
        return int(v) if integer else float(v)

    def string(self, m: dict, key: str, path: str, default: Any = None, choices: tuple | None = None) -> Any:
        p = _join(path, key)
        if key not in m:
            return default
        v = m[key]
        if not isinstance(v, str) or not v.strip():
            self.err(p, f"expected a non-empty string, got {_tname(v)} {v!r}")
            return default
        if choices is not None and v not in choices:
            self.err(p, f"expected one of {', '.join(choices)}, got '{v}'")
            return default
        return v

    def boolean(self, m: dict, key: str, path: str, default: bool) -> bool:
        if key not in m:
            return default
        v = m[key]
        if not isinstance(v, bool):
            self.err(_join(path, key), f"expected true or false, got {_tname(v)} {v!r}")
            return default
        return v

    def str_list(self, m: dict, key: str, path: str) -> tuple[str, ...]:
        p = _join(path, key)
        if key not in m:
            return ()
        v = m[key]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
            self.err(p, f"expected a non-empty list of edge ids (strings), got {v!r}")
            return ()
        return tuple(v)

    def items(self, m: dict, key: str, path: str) -> list:
        if key not in m or m[key] is None:
            return []
        v = m[key]
        if not isinstance(v, list):
            self.err(_join(path, key), f"expected a list, got {_tname(v)}")
            return []
        return v


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _tname(v: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean", int: "an integer",
            float: "a number", type(None): "nothing (null)"}.get(type(v), type(v).__name__)


# ---------------------------------------------------------------------------------------------


def apply_overrides(data: Any, overrides: list[str]) -> list[str]:
    """Apply ``KEY.PATH=VALUE`` overrides (YAML values; list items by index, e.g.
    ``rsus.0.comm_range_m=50``) to loaded YAML data in place; return problems."""
    problems = []
    for item in overrides:
        if "=" not in item:
            problems.append(f"--set {item}: expected KEY.PATH=VALUE")
            continue
        key, raw = item.split("=", 1)
        parts = [p for p in key.strip().split(".") if p]
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            problems.append(f"--set {item}: value is not valid YAML")
            continue
        node = data
        for j, part in enumerate(parts):
            last = j == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    problems.append(f"--set {item}: '{part}' is not an index of {'.'.join(parts[:j]) or 'the list'}")
                    break
                if last:
                    node[int(part)] = value
                else:
                    node = node[int(part)]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    node = node.setdefault(part, {})
            else:
                problems.append(f"--set {item}: '{'.'.join(parts[:j])}' is not a mapping or list")
                break
        if not parts:
            problems.append(f"--set {item}: empty key")
    return problems


def load(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Read and validate one scenario file, after applying ``overrides`` (``--set``); raise
    ScenarioError listing every problem found."""
    path = Path(path)
    fname = str(path)
    if not path.is_file():
        raise ScenarioError(fname, ["file not found"])
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ScenarioError(fname, [f"not valid YAML: {exc}".replace("\n", " ")]) from None
    except UnicodeDecodeError:
        raise ScenarioError(fname, ["not a UTF-8 text file"]) from None
    if overrides:
        problems = apply_overrides(data, overrides)
        if problems:
            raise ScenarioError(fname, problems)
    r = _Reader()
    scen = _read(data, path, r)
    if r.problems:
        raise ScenarioError(fname, r.problems)
    assert scen is not None
    return scen


def _read(data: Any, path: Path, r: _Reader) -> Scenario | None:
    top = r.mapping(data, "", {"version", "name", "network", "duration_s", "egos"},
                    {"description", "buildings", "step_length_s", "seeds", "conditions", "demand",
                     "actors", "incidents", "sim", "rsus", "channel", "v2x", "attackers"})
    if not top:
        return None
    version = top.get("version")
    if "version" in top and (isinstance(version, bool) or version != SCHEMA_VERSION):
        r.err("version", f"expected {SCHEMA_VERSION} (the only schema version this release reads), got {version!r}")
    name = r.string(top, "name", "", "")
    desc = top.get("description", "")
    if not isinstance(desc, str):
        r.err("description", f"expected a string, got {_tname(desc)}")
        desc = ""
    base = path.resolve().parent
    net_path = _file(r, top, "network", base, ".net.xml")
    bld_path = _file(r, top, "buildings", base, ".poly.xml") if "buildings" in top else None
    duration = r.num(top, "duration_s", "", 0.0, lo=0, lo_open=True, hi=3600)
    step = r.num(top, "step_length_s", "", 0.1, lo=0, lo_open=True, hi=1.0)
    if duration and step and duration / step > 200000:
        r.err("duration_s", "expected at most 200000 steps (duration_s / step_length_s)")
    seeds = range(0, 20)
    if "seeds" in top:
        try:
            seeds = parse_seed_range(str(top["seeds"]) if not isinstance(top["seeds"], bool) else "x")
        except ValueError as exc:
            r.err("seeds", str(exc))
    cond = r.string(top, "conditions", "", "clear_noon", tuple(conditions_mod.PRESETS))
    net = None
    if net_path is not None:
        try:
            net = netinfo.load(netinfo.network_path(net_path))
        except ValueError as exc:
            r.err("network", str(exc))
    ctx = _Ctx(r, net, duration or 0.0)

    demand = top.get("demand", {}) or {}
    flows = []
    if "demand" in top:
        dm = r.mapping(demand, "demand", set(), {"flows"})
        for i, f in enumerate(r.items(dm, "flows", "demand")):
            flows.append(_flow(f, f"demand.flows[{i}]", ctx))
    actors = [_actor(a, f"actors[{i}]", ctx) for i, a in enumerate(r.items(top, "actors", ""))]
    egos_raw = r.items(top, "egos", "")
    if "egos" in top and not egos_raw:
        r.err("egos", "expected at least one ego vehicle")
    egos = [_ego(e, f"egos[{i}]", ctx) for i, e in enumerate(egos_raw)]
    ids = [x.actor_id for x in actors if x] + [x.ego_id for x in egos if x] + [x.flow_id for x in flows if x]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        r.err("actors/egos/demand", f"ids must be unique, duplicated: {', '.join(dup)}")
    ctx.ego_ids = {e.ego_id for e in egos if e}
    ctx.actor_ids = {a.actor_id for a in actors if a}
    incidents = [_incident(x, f"incidents[{i}]", ctx) for i, x in enumerate(r.items(top, "incidents", ""))]
    sim = SimSettings()
    if "sim" in top:
        sm = r.mapping(top["sim"], "sim", set(), {"reply_timeout_s", "startup_timeout_s", "stop_when_egos_done"})
        sim = SimSettings(reply_timeout_s=r.num(sm, "reply_timeout_s", "sim", 5.0, lo=0.1, hi=9.0),
                          startup_timeout_s=r.num(sm, "startup_timeout_s", "sim", 60.0, lo=1, hi=600),
                          stop_when_egos_done=r.boolean(sm, "stop_when_egos_done", "sim", True))
    rsus = [_rsu(x, f"rsus[{i}]", ctx, base, i) for i, x in enumerate(r.items(top, "rsus", ""))]
    rsu_ids = [x.rsu_id for x in rsus if x]
    if len(set(rsu_ids)) != len(rsu_ids):
        r.err("rsus", "RSU ids must be unique")
    channel = _channel(top["channel"], "channel", r) if "channel" in top else ChannelSpec()
    v2x = V2xSettings()
    if "v2x" in top:
        vm = r.mapping(top["v2x"], "v2x", set(), {"max_age_s", "delta_t_s", "lookahead_m", "trusted"})
        trusted = None
        if "trusted" in vm:
            tv = vm["trusted"]
            if not isinstance(tv, list) or not all(isinstance(x, str) for x in tv):
                r.err("v2x.trusted", f"expected a list of RSU ids, got {tv!r}")
            else:
                for j, x in enumerate(tv):
                    if x not in rsu_ids:
                        r.err(f"v2x.trusted[{j}]", f"expected the id of an RSU in rsus, got '{x}'")
                trusted = tuple(tv)
        v2x = V2xSettings(max_age_s=r.num(vm, "max_age_s", "v2x", 1.0, lo=0, lo_open=True, hi=60),
                          delta_t_s=r.num(vm, "delta_t_s", "v2x", 5.0, lo=0, lo_open=True, hi=600),
                          lookahead_m=r.num(vm, "lookahead_m", "v2x", 400.0, lo=0, lo_open=True, hi=10000),
                          trusted=trusted)
    attackers = [_attacker(x, f"attackers[{i}]", ctx) for i, x in enumerate(r.items(top, "attackers", ""))]
    if r.problems:
        return None
    return Scenario(path=path, name=name, description=desc.strip(), network=net_path, buildings=bld_path,
                    duration_s=duration, step_length_s=step, seeds=seeds, conditions=cond,
                    flows=tuple(flows), actors=tuple(actors), egos=tuple(egos),
                    incidents=tuple(incidents), sim=sim, rsus=tuple(rsus), channel=channel, v2x=v2x,
                    attackers=tuple(attackers))


def _file(r: _Reader, m: dict, key: str, base: Path, suffix: str) -> Path | None:
    v = r.string(m, key, "")
    if v is None:
        return None
    p = (base / v).resolve()
    if not v.endswith(suffix):
        r.err(key, f"expected a path to a {suffix} file, got '{v}'")
        return None
    if not p.is_file():
        r.err(key, f"file not found: {v} (resolved to {p})")
        return None
    return p


class _Ctx:
    def __init__(self, r: _Reader, net: netinfo.NetInfo | None, duration_s: float):
        self.r, self.net, self.duration_s = r, net, duration_s
        self.ego_ids: set[str] = set()
        self.actor_ids: set[str] = set()

    def route(self, m: dict, key: str, path: str) -> tuple[str, ...]:
        route = self.r.str_list(m, key, path)
        if self.net is None or not route:
            return route
        for j, e in enumerate(route):
            if e not in self.net.edges:
                self.r.err(f"{_join(path, key)}[{j}]", f"edge '{e}' is not in the network")
                return route
        for j in range(len(route) - 1):
            if not self.net.connected(route[j], route[j + 1]):
                self.r.err(f"{_join(path, key)}[{j + 1}]",
                           f"edge '{route[j + 1]}' is not reachable from '{route[j]}' (no connection)")
        return route

    def lane(self, m: dict, key: str, path: str, edge: str | None, default: int = 0) -> int:
        lane = self.r.num(m, key, path, default, lo=0, integer=True)
        if self.net is not None and edge in self.net.edges and lane is not None:
            n = self.net.edges[edge].num_lanes
            if lane >= n:
                self.r.err(_join(path, key), f"expected a lane index below {n} (edge '{edge}' has {n} lanes), got {lane}")
        return lane

    def pos(self, m: dict, key: str, path: str, edge: str | None, default: float = 0.0) -> float:
        pos = self.r.num(m, key, path, default, lo=0)
        if self.net is not None and edge in self.net.edges and pos is not None:
            length = self.net.edges[edge].length_m
            if pos > length:
                self.r.err(_join(path, key), f"expected a position within edge '{edge}' (0..{length:.1f} m), got {pos}")
        return pos


def _flow(v: Any, path: str, c: _Ctx) -> Flow | None:
    r = c.r
    m = r.mapping(v, path, {"id", "route", "vehicles_per_hour"}, {"vtype", "begin_s", "end_s", "depart_lane"})
    if not m:
        return None
    begin = r.num(m, "begin_s", path, 0.0, lo=0)
    end = r.num(m, "end_s", path, c.duration_s, lo=0)
    if begin is not None and end is not None and end <= begin:
        r.err(_join(path, "end_s"), f"expected end_s > begin_s ({begin}), got {end}")
    lane = m.get("depart_lane", "best")
    if not (lane in ("best", "random", "free") or (isinstance(lane, int) and not isinstance(lane, bool) and lane >= 0)):
        r.err(_join(path, "depart_lane"), f"expected best, random, free or a lane index, got {lane!r}")
    return Flow(flow_id=r.string(m, "id", path, ""), route=c.route(m, "route", path),
                vehicles_per_hour=r.num(m, "vehicles_per_hour", path, 0.0, lo=0, lo_open=True, hi=4000),
                vtype=r.string(m, "vtype", path, "passenger", VTYPES), begin_s=begin, end_s=end,
                depart_lane=str(lane))


def _actor(v: Any, path: str, c: _Ctx) -> Actor | None:
    r = c.r
    m = r.mapping(v, path, {"id", "route", "depart_s"},
                  {"vtype", "depart_lane", "depart_pos_m", "depart_speed_mps", "lane_changes"})
    if not m:
        return None
    route = c.route(m, "route", path)
    first = route[0] if route else None
    return Actor(actor_id=r.string(m, "id", path, ""), vtype=r.string(m, "vtype", path, "passenger", VTYPES),
                 route=route, depart_s=r.num(m, "depart_s", path, 0.0, lo=0),
                 depart_lane=c.lane(m, "depart_lane", path, first), depart_pos_m=c.pos(m, "depart_pos_m", path, first),
                 depart_speed_mps=r.num(m, "depart_speed_mps", path, 0.0, lo=0, hi=70),
                 lane_changes=r.boolean(m, "lane_changes", path, True))


VLM_DTYPES = ("fp32", "bf16", "int8")


def _vlm_options(v: Any, path: str, r: "_Reader") -> dict:
    """``planner.vlm``: options of the VLM backend (see vehicle.vlm.model.VlmOptions)."""
    m = r.mapping(v, path, set(), {"model", "dtype", "attn", "prompt", "max_new_tokens", "max_reason_tokens", "device"})
    out = {"model": r.string(m, "model", path, ""), "dtype": r.string(m, "dtype", path, "fp32", VLM_DTYPES),
           "attn": r.string(m, "attn", path, "sdpa", ("sdpa", "eager")),
           "prompt": r.string(m, "prompt", path, "compact", ("full", "compact")),
           "device": r.string(m, "device", path, "cpu")}
    for key, default, lo, hi in (("max_new_tokens", 96, 8, 1024), ("max_reason_tokens", 12, 0, 256)):
        val = r.num(m, key, path, default, lo=lo, hi=hi)
        if val is not None and val != int(val):
            r.err(_join(path, key), f"expected an integer, got {val}")
        out[key] = int(val) if val is not None else default
    return {k: v for k, v in out.items() if v is not None}


def _ego(v: Any, path: str, c: _Ctx) -> Ego | None:
    r = c.r
    m = r.mapping(v, path, {"id", "route", "depart_s"},
                  {"depart_lane", "depart_pos_m", "depart_speed_mps", "planner"})
    if not m:
        return None
    route = c.route(m, "route", path)
    first = route[0] if route else None
    planner = PlannerSettings()
    if "planner" in m:
        pp = _join(path, "planner")
        pm = r.mapping(m["planner"], pp, set(), {"name", "desired_speed_mps", "time_headway_s", "min_gap_m",
                                                 "max_accel_mps2", "comfort_decel_mps2", "horizon_s", "latency_s",
                                                 "vlm"})
        planner = PlannerSettings(
            name=r.string(pm, "name", pp, "nominal", PLANNERS),
            desired_speed_mps=r.num(pm, "desired_speed_mps", pp, None, lo=0, lo_open=True, hi=70),
            time_headway_s=r.num(pm, "time_headway_s", pp, 1.5, lo=0.5, hi=5),
            min_gap_m=r.num(pm, "min_gap_m", pp, 2.5, lo=0.5, hi=20),
            max_accel_mps2=r.num(pm, "max_accel_mps2", pp, 2.0, lo=0.1, hi=6),
            comfort_decel_mps2=r.num(pm, "comfort_decel_mps2", pp, 3.0, lo=0.5, hi=8),
            horizon_s=r.num(pm, "horizon_s", pp, 3.0, lo=0.5, hi=10),
            latency_s=r.num(pm, "latency_s", pp, None, lo=0, hi=10),
            vlm=_vlm_options(pm.get("vlm"), _join(pp, "vlm"), r) if "vlm" in pm else {})
    return Ego(ego_id=r.string(m, "id", path, ""), route=route, depart_s=r.num(m, "depart_s", path, 0.0, lo=0),
               depart_lane=c.lane(m, "depart_lane", path, first), depart_pos_m=c.pos(m, "depart_pos_m", path, first),
               depart_speed_mps=r.num(m, "depart_speed_mps", path, 0.0, lo=0, hi=70), planner=planner)


def _incident(v: Any, path: str, c: _Ctx) -> Incident | None:
    r = c.r
    m = r.mapping(v, path, {"id", "type", "trigger", "edge", "pos_m", "duration_s"},
                  {"lane", "lanes", "vehicles_per_lane", "occluder", "victim", "striker_route", "striker_lane",
                   "striker_depart_pos_m", "pull_out_ahead_m"})
    if not m:
        return None
    itype = r.string(m, "type", path, "", INCIDENT_TYPES)
    edge = r.string(m, "edge", path, "")
    if c.net is not None and edge and edge not in c.net.edges:
        r.err(_join(path, "edge"), f"edge '{edge}' is not in the network")
    trig = Trigger()
    tp = _join(path, "trigger")
    if "trigger" in m:
        tm = r.mapping(m["trigger"], tp, set(), {"time_s", "ego", "distance_m"})
        if "time_s" in tm and ("ego" in tm or "distance_m" in tm):
            r.err(tp, "expected either time_s or ego + distance_m, not both")
        elif "time_s" in tm:
            trig = Trigger(time_s=r.num(tm, "time_s", tp, 0.0, lo=0))
        elif "ego" in tm and "distance_m" in tm:
            ego = r.string(tm, "ego", tp, "")
            if ego and ego not in c.ego_ids:
                r.err(_join(tp, "ego"), f"expected the id of an ego in egos, got '{ego}'")
            trig = Trigger(ego=ego, distance_m=r.num(tm, "distance_m", tp, 100.0, lo=0, lo_open=True, hi=5000))
        elif tm:
            r.err(tp, "expected time_s, or ego together with distance_m")
    lanes = ()
    lane = c.lane(m, "lane", path, edge)
    if "lanes" in m:
        lv = m["lanes"]
        if not isinstance(lv, list) or not lv or not all(isinstance(x, int) and not isinstance(x, bool) for x in lv):
            r.err(_join(path, "lanes"), f"expected a non-empty list of lane indices, got {lv!r}")
        else:
            for j, x in enumerate(lv):
                c.lane({"l": x}, "l", f"{path}.lanes[{j}]", edge)
            lanes = tuple(lv)
    occ = None
    if "occluder" in m:
        op = _join(path, "occluder")
        om = r.mapping(m["occluder"], op, {"actor", "to_lane"}, {"swerve_distance_m"})
        if om:
            actor = r.string(om, "actor", op, "")
            if actor and actor not in c.actor_ids:
                r.err(_join(op, "actor"), f"expected the id of an actor in actors, got '{actor}'")
            occ = Occluder(actor=actor, swerve_distance_m=r.num(om, "swerve_distance_m", op, 20.0, lo=1, hi=200),
                           to_lane=c.lane(om, "to_lane", op, edge))
    victim = r.string(m, "victim", path, None)
    if itype == "rear_end" and victim is not None and victim not in c.actor_ids:
        r.err(_join(path, "victim"), f"expected the id of an actor (the vehicle a car pulls out in front of), got '{victim}'")
    elif victim is not None and victim not in c.ego_ids | c.actor_ids:
        r.err(_join(path, "victim"), f"expected the id of an actor or ego, got '{victim}'")
    striker_route = c.route(m, "striker_route", path) if "striker_route" in m else ()
    if itype == "side_impact":
        if not striker_route:
            r.err(_join(path, "striker_route"), "side_impact needs the striker's route (through the junction)")
        if victim is None:
            r.err(_join(path, "victim"), "side_impact needs a victim (an actor or ego id) to hit")
    s_first = striker_route[0] if striker_route else None
    return Incident(incident_id=r.string(m, "id", path, ""), type=itype, trigger=trig, edge=edge, lane=lane,
                    pos_m=c.pos(m, "pos_m", path, edge), duration_s=r.num(m, "duration_s", path, 60.0, lo=0, lo_open=True),
                    lanes=lanes or (lane,), vehicles_per_lane=r.num(m, "vehicles_per_lane", path, 2, lo=1, hi=8, integer=True),
                    occluder=occ, victim=victim, striker_route=striker_route,
                    striker_lane=c.lane(m, "striker_lane", path, s_first),
                    striker_depart_pos_m=c.pos(m, "striker_depart_pos_m", path, s_first),
                    pull_out_ahead_m=r.num(m, "pull_out_ahead_m", path, 9.0, lo=1, hi=200))


def _position(m: dict, path: str, c: _Ctx) -> tuple[float, float] | None:
    """``position: [x, y]`` (map frame, m) or ``at: {edge, pos_m, offset_m}`` (right of lane 0)."""
    r = c.r
    if ("position" in m) == ("at" in m):
        r.err(path, "expected exactly one of position: [x_m, y_m] or at: {edge, pos_m, offset_m}")
        return None
    if "position" in m:
        v = m["position"]
        if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            r.err(_join(path, "position"), f"expected [x_m, y_m], got {v!r}")
            return None
        return float(v[0]), float(v[1])
    ap = _join(path, "at")
    am = r.mapping(m["at"], ap, {"edge", "pos_m"}, {"offset_m"})
    if not am:
        return None
    edge = r.string(am, "edge", ap, "")
    if c.net is None or edge not in c.net.edges:
        r.err(_join(ap, "edge"), f"edge '{edge}' is not in the network")
        return None
    pos = c.pos(am, "pos_m", ap, edge)
    off = r.num(am, "offset_m", ap, 6.0, lo=-100, hi=100)
    shape = np.asarray(c.net.edges[edge].lane0_shape, dtype=float)
    if len(shape) < 2 or pos is None or off is None:
        return None
    p0, p1 = geometry.polyline_point_at(shape, [max(0.0, pos - 1.0), pos + 1.0])
    d = (p1 - p0) / max(float(np.linalg.norm(p1 - p0)), 1e-9)
    centre = geometry.polyline_point_at(shape, [pos])[0]
    right = np.array([d[1], -d[0]])
    x, y = centre + off * right
    return round(float(x), 2), round(float(y), 2)


def _rsu(v: Any, path: str, c: _Ctx, base: Path, index: int) -> Rsu | None:
    r = c.r
    m = r.mapping(v, path, {"id"}, {"position", "at", "height_m", "heading_deg", "sensing_radius_m", "comm_range_m",
                                    "detection", "repeat_interval_s", "validity_s", "relevance_distance_m", "key_file",
                                    "station_id"})
    if not m:
        return None
    pos = _position(m, path, c)
    det = Detection()
    if "detection" in m:
        dp = _join(path, "detection")
        dm = r.mapping(m["detection"], dp, set(), {"stationary_delay_s", "delay_s", "miss_prob", "false_alarm_per_min",
                                                   "conflict_ttc_s"})
        det = Detection(stationary_delay_s=r.num(dm, "stationary_delay_s", dp, 2.0, lo=0, hi=120),
                        delay_s=r.num(dm, "delay_s", dp, 0.0, lo=0, hi=60),
                        miss_prob=r.num(dm, "miss_prob", dp, 0.0, lo=0, hi=1),
                        false_alarm_per_min=r.num(dm, "false_alarm_per_min", dp, 0.0, lo=0, hi=600),
                        conflict_ttc_s=r.num(dm, "conflict_ttc_s", dp, 0.0, lo=0, hi=10))
    key_file = None
    if "key_file" in m:
        kf = r.string(m, "key_file", path, "")
        key_file = (base / kf).resolve() if kf else None
        if key_file is not None and not key_file.is_file():
            r.err(_join(path, "key_file"), f"file not found: {kf}")
    return Rsu(rsu_id=r.string(m, "id", path, ""), station_id=r.num(m, "station_id", path, 1000 + index, lo=0, hi=2**32 - 1, integer=True),
               x_m=pos[0] if pos else 0.0, y_m=pos[1] if pos else 0.0,
               height_m=r.num(m, "height_m", path, 6.0, lo=0, hi=100),
               heading_rad=math.radians(r.num(m, "heading_deg", path, 0.0, lo=-360, hi=360)),
               sensing_radius_m=r.num(m, "sensing_radius_m", path, 150.0, lo=0, lo_open=True, hi=2000),
               comm_range_m=r.num(m, "comm_range_m", path, 500.0, lo=0, lo_open=True, hi=10000),
               detection=det, repeat_interval_s=r.num(m, "repeat_interval_s", path, 0.5, lo=0.05, hi=60),
               validity_s=r.num(m, "validity_s", path, 10.0, lo=0, lo_open=True, hi=3600),
               relevance_distance_m=r.num(m, "relevance_distance_m", path, 800.0, lo=0, lo_open=True, hi=20000),
               key_file=key_file)


def _channel(v: Any, path: str, r: _Reader) -> ChannelSpec:
    m = r.mapping(v, path, set(), {"latency_s", "jitter_s", "loss_model", "loss_p", "ge_p_good_to_bad",
                                   "ge_p_bad_to_good", "ge_loss_good", "ge_loss_bad"})
    d = ChannelSpec()
    return ChannelSpec(latency_s=r.num(m, "latency_s", path, d.latency_s, lo=0, hi=10),
                       jitter_s=r.num(m, "jitter_s", path, d.jitter_s, lo=0, hi=10),
                       loss_model=r.string(m, "loss_model", path, d.loss_model, LOSS_MODELS),
                       loss_p=r.num(m, "loss_p", path, d.loss_p, lo=0, hi=1),
                       ge_p_good_to_bad=r.num(m, "ge_p_good_to_bad", path, d.ge_p_good_to_bad, lo=0, hi=1),
                       ge_p_bad_to_good=r.num(m, "ge_p_bad_to_good", path, d.ge_p_bad_to_good, lo=0, hi=1),
                       ge_loss_good=r.num(m, "ge_loss_good", path, d.ge_loss_good, lo=0, hi=1),
                       ge_loss_bad=r.num(m, "ge_loss_bad", path, d.ge_loss_bad, lo=0, hi=1))


def _attacker(v: Any, path: str, c: _Ctx) -> Attacker | None:
    r = c.r
    m = r.mapping(v, path, {"id"}, {"position", "at", "comm_range_m", "rate_hz", "kinds", "start_s"})
    if not m:
        return None
    pos = _position(m, path, c)
    kinds = ATTACK_KINDS
    if "kinds" in m:
        kv = m["kinds"]
        if not isinstance(kv, list) or not kv or not all(k in ATTACK_KINDS for k in kv):
            r.err(_join(path, "kinds"), f"expected a non-empty list drawn from {', '.join(ATTACK_KINDS)}, got {kv!r}")
        else:
            kinds = tuple(kv)
    return Attacker(attacker_id=r.string(m, "id", path, ""), x_m=pos[0] if pos else 0.0, y_m=pos[1] if pos else 0.0,
                    comm_range_m=r.num(m, "comm_range_m", path, 500.0, lo=0, lo_open=True, hi=10000),
                    rate_hz=r.num(m, "rate_hz", path, 5.0, lo=0, lo_open=True, hi=100),
                    kinds=kinds, start_s=r.num(m, "start_s", path, 0.0, lo=0))
