"""Readers for the parts of a scenario file: flows, actors, egos, incidents, RSUs, attackers.

Each ``read_*`` checks one mapping against the network (edges, lanes, positions, connected
routes) and returns the schema object, collecting problems in the shared ``Reader``. Pure.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from react_cosim.scenario import draw, fields
from react_cosim.scenario.fields import join as _join
from react_cosim.scenario.fields import show
from react_cosim.scenario.keyfile import load_private_key_file
from react_cosim.scenario.model import (
    ATTACK_KINDS,
    DRAWN_TYPES,
    INCIDENT_TYPES,
    VTYPES,
    Actor,
    Attacker,
    Ego,
    Flow,
    Incident,
    IncidentRegion,
    Occluder,
    RandomTrips,
    Rsu,
    Trigger,
)
from react_cosim.scenario.reader import Reader
from react_cosim.scenario.settings import ChannelSettings, DetectionSettings, PlannerSettings
from react_cosim.world import geometry, network, routing

MAX_TIME_S = 86400.0   # no time in a scenario lies beyond a day
MAX_POS_M = 100000.0   # nor a position beyond 100 km
MAX_LANES = 63


class Ctx:
    """What the part readers share: the problem collector, the network, the duration and the known ids."""

    def __init__(self, r: Reader, net: network.NetInfo | None, duration_s: float, net_file: str = ""):
        self.r, self.net, self.duration_s, self.net_file = r, net, duration_s, net_file
        self.ego_ids: set[str] = set()
        self.routes: dict[str, tuple[str, ...]] = {}  # of the egos and actors, by id
        self.depart_pos: dict[str, float] = {}  # their depart positions (m), by id
        self.depart_lane: dict[str, int] = {}  # and depart lanes
        self.actor_ids: set[str] = set()

    def route(self, m: dict, key: str, path: str) -> tuple[str, ...]:
        """The edge ids of ``m[key]``, each checked to be in the network and connected to the next."""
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
        """The lane index ``m[key]``, checked to be below the lane count of ``edge``."""
        lane = self.r.num(m, key, path, default, lo=0, hi=MAX_LANES, integer=True)
        if self.net is not None and edge in self.net.edges and lane is not None:
            n = self.net.edges[edge].num_lanes
            if lane >= n:
                self.r.err(_join(path, key), f"expected a lane index below {n} (edge '{edge}' has {n} lanes), got {lane}")
        return lane

    def pos(self, m: dict, key: str, path: str, edge: str | None, default: float = 0.0) -> float:
        """The position ``m[key]`` along ``edge`` (m), checked to be within the edge's length."""
        pos = self.r.num(m, key, path, default, lo=0, hi=MAX_POS_M)
        if self.net is not None and edge in self.net.edges and pos is not None:
            length = self.net.edges[edge].length_m
            if pos > length:
                self.r.err(_join(path, key), f"expected a position within edge '{edge}' (0..{length:.1f} m), got {pos}")
        return pos


def _time_window(m: dict, path: str, c: Ctx) -> tuple[float, float]:
    """``begin_s`` (default 0) and ``end_s`` (default: the scenario's duration), s, with end > begin."""
    begin = c.r.num(m, "begin_s", path, 0.0, lo=0, hi=MAX_TIME_S)
    end = c.r.num(m, "end_s", path, c.duration_s, lo=0, hi=MAX_TIME_S)
    if begin is not None and end is not None and end <= begin:
        c.r.err(_join(path, "end_s"), f"expected end_s > begin_s ({begin}), got {end}")
    return begin, end


def read_flow(v: Any, path: str, c: Ctx) -> Flow | None:
    """One ``flows`` entry: id, route, vehicles per hour, vehicle type, begin and end (s) and depart lane."""
    r = c.r
    m = r.mapping(v, path, {"id", "route", "vehicles_per_hour"}, {"vtype", "begin_s", "end_s", "depart_lane"})
    if not m:
        return None
    begin, end = _time_window(m, path, c)
    lane = m.get("depart_lane", "best")
    route = c.route(m, "route", path)
    if isinstance(lane, int) and not isinstance(lane, bool):
        c.lane(m, "depart_lane", path, route[0] if route else None)  # an index the first edge has
    elif lane not in ("best", "random", "free"):
        r.err(_join(path, "depart_lane"), f"expected best, random, free or a lane index, got {show(lane)}")
    return Flow(flow_id=r.string(m, "id", path, ""), route=route,
                vehicles_per_hour=r.num(m, "vehicles_per_hour", path, 0.0, lo=0, lo_open=True, hi=4000),
                vtype=r.string(m, "vtype", path, "passenger", VTYPES), begin_s=begin, end_s=end,
                depart_lane=str(lane))


