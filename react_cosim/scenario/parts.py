"""Readers for the parts of a scenario file: flows, random trips, actors, egos, RSUs, attackers
(incidents: ``react_cosim.scenario.incidents``).

Each ``read_*`` reads one mapping through the entity's field specs (``fields.values``: keys,
types, limits and defaults, declared once in ``model``), then checks it against the network
(edges, lanes, positions, connected routes) and the other entities, and returns the schema
object; every problem goes to the shared ``Ctx``. Pure.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from react_cosim.scenario import fields
from react_cosim.scenario.fields import join as _join
from react_cosim.scenario.fields import show
from react_cosim.scenario.keyfile import load_private_key_file
from react_cosim.scenario.model import (
    ATTACK_KINDS,
    DEPART_LANES,
    MAX_POS_M,
    Actor,
    At,
    Attacker,
    Ego,
    Flow,
    RandomTrips,
    Rsu,
)
from react_cosim.scenario.plugins import is_reference
from react_cosim.scenario.settings import ChannelSettings, planner_names
from react_cosim.world import geometry, network


class Ctx:
    """What the part readers share: the problems found so far, the network (None when it was
    refused), the scenario's duration (s), the network file and the ids and departures of the road
    users read so far."""

    def __init__(self, problems: list[str], net: network.NetInfo | None, duration_s: float, net_file: str = ""):
        self.problems, self.net, self.duration_s, self.net_file = problems, net, duration_s, net_file
        self.ego_ids: set[str] = set()
        self.routes: dict[str, tuple[str, ...]] = {}  # of the egos and actors, by id
        self.depart_pos: dict[str, float] = {}  # their depart positions (m), by id
        self.depart_lane: dict[str, int] = {}  # and depart lanes
        self.actor_ids: set[str] = set()

    def err(self, path: str, msg: str) -> None:
        """Record the problem ``msg`` at ``path``."""
        self.problems.append(f"{path}: {msg}")

    def values(self, cls: type, v: Any, path: str, **kw: Any) -> dict[str, Any] | None:
        """``fields.values`` of ``cls`` from ``v`` into this context's problems; None when ``v`` is
        not a mapping or is empty (an entity without a single key is not read further)."""
        got = fields.values(cls, v, path, self.problems, **kw)
        return got if got is not None and v else None

    def route(self, route: tuple[str, ...], where: str) -> tuple[str, ...]:
        """``route`` (read at ``where``), each edge checked to be in the network and connected to the next."""
        if self.net is None or not route:
            return route
        for j, e in enumerate(route):
            if e not in self.net.edges:
                self.err(f"{where}[{j}]", f"edge '{e}' is not in the network")
                return route
        for j in range(len(route) - 1):
            if not self.net.connected(route[j], route[j + 1]):
                self.err(f"{where}[{j + 1}]", f"edge '{route[j + 1]}' is not reachable from '{route[j]}' (no connection)")
        return route

    def lane(self, lane: int, where: str, edge: str | None) -> int:
        """The lane index ``lane`` (read at ``where``), checked to be below the lane count of ``edge``."""
        if self.net is not None and edge in self.net.edges:
            n = self.net.edges[edge].num_lanes
            if lane >= n:
                self.err(where, f"expected a lane index below {n} (edge '{edge}' has {n} lanes), got {lane}")
        return lane

    def pos(self, pos: float, where: str, edge: str | None) -> float:
        """The position ``pos`` along ``edge`` (m, read at ``where``), checked to be within the edge's length."""
        if self.net is not None and edge in self.net.edges:
            length = self.net.edges[edge].length_m
            if pos > length:
                self.err(where, f"expected a position within edge '{edge}' (0..{length:.1f} m), got {pos}")
        return pos

    def departure(self, got: dict[str, Any], path: str) -> None:
        """Check an actor's or ego's route, depart lane and position (in ``got``) against the network."""
        self.route(got["route"], _join(path, "route"))
        first = got["route"][0] if got["route"] else None
        self.lane(got["depart_lane"], _join(path, "depart_lane"), first)
        self.pos(got["depart_pos_m"], _join(path, "depart_pos_m"), first)


