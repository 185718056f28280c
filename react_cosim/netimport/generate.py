"""``react-cosim new-scenario``: a valid, commented scenario for any SUMO network (pure; the result
is checked with the scenario loader before it is written).

What it builds, and why (the comments of the written file say the same for the choices made):

* the ego's route: a shortest path between two edges given, or drawn with a seed (first edge long
  enough for the scene, route long enough to reach the incident and drive on);
* background traffic that fits the roads: a seeded Poisson flow along the ego's route, or
  (``--demand random``) trips between random edges drawn per seed by SUMO's randomTrips.py;
* the incident at a stated distance along the route. ``rear_end`` (the default) stages the
  packaged downtown scene, hidden (occluded): the ego follows a van, a parked car pulls out in front of the van and
  stalls, the van rams it and stops dead ahead of the ego, which could not see the stalled car.
  Without it a vehicle stalls in the ego's lane, in plain view;
* with ``--rsu auto`` one roadside unit beside the incident, whose sensing circle covers it;
* how closely the ego follows the van (``Staging``): the first of ``STAGINGS`` as generated, a
  closer one when ``--check-incident`` finds the nominal stack surviving the crash too often
  (``react_cosim.netimport.calibrate``).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

from react_cosim.scenario.model import FAMILIES  # noqa: F401 - re-exported for the CLI's --family
from react_cosim.world import network, seeds
from react_cosim.world import routing as routes

DEPART_S = 3.0
VAN_AHEAD_M = 20.0          # the van's front departs this far ahead of the ego's, as in the packaged scene
VAN_LENGTH_M = 6.5          # the van vtype's length (react_cosim.sim.demand.VTYPE_PARAMS)
PULL_OUT_AHEAD_M = 15.0     # the car pulls out this far in front of the van (25 m in the packaged scene)
TRIGGER_DISTANCE_M = 60.0   # ... when the ego is this far from the incident position
RSU_OFFSET_M = 8.0
RSU_SENSING_M = 150.0
RSU_COMM_M = 600.0
TIME_HEADWAY_S = 0.8        # the ego follows the van closely (1.0 s in the packaged scene), so that the
                            # nominal stack cannot always stop behind it: the scene is worth studying
MARGIN_M = 15.0             # keep the incident this far from either end of its edge
DEPART_SPEED_CAP_MPS = 13.0  # the generated departures go no faster than this (the ego speeds up on its own)


@dataclass(frozen=True)
class Staging:
    """How closely the ego follows the van and how fast both depart: what makes the hidden crash
    hard or easy to survive for the nominal stack. ``van_gap_m``: from the ego's front bumper to the
    van's rear at departure (m); ``time_headway_s`` and ``min_gap_m``: the ego planner's following
    settings (s, m; None: the scenario default); ``speed_share``: the departure speed as a share
    of the first lane's limit (capped at ``DEPART_SPEED_CAP_MPS`` unless ``at_limit``, never above
    the limit); ``van_speed_factor``: the van's speed as a share of the limits (None: its type's,
    the limit itself), below 1 the ego closes up to its own following gap; ``change``: what this
    staging changes against the first one, in words."""

    van_gap_m: float
    time_headway_s: float
    min_gap_m: float | None
    speed_share: float
    at_limit: bool
    van_speed_factor: float | None
    change: str

    def depart_speed_mps(self, limit_mps: float) -> float:
        """The ego's and the van's departure speed (m/s) on a first lane whose limit is ``limit_mps``."""
        speed = self.speed_share * limit_mps
        return round(min(speed if self.at_limit else min(DEPART_SPEED_CAP_MPS, speed), limit_mps), 1)

    def van_depart_speed_mps(self, limit_mps: float) -> float:
        """The van's departure speed (m/s): the ego's, or at most its own share of the limit (SUMO
        refuses a departure faster than the vehicle may drive)."""
        speed = self.depart_speed_mps(limit_mps)
        if self.van_speed_factor is None:
            return speed
        return min(speed, math.floor(self.van_speed_factor * limit_mps * 10.0) / 10.0)


# the generated scene first, then ever closer following at the road's limit: `new-scenario
# --check-incident` takes the first one whose hidden crash the nominal stack fails to survive often
# enough on the calibration seeds (react_cosim.netimport.calibrate)
_GAP_M = VAN_AHEAD_M - VAN_LENGTH_M
STAGINGS = (
    Staging(_GAP_M, TIME_HEADWAY_S, None, 0.9, False, None, "as generated"),
    Staging(_GAP_M, 0.65, None, 0.9, False, 0.85,
            "van0 drives at 85% of the limit, so that the ego closes up to its following gap, at 0.65 s headway"),
    Staging(_GAP_M, 0.5, None, 0.9, False, 0.85,
            "van0 drives at 85% of the limit, so that the ego closes up to its following gap, at 0.5 s headway"),
    Staging(_GAP_M, 0.5, None, 0.9, False, 0.7,
            "van0 drives at 70% of the limit, so that the ego closes up to its following gap, at 0.5 s headway"),
    Staging(_GAP_M, 0.5, 1.5, 0.9, False, 0.7,
            "van0 drives at 70% of the limit, so that the ego closes up to its following gap, at 0.5 s headway "
            "and 1.5 m standstill gap"),
)


class GenerateError(ValueError):
    """No scenario can be built as asked (one line: what and why)."""


@dataclass(frozen=True)
class Choice:
    """What the generator chose: the route, the incident's edge and position, the RSU's."""

    route: list[str]
    route_length_m: float
    incident_edge: str
    incident_lane: int
    incident_pos_m: float
    incident_at_m: float
    ego_lane: int
    speed_mps: float


def choose(net_file: str, *, route: tuple[str, str] | None, seed: int, incident_at_m: float) -> Choice:
    """The route and the incident's place. The incident must lie on the route's first edge (the
    van keeps its lane there, so it is in the lane where the car pulls out)."""
    net = network.load(str(net_file))
    lanes_for_cars = routes.car_lanes(str(net_file))
    car_edges = sorted(e for e in net.edges if e in lanes_for_cars)
    need_first = incident_at_m + MARGIN_M
    if route is not None:
        a, b = route
        for e in (a, b):
            if e not in net.edges:
                raise GenerateError(f"--route: edge '{e}' is not in the network")
            if e not in lanes_for_cars:
                raise GenerateError(f"--route: edge '{e}' has no lane open to passenger cars")
        path = routes.shortest_route(net, a, b, set(car_edges))
        if path is None:
            raise GenerateError(f"--route {a} {b}: {b} cannot be reached from {a} by roads open to cars")
        if net.edges[a].length_m < need_first:
            raise GenerateError(f"--route: the first edge {a} is {net.edges[a].length_m:.0f} m long; the incident "
                                f"at {incident_at_m:.0f} m needs at least {need_first:.0f} m (lower --incident-at-m)")
    else:
        path = routes.random_route(net, seeds.route_rng(seed), first_edge_min_m=need_first,
                                   min_length_m=incident_at_m + 150.0, max_length_m=incident_at_m + 1500.0,
                                   candidates=car_edges)
        if path is None:
            longest = max((net.edges[e].length_m for e in car_edges), default=0.0)
            raise GenerateError(f"no route found: the incident at {incident_at_m:.0f} m needs a first edge of at least "
                                f"{need_first:.0f} m (the longest edge open to cars is {longest:.0f} m; lower "
                                "--incident-at-m) followed by 150 m more of road")
    first = path[0]
    lane = _lane_for(str(net_file), net, path, lanes_for_cars[first])
    speed = next((ln.max_speed_mps for ln in network.lanes(str(net_file)) if ln.lane_id == f"{first}_{lane}"), 13.89)
    return Choice(route=path, route_length_m=routes.route_length_m(net, path), incident_edge=first, incident_lane=lane,
                  incident_pos_m=incident_at_m, incident_at_m=incident_at_m, ego_lane=lane, speed_mps=speed)


def check_cut_s(c: Choice) -> float:
    """How much sim time (s) an incident check's episode needs: the ego's drive to the incident at
    half its departure speed, and 30 s more for the crash and the wreck (bounded steps per episode)."""
    return round(DEPART_S + c.incident_at_m / max(0.45 * c.speed_mps, 2.0) + 30.0, 1)


def _planner_fields(staging: Staging) -> str:
    """The ego planner's following settings of ``staging``, as YAML flow-mapping items."""
    items = [f"time_headway_s: {staging.time_headway_s}"]
    if staging.min_gap_m is not None:
        items.append(f"min_gap_m: {staging.min_gap_m}")
    return ", ".join(items)


