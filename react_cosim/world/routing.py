"""Routes on a network's edge graph (pure): the lanes open to cars, shortest paths by length over
the network's connections, and a seeded random route long enough for a scenario."""
from __future__ import annotations

import functools
import heapq
import math
import random

from react_cosim.world import network
from react_cosim.world.network import NetInfo


def car_lanes(net_file: str) -> dict[str, list[int]]:
    """Per normal edge, the indices of its lanes that admit passenger cars (edges without any left out)."""
    out: dict[str, list[int]] = {}
    for ln in network.lanes(net_file):
        if not ln.internal and ln.for_cars:
            out.setdefault(ln.edge_id, []).append(ln.index)
    return out


def edge_offsets_m(net: network.NetInfo, route: tuple[str, ...]) -> list[float]:
    """Arc length (m) from the route's start to each edge's start, counting the junction between two
    edges as the straight gap between their rightmost lanes (as the host measures routes)."""
    out, pos = [], 0.0
    for i, e in enumerate(route):
        out.append(pos)
        pos += net.edges[e].length_m
        if i + 1 < len(route):
            a, b = net.edges[e].lane0_shape, net.edges[route[i + 1]].lane0_shape
            if a and b:
                pos += math.hypot(b[0][0] - a[-1][0], b[0][1] - a[-1][1])
    return out


@functools.lru_cache(maxsize=8)
def straight_successors(net_file: str) -> dict[str, str]:
    """Per normal edge, the edge straight ahead (its connection of direction ``s``, SUMO's
    ``dir="s"``), where there is one; edges with none are left out."""
    out: dict[str, str] = {}
    for c in network.parse_xml(net_file).getroot().iter("connection"):
        a, b = c.get("from", ""), c.get("to", "")
        if c.get("dir") == "s" and not a.startswith(":") and not b.startswith(":"):
            out.setdefault(a, b)
    return out


def straight_route(net_file: str, start: str, allowed: set[str], max_edges: int = 64) -> list[str]:
    """From ``start``, straight on (``straight_successors``) over the ``allowed`` edges until no
    edge lies straight ahead, an edge would repeat, or ``max_edges`` edges are reached."""
    ahead = straight_successors(net_file)
    route = [start]
    while len(route) < max_edges and ahead.get(route[-1]) in allowed and ahead[route[-1]] not in route:
        route.append(ahead[route[-1]])
    return route


def _successors(net: NetInfo, allowed: set[str] | None) -> dict[str, list[str]]:
    ok = set(net.edges) if allowed is None else set(allowed) & set(net.edges)
    out: dict[str, list[str]] = {e: [] for e in sorted(ok)}
    for a, b in sorted(net.connections):
        if a in out and b in ok:
            out[a].append(b)
    return out


def distances_from(net: NetInfo, start: str, allowed: set[str] | None = None) -> tuple[dict[str, float], dict[str, str]]:
    """Dijkstra from the start of edge ``start`` over the ``allowed`` edges (default: all): for
    every reachable edge, the distance (m) to its start, and its predecessor on a shortest route."""
    return _dijkstra(net, _successors(net, allowed), start)


def _dijkstra(net: NetInfo, succ: dict[str, list[str]], start: str) -> tuple[dict[str, float], dict[str, str]]:
    dist = {start: 0.0}
    prev: dict[str, str] = {}
    heap = [(0.0, start)]
    while heap:
        d, e = heapq.heappop(heap)
        if d > dist.get(e, float("inf")):
            continue
        nd = d + net.edges[e].length_m
        for f in succ.get(e, ()):
            if nd < dist.get(f, float("inf")) - 1e-9:
                dist[f] = nd
                prev[f] = e
                heapq.heappush(heap, (nd, f))
    return dist, prev


def _path(prev: dict[str, str], start: str, end: str) -> list[str]:
    out = [end]
    while out[-1] != start:
        out.append(prev[out[-1]])
    return out[::-1]


def shortest_route(net: NetInfo, start: str, end: str, allowed: set[str] | None = None) -> list[str] | None:
    """The shortest edge sequence from ``start`` to ``end`` (both included) over the ``allowed``
    edges, or None when ``end`` cannot be reached."""
    dist, prev = distances_from(net, start, allowed)
    return _path(prev, start, end) if end in dist else None


def route_length_m(net: NetInfo, route: list[str]) -> float:
    """Summed length of the route's edges (m)."""
    return sum(net.edges[e].length_m for e in route)


def random_route(net: NetInfo, rng: random.Random, *, first_edge_min_m: float, min_length_m: float,
                 max_length_m: float, candidates: list[str] | None = None) -> list[str] | None:
    """A shortest route whose first edge is at least ``first_edge_min_m`` long and whose length
    lies between the two bounds, drawn with ``rng`` (deterministic for a seed); None when the
    network has none. ``candidates``: the edges the route may use (default: every edge)."""
    allowed = set(net.edges) if candidates is None else set(candidates)
    succ = _successors(net, allowed)  # once, for every start tried
    starts = sorted(e for e in allowed if net.edges[e].length_m >= first_edge_min_m)
    rng.shuffle(starts)
    for start in starts:
        dist, prev = _dijkstra(net, succ, start)
        ends = sorted(e for e, d in dist.items()
                      if min_length_m <= d + net.edges[e].length_m <= max_length_m and e != start)
        if ends:
            return _path(prev, start, rng.choice(ends))
    return None