def _time_window(got: dict[str, Any], path: str, c: Ctx) -> None:
    """``begin_s`` < ``end_s`` (s)."""
    if got["end_s"] <= got["begin_s"]:
        c.err(_join(path, "end_s"), f"expected end_s > begin_s ({got['begin_s']}), got {got['end_s']}")


def read_flow(v: Any, path: str, c: Ctx) -> Flow | None:
    """One ``flows`` entry: id, route, vehicles per hour, vehicle type, begin and end (s) and depart lane."""
    got = c.values(Flow, v, path, defaults={"end_s": c.duration_s})
    if got is None:
        return None
    _time_window(got, path, c)
    c.route(got["route"], _join(path, "route"))
    lane = v.get("depart_lane", fields.default(Flow, "depart_lane"))
    if isinstance(lane, int) and not isinstance(lane, bool):
        before = len(c.problems)
        index = fields.check(Actor, "depart_lane", lane, _join(path, "depart_lane"), c.problems)  # a lane index
        if len(c.problems) == before:  # one the first edge has
            c.lane(index, _join(path, "depart_lane"), got["route"][0] if got["route"] else None)
    elif lane not in DEPART_LANES:
        c.err(_join(path, "depart_lane"), f"expected {', '.join(DEPART_LANES)} or a lane index, got {show(lane)}")
    return Flow(**{**got, "depart_lane": str(lane)})


def read_random_trips(v: Any, path: str, c: Ctx) -> RandomTrips | None:
    """``demand.random_trips``: vehicles per hour, begin and end (s), minimum trip distance (m) and fringe factor."""
    got = c.values(RandomTrips, v, path, defaults={"end_s": c.duration_s})
    if got is None:
        return None
    _time_window(got, path, c)
    return RandomTrips(**got)


def read_actor(v: Any, path: str, c: Ctx) -> Actor | None:
    """One ``actors`` entry: id, vehicle type, route, departure time (s), lane, position (m), speed (m/s)
    and optionally its speed factor (a share of the lanes' limits)."""
    got = c.values(Actor, v, path)
    if got is None:
        return None
    c.departure(got, path)
    return Actor(**got)


def read_ego(v: Any, path: str, c: Ctx) -> Ego | None:
    """One ``egos`` entry: id, route, departure time (s), lane, position (m), speed (m/s) and planner settings."""
    got = c.values(Ego, v, path)
    if got is None:
        return None
    c.departure(got, path)
    name = got["planner"].name
    if is_reference(name):  # code named by a shared file would run on whoever runs it
        c.err(_join(path, "planner.name"), f"'{name}' is a module:factory reference to Python code, which a scenario "
              f"file may not name (it would run that code for whoever runs the file); expected a planner name "
              f"({', '.join(planner_names())}); give the reference on the command line (--planner {name}) or "
              "in a study file's planners:")
    return Ego(**got)


def _position(m: dict[str, Any], path: str, c: Ctx) -> tuple[float, float] | None:
    """``position: [x, y]`` (map frame, m) or ``at: {edge, pos_m, offset_m}`` (right of lane 0)."""
    if ("position" in m) == ("at" in m):
        c.err(path, "expected exactly one of position: [x_m, y_m] or at: {edge, pos_m, offset_m}")
        return None
    if "position" in m:
        v = m["position"]
        if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              and math.isfinite(x) and abs(x) <= MAX_POS_M for x in v)):
            c.err(_join(path, "position"), f"expected [x_m, y_m], got {show(v)}")
            return None
        return float(v[0]), float(v[1])
    ap = _join(path, "at")
    before = len(c.problems)
    at = c.values(At, m["at"], ap)
    if at is None:
        return None
    if c.net is None or at["edge"] not in c.net.edges:
        if "edge" in m["at"] or len(c.problems) == before:
            c.err(_join(ap, "edge"), f"edge '{at['edge']}' is not in the network")
        return None
    pos = c.pos(at["pos_m"], _join(ap, "pos_m"), at["edge"])
    if len(c.problems) > before:
        return None
    return _offset_point(c.net, at["edge"], pos, at["offset_m"])


