"""Versioned YAML scenario files (``version: 1``): strict loading and validation.

Every problem is reported as ``FILE: FIELD.PATH: what was expected (got ...)``. Unknown keys,
wrong types, missing files and impossible values (negative times, NaN, lanes the edge lacks,
routes whose edges are not connected, positions past the edge end) are all errors. Paths in a
scenario are relative to the scenario file. Pure: pyyaml and the standard library.

See ``docs/scenario.md`` for the field reference.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

from react_cosim.scenario import conditions as conditions_mod
from react_cosim.scenario import fields, yaml_io
from react_cosim.scenario.fields import show
from react_cosim.scenario.model import FAMILIES, SCHEMA_VERSION, Scenario
from react_cosim.scenario.parts import (
    Ctx,
    check_drawn_routes,
    read_actor,
    read_attacker,
    read_ego,
    read_flow,
    read_incident,
    read_random_trips,
    read_rsu,
)
from react_cosim.scenario.reader import Reader, apply_overrides
from react_cosim.scenario.settings import ChannelSettings, SimSettings, V2xSettings
from react_cosim.world import network
from react_cosim.world.seeds import parse_seed_range

SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
TOP_REQUIRED = {"version", "name", "network", "duration_s", "egos"}
TOP_OPTIONAL = {"description", "buildings", "step_length_s", "seeds", "conditions", "demand", "actors", "incidents",
                "sim", "rsus", "channel", "v2x", "attackers", "family", "traffic_lights"}


class ScenarioError(Exception):
    """A scenario file is invalid. ``problems`` holds one line per error."""

    def __init__(self, file: str, problems: list[str]):
        self.file = file
        self.problems = problems
        super().__init__("\n".join(f"{file}: {p}" for p in problems))


def load(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Read and validate one scenario file, after applying ``overrides`` (``--set``); raise
    ScenarioError listing every problem found."""
    path = Path(path)
    fname = str(path)
    if not path.is_file():
        raise ScenarioError(fname, ["file not found"])
    try:
        if path.stat().st_size > yaml_io.MAX_BYTES:
            raise ScenarioError(fname, [f"larger than {yaml_io.MAX_BYTES} bytes; a scenario file is a few KiB"])
        data = yaml_io.loads(path.read_bytes().decode("utf-8"))
    except yaml_io.YamlError as exc:
        raise ScenarioError(fname, [str(exc)]) from None
    except UnicodeDecodeError:
        raise ScenarioError(fname, ["not a UTF-8 text file"]) from None
    except OSError as exc:
        raise ScenarioError(fname, [f"cannot read the file: {exc.strerror or exc}"]) from None
    if overrides:
        problems = apply_overrides(data, overrides)
        if problems:
            raise ScenarioError(fname, problems)
    r = Reader()
    scen = _read(data, path, r)
    if r.problems or scen is None:
        raise ScenarioError(fname, r.problems or ["(top level): expected a mapping"])
    return dataclasses.replace(scen, overrides=tuple(overrides or ()))


def _read(data: Any, path: Path, r: Reader) -> Scenario | None:
    top = r.mapping(data, "", TOP_REQUIRED, TOP_OPTIONAL)
    if not top:
        return None
    head = _read_head(top, path, r)
    ctx = Ctx(r, head.pop("net"), head["duration_s"] or 0.0,
              network.network_path(head["network"]) if head["network"] else "")
    people = _read_road_users(top, ctx)
    incidents = [read_incident(x, f"incidents[{i}]", ctx) for i, x in enumerate(r.items(top, "incidents", ""))]
    check_drawn_routes(incidents, r)
    sim = fields.read(SimSettings, top["sim"], "sim", r.problems) if "sim" in top else SimSettings()
    channel = fields.read(ChannelSettings, top["channel"], "channel", r.problems) if "channel" in top else ChannelSettings()
    rsus = [read_rsu(x, f"rsus[{i}]", ctx, path.resolve().parent, i, channel)
            for i, x in enumerate(r.items(top, "rsus", ""))]
    rsu_ids = [x.rsu_id for x in rsus if x]
    if len(set(rsu_ids)) != len(rsu_ids):
        r.err("rsus", "RSU ids must be unique")
    v2x, trusted = _read_v2x(top, rsu_ids, r)
    attackers = [read_attacker(x, f"attackers[{i}]", ctx) for i, x in enumerate(r.items(top, "attackers", ""))]
    for what, ids in (("incidents", [x.incident_id for x in incidents if x]), ("attackers", [x.attacker_id for x in attackers if x])):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            r.err(what, f"ids must be unique, duplicated: {', '.join(dup)}")
    tls = _read_tls_programs(top, head, ctx.net is not None, r)
    if r.problems:
        return None
    return Scenario(path=path, **head, **people, incidents=tuple(incidents), sim=sim, rsus=tuple(rsus),
                    channel=channel, v2x=v2x, trusted_rsus=trusted, attackers=tuple(attackers), tls_programs=tls)


