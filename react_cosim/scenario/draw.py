"""Incidents drawn per seed: a scenario's ``region`` incidents become concrete ones. Pure.

For each incident with a ``region`` (``react_cosim.scenario.model.IncidentRegion``), in the
scenario's order, a generator seeded from the episode seed and the incident id draws, in this
order: the type (by weight), the place (an edge of the list, uniformly, or an arc length along the
ego's route span), the lane (when ``lane: any``), the position along the edge, and the trigger
distance. The same scenario and seed always give the same incidents, on any machine; adding a
second drawn incident does not change the draws of the first. When the region reroutes egos or
actors, each one's route becomes the shortest path (over roads open to cars) from its first edge
to the drawn edge and on to its last edge (unchanged when it passes the drawn edge already), or
with ``start_on_edge`` the path from the drawn edge to its last edge, or with ``straight_on`` too
the road straight on from the drawn edge, as far as it goes.

``for_seed`` returns the scenario with those incidents (and routes) in place and one ``Drawn``
record per drawn incident, which ``episodes.csv`` reports (``report.results.DRAWN_COLUMNS``).
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from react_cosim.scenario.model import Incident, Scenario, Trigger
from react_cosim.world import geometry, network, routing
from react_cosim.world.seeds import rng_for

END_MARGIN_M = 1.0         # a drawn position stays this far before the end of its edge
REAR_END_ROOM_M = 23.0     # the rear-end striker starts 22 m behind its victim
PILEUP_GAP_M = 14.0        # spacing of a pile-up's vehicles (see the crash engine)


class Drawn(NamedTuple):
    """One drawn incident: id, type, edge, lane, position along the edge (m), map position (m) and
    the trigger distance (m; None for a time trigger)."""

    incident_id: str
    type: str
    edge: str
    lane: int
    pos_m: float
    x_m: float
    y_m: float
    trigger_m: float | None


def has_drawn(scenario: Scenario) -> bool:
    """Whether any incident of the scenario is drawn per seed."""
    return any(i.region is not None for i in scenario.incidents)


def room_needed_m(itype: str, lanes: list[int], vehicles_per_lane: int, victim: bool = False) -> float:
    """The least position along an edge (m) at which the crash engine can stage an incident of
    ``itype`` on these lane indices (its strikers start behind it on the same edge, a pile-up's
    head on lane i 2 i m further back; a rear-end with a victim actor is staged ahead of that actor,
    wherever it is)."""
    if itype == "rear_end" and not victim:
        return REAR_END_ROOM_M
    if itype == "pileup":
        return 2.0 * max(lanes, default=0) + PILEUP_GAP_M * vehicles_per_lane + 1.0
    return 0.0


def span_edges(net: network.NetInfo, route: tuple[str, ...], span_m: tuple[float, float]) -> list[tuple[str, float, float]]:
    """The route's edges that the span touches: ``(edge, first position m, last position m)`` on each."""
    out = []
    for e, off in zip(route, routing.edge_offsets_m(net, route)):
        lo, hi = max(span_m[0] - off, 0.0), min(span_m[1] - off, net.edges[e].length_m)
        if hi - lo > 1e-6:  # a span that only touches an edge's end does not reach onto it
            out.append((e, lo, hi))
    return out


def _pick_type(rng: np.random.Generator, types: tuple[tuple[str, float], ...]) -> str:
    w = np.array([x[1] for x in types], dtype=float)
    return types[int(rng.choice(len(types), p=w / w.sum()))][0]


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(lo) if hi <= lo else float(rng.uniform(lo, hi))


def reroute(net: network.NetInfo, allowed: set[str], route: tuple[str, ...], edge: str,
            start_on_edge: bool = False, straight_on: bool = False, net_file: str = "") -> tuple[str, ...] | None:
    """``route`` redrawn through ``edge``: shortest paths over the ``allowed`` edges from its first
    edge to ``edge`` and on to its last (unchanged when it passes ``edge`` already), or, with
    ``start_on_edge``, from ``edge`` to its last, or with ``straight_on`` too, from ``edge``
    straight on as far as the roads go (``routing.straight_route`` on ``net_file``); None when
    there is no such path."""
    if straight_on:
        return tuple(routing.straight_route(net_file, edge, allowed))
    if start_on_edge:
        b = routing.shortest_route(net, edge, route[-1], allowed)
        return None if b is None else tuple(b)
    if edge in route:
        return route
    a = routing.shortest_route(net, route[0], edge, allowed)
    b = routing.shortest_route(net, edge, route[-1], allowed)
    return None if a is None or b is None else tuple(a + b[1:])