LOOKAHEAD_M = 3000.0  # how far along the route a lane's continuation is followed (SUMO's strategic look-ahead)


def lane_links(net_file: str, route: list[str]) -> dict[tuple[int, int], set[int]]:
    """``(k, lane) -> lanes of route[k + 1]`` that lane ``lane`` of ``route[k]`` connects to."""
    pairs = {(a, b): k for k, (a, b) in enumerate(zip(route, route[1:]))}
    out: dict[tuple[int, int], set[int]] = {}
    for c in network.parse_xml(net_file).getroot().iter("connection"):
        k = pairs.get((c.get("from", ""), c.get("to", "")))
        if k is not None:
            out.setdefault((k, int(c.get("fromLane", "-1"))), set()).add(int(c.get("toLane", "-1")))
    return out


def continuation_m(net: network.NetInfo, route: list[str], links: dict, lane: int) -> float:
    """How far (m, up to LOOKAHEAD_M) a vehicle in ``lane`` of the route's first edge drives along
    the route without changing lanes."""
    best: dict[int, float] = {}  # lane of edge k -> continuation from edge k's start, filled from the end
    for k in range(len(route) - 1, -1, -1):
        length_m = net.edges[route[k]].length_m
        lanes = range(net.edges[route[k]].num_lanes)
        best = {i: length_m + max((best.get(j, 0.0) for j in links.get((k, i), ())), default=0.0)
                for i in lanes} if k < len(route) - 1 else {i: length_m for i in lanes}
    return min(best.get(lane, 0.0), LOOKAHEAD_M)