def _read_tls_programs(top: dict, head: dict, net_ok: bool, r: Reader) -> tuple[tuple[str, str], ...]:
    """``traffic_lights: {TLS_ID: PROGRAM_ID}``: the program each listed traffic light runs (one of
    the network's programs for it, or ``off``)."""
    if "traffic_lights" not in top or top["traffic_lights"] is None:
        return ()
    m = top["traffic_lights"]
    if not isinstance(m, dict):
        r.err("traffic_lights", "expected a mapping of traffic light ids to program ids")
        return ()
    if not net_ok:  # the network itself was refused above
        return ()
    programs: dict[str, set[str]] = {}
    try:
        for t in network.parse_xml(head["network"]).getroot().iter("tlLogic"):
            programs.setdefault(t.get("id", ""), set()).add(t.get("programID", "0"))
    except (OSError, ValueError) as exc:
        r.err("network", f"cannot read traffic lights: {exc}")
        return ()
    out = []
    for tls_id, prog in m.items():
        key = f"traffic_lights.{tls_id}"
        if not isinstance(tls_id, str):
            r.err(key, f"expected a traffic light id as a string, got {tls_id!r} (quote ids such as '0123')")
        elif tls_id not in programs:
            r.err(key, f"no traffic light '{tls_id}' in the network (it has {', '.join(sorted(programs)) or 'none'})")
        elif not isinstance(prog, (str, int)) or isinstance(prog, bool) or (str(prog) not in programs[str(tls_id)]
                                                                            and str(prog) != "off"):
            r.err(key, f"expected one of the programs {', '.join(sorted(programs[str(tls_id)]))} or off, got {prog!r}")
        else:
            out.append((str(tls_id), str(prog)))
    return tuple(out)


def _read_head(top: dict, path: Path, r: Reader) -> dict:
    """Version, name, description, files, duration, step, seeds and conditions (plus the parsed
    network under ``net``)."""
    version = top.get("version")
    if "version" in top and (isinstance(version, bool) or not isinstance(version, int) or version != SCHEMA_VERSION):
        r.err("version", f"expected {SCHEMA_VERSION} (the only schema version this release reads), got {show(version)}")
    name = r.string(top, "name", "", "")
    if name and not SAFE_NAME.fullmatch(name):
        r.err("name", f"expected a name usable as a folder name (letters, digits, '_', '.', '-'; at most 100, "
                      f"not starting with '.' or '-'), got {show(name)}")
        name = ""
    desc = top.get("description", "")
    if not isinstance(desc, str):
        r.err("description", f"expected a string, got {fields.type_name(desc)}")
        desc = ""
    base = path.resolve().parent
    net_path = _file(r, top, "network", base, ".net.xml")
    buildings = _file(r, top, "buildings", base, ".poly.xml") if "buildings" in top else None
    duration = r.num(top, "duration_s", "", 0.0, lo=0, lo_open=True, hi=3600)
    step = r.num(top, "step_length_s", "", 0.1, lo=0, lo_open=True, hi=1.0)
    if duration and step and duration / step > 200000:
        r.err("duration_s", "expected at most 200000 steps (duration_s / step_length_s)")
    if duration and step and int(round(duration / step)) < 1:
        r.err("duration_s", f"expected at least one step of step_length_s ({step} s), got {duration}")
    seeds = range(0, 20)
    if "seeds" in top:
        try:
            seeds = parse_seed_range(str(top["seeds"]) if not isinstance(top["seeds"], bool) else "x")
        except ValueError as exc:
            r.err("seeds", str(exc))
    conditions = r.string(top, "conditions", "", "clear_noon", tuple(conditions_mod.PRESETS))
    family = r.string(top, "family", "", None, FAMILIES)
    net = None
    if net_path is not None:
        try:
            net = network.load(network.network_path(net_path))
        except ValueError as exc:
            r.err("network", str(exc))
    return {"name": name, "description": desc.strip(), "network": net_path, "buildings": buildings, "family_declared": family,
            "duration_s": duration, "step_length_s": step, "seeds": seeds, "conditions": conditions, "net": net}


