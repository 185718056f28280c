"""Readers for a scenario's ``incidents``: scripted ones (a place on the network) and drawn ones
(a ``region`` from which each seed draws the place, type and trigger distance).

Keys, types, limits and defaults come from the field specs of ``model.Incident``,
``model.Trigger``, ``model.Occluder``, ``model.IncidentRegion`` and ``model.RouteSpan``
(``fields.values``); this module adds the checks against the network and the other entities:
every place has room for every type, lies where the trigger ego drives, and can be passed by every
rerouted vehicle. Pure.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

from react_cosim.scenario import draw, fields
from react_cosim.scenario.fields import join as _join
from react_cosim.scenario.fields import show
from react_cosim.scenario.model import (
    DRAWN_TYPES,
    MAX_POS_M,
    Incident,
    IncidentRegion,
    Occluder,
    RouteSpan,
    Trigger,
)
from react_cosim.scenario.parts import Ctx
from react_cosim.world import routing

SCRIPTED = tuple(f.name for f in dataclasses.fields(Incident) if f.name != "region")
"""The fields a scripted incident reads (every one but ``region``)."""
DRAWN = ("incident_id", "region", "duration_s", "trigger", "vehicles_per_lane", "victim", "pull_out_ahead_m",
         "occluder", "clearance")
"""The fields a drawn incident reads, besides its ``type`` (one type or ``{type: weight}``)."""
DRAWN_REQUIRED = ("id", "type", "region", "duration_s")

Place = tuple[str, float, float, str]
"""A place a drawn incident may take: (edge, lowest position m, highest position m, its path in the file)."""


def read_incident(v: Any, path: str, c: Ctx) -> Incident | None:
    """One ``incidents`` entry: type, trigger, place on the network and the type's own fields (victim, striker, occluder, lanes);
    with ``region``, a drawn incident (``read_drawn_incident``)."""
    if isinstance(v, dict) and "region" in v:
        return read_drawn_incident(v, path, c)
    got = c.values(Incident, v, path, only=SCRIPTED)
    if got is None:
        return None
    itype, edge = got["type"], got["edge"]
    if c.net is not None and edge and edge not in c.net.edges:
        c.err(_join(path, "edge"), f"edge '{edge}' is not in the network")
    got["trigger"] = _trigger(v["trigger"], _join(path, "trigger"), c) if "trigger" in v else Trigger()
    c.lane(got["lane"], _join(path, "lane"), edge)
    lanes = _lanes(v, path, c, edge)
    got["occluder"] = _occluder(v["occluder"], _join(path, "occluder"), c, edge) if "occluder" in v else None
    _check_victim(got["victim"], _join(path, "victim"), itype == "rear_end", c)
    striker_route = c.route(got["striker_route"], _join(path, "striker_route"))
    if itype == "side_impact":
        if not striker_route:
            c.err(_join(path, "striker_route"), "side_impact needs the striker's route (through the junction)")
        if got["victim"] is None:
            c.err(_join(path, "victim"), "side_impact needs a victim (an actor or ego id) to hit")
    s_first = striker_route[0] if striker_route else None
    c.pos(got["pos_m"], _join(path, "pos_m"), edge)
    c.lane(got["striker_lane"], _join(path, "striker_lane"), s_first)
    c.pos(got["striker_depart_pos_m"], _join(path, "striker_depart_pos_m"), s_first)
    return Incident(**{**got, "lanes": lanes or (got["lane"],)})


def _check_victim(victim: str | None, where: str, actor_only: bool, c: Ctx) -> None:
    """A victim is an actor (``actor_only``: the vehicle a car pulls out in front of) or an ego."""
    if victim is None:
        return
    if actor_only and victim not in c.actor_ids:
        c.err(where, f"expected the id of an actor (the vehicle a car pulls out in front of), got '{victim}'")
    elif victim not in c.ego_ids | c.actor_ids:
        c.err(where, f"expected the id of an actor or ego, got '{victim}'")


def read_drawn_incident(v: dict[str, Any], path: str, c: Ctx) -> Incident | None:
    """An ``incidents`` entry with a ``region``: each seed draws its place, type and trigger distance
    (``react_cosim.scenario.draw``). ``type`` is one type or ``{type: weight, ...}`` of the types
    that need no actor; ``trigger: {ego, distance_m}`` may give ``distance_m: [lo, hi]``."""
    got = c.values(Incident, v, path, only=DRAWN, extra=("type",), required=DRAWN_REQUIRED)
    if got is None:
        return None
    types = _drawn_types(v, path, c)
    trig_range = None
    tp = _join(path, "trigger")
    if isinstance(v.get("trigger"), dict) and isinstance(v["trigger"].get("distance_m"), list):
        tm = dict(v["trigger"])
        trig_range = _range(tm, "distance_m", tp, c, lo=0.1, hi=fields.specs(Trigger)["distance_m"].metadata["hi"])
        tm["distance_m"] = trig_range[0] if trig_range else 1.0  # a stand-in: the range's problem is reported
        trig = _trigger(tm, tp, c)
    else:
        trig = _trigger(v["trigger"], tp, c) if "trigger" in v else Trigger()
    victim = got["victim"]
    _check_victim(victim, _join(path, "victim"), True, c)
    if victim is not None and any(t != "rear_end" for t, _ in types):
        c.err(_join(path, "victim"), "a victim goes with type rear_end only (a car pulls out in front of it)")
    region = _region(v["region"], _join(path, "region"), c, types, trig_range, got["vehicles_per_lane"],
                     victim is not None, trig.ego)
    if region is None:
        return None
    occ = _occluder(v["occluder"], _join(path, "occluder"), c, None) if "occluder" in v else None
    if occ is not None and c.net is not None:
        for e in region.edges:
            if e in c.net.edges and occ.to_lane >= c.net.edges[e].num_lanes:
                c.err(_join(path, "occluder.to_lane"), f"edge '{e}' of the region has {c.net.edges[e].num_lanes} lanes; "
                                                       f"expected a lane index below that, got {occ.to_lane}")
                break
    return Incident(**{**got, "type": types[0][0] if types else "stalled_vehicle", "trigger": trig,
                       "edge": region.edges[0] if region.edges else "", "lane": region.lane or 0,
                       "pos_m": region.pos_m[0] if region.pos_m else 0.0, "occluder": occ, "region": region})


def _drawn_types(m: dict[str, Any], path: str, c: Ctx) -> tuple[tuple[str, float], ...]:
    """``type: T`` or ``type: {T: weight, ...}`` (weights > 0) among ``DRAWN_TYPES``."""
    tp = _join(path, "type")
    v = m.get("type")
    if isinstance(v, str):
        v = {v: 1}
    if not isinstance(v, dict) or not v:
        c.err(tp, f"expected a type or a mapping {{type: weight}} of {', '.join(DRAWN_TYPES)}, got {show(v)}")
        return ()
    out = []
    for k, w in v.items():
        if k not in DRAWN_TYPES:
            why = " (side_impact needs a striker route through one junction)" if k == "side_impact" else ""
            c.err(_join(tp, str(k)), f"a region draws one of {', '.join(DRAWN_TYPES)}; got {show(k)}{why}")
        elif not isinstance(w, (int, float)) or isinstance(w, bool) or not math.isfinite(w) or w <= 0:
            c.err(_join(tp, str(k)), f"expected a weight > 0, got {show(w)}")
        else:
            out.append((k, float(w)))
    return tuple(out)


def _range(m: dict[str, Any], key: str, path: str, c: Ctx, lo: float, hi: float) -> tuple[float, float] | None:
    """``key: [a, b]`` with lo <= a <= b <= hi (or one number, a = b); None when absent or bad."""
    if key not in m:
        return None
    v = m[key]
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = [v, v]
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                         and math.isfinite(x) for x in v)
            and lo <= v[0] <= v[1] <= hi):
        c.err(_join(path, key), f"expected [low, high] with {lo:g} <= low <= high <= {hi:g}, got {show(v)}")
        return None
    return float(v[0]), float(v[1])


def _region(v: Any, rp: str, c: Ctx, types: tuple[tuple[str, float], ...], trig_range: tuple[float, float] | None,
            vpl: int, victim: bool, trigger_ego: str | None) -> IncidentRegion | None:
    """``region: {edges: [...] | route_span: {ego, from_m, to_m}, pos_m: [lo, hi], lane: N | any, reroute: [ID, ...],
    start_on_edge, straight_on}``, checked against the network: every place has room for every type,
    lies where the trigger ego drives (or the ego is rerouted), and every rerouted vehicle can pass it."""
    got = fields.values(IncidentRegion, v, rp, c.problems, extra=("route_span",))
    if got is None or ("edges" in v) == ("route_span" in v):
        if got is not None:
            c.err(rp, "expected exactly one of edges: [EDGE, ...] or route_span: {ego, from_m, to_m}")
        return None
    lane_v = v.get("lane", got["lane"])
    got["lane"] = None if lane_v == "any" else fields.check(Incident, "lane", lane_v, _join(rp, "lane"), c.problems)
    got["reroute"] = _reroute(v, got, rp, c)
    got.update(types=types, trigger_distance_m=trig_range)
    if "route_span" in v:
        if got["reroute"]:
            c.err(_join(rp, "reroute"), "a route span lies on the ego's route already; reroute goes with edges")
        span = _span_places(v["route_span"], _join(rp, "route_span"), c)
        if span is None:
            return None
        got.update(span_ego=span[0], span_m=span[1], edges=tuple(e for e, _, _, _ in span[2]), pos_m=None)
        places = span[2]
    else:
        got["pos_m"] = _range(v, "pos_m", rp, c, lo=0, hi=MAX_POS_M)
        edge_places = _edge_places(got["edges"], got["pos_m"], rp, c)
        if edge_places is None:
            return None
        places = edge_places
    region = IncidentRegion(**got)
    if c.net is not None:
        _check_places(c, rp, places, region, vpl, victim, trigger_ego)
    return region


def _reroute(v: dict[str, Any], got: dict[str, Any], rp: str, c: Ctx) -> tuple[str, ...]:
    """``reroute``: an id or a list of ids of egos and actors; with ``start_on_edge`` and
    ``straight_on`` (already in ``got``) checked to go together."""
    reroute = v.get("reroute", list(got["reroute"]))
    reroute = [reroute] if isinstance(reroute, str) else reroute
    if not isinstance(reroute, list) or not all(isinstance(x, str) and x in c.ego_ids | c.actor_ids for x in reroute):
        c.err(_join(rp, "reroute"), f"expected an id or a list of ids of egos and actors, got {show(v.get('reroute'))}")
        reroute = []
    if got["start_on_edge"] and not reroute:
        c.err(_join(rp, "start_on_edge"), "start_on_edge needs reroute (the vehicles that start on the drawn edge)")
    if got["straight_on"] and not got["start_on_edge"]:
        c.err(_join(rp, "straight_on"), "straight_on goes with start_on_edge: true (the vehicles start on the drawn edge "
                                        "and drive straight on from it)")
    return tuple(reroute)


def _span_places(v: Any, sp: str, c: Ctx) -> tuple[str, tuple[float, float], list[Place]] | None:
    """``route_span: {ego, from_m, to_m}``: the ego, the span (m) and the places along its route;
    None when bad or when the network or the route cannot be checked."""
    sm = c.values(RouteSpan, v, sp)
    if sm is None:
        return None
    span_ego, lo, hi = sm["ego"], sm["from_m"], sm["to_m"]
    if span_ego not in c.ego_ids:
        c.err(_join(sp, "ego"), f"expected the id of an ego in egos, got '{span_ego}'")
        return None
    if hi <= lo:
        c.err(_join(sp, "to_m"), f"expected to_m > from_m ({lo}), got {hi}")
        return None
    if c.net is None:
        return None
    route = c.routes.get(span_ego, ())
    if not route or any(e not in c.net.edges for e in route):
        return None
    pieces = draw.span_edges(c.net, route, (lo, hi))
    if not pieces:
        c.err(_join(sp, "from_m"), f"the span starts beyond the end of {span_ego}'s route")
        return None
    return span_ego, (lo, hi), [(e, a, b, sp) for e, a, b in pieces]


def _edge_places(edges: tuple[str, ...], pos: tuple[float, float] | None, rp: str, c: Ctx) -> list[Place] | None:
    """The places of ``edges: [...]`` within ``pos`` (m, clipped to each edge); None when bad."""
    if not edges:
        c.err(_join(rp, "edges"), "expected a non-empty list of edge ids")
        return None
    places = []
    for j, e in enumerate(edges):
        if c.net is not None and e not in c.net.edges:
            c.err(f"{_join(rp, 'edges')}[{j}]", f"edge '{e}' is not in the network")
            return None
        if c.net is not None:
            length = c.net.edges[e].length_m
            places.append((e, pos[0] if pos else 0.0, min(pos[1], length) if pos else length, f"{_join(rp, 'edges')}[{j}]"))
    return places


def _check_places(c: Ctx, rp: str, places: list[Place], reg: IncidentRegion, vpl: int, victim: bool,
                  trigger_ego: str | None) -> None:
    """Every place of a region admits cars, has room for every type, lies on the trigger ego's
    route unless that ego is rerouted, and can be passed (or started on) by every rerouted vehicle."""
    assert c.net is not None
    cars = routing.car_lanes(c.net_file)
    for e, lo, hi, p in places:
        if e not in cars:
            c.err(p, f"edge '{e}' has no lane open to cars")
            continue
        if reg.lane is not None and reg.lane not in cars[e]:
            c.err(_join(rp, "lane"), f"edge '{e}' has no car lane {reg.lane} (its car lanes: {cars[e]})")
        length = c.net.edges[e].length_m
        for t, _ in reg.types:
            need = draw.room_needed_m(t, cars[e], vpl, victim)
            # a span's place moves forward to the room it needs; a pos_m range must leave that room itself
            if need > length - draw.END_MARGIN_M or (reg.span_m is None and need > hi):
                c.err(p, f"edge '{e}' ({length:.1f} m, positions {lo:g}..{hi:g} m) leaves no room for a {t} "
                         f"(it needs a position of at least {need:g} m)")
        if trigger_ego and trigger_ego not in reg.reroute and e not in c.routes.get(trigger_ego, ()):
            c.err(p, f"edge '{e}' is not on the route of {trigger_ego}, whose distance triggers the incident "
                     f"(list {trigger_ego} under reroute to route it there)")
        for vid in reg.reroute:
            _check_rerouted(c, p, e, lo, vid, reg, set(cars))


def _check_rerouted(c: Ctx, p: str, e: str, lo: float, vid: str, reg: IncidentRegion, car_edges: set[str]) -> None:
    """Rerouted vehicle ``vid`` can be routed through (or started on) edge ``e`` before position ``lo`` (m)."""
    assert c.net is not None
    route = c.routes.get(vid, ())
    if not route or not all(x in c.net.edges for x in route):
        return
    if not reg.straight_on and draw.reroute(c.net, car_edges, route, e, reg.start_on_edge) is None:
        where = f"from '{e}'" if reg.start_on_edge else f"from '{route[0]}' through '{e}'"
        c.err(p, f"{vid} cannot be routed {where} to '{route[-1]}'")
    if reg.start_on_edge:
        dpos, dlane = c.depart_pos.get(vid, 0.0), c.depart_lane.get(vid, 0)
        if dpos >= lo:
            c.err(p, f"{vid} departs at {dpos:g} m, not before the incident's first position on edge '{e}' ({lo:g} m)")
        if dlane >= c.net.edges[e].num_lanes:
            c.err(p, f"{vid} departs on lane {dlane}; edge '{e}' has {c.net.edges[e].num_lanes} lanes")


def check_drawn_routes(incidents: list[Incident | None], c: Ctx) -> None:
    """Across incidents: a route span must not lie on the route of an ego that another incident reroutes."""
    rerouted = {vid: inc.incident_id for inc in incidents if inc and inc.region for vid in inc.region.reroute}
    for i, inc in enumerate(incidents):
        if inc and inc.region and inc.region.span_ego in rerouted:
            c.err(f"incidents[{i}].region.route_span.ego", f"{inc.region.span_ego}'s route is redrawn by incident "
                  f"'{rerouted[inc.region.span_ego]}'; a route span needs a route that stays as written")


def _trigger(tv: Any, tp: str, c: Ctx) -> Trigger:
    """``trigger: {time_s}`` or ``trigger: {ego, distance_m}`` (an empty one: at the start)."""
    got = fields.values(Trigger, tv, tp, c.problems)
    if got is None:
        return Trigger()
    if "time_s" in tv and ("ego" in tv or "distance_m" in tv):
        c.err(tp, "expected either time_s or ego + distance_m, not both")
    elif "time_s" in tv:
        return Trigger(time_s=got["time_s"])
    elif "ego" in tv and "distance_m" in tv:
        if got["ego"] and got["ego"] not in c.ego_ids:
            c.err(_join(tp, "ego"), f"expected the id of an ego in egos, got '{got['ego']}'")
        return Trigger(ego=got["ego"], distance_m=got["distance_m"])
    elif tv:
        c.err(tp, "expected time_s, or ego together with distance_m")
    return Trigger()


def _lanes(m: dict[str, Any], path: str, c: Ctx, edge: str) -> tuple[int, ...]:
    """``lanes: [i, ...]`` of a pile-up (empty when absent), each a lane index of ``edge``."""
    if "lanes" not in m:
        return ()
    lv = m["lanes"]
    if not isinstance(lv, list) or not lv or not all(isinstance(x, int) and not isinstance(x, bool) for x in lv):
        c.err(_join(path, "lanes"), f"expected a non-empty list of lane indices, got {show(lv)}")
        return ()
    for j, x in enumerate(lv):
        where = f"{_join(path, 'lanes')}[{j}]"
        before = len(c.problems)
        lane = fields.check(Incident, "lane", x, where, c.problems)
        if len(c.problems) == before:
            c.lane(lane, where, edge)
    return tuple(lv)


def _occluder(v: Any, op: str, c: Ctx, edge: str | None) -> Occluder | None:
    """``occluder: {actor, to_lane, swerve_distance_m}``."""
    got = c.values(Occluder, v, op)
    if got is None:
        return None
    if got["actor"] and got["actor"] not in c.actor_ids:
        c.err(_join(op, "actor"), f"expected the id of an actor in actors, got '{got['actor']}'")
    c.lane(got["to_lane"], _join(op, "to_lane"), edge)
    return Occluder(**got)