def read_random_trips(v: Any, path: str, c: Ctx) -> RandomTrips | None:
    """``demand.random_trips``: vehicles per hour, begin and end (s), minimum trip distance (m) and fringe factor."""
    r = c.r
    m = r.mapping(v, path, {"vehicles_per_hour"}, {"begin_s", "end_s", "min_distance_m", "fringe_factor"})
    if not m:
        return None
    begin, end = _time_window(m, path, c)
    return RandomTrips(vehicles_per_hour=r.num(m, "vehicles_per_hour", path, 0.0, lo=0, lo_open=True, hi=20000),
                       begin_s=begin, end_s=end, min_distance_m=r.num(m, "min_distance_m", path, 300.0, lo=0, hi=MAX_POS_M),
                       fringe_factor=r.num(m, "fringe_factor", path, 5.0, lo=1, hi=1000))


def read_actor(v: Any, path: str, c: Ctx) -> Actor | None:
    """One ``actors`` entry: id, vehicle type, route, departure time (s), lane, position (m), speed (m/s)
    and optionally its speed factor (a share of the lanes' limits)."""
    r = c.r
    m = r.mapping(v, path, {"id", "route", "depart_s"},
                  {"vtype", "depart_lane", "depart_pos_m", "depart_speed_mps", "lane_changes", "speed_factor"})
    if not m:
        return None
    route = c.route(m, "route", path)
    first = route[0] if route else None
    return Actor(actor_id=r.string(m, "id", path, ""), vtype=r.string(m, "vtype", path, "passenger", VTYPES),
                 route=route, depart_s=r.num(m, "depart_s", path, 0.0, lo=0, hi=MAX_TIME_S),
                 depart_lane=c.lane(m, "depart_lane", path, first), depart_pos_m=c.pos(m, "depart_pos_m", path, first),
                 depart_speed_mps=r.num(m, "depart_speed_mps", path, 0.0, lo=0, hi=70),
                 lane_changes=r.boolean(m, "lane_changes", path, True),
                 speed_factor=r.num(m, "speed_factor", path, None, lo=0.3, hi=1.5))



def read_ego(v: Any, path: str, c: Ctx) -> Ego | None:
    """One ``egos`` entry: id, route, departure time (s), lane, position (m), speed (m/s) and planner settings."""
    r = c.r
    m = r.mapping(v, path, {"id", "route", "depart_s"},
                  {"depart_lane", "depart_pos_m", "depart_speed_mps", "planner"})
    if not m:
        return None
    route = c.route(m, "route", path)
    first = route[0] if route else None
    planner = fields.read(PlannerSettings, m["planner"], _join(path, "planner"), r.problems) if "planner" in m \
        else PlannerSettings()
    return Ego(ego_id=r.string(m, "id", path, ""), route=route, depart_s=r.num(m, "depart_s", path, 0.0, lo=0, hi=MAX_TIME_S),
               depart_lane=c.lane(m, "depart_lane", path, first), depart_pos_m=c.pos(m, "depart_pos_m", path, first),
               depart_speed_mps=r.num(m, "depart_speed_mps", path, 0.0, lo=0, hi=70), planner=planner)