def _lane_for(net_file: str, net: network.NetInfo, path: list[str], car_lanes: list[int]) -> int:
    """The lane of the route's first edge where the ego and the van depart: the rightmost lane open
    to cars among those that drive furthest along the route without a lane change. The ego changes
    lanes only to follow its route (as SUMO's strategic model, which looks that far ahead), so it
    stays behind the van there."""
    links = lane_links(net_file, path)
    reach = {lane: continuation_m(net, path, links, lane) for lane in car_lanes}
    return min(lane for lane in car_lanes if reach[lane] >= max(reach.values()) - 1e-6)


def _q(text: str) -> str:
    """A YAML string (OSM edge ids such as -84651919 or 172093341#3, and paths, need quotes)."""
    return json.dumps(text)


def _rel(path: Path, base: Path) -> str:
    return os.path.relpath(Path(path).resolve(), base.resolve()).replace(os.sep, "/")


def scenario_text(net_file: Path, buildings: Path | None, out: Path, c: Choice, *, name: str, family: str,
                  occluded: bool, rsu: bool, conditions: str, seed: int, vehicles_per_hour: int,
                  random_demand: bool = False, staging: Staging = STAGINGS[0],
                  calibration: tuple[str, ...] = ()) -> str:
    """The scenario YAML, commented. ``staging``: how close and fast the ego follows the van;
    ``calibration``: comment lines on how the incident check chose it (none: not checked)."""
    depart_speed = staging.depart_speed_mps(c.speed_mps)
    van_ahead_m = round(staging.van_gap_m + VAN_LENGTH_M, 1)
    duration = max(60, int(math.ceil(DEPART_S + c.route_length_m / max(depart_speed, 5.0) * 1.5 + 20)))
    route = "[" + ", ".join(_q(e) for e in c.route) + "]"
    lines = _comment_lines(net_file, c, seed=seed, occluded=occluded, rsu=rsu, vehicles_per_hour=vehicles_per_hour,
                           random_demand=random_demand, van_ahead_m=van_ahead_m)
    lines += [f"# {line}" for line in calibration]
    lines += _head_lines(net_file, buildings, out.parent, c, name=name, family=family, occluded=occluded,
                         duration_s=duration, conditions=conditions)
    lines += _demand_lines(route, vehicles_per_hour, random_demand)
    if occluded:
        lines += [
            "actors:",
            f"  - {{id: van0, vtype: van, route: {route}, depart_s: {DEPART_S}, depart_lane: {c.ego_lane}, "
            f"depart_pos_m: {van_ahead_m}, depart_speed_mps: {staging.van_depart_speed_mps(c.speed_mps)}, lane_changes: false"
            + ("" if staging.van_speed_factor is None else f", speed_factor: {staging.van_speed_factor}") + "}",
        ]
    lines += [
        "egos:",
        "  - id: ego0",
        f"    route: {route}",
        f"    depart_s: {DEPART_S}",
        f"    depart_lane: {c.ego_lane}",
        "    depart_pos_m: 0",
        f"    depart_speed_mps: {depart_speed}",
        f"    planner: {{{_planner_fields(staging)}}}   # following closely: the hidden crash is hard to survive",
    ]
    lines += _incident_lines(c, occluded)
    if rsu:
        lines += _rsu_lines(c)
    return "\n".join(lines) + "\n"


