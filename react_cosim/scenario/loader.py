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

from react_cosim.scenario import fields, yaml_io
from react_cosim.scenario.fields import show
from react_cosim.scenario.incidents import check_drawn_routes, read_incident
from react_cosim.scenario.model import SCHEMA_VERSION, Demand, Scenario, ScenarioFile
from react_cosim.scenario.overrides import apply_overrides
from react_cosim.scenario.parts import (
    Ctx,
    read_actor,
    read_attacker,
    read_ego,
    read_flow,
    read_random_trips,
    read_rsu,
)
from react_cosim.scenario.settings import V2xSettings
from react_cosim.world import network
from react_cosim.world.seeds import parse_seed_range

__all__ = ["ScenarioError", "apply_overrides", "load"]

SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")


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
        refused = apply_overrides(data, overrides)
        if refused:
            raise ScenarioError(fname, refused)
    problems: list[str] = []
    scen = _read(data, path, problems)
    if problems or scen is None:
        raise ScenarioError(fname, problems or ["(top level): expected a mapping"])
    return dataclasses.replace(scen, overrides=tuple(overrides or ()))


def _read(data: Any, path: Path, problems: list[str]) -> Scenario | None:
    """The scenario of ``data`` (a file's YAML), every problem into ``problems``; None when any."""
    top = fields.values(ScenarioFile, data, "", problems)
    if not top or not data:
        return None
    head = _read_head(data, top, path, problems)
    ctx = Ctx(problems, head.pop("net"), head["duration_s"] or 0.0,
              network.network_path(head["network"]) if head["network"] else "")
    people = _read_road_users(data, ctx)
    incidents = [read_incident(x, f"incidents[{i}]", ctx) for i, x in enumerate(fields.items(data, "incidents", "", problems))]
    check_drawn_routes(incidents, ctx)
    rsus = [read_rsu(x, f"rsus[{i}]", ctx, path.resolve().parent, i, top["channel"])
            for i, x in enumerate(fields.items(data, "rsus", "", problems))]
    rsu_ids = [x.rsu_id for x in rsus if x]
    if len(set(rsu_ids)) != len(rsu_ids):
        ctx.err("rsus", "RSU ids must be unique")
    v2x, trusted = _read_v2x(data, rsu_ids, ctx)
    attackers = [read_attacker(x, f"attackers[{i}]", ctx) for i, x in enumerate(fields.items(data, "attackers", "", problems))]
    for what, ids in (("incidents", [x.incident_id for x in incidents if x]), ("attackers", [x.attacker_id for x in attackers if x])):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            ctx.err(what, f"ids must be unique, duplicated: {', '.join(dup)}")
    tls = _read_tls_programs(data, head, ctx.net is not None, ctx)
    if problems:
        return None
    return Scenario(path=path, **head, **people, incidents=tuple(x for x in incidents if x is not None), sim=top["sim"],
                    rsus=tuple(x for x in rsus if x is not None), channel=top["channel"], v2x=v2x, trusted_rsus=trusted,
                    attackers=tuple(x for x in attackers if x is not None), tls_programs=tls)


def _read_tls_programs(top: dict[str, Any], head: dict[str, Any], net_ok: bool, c: Ctx) -> tuple[tuple[str, str], ...]:
    """``traffic_lights: {TLS_ID: PROGRAM_ID}``: the program each listed traffic light runs (one of
    the network's programs for it, or ``off``)."""
    if "traffic_lights" not in top or top["traffic_lights"] is None:
        return ()
    m = top["traffic_lights"]
    if not isinstance(m, dict):
        c.err("traffic_lights", "expected a mapping of traffic light ids to program ids")
        return ()
    if not net_ok:  # the network itself was refused above
        return ()
    programs: dict[str, set[str]] = {}
    try:
        root = network.parse_xml(head["network"]).getroot()
        for t in root.iter("tlLogic") if root is not None else ():
            programs.setdefault(t.get("id", ""), set()).add(t.get("programID", "0"))
    except (OSError, ValueError) as exc:
        c.err("network", f"cannot read traffic lights: {exc}")
        return ()
    out = []
    for tls_id, prog in m.items():
        key = f"traffic_lights.{tls_id}"
        if not isinstance(tls_id, str):
            c.err(key, f"expected a traffic light id as a string, got {tls_id!r} (quote ids such as '0123')")
        elif tls_id not in programs:
            c.err(key, f"no traffic light '{tls_id}' in the network (it has {', '.join(sorted(programs)) or 'none'})")
        elif not isinstance(prog, (str, int)) or isinstance(prog, bool) or (str(prog) not in programs[str(tls_id)]
                                                                            and str(prog) != "off"):
            c.err(key, f"expected one of the programs {', '.join(sorted(programs[str(tls_id)]))} or off, got {prog!r}")
        else:
            out.append((str(tls_id), str(prog)))
    return tuple(out)