def read_incident(v: Any, path: str, c: Ctx) -> Incident | None:
    """One ``incidents`` entry: type, trigger, place on the network and the type's own fields (victim, striker, occluder, lanes);
    with ``region``, a drawn incident (``read_drawn_incident``)."""
    r = c.r
    if isinstance(v, dict) and "region" in v:
        return read_drawn_incident(v, path, c)
    m = r.mapping(v, path, {"id", "type", "trigger", "edge", "pos_m", "duration_s"},
                  {"lane", "lanes", "vehicles_per_lane", "occluder", "victim", "striker_route", "striker_lane",
                   "striker_depart_pos_m", "pull_out_ahead_m"})
    if not m:
        return None
    itype = r.string(m, "type", path, "", INCIDENT_TYPES)
    edge = r.string(m, "edge", path, "")
    if c.net is not None and edge and edge not in c.net.edges:
        r.err(_join(path, "edge"), f"edge '{edge}' is not in the network")
    trig = _trigger(m, path, c)
    lane = c.lane(m, "lane", path, edge)
    lanes = _lanes(m, path, c, edge)
    occ = _occluder(m["occluder"], _join(path, "occluder"), c, edge) if "occluder" in m else None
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
                    pos_m=c.pos(m, "pos_m", path, edge), duration_s=r.num(m, "duration_s", path, 60.0, lo=0, lo_open=True, hi=MAX_TIME_S),
                    lanes=lanes or (lane,), vehicles_per_lane=r.num(m, "vehicles_per_lane", path, 2, lo=1, hi=8, integer=True),
                    occluder=occ, victim=victim, striker_route=striker_route,
                    striker_lane=c.lane(m, "striker_lane", path, s_first),
                    striker_depart_pos_m=c.pos(m, "striker_depart_pos_m", path, s_first),
                    pull_out_ahead_m=r.num(m, "pull_out_ahead_m", path, 9.0, lo=1, hi=200))


def read_drawn_incident(v: dict, path: str, c: Ctx) -> Incident | None:
    """An ``incidents`` entry with a ``region``: each seed draws its place, type and trigger distance
    (``react_cosim.scenario.draw``). ``type`` is one type or ``{type: weight, ...}`` of the types
    that need no actor; ``trigger: {ego, distance_m}`` may give ``distance_m: [lo, hi]``."""
    r = c.r
    m = r.mapping(v, path, {"id", "type", "region", "duration_s"}, {"trigger", "vehicles_per_lane", "victim",
                                                                       "pull_out_ahead_m", "occluder"})
    if not m:
        return None
    types = _drawn_types(m, path, c)
    trig_range = None
    if isinstance(m.get("trigger"), dict) and isinstance(m["trigger"].get("distance_m"), list):
        tm = dict(m["trigger"])
        trig_range = _range(tm, "distance_m", _join(path, "trigger"), c, lo=0.1, hi=5000)
        tm["distance_m"] = trig_range[0] if trig_range else 100.0
        trig = _trigger({"trigger": tm}, path, c)
    else:
        trig = _trigger(m, path, c)
    vpl = r.num(m, "vehicles_per_lane", path, 2, lo=1, hi=8, integer=True)
    victim = r.string(m, "victim", path, None)
    if victim is not None and victim not in c.actor_ids:
        r.err(_join(path, "victim"), f"expected the id of an actor (the vehicle a car pulls out in front of), got '{victim}'")
    if victim is not None and any(t != "rear_end" for t, _ in types):
        r.err(_join(path, "victim"), "a victim goes with type rear_end only (a car pulls out in front of it)")
    region = _region(m["region"], _join(path, "region"), c, types, trig_range, vpl, victim is not None, trig.ego)
    if region is None:
        return None
    occ = _occluder(m["occluder"], _join(path, "occluder"), c, None) if "occluder" in m else None
    if occ is not None and c.net is not None:
        for e in region.edges:
            if e in c.net.edges and occ.to_lane >= c.net.edges[e].num_lanes:
                r.err(_join(path, "occluder.to_lane"), f"edge '{e}' of the region has {c.net.edges[e].num_lanes} lanes; "
                                                       f"expected a lane index below that, got {occ.to_lane}")
                break
    first = region.edges[0] if region.edges else ""
    return Incident(incident_id=r.string(m, "id", path, ""), type=types[0][0] if types else "stalled_vehicle",
                    trigger=trig, edge=first, lane=region.lane or 0,
                    pos_m=region.pos_m[0] if region.pos_m else 0.0,
                    duration_s=r.num(m, "duration_s", path, 60.0, lo=0, lo_open=True, hi=MAX_TIME_S),
                    vehicles_per_lane=vpl, victim=victim, occluder=occ,
                    pull_out_ahead_m=r.num(m, "pull_out_ahead_m", path, 9.0, lo=1, hi=200), region=region)