def _comment_lines(net_file: Path, c: Choice, *, seed: int, occluded: bool, rsu: bool, vehicles_per_hour: int,
                   random_demand: bool, van_ahead_m: float) -> list[str]:
    """The scenario's opening comment: route, incident, background traffic and RSU in words."""
    lines = [
        f"# Generated by react-cosim new-scenario on {net_file.name} (generation seed {seed}).",
        f"# Ego route: {len(c.route)} edges, {c.route_length_m:.0f} m, a shortest path by length over the network's",
        f"# connections, starting on {c.route[0]}; the ego departs on that edge's rightmost lane open to cars"
        f" (lane {c.ego_lane}).",
    ]
    if occluded:
        lines += [
            f"# Incident {c.incident_at_m:.0f} m along the route, hidden: the ego follows van0 ({van_ahead_m:.0f} m ahead);"
            f" when the ego is",
            f"# {TRIGGER_DISTANCE_M:.0f} m from the incident point a parked car pulls out {PULL_OUT_AHEAD_M:.0f} m in front of"
            " the van and stalls, the van",
            "# rams it and stops dead ahead of the ego, which could not see the stalled car behind the van.",
        ]
    else:
        lines += [f"# Incident {c.incident_at_m:.0f} m along the route: a vehicle stalls in the ego's lane, in plain view,"
                  f" when the ego is {TRIGGER_DISTANCE_M * 2:.0f} m away."]
    if random_demand:
        lines += [
            f"# Background: {vehicles_per_hour} vehicles/h between random edges of the whole network, drawn for each",
            "# episode by SUMO's randomTrips.py (seeded from the episode's seed) and routed by duarouter, so",
            "# traffic crosses the ego's way; the ego's stack gives way where its links are minor.",
        ]
    else:
        lines += [
            f"# Background: a Poisson flow of {vehicles_per_hour} vehicles/h along the ego's route (seeded by each"
            " episode's seed),",
            "# so every road it uses carries traffic (--demand random adds crossing traffic over the network).",
        ]
    if rsu:
        lines += [f"# RSU rsu0 stands {RSU_OFFSET_M:.0f} m beside the incident point: its {RSU_SENSING_M:.0f} m sensing "
                  f"circle covers it, its {RSU_COMM_M:.0f} m radio reaches the ego well before."]
    else:
        lines += ["# No roadside unit (--rsu none): add one under rsus: to compare placements."]
    return lines


def _head_lines(net_file: Path, buildings: Path | None, base: Path, c: Choice, *, name: str, family: str,
                occluded: bool, duration_s: int, conditions: str) -> list[str]:
    """The scenario's top-level fields from ``version`` to ``conditions`` (paths relative to ``base``,
    the folder the scenario file is written to)."""
    lines = [
        "version: 1",
        f"name: {_q(name)}",
        "description: >",
        f"  Generated on {net_file.name}: {'a crash hidden by the van the ego follows' if occluded else 'a stalled vehicle'}"
        f" {c.incident_at_m:.0f} m along a {c.route_length_m:.0f} m route.",
        f"network: {_q(_rel(net_file, base))}",
    ]
    if buildings is not None:
        lines.append(f"buildings: {_q(_rel(buildings, base))}")
    lines += [
        f"family: {family}",
        f"duration_s: {duration_s}",
        "step_length_s: 0.1",
        'seeds: "0:20"',
        f"conditions: {conditions}",
    ]
    return lines


def _demand_lines(route: str, vehicles_per_hour: int, random_demand: bool) -> list[str]:
    """The ``demand:`` section: random trips over the network, or a flow along the ego's ``route`` (YAML list)."""
    if random_demand:
        return ["demand:",
                f"  random_trips: {{vehicles_per_hour: {vehicles_per_hour}, min_distance_m: 300, fringe_factor: 5}}"]
    return ["demand:", "  flows:",
            f"    - {{id: bg_route, route: {route}, vehicles_per_hour: {vehicles_per_hour}, depart_lane: random}}"]


def _incident_lines(c: Choice, occluded: bool) -> list[str]:
    """The ``incidents:`` section: the van's rear-end crash (occluded) or a stalled vehicle in plain view."""
    lines = ["incidents:"]
    if occluded:
        lines += [
            "  - id: pull_out",
            "    type: rear_end",
            "    victim: van0",
            f"    pull_out_ahead_m: {PULL_OUT_AHEAD_M:.0f}",
            f"    trigger: {{ego: ego0, distance_m: {TRIGGER_DISTANCE_M:.0f}}}",
        ]
    else:
        lines += [
            "  - id: stalled",
            "    type: stalled_vehicle",
            f"    trigger: {{ego: ego0, distance_m: {TRIGGER_DISTANCE_M * 2:.0f}}}",
        ]
    return lines + [
        f"    edge: {_q(c.incident_edge)}",
        f"    lane: {c.incident_lane}",
        f"    pos_m: {c.incident_pos_m:.0f}",
        "    duration_s: 45",
    ]


def _rsu_lines(c: Choice) -> list[str]:
    """The ``rsus:`` section: rsu0 beside the incident point."""
    return [
        "rsus:",
        "  - id: rsu0",
        f"    at: {{edge: {_q(c.incident_edge)}, pos_m: {max(0.0, c.incident_pos_m - 10):.0f}, offset_m: {RSU_OFFSET_M:.0f}}}",
        "    height_m: 6",
        f"    sensing_radius_m: {RSU_SENSING_M:.0f}",
        f"    comm_range_m: {RSU_COMM_M:.0f}",
        "    detection: {stationary_delay_s: 0.3}",
    ]