def _read_road_users(top: dict, ctx: Ctx) -> dict:
    """Demand flows, actors and egos, with unique ids across the three."""
    r = ctx.r
    flows, trips = [], None
    if "demand" in top:
        dm = r.mapping(top.get("demand") or {}, "demand", set(), {"flows", "random_trips"})
        flows = [read_flow(f, f"demand.flows[{i}]", ctx) for i, f in enumerate(r.items(dm, "flows", "demand"))]
        if "random_trips" in dm:
            trips = read_random_trips(dm["random_trips"], "demand.random_trips", ctx)
    actors = [read_actor(a, f"actors[{i}]", ctx) for i, a in enumerate(r.items(top, "actors", ""))]
    egos_raw = r.items(top, "egos", "")
    if "egos" in top and not egos_raw:
        r.err("egos", "expected at least one ego vehicle")
    egos = [read_ego(e, f"egos[{i}]", ctx) for i, e in enumerate(egos_raw)]
    ids = [x.actor_id for x in actors if x] + [x.ego_id for x in egos if x] + [x.flow_id for x in flows if x]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        r.err("actors/egos/demand", f"ids must be unique, duplicated: {', '.join(dup)}")
    ctx.ego_ids = {e.ego_id for e in egos if e}
    ctx.routes = {x.ego_id: x.route for x in egos if x} | {x.actor_id: x.route for x in actors if x}
    ctx.depart_pos = {x.ego_id: x.depart_pos_m for x in egos if x} | {x.actor_id: x.depart_pos_m for x in actors if x}
    ctx.depart_lane = {x.ego_id: x.depart_lane for x in egos if x} | {x.actor_id: x.depart_lane for x in actors if x}
    ctx.actor_ids = {a.actor_id for a in actors if a}
    return {"flows": tuple(flows), "actors": tuple(actors), "egos": tuple(egos), "random_trips": trips}


def _read_v2x(top: dict, rsu_ids: list[str], r: Reader) -> tuple[V2xSettings, tuple[str, ...] | None]:
    """``v2x:``: the validation settings and the list of trusted RSU ids (None: all)."""
    if "v2x" not in top:
        return V2xSettings(), None
    vm = top["v2x"]
    v2x = fields.read(V2xSettings, vm, "v2x", r.problems, extra=("trusted",))
    if not isinstance(vm, dict) or "trusted" not in vm:
        return v2x, None
    tv = vm["trusted"]
    if not isinstance(tv, list) or not all(isinstance(x, str) for x in tv):
        r.err("v2x.trusted", f"expected a list of RSU ids, got {show(tv)}")
        return v2x, None
    for j, x in enumerate(tv):
        if x not in rsu_ids:
            r.err(f"v2x.trusted[{j}]", f"expected the id of an RSU in rsus, got '{x}'")
    return v2x, tuple(tv)


def _file(r: Reader, m: dict, key: str, base: Path, suffix: str) -> Path | None:
    """A file path relative to the scenario file, ending in ``suffix`` or ``suffix + '.gz'``."""
    v = r.string(m, key, "")
    if v is None:
        return None
    what = f"a path to a {suffix} (or {suffix}.gz) file"
    if "\x00" in v:
        r.err(key, f"expected {what}, got a string with a NUL character")
        return None
    p = (base / v).resolve()
    if not (v.endswith(suffix) or v.endswith(suffix + ".gz")):
        r.err(key, f"expected {what}, got '{v}'")
        return None
    if not p.is_file():
        r.err(key, f"file not found: {v} (resolved to {p})")
        return None
    return p