def _drawn_types(m: dict, path: str, c: Ctx) -> tuple[tuple[str, float], ...]:
    """``type: T`` or ``type: {T: weight, ...}`` (weights > 0) among ``DRAWN_TYPES``."""
    r, tp = c.r, _join(path, "type")
    v = m.get("type")
    if isinstance(v, str):
        v = {v: 1}
    if not isinstance(v, dict) or not v:
        r.err(tp, f"expected a type or a mapping {{type: weight}} of {', '.join(DRAWN_TYPES)}, got {show(v)}")
        return ()
    out = []
    for k, w in v.items():
        if k not in DRAWN_TYPES:
            why = " (side_impact needs a striker route through one junction)" if k == "side_impact" else ""
            r.err(_join(tp, str(k)), f"a region draws one of {', '.join(DRAWN_TYPES)}; got {show(k)}{why}")
        elif not isinstance(w, (int, float)) or isinstance(w, bool) or not math.isfinite(w) or w <= 0:
            r.err(_join(tp, str(k)), f"expected a weight > 0, got {show(w)}")
        else:
            out.append((k, float(w)))
    return tuple(out)


def _range(m: dict, key: str, path: str, c: Ctx, lo: float, hi: float) -> tuple[float, float] | None:
    """``key: [a, b]`` with lo <= a <= b <= hi (or one number, a = b); None when absent or bad."""
    if key not in m:
        return None
    v = m[key]
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = [v, v]
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                         and math.isfinite(x) for x in v)
            and lo <= v[0] <= v[1] <= hi):
        c.r.err(_join(path, key), f"expected [low, high] with {lo:g} <= low <= high <= {hi:g}, got {show(v)}")
        return None
    return float(v[0]), float(v[1])


def _region(v: Any, rp: str, c: Ctx, types, trig_range, vpl: int, victim: bool,
            trigger_ego: str | None) -> IncidentRegion | None:
    """``region: {edges: [...] | route_span: {ego, from_m, to_m}, pos_m: [lo, hi], lane: N | any, reroute: [ID, ...],
    start_on_edge, straight_on}``, checked against the network: every place has room for every type,
    lies where the trigger ego drives (or the ego is rerouted), and every rerouted vehicle can pass it."""
    r = c.r
    m = r.mapping(v, rp, set(), {"edges", "route_span", "pos_m", "lane", "reroute", "start_on_edge", "straight_on"})
    if ("edges" in m) == ("route_span" in m):
        if isinstance(v, dict):
            r.err(rp, "expected exactly one of edges: [EDGE, ...] or route_span: {ego, from_m, to_m}")
        return None
    lane_v = m.get("lane", 0)
    lane = None if lane_v == "any" else r.num(m, "lane", rp, 0, lo=0, hi=MAX_LANES, integer=True)
    reroute = m.get("reroute", [])
    reroute = [reroute] if isinstance(reroute, str) else reroute
    if not isinstance(reroute, list) or not all(isinstance(x, str) and x in c.ego_ids | c.actor_ids for x in reroute):
        r.err(_join(rp, "reroute"), f"expected an id or a list of ids of egos and actors, got {show(m.get('reroute'))}")
        reroute = []
    reroute = tuple(reroute)
    start_on_edge = r.boolean(m, "start_on_edge", rp, False)
    if start_on_edge and not reroute:
        r.err(_join(rp, "start_on_edge"), "start_on_edge needs reroute (the vehicles that start on the drawn edge)")
    straight_on = r.boolean(m, "straight_on", rp, False)
    if straight_on and not start_on_edge:
        r.err(_join(rp, "straight_on"), "straight_on goes with start_on_edge: true (the vehicles start on the drawn edge "
                                        "and drive straight on from it)")
    span_ego, span = None, None
    places: list[tuple[str, float, float, str]] = []  # (edge, lo m, hi m, its path) to check
    if "route_span" in m:
        sp = _join(rp, "route_span")
        sm = r.mapping(m["route_span"], sp, {"ego", "from_m", "to_m"}, set())
        if not sm:
            return None
        span_ego = r.string(sm, "ego", sp, "")
        lo, hi = r.num(sm, "from_m", sp, 0.0, lo=0, hi=MAX_POS_M), r.num(sm, "to_m", sp, 0.0, lo=0, hi=MAX_POS_M)
        if span_ego not in c.ego_ids:
            r.err(_join(sp, "ego"), f"expected the id of an ego in egos, got '{span_ego}'")
            return None
        if lo is None or hi is None or hi <= lo:
            r.err(_join(sp, "to_m"), f"expected to_m > from_m ({lo}), got {hi}")
            return None
        if reroute:
            r.err(_join(rp, "reroute"), "a route span lies on the ego's route already; reroute goes with edges")
        span = (lo, hi)
        if c.net is None:
            return None
        route = c.routes.get(span_ego, ())
        if not route or any(e not in c.net.edges for e in route):
            return None
        pieces = draw.span_edges(c.net, route, span)
        if not pieces:
            r.err(_join(sp, "from_m"), f"the span starts beyond the end of {span_ego}'s route")
            return None
        places = [(e, a, b, sp) for e, a, b in pieces]
        edges = tuple(e for e, _, _ in pieces)
        pos = None
    else:
        edges = tuple(r.str_list(m, "edges", rp))
        if not edges:
            r.err(_join(rp, "edges"), "expected a non-empty list of edge ids")
            return None
        pos = _range(m, "pos_m", rp, c, lo=0, hi=MAX_POS_M)
        for j, e in enumerate(edges):
            if c.net is not None and e not in c.net.edges:
                r.err(f"{_join(rp, 'edges')}[{j}]", f"edge '{e}' is not in the network")
                return None
            if c.net is not None:
                length = c.net.edges[e].length_m
                places.append((e, pos[0] if pos else 0.0, min(pos[1], length) if pos else length, f"{_join(rp, 'edges')}[{j}]"))
    region = IncidentRegion(edges=edges, types=types, trigger_distance_m=trig_range, pos_m=pos, lane=lane,
                            span_ego=span_ego, span_m=span, reroute=reroute, start_on_edge=start_on_edge,
                            straight_on=straight_on)
    if c.net is not None:
        _check_places(c, rp, places, region, vpl, victim, trigger_ego)
    return region