def _map_xy(pos: tuple[float, float] | None) -> dict[str, float]:
    """``x_m`` and ``y_m`` of a read position; none when it was refused (the problem is reported)."""
    return {"x_m": pos[0], "y_m": pos[1]} if pos else {}


def _offset_point(net: network.NetInfo, edge: str, pos: float, off: float) -> tuple[float, float] | None:
    """The map point (m, rounded to cm) ``off`` m right of lane 0's centre of ``edge`` at ``pos`` m."""
    shape = np.asarray(net.edges[edge].lane0_shape, dtype=float)
    if len(shape) < 2:
        return None
    p0, p1 = geometry.polyline_point_at(shape, np.array([max(0.0, pos - 1.0), pos + 1.0], dtype=float))
    d = (p1 - p0) / max(float(np.linalg.norm(p1 - p0)), 1e-9)
    centre = geometry.polyline_point_at(shape, np.array([pos], dtype=float))[0]
    right = np.array([d[1], -d[0]])
    x, y = centre + off * right
    return round(float(x), 2), round(float(y), 2)


def _key_file(m: dict[str, Any], path: str, c: Ctx, base: Path) -> Path | None:
    """``key_file``: a private key file relative to ``base`` (the scenario's folder), checked to load."""
    if "key_file" not in m:
        return None
    kf, where = m["key_file"], _join(path, "key_file")
    if not isinstance(kf, str) or not kf.strip():
        c.err(where, f"expected a non-empty string, got {fields.type_name(kf)} {show(kf)}")
        return None
    key_file = (base / kf).resolve()
    if not key_file.is_file():
        c.err(where, f"file not found: {kf}")
        return key_file
    try:
        load_private_key_file(key_file)
    except ValueError as exc:
        c.err(where, str(exc))
    return key_file


def read_rsu(v: Any, path: str, c: Ctx, base: Path, index: int,
             channel: ChannelSettings | None = None) -> Rsu | None:
    """One ``rsus`` entry (the ``index``-th): position, sensing and radio ranges (m), detection, alert timing (s),
    key file (relative to ``base``) and its own channel settings (the keys it gives replace those of
    the scenario's ``channel``)."""
    got = c.values(Rsu, v, path, extra=("position", "at"), defaults={"station_id": 1000 + index})
    if got is None:
        return None
    own_channel = None
    if "channel" in v:
        cp = _join(path, "channel")
        if isinstance(v["channel"], dict):
            own_channel = fields.read(ChannelSettings, {**fields.to_wire(channel or ChannelSettings()), **v["channel"]},
                                      cp, c.problems)
        else:
            c.err(cp, f"expected a mapping of channel settings, got {fields.type_name(v['channel'])}")
    pos = _position(v, path, c)
    key_file = _key_file(v, path, c, base)
    return Rsu(**{**got, **_map_xy(pos), "key_file": key_file, "channel": own_channel})


def read_attacker(v: Any, path: str, c: Ctx) -> Attacker | None:
    """One ``attackers`` entry: position, radio range (m), send rate (Hz), attack kinds and start time (s)."""
    got = c.values(Attacker, v, path, extra=("position", "at"))
    if got is None:
        return None
    pos = _position(v, path, c)
    if "kinds" in v:
        kv = v["kinds"]
        if not isinstance(kv, list) or not kv or not all(k in ATTACK_KINDS for k in kv):
            c.err(_join(path, "kinds"), f"expected a non-empty list drawn from {', '.join(ATTACK_KINDS)}, got {show(kv)}")
        else:
            got["kinds"] = tuple(kv)
    return Attacker(**{**got, **_map_xy(pos)})