def draw_one(scenario: Scenario, inc: Incident, seed: int) -> tuple[Incident, Drawn, dict[str, tuple[str, ...]]]:
    """Draw one region incident for ``seed``: the concrete incident, its record, and the new routes
    of the rerouted egos and actors by id. Raises ValueError when the draw finds no route through
    the drawn edge (the scenario reader checks every edge, so this is a broken network)."""
    reg = inc.region
    if reg is None:
        raise ValueError(f"{scenario.path}: incident {inc.incident_id} has no region to draw from")
    net_file = network.network_path(scenario.network)
    net = network.load(net_file)
    rng = rng_for(seed, f"incident:{inc.incident_id}")
    itype = _pick_type(rng, reg.types)
    if reg.span_m is not None:
        ego = next(e for e in scenario.egos if e.ego_id == reg.span_ego)
        pieces = span_edges(net, ego.route, reg.span_m)
        if not pieces:
            raise ValueError(f"{scenario.path}: incident {inc.incident_id}: the route span lies beyond the end of "
                             f"{reg.span_ego}'s route")
        d = _uniform(rng, 0.0, sum(hi - lo for _, lo, hi in pieces))
        for k, (edge, lo, hi) in enumerate(pieces):
            if d <= hi - lo or k == len(pieces) - 1:
                pos_range = (lo + min(d, hi - lo),) * 2
                break
            d -= hi - lo
    else:
        edge = reg.edges[int(rng.integers(len(reg.edges)))]
        pos_range = reg.pos_m or (0.0, net.edges[edge].length_m)
    cars = routing.car_lanes(net_file)  # once per draw: the drawn edge's lanes and the edges a reroute may use
    lanes = sorted(cars[edge])
    lane = lanes[int(rng.integers(len(lanes)))] if reg.lane is None else reg.lane
    length = net.edges[edge].length_m
    need = room_needed_m(itype, lanes, inc.vehicles_per_lane, inc.victim is not None)
    lo = min(max(pos_range[0], need), length - END_MARGIN_M)
    hi = max(min(pos_range[1], length - END_MARGIN_M), lo)
    pos = round(_uniform(rng, lo, hi), 2)
    trig = inc.trigger
    if reg.trigger_distance_m is not None:
        trig = Trigger(ego=trig.ego, distance_m=round(_uniform(rng, *reg.trigger_distance_m), 1))
    new_routes: dict[str, tuple[str, ...]] = {}
    if reg.reroute:
        car_edges = set(cars)
        old = {e.ego_id: e.route for e in scenario.egos} | {a.actor_id: a.route for a in scenario.actors}
        for vid in reg.reroute:
            route = reroute(net, car_edges, old[vid], edge, reg.start_on_edge, reg.straight_on, net_file)
            if route is None:
                raise ValueError(f"{scenario.path}: no route for {vid} through edge '{edge}'")
            new_routes[vid] = route
    lane_shape = next((ln.shape for ln in network.lanes(net_file) if ln.lane_id == f"{edge}_{lane}"), None)
    shape = lane_shape if lane_shape is not None else np.asarray(net.edges[edge].lane0_shape, dtype=float)
    x, y = geometry.polyline_point_at(np.asarray(shape, dtype=float), np.array([pos], dtype=float))[0]
    concrete = dataclasses.replace(inc, type=itype, trigger=trig, edge=edge, lane=lane, pos_m=pos,
                                   lanes=tuple(lanes) if itype == "pileup" else (lane,), region=None)
    rec = Drawn(inc.incident_id, itype, edge, lane, pos, round(float(x), 2), round(float(y), 2),
                trig.distance_m if trig.ego is not None else None)
    return concrete, rec, new_routes


def for_seed(scenario: Scenario, seed: int) -> tuple[Scenario, list[Drawn]]:
    """The scenario with every region incident drawn for ``seed`` (and rerouted vehicles), and the
    records of the drawn incidents in scenario order; the scenario itself when nothing is drawn."""
    if not has_drawn(scenario):
        return scenario, []
    sc, incidents, drawn = scenario, [], []
    for inc in scenario.incidents:
        if inc.region is None:
            incidents.append(inc)
            continue
        concrete, rec, new = draw_one(sc, inc, seed)  # a later region sees the routes drawn before it
        incidents.append(concrete)
        drawn.append(rec)
        if new:
            sc = dataclasses.replace(
                sc, egos=tuple(dataclasses.replace(e, route=new.get(e.ego_id, e.route)) for e in sc.egos),
                actors=tuple(dataclasses.replace(a, route=new.get(a.actor_id, a.route)) for a in sc.actors))
    return dataclasses.replace(sc, incidents=tuple(incidents)), drawn