def _check_places(c: Ctx, rp: str, places, reg: IncidentRegion, vpl: int, victim: bool, trigger_ego: str | None) -> None:
    """Every place of a region admits cars, has room for every type, lies on the trigger ego's
    route unless that ego is rerouted, and can be passed (or started on) by every rerouted vehicle."""
    cars = routing.car_lanes(c.net_file)
    for e, lo, hi, p in places:
        if e not in cars:
            c.r.err(p, f"edge '{e}' has no lane open to cars")
            continue
        if reg.lane is not None and reg.lane not in cars[e]:
            c.r.err(_join(rp, "lane"), f"edge '{e}' has no car lane {reg.lane} (its car lanes: {cars[e]})")
        length = c.net.edges[e].length_m
        for t, _ in reg.types:
            need = draw.room_needed_m(t, cars[e], vpl, victim)
            # a span's place moves forward to the room it needs; a pos_m range must leave that room itself
            if need > length - draw.END_MARGIN_M or (reg.span_m is None and need > hi):
                c.r.err(p, f"edge '{e}' ({length:.1f} m, positions {lo:g}..{hi:g} m) leaves no room for a {t} "
                           f"(it needs a position of at least {need:g} m)")
        if trigger_ego and trigger_ego not in reg.reroute and e not in c.routes.get(trigger_ego, ()):
            c.r.err(p, f"edge '{e}' is not on the route of {trigger_ego}, whose distance triggers the incident "
                       f"(list {trigger_ego} under reroute to route it there)")
        for vid in reg.reroute:
            route = c.routes.get(vid, ())
            if not route or not all(x in c.net.edges for x in route):
                continue
            if not reg.straight_on and draw.reroute(c.net, set(cars), route, e, reg.start_on_edge) is None:
                where = f"from '{e}'" if reg.start_on_edge else f"from '{route[0]}' through '{e}'"
                c.r.err(p, f"{vid} cannot be routed {where} to '{route[-1]}'")
            if reg.start_on_edge:
                dpos, dlane = c.depart_pos.get(vid, 0.0), c.depart_lane.get(vid, 0)
                if dpos >= lo:
                    c.r.err(p, f"{vid} departs at {dpos:g} m, not before the incident's first position on edge '{e}' "
                               f"({lo:g} m)")
                if dlane >= c.net.edges[e].num_lanes:
                    c.r.err(p, f"{vid} departs on lane {dlane}; edge '{e}' has {c.net.edges[e].num_lanes} lanes")