def _read_head(data: dict[str, Any], top: dict[str, Any], path: Path, problems: list[str]) -> dict[str, Any]:
    """Version, name, description, files, duration, step, seeds and conditions (plus the parsed
    network under ``net``); ``top`` holds the values of ``ScenarioFile``'s specs."""
    def err(where: str, msg: str) -> None:
        problems.append(f"{where}: {msg}")

    version = data.get("version")
    if "version" in data and (isinstance(version, bool) or not isinstance(version, int) or version != SCHEMA_VERSION):
        err("version", f"expected {SCHEMA_VERSION} (the only schema version this release reads), got {show(version)}")
    name = top["name"]
    if name and not SAFE_NAME.fullmatch(name):
        err("name", f"expected a name usable as a folder name (letters, digits, '_', '.', '-'; at most 100, "
                    f"not starting with '.' or '-'), got {show(name)}")
        name = ""
    base = path.resolve().parent
    net_path = _file(data, "network", base, ".net.xml", problems)
    buildings = _file(data, "buildings", base, ".poly.xml", problems) if "buildings" in data else None
    duration, step = top["duration_s"], top["step_length_s"]
    if duration and step and duration / step > 200000:  # an infinite ratio (a subnormal step) too
        err("duration_s", "expected at most 200000 steps (duration_s / step_length_s)")
    elif duration and step and int(round(duration / step)) < 1:
        err("duration_s", f"expected at least one step of step_length_s ({step} s), got {duration}")
    seeds = parse_seed_range(top["seeds"])
    if "seeds" in data:
        try:
            seeds = parse_seed_range(str(data["seeds"]) if not isinstance(data["seeds"], bool) else "x")
        except ValueError as exc:
            err("seeds", str(exc))
    net = None
    if net_path is not None:
        try:
            net = network.load(network.network_path(net_path))
        except ValueError as exc:
            err("network", str(exc))
    return {"name": name, "description": top["description"].strip(), "network": net_path, "buildings": buildings,
            "family_declared": top["family"], "duration_s": duration, "step_length_s": step, "seeds": seeds,
            "conditions": top["conditions"], "net": net}


def _read_road_users(top: dict[str, Any], ctx: Ctx) -> dict[str, Any]:
    """Demand flows, actors and egos, with unique ids across the three."""
    flows, trips = [], None
    if "demand" in top:
        raw = top.get("demand") or {}
        if fields.values(Demand, raw, "demand", ctx.problems) is not None:
            flows = [read_flow(f, f"demand.flows[{i}]", ctx)
                     for i, f in enumerate(fields.items(raw, "flows", "demand", ctx.problems))]
            if "random_trips" in raw:
                trips = read_random_trips(raw["random_trips"], "demand.random_trips", ctx)
    actors = [read_actor(a, f"actors[{i}]", ctx) for i, a in enumerate(fields.items(top, "actors", "", ctx.problems))]
    egos_raw = fields.items(top, "egos", "", ctx.problems)
    if "egos" in top and not egos_raw:
        ctx.err("egos", "expected at least one ego vehicle")
    egos = [read_ego(e, f"egos[{i}]", ctx) for i, e in enumerate(egos_raw)]
    ids = [x.actor_id for x in actors if x] + [x.ego_id for x in egos if x] + [x.flow_id for x in flows if x]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        ctx.err("actors/egos/demand", f"ids must be unique, duplicated: {', '.join(dup)}")
    ctx.ego_ids = {e.ego_id for e in egos if e}
    ctx.routes = {x.ego_id: x.route for x in egos if x} | {x.actor_id: x.route for x in actors if x}
    ctx.depart_pos = {x.ego_id: x.depart_pos_m for x in egos if x} | {x.actor_id: x.depart_pos_m for x in actors if x}
    ctx.depart_lane = {x.ego_id: x.depart_lane for x in egos if x} | {x.actor_id: x.depart_lane for x in actors if x}
    ctx.actor_ids = {a.actor_id for a in actors if a}
    return {"flows": tuple(flows), "actors": tuple(actors), "egos": tuple(egos), "random_trips": trips}


def _read_v2x(top: dict[str, Any], rsu_ids: list[str], c: Ctx) -> tuple[V2xSettings, tuple[str, ...] | None]:
    """``v2x:``: the validation settings and the list of trusted RSU ids (None: all)."""
    if "v2x" not in top:
        return V2xSettings(), None
    vm = top["v2x"]
    v2x = fields.read(V2xSettings, vm, "v2x", c.problems, extra=("trusted",))
    if not isinstance(vm, dict) or "trusted" not in vm:
        return v2x, None
    tv = vm["trusted"]
    if not isinstance(tv, list) or not all(isinstance(x, str) for x in tv):
        c.err("v2x.trusted", f"expected a list of RSU ids, got {show(tv)}")
        return v2x, None
    for j, x in enumerate(tv):
        if x not in rsu_ids:
            c.err(f"v2x.trusted[{j}]", f"expected the id of an RSU in rsus, got '{x}'")
    return v2x, tuple(tv)


def _file(m: dict[str, Any], key: str, base: Path, suffix: str, problems: list[str]) -> Path | None:
    """A file path relative to the scenario file, ending in ``suffix`` or ``suffix + '.gz'``."""
    if key not in m:
        return None
    v = m[key]
    what = f"a path to a {suffix} (or {suffix}.gz) file"
    if not isinstance(v, str) or not v.strip():
        problems.append(f"{key}: expected a non-empty string, got {fields.type_name(v)} {show(v)}")
        return None
    if "\x00" in v:
        problems.append(f"{key}: expected {what}, got a string with a NUL character")
        return None
    p = (base / v).resolve()
    if not (v.endswith(suffix) or v.endswith(suffix + ".gz")):
        problems.append(f"{key}: expected {what}, got '{v}'")
        return None
    if not p.is_file():
        problems.append(f"{key}: file not found: {v} (resolved to {p})")
        return None
    return p
