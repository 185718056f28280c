"""A SUMO-free stand-in for the adapter: the same named queries and commands as ``SumoSim`` on a
deliberately simple world, for unit tests of the host and the crash engine.

The world: vehicles on the lanes of a ``.net.xml`` (read with ``react_cosim.world.network``),
driving along their route's edges on a fixed lane index. A speed set with ``set_speed`` is taken
at once (as under ``SPEED_NO_CHECKS``); without one a vehicle keeps its speed. A vehicle added at
a step appears at the next ``step()`` without moving (as SUMO inserts it), then advances by
``speed * step`` along its lane (Euler, as SUMO's default). Lane changes happen at the next step.
Collisions: a follower whose front passes the rear of the vehicle ahead on the same lane. There
are no traffic lights or junction-internal lanes. Every command is logged in ``commands``.

Vehicles from the route file of the options (``-r``) depart at their ``depart`` time. Pure.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from react_cosim.sim.adapter import INVALID_DOUBLE, Snapshot
from react_cosim.sim.modes import SPEED_ALL_CHECKS, SpeedCheck
from react_cosim.world import geometry, network
from react_cosim.world.network import Link, TrafficLight

DEFAULT_DIMS = (5.0, 1.8)  # SUMO's DEFAULT_VEHTYPE length and width (m)


@dataclass
class _Vehicle:
    vid: str
    route: list[str]
    vtype: str
    lane: int
    pos_m: float
    speed_mps: float
    edge_index: int = 0
    target_mps: float | None = None
    speed_mode: int = int(SPEED_ALL_CHECKS)
    lc_mode: int = 0
    accel_mps2: float = 0.0
    want_lane: int | None = None


def _option(options: list[str], name: str) -> str | None:
    return options[options.index(name) + 1] if name in options else None


class FakeSim:
    """``FakeSim(options, gui=False, dims=None)``: the same construction as ``SumoSim``."""

    def __init__(self, options: list[str], gui: bool = False, dims: dict[str, tuple[float, float]] | None = None,
                 min_gap_m: float = 2.5):
        self.min_gap_m = min_gap_m
        self.net_path = _option(options, "-n")
        self.dt = float(_option(options, "--step-length") or 1.0)
        self.t = 0.0
        self.lanes = {ln.lane_id: ln for ln in network.lanes(self.net_path)}
        self.dims = dict(dims or {})
        self.vehicles: dict[str, _Vehicle] = {}
        self.pending: list[_Vehicle] = []
        self.departures = self._read_routes(_option(options, "-r"))
        self.commands: list[tuple] = []
        self.closed = False

    def _read_routes(self, path: str | None) -> list[tuple[float, _Vehicle]]:
        if path is None:
            return []
        root = ET.parse(path).getroot()
        routes = {r.get("id"): r.get("edges", "").split() for r in root.iter("route")}
        out = []
        for v in root.iter("vehicle"):
            lane = v.get("departLane", "0")
            speed = v.get("departSpeed", "0")
            route = routes[v.get("route")]
            out.append((float(v.get("depart", "0")), _Vehicle(
                v.get("id", ""), route, v.get("type", "DEFAULT_VEHTYPE"), int(lane) if lane.isdigit() else 0,
                float(v.get("departPos", "0")), self.lanes[f"{route[0]}_0"].max_speed_mps if speed == "max"
                else float(speed))))
        return sorted(out, key=lambda d: d[0])

    # ------------------------------------------------------------------ world queries

    def time_s(self) -> float:
        """Current simulation time (s)."""
        return round(self.t, 9)

    def vehicle_ids(self) -> list[str]:
        """Ids of the vehicles on the road, in insertion order."""
        return list(self.vehicles)

    def waiting_times_s(self) -> dict[str, float]:
        """Standing time per vehicle (s): the fake keeps none, so 0 for each."""
        return {v: 0.0 for v in self.vehicles}

    def _dims(self, v: _Vehicle) -> tuple[float, float]:
        return self.dims.get(v.vid) or self.dims.get(v.vtype) or DEFAULT_DIMS

    def _front_pose(self, v: _Vehicle) -> tuple[float, float, float]:
        shape = self.lanes[self.lane_id(v.vid)].shape
        p0, p1 = geometry.polyline_point_at(shape, [max(0.0, v.pos_m - 0.1), v.pos_m + 0.1])
        x, y = geometry.polyline_point_at(shape, [v.pos_m])[0]
        return float(x), float(y), math.atan2(p1[1] - p0[1], p1[0] - p0[0])

    def snapshot(self) -> Snapshot:
        """Every vehicle's box (N, 5) and speed (N,), as ``SumoSim.snapshot``."""
        ids = list(self.vehicles)
        boxes = np.empty((len(ids), 5))
        for i, vid in enumerate(ids):
            v = self.vehicles[vid]
            length, width = self._dims(v)
            x, y, yaw = self._front_pose(v)
            cx, cy = geometry.front_to_center(x, y, yaw, length)
            boxes[i] = (cx, cy, yaw, length, width)
        return Snapshot(ids, boxes, np.array([self.vehicles[v].speed_mps for v in ids], dtype=float))

    def collisions(self) -> list[tuple[str, str]]:
        """``(follower, leader)`` pairs whose footprints overlap along a lane after the last step."""
        out = []
        for v in self.vehicles.values():
            found = self._ahead(v.vid)
            if found is not None and found[1] < 0.0:
                out.append((v.vid, found[0]))
        return out

    # ------------------------------------------------------------------ vehicle queries

    def lane_id(self, vid: str) -> str:
        """``<edge>_<index>`` of the vehicle's lane."""
        v = self.vehicles[vid]
        return f"{v.route[v.edge_index]}_{v.lane}"

    def lane_index(self, vid: str) -> int:
        """Index of the vehicle's lane on its edge."""
        return self.vehicles[vid].lane

    def lane_pos_m(self, vid: str) -> float:
        """Front bumper from the lane start (m)."""
        return float(self.vehicles[vid].pos_m)

    def road_id(self, vid: str) -> str:
        """The edge the vehicle is on."""
        v = self.vehicles[vid]
        return v.route[v.edge_index]

    def route(self, vid: str) -> tuple[str, ...]:
        """The vehicle's route."""
        return tuple(self.vehicles[vid].route)

    def route_index(self, vid: str) -> int:
        """Index of the current edge in the route."""
        return self.vehicles[vid].edge_index

    def speed_mps(self, vid: str) -> float:
        """Speed (m/s)."""
        return float(self.vehicles[vid].speed_mps)

    def accel_mps2(self, vid: str) -> float:
        """Acceleration in the last step (m/s^2)."""
        return float(self.vehicles[vid].accel_mps2)

    def length_m(self, vid: str) -> float:
        """Vehicle length (m)."""
        return float(self._dims(self.vehicles[vid])[0])

    def next_tls(self, vid: str) -> list[TrafficLight]:
        """No traffic lights in the fake world."""
        return []

    def next_links_raw(self, vid: str) -> list[Link]:
        """The next edges of the route, straight on with priority (no junction-internal lanes)."""
        v = self.vehicles[vid]
        rows = []
        for edge in v.route[v.edge_index + 1:]:
            n = self.edge_lane_count(edge)
            rows.append(Link(f"{edge}_{min(v.lane, n - 1)}", True, True, False, "", "M", "s", 0.0))
        return rows

    def next_links(self, vid: str, lane_id: str, n: int = 3) -> list[Link]:
        """The first ``n`` of ``next_links_raw`` (no junction-internal lanes here)."""
        return self.next_links_raw(vid)[:n]

    def leader(self, vid: str, lookahead_m: float) -> tuple[str, float] | None:
        """The nearest vehicle ahead on the same lane within ``lookahead_m``: ``(id, gap m)``, the
        gap measured as TraCI does, from the follower's front plus its minGap to the leader's rear."""
        found = self._ahead(vid)
        return (found[0], found[1] - self.min_gap_m) if found and found[1] - self.min_gap_m <= lookahead_m else None

    def _ahead(self, vid: str) -> tuple[str, float] | None:
        """The nearest vehicle ahead on the same lane and the bumper-to-bumper gap (m; < 0: overlap)."""
        v = self.vehicles[vid]
        lane = self.lane_id(vid)
        best = None
        for o in self.vehicles.values():
            if o.vid == vid or self.lane_id(o.vid) != lane or o.pos_m < v.pos_m:
                continue
            gap = o.pos_m - self._dims(o)[0] - v.pos_m
            if best is None or gap < best[1]:
                best = (o.vid, gap)
        return best

    def driving_distance_m(self, vid: str, edge: str, pos_m: float, lane: int) -> float:
        """Route distance (m) to ``pos_m`` on ``edge``; INVALID_DOUBLE when not ahead on the route."""
        v = self.vehicles[vid]
        dist = -v.pos_m
        for e in v.route[v.edge_index:]:
            if e == edge:
                d = dist + pos_m
                return d if d >= 0 else INVALID_DOUBLE
            dist += self.lane_length(f"{e}_0")
        return INVALID_DOUBLE

    # ------------------------------------------------------------------ lanes and edges

    def lane_shape(self, lane_id: str) -> tuple:
        """Centre line of a lane as (x, y) tuples."""
        return tuple(map(tuple, self.lanes[lane_id].shape))

    def lane_max_speed(self, lane_id: str) -> float:
        """Speed limit (m/s)."""
        return self.lanes[lane_id].max_speed_mps

    def lane_length(self, lane_id: str) -> float:
        """Length (m)."""
        return self.lanes[lane_id].length_m

    def lane_width_m(self, lane_id: str) -> float:
        """Width (m)."""
        return self.lanes[lane_id].width_m

    def edge_lane_count(self, edge_id: str) -> int:
        """Number of lanes of an edge."""
        return sum(1 for ln in self.lanes.values() if ln.edge_id == edge_id)

    def edge_car_lanes(self, edge_id: str) -> tuple[int, int]:
        """``(lowest, highest)`` index of the edge's lanes that admit passenger cars."""
        idx = [ln.index for ln in self.lanes.values() if ln.edge_id == edge_id]
        ok = [ln.index for ln in self.lanes.values() if ln.edge_id == edge_id and ln.for_cars]
        return (min(ok), max(ok)) if ok else (min(idx, default=0), max(idx, default=0))

    def set_tls_program(self, tls_id: str, program_id: str) -> None:
        """Recorded only: the fake world has no traffic lights."""
        self.commands.append(("tls_program", tls_id, program_id))

    def internal_successor(self, lane_id: str) -> Link | None:
        """No junction-internal lanes in the fake world."""
        return None

    # ------------------------------------------------------------------ commands

    def step(self) -> None:
        """Move every vehicle, insert the pending and departing ones, advance the clock."""
        for v in list(self.vehicles.values()):
            self._move(v)
        self.t += self.dt
        for v in self.pending:
            self.vehicles[v.vid] = v
        self.pending = []
        while self.departures and self.departures[0][0] <= self.t - self.dt + 1e-9:
            v = self.departures.pop(0)[1]
            self.vehicles[v.vid] = v

    def _move(self, v: _Vehicle) -> None:
        if v.want_lane is not None:
            v.lane, v.want_lane = v.want_lane, None
        new = v.speed_mps if v.target_mps is None else max(0.0, v.target_mps)
        v.accel_mps2 = (new - v.speed_mps) / self.dt
        v.speed_mps = new
        v.pos_m += new * self.dt
        while v.pos_m > self.lane_length(self.lane_id(v.vid)):
            if v.edge_index + 1 >= len(v.route):
                del self.vehicles[v.vid]  # arrived
                return
            v.pos_m -= self.lane_length(self.lane_id(v.vid))
            v.edge_index += 1
            v.lane = min(v.lane, self.edge_lane_count(v.route[v.edge_index]) - 1)

    def add_vehicle(self, vid: str, route: list[str], *, vtype: str, lane: int, pos_m: float, speed_mps: float) -> None:
        """Insert a vehicle at the next step."""
        self.commands.append(("add_vehicle", vid, tuple(route), vtype, lane, round(max(0.0, pos_m), 2), speed_mps))
        self.pending.append(_Vehicle(vid, list(route), vtype, lane, round(max(0.0, pos_m), 2), round(speed_mps, 2)))

    def remove(self, vid: str) -> None:
        """Take a vehicle off the road now."""
        self.commands.append(("remove", vid))
        self.vehicles.pop(vid, None)

    def _get(self, vid: str) -> _Vehicle:
        v = self.vehicles.get(vid) or next((p for p in self.pending if p.vid == vid), None)
        if v is None:
            raise KeyError(f"vehicle '{vid}' is not known")
        return v

    def set_speed(self, vid: str, speed_mps: float) -> None:
        """Drive at ``speed_mps`` from the next step on."""
        self.commands.append(("set_speed", vid, speed_mps))
        self._get(vid).target_mps = speed_mps

    def release_speed(self, vid: str) -> None:
        """Forget the set speed (the vehicle keeps its current speed)."""
        self.commands.append(("release_speed", vid))
        self._get(vid).target_mps = None

    def set_speed_mode(self, vid: str, checks: SpeedCheck) -> None:
        """Recorded; the fake world always drives the set speed as is."""
        self.commands.append(("set_speed_mode", vid, int(checks)))
        self._get(vid).speed_mode = int(checks)

    def set_lane_change_mode(self, vid: str, mode: int) -> None:
        """Recorded; the fake world makes no lane changes of its own."""
        self.commands.append(("set_lane_change_mode", vid, int(mode)))
        self._get(vid).lc_mode = int(mode)

    def change_lane(self, vid: str, lane_index: int, duration_s: float) -> None:
        """Move to ``lane_index`` at the next step (when the edge has it)."""
        self.commands.append(("change_lane", vid, lane_index, duration_s))
        v = self._get(vid)
        if 0 <= lane_index < self.edge_lane_count(v.route[v.edge_index]):
            v.want_lane = lane_index

    def set_color(self, vid: str, rgba: tuple[int, int, int, int]) -> None:
        """Recorded."""
        self.commands.append(("set_color", vid, tuple(rgba)))

    def close(self) -> None:
        """Nothing to release."""
        self.closed = True