def check_drawn_routes(incidents: list, r) -> None:
    """Across incidents: a route span must not lie on the route of an ego that another incident reroutes."""
    rerouted = {vid: inc.incident_id for inc in incidents if inc and inc.region for vid in inc.region.reroute}
    for i, inc in enumerate(incidents):
        if inc and inc.region and inc.region.span_ego in rerouted:
            r.err(f"incidents[{i}].region.route_span.ego", f"{inc.region.span_ego}'s route is redrawn by incident "
                  f"'{rerouted[inc.region.span_ego]}'; a route span needs a route that stays as written")


def _trigger(m: dict, path: str, c: Ctx) -> Trigger:
    """``trigger: {time_s}`` or ``trigger: {ego, distance_m}`` (default: at the start)."""
    r = c.r
    tp = _join(path, "trigger")
    if "trigger" not in m:
        return Trigger()
    tm = r.mapping(m["trigger"], tp, set(), {"time_s", "ego", "distance_m"})
    if "time_s" in tm and ("ego" in tm or "distance_m" in tm):
        r.err(tp, "expected either time_s or ego + distance_m, not both")
    elif "time_s" in tm:
        return Trigger(time_s=r.num(tm, "time_s", tp, 0.0, lo=0, hi=MAX_TIME_S))
    elif "ego" in tm and "distance_m" in tm:
        ego = r.string(tm, "ego", tp, "")
        if ego and ego not in c.ego_ids:
            r.err(_join(tp, "ego"), f"expected the id of an ego in egos, got '{ego}'")
        return Trigger(ego=ego, distance_m=r.num(tm, "distance_m", tp, 100.0, lo=0, lo_open=True, hi=5000))
    elif tm:
        r.err(tp, "expected time_s, or ego together with distance_m")
    return Trigger()


def _lanes(m: dict, path: str, c: Ctx, edge: str) -> tuple[int, ...]:
    """``lanes: [i, ...]`` of a pile-up (empty when absent)."""
    if "lanes" not in m:
        return ()
    lv = m["lanes"]
    if not isinstance(lv, list) or not lv or not all(isinstance(x, int) and not isinstance(x, bool) for x in lv):
        c.r.err(_join(path, "lanes"), f"expected a non-empty list of lane indices, got {show(lv)}")
        return ()
    for j, x in enumerate(lv):
        c.lane({"l": x}, "l", f"{path}.lanes[{j}]", edge)
    return tuple(lv)


def _occluder(v: Any, op: str, c: Ctx, edge: str) -> Occluder | None:
    """``occluder: {actor, to_lane, swerve_distance_m}``."""
    r = c.r
    om = r.mapping(v, op, {"actor", "to_lane"}, {"swerve_distance_m"})
    if not om:
        return None
    actor = r.string(om, "actor", op, "")
    if actor and actor not in c.actor_ids:
        r.err(_join(op, "actor"), f"expected the id of an actor in actors, got '{actor}'")
    return Occluder(actor=actor, swerve_distance_m=r.num(om, "swerve_distance_m", op, 20.0, lo=1, hi=200),
                    to_lane=c.lane(om, "to_lane", op, edge))


def _position(m: dict, path: str, c: Ctx) -> tuple[float, float] | None:
    """``position: [x, y]`` (map frame, m) or ``at: {edge, pos_m, offset_m}`` (right of lane 0)."""
    r = c.r
    if ("position" in m) == ("at" in m):
        r.err(path, "expected exactly one of position: [x_m, y_m] or at: {edge, pos_m, offset_m}")
        return None
    if "position" in m:
        v = m["position"]
        if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              and math.isfinite(x) and abs(x) <= MAX_POS_M for x in v)):
            r.err(_join(path, "position"), f"expected [x_m, y_m], got {show(v)}")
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


def read_rsu(v: Any, path: str, c: Ctx, base: Path, index: int,
             channel: ChannelSettings | None = None) -> Rsu | None:
    """One ``rsus`` entry (the ``index``-th): position, sensing and radio ranges (m), detection, alert timing (s),
    key file (relative to ``base``) and its own channel settings (the keys it gives replace those of
    the scenario's ``channel``)."""
    r = c.r
    m = r.mapping(v, path, {"id"}, {"position", "at", "height_m", "heading_deg", "sensing_radius_m", "comm_range_m",
                                    "detection", "repeat_interval_s", "validity_s", "relevance_distance_m", "key_file",
                                    "station_id", "channel"})
    if not m:
        return None
    own_channel = None
    if "channel" in m:
        cp = _join(path, "channel")
        if isinstance(m["channel"], dict):
            own_channel = fields.read(ChannelSettings, {**fields.to_wire(channel or ChannelSettings()), **m["channel"]},
                                      cp, r.problems)
        else:
            r.err(cp, f"expected a mapping of channel settings, got {fields.type_name(m['channel'])}")
    pos = _position(m, path, c)
    det = fields.read(DetectionSettings, m["detection"], _join(path, "detection"), r.problems) if "detection" in m \
        else DetectionSettings()
    key_file = None
    if "key_file" in m:
        kf = r.string(m, "key_file", path, "")
        key_file = (base / kf).resolve() if kf else None
        if key_file is not None and not key_file.is_file():
            r.err(_join(path, "key_file"), f"file not found: {kf}")
        elif key_file is not None:
            try:
                load_private_key_file(key_file)
            except ValueError as exc:
                r.err(_join(path, "key_file"), str(exc))
    return Rsu(rsu_id=r.string(m, "id", path, ""), station_id=r.num(m, "station_id", path, 1000 + index, lo=0, hi=2**32 - 1, integer=True),
               x_m=pos[0] if pos else 0.0, y_m=pos[1] if pos else 0.0,
               height_m=r.num(m, "height_m", path, 6.0, lo=0, hi=100),
               heading_rad=math.radians(r.num(m, "heading_deg", path, 0.0, lo=-360, hi=360)),
               sensing_radius_m=r.num(m, "sensing_radius_m", path, 150.0, lo=0, lo_open=True, hi=2000),
               comm_range_m=r.num(m, "comm_range_m", path, 500.0, lo=0, lo_open=True, hi=10000),
               detection=det, repeat_interval_s=r.num(m, "repeat_interval_s", path, 0.5, lo=0.05, hi=60),
               validity_s=r.num(m, "validity_s", path, 10.0, lo=0, lo_open=True, hi=3600),
               relevance_distance_m=r.num(m, "relevance_distance_m", path, 800.0, lo=0, lo_open=True, hi=20000),
               key_file=key_file, channel=own_channel)



def read_attacker(v: Any, path: str, c: Ctx) -> Attacker | None:
    """One ``attackers`` entry: position, radio range (m), send rate (Hz), attack kinds and start time (s)."""
    r = c.r
    m = r.mapping(v, path, {"id"}, {"position", "at", "comm_range_m", "rate_hz", "kinds", "start_s"})
    if not m:
        return None
    pos = _position(m, path, c)
    kinds = ATTACK_KINDS
    if "kinds" in m:
        kv = m["kinds"]
        if not isinstance(kv, list) or not kv or not all(k in ATTACK_KINDS for k in kv):
            r.err(_join(path, "kinds"), f"expected a non-empty list drawn from {', '.join(ATTACK_KINDS)}, got {show(kv)}")
        else:
            kinds = tuple(kv)
    return Attacker(attacker_id=r.string(m, "id", path, ""), x_m=pos[0] if pos else 0.0, y_m=pos[1] if pos else 0.0,
                    comm_range_m=r.num(m, "comm_range_m", path, 500.0, lo=0, lo_open=True, hi=10000),
                    rate_hz=r.num(m, "rate_hz", path, 5.0, lo=0, lo_open=True, hi=100),
                    kinds=kinds, start_s=r.num(m, "start_s", path, 0.0, lo=0, hi=MAX_TIME_S))
