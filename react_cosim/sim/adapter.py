"""The SUMO adapter: the only module that imports libsumo (or, for ``--gui``, traci with sumo-gui).

``SumoSim`` starts one simulation in this process with the options the co-simulation relies on
(``docs/architecture.md``): collisions are reported but not resolved (``--collision.action warn``),
junction collisions are checked, a gap below minGap is not a crash (mingap factor 0), vehicles are
never teleported away (``--time-to-teleport -1``) and the random seed is explicit.

It hands out no raw TraCI module: the host and the crash engine read the world through named
queries (``snapshot`` and per-vehicle lookups, units in the names) and change it through named
commands (``add_vehicle``, ``set_speed``, ``set_speed_mode`` with ``modes.SpeedCheck`` flags, ...).
``react_cosim.sim.fake.FakeSim`` offers the same methods without SUMO.
"""
from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from react_cosim.sim.modes import SpeedCheck
from react_cosim.world import geometry, network
from react_cosim.world.network import Link, TrafficLight

INVALID_DOUBLE = -1073741824.0  # libsumo's INVALID_DOUBLE_VALUE
GUI_CONNECT_RETRIES = 8  # TraCI waits about a second per retry for sumo-gui to listen


class GuiError(RuntimeError):
    """sumo-gui could not be started or connected to (one line, for the user)."""


@dataclass(frozen=True)
class Snapshot:
    """Every vehicle now: ``ids`` (N,), ``boxes`` (N, 5) of centre x, y (m), yaw (rad, from +x,
    counter-clockwise), length, width (m), and ``speeds_mps`` (N,)."""

    ids: list[str]
    boxes: np.ndarray
    speeds_mps: np.ndarray


def save_configuration(options: list[str], path: Path) -> None:
    """Write the ``.sumocfg`` of ``options`` with SUMO's own ``--save-configuration`` (nothing runs)."""
    import subprocess  # noqa: PLC0415

    import sumolib  # noqa: PLC0415

    done = subprocess.run([sumolib.checkBinary("sumo"), *options, "--save-configuration", str(path)],
                          capture_output=True, text=True, timeout=60)
    if done.returncode != 0:
        raise OSError(f"sumo --save-configuration {path} failed: {done.stderr.strip()[-300:]}")


def sumo_options(net: Path, step_length_s: float, seed: int, additional: list[Path] | None = None,
                 routes: Path | None = None) -> list[str]:
    """Command-line options for one episode (without the binary name).

    Vehicles added at run time (the crash engine's wrecks) skip insertion checks, so that a wreck
    appears exactly where the scenario puts it; vehicles from the route file keep every check
    (they set ``insertionChecks="all"`` themselves).
    """
    opts = ["-n", str(net), "--step-length", repr(float(step_length_s)), "--seed", str(int(seed)),
            "--collision.action", "warn", "--collision.check-junctions", "true",
            "--collision.mingap-factor", "0", "--time-to-teleport", "-1",
            "--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
            "--insertion-checks", "none", "--begin", "0"]
    if routes:
        opts += ["-r", str(routes)]
    if additional:
        opts += ["--additional-files", ",".join(str(p) for p in additional)]
    return opts


class SumoSim:
    """One running SUMO instance. ``gui=True`` opens sumo-gui through traci instead of libsumo.

    ``dims`` seeds the per-vehicle-id (length, width) cache of ``snapshot``; any other vehicle's size
    is asked once. (The host passes the vehicle type names, as the code before it did; the lookup is
    by vehicle id, so those entries only matter for a vehicle named like a type.)"""

    def __init__(self, options: list[str], gui: bool = False, dims: dict[str, tuple[float, float]] | None = None):
        self.gui = gui
        if gui:
            import sumolib  # noqa: PLC0415 - only for the GUI path
            import traci  # noqa: PLC0415

            self._api = traci
            try:
                with warnings.catch_warnings():  # TraCI warns on every failed connection attempt
                    warnings.simplefilter("ignore")
                    traci.start([sumolib.checkBinary("sumo-gui"), "--start", "true", "--quit-on-end", "true", *options],
                                numRetries=GUI_CONNECT_RETRIES)
            except Exception as exc:  # FatalTraCIError, or sumo-gui exiting before it listens
                raise GuiError(f"sumo-gui did not start: {' '.join(str(exc).split())[:200] or type(exc).__name__}"
                               " (is the display usable? try without --gui)") from None
        else:
            import libsumo  # noqa: PLC0415

            self._api = libsumo
            libsumo.start(["sumo", *options])
        self._veh = self._api.vehicle
        self._dims: dict[str, tuple[float, float]] = dict(dims or {})
        c = self._api.constants
        self._pos, self._angle, self._speed = c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED
        self._snapshot_vars = (self._pos, self._angle, self._speed)
        self._subscribed: set[str] = set()
        self.subscribe_snapshot = gui  # see snapshot(); set it before the first snapshot
        self._closed = False

    # ------------------------------------------------------------------ world queries

    def time_s(self) -> float:
        """Current simulation time (s)."""
        return float(self._api.simulation.getTime())

    def vehicle_ids(self) -> list[str]:
        """Ids of the vehicles on the road, in SUMO's order."""
        return list(self._veh.getIDList())

    def waiting_times_s(self) -> dict[str, float]:
        """How long each vehicle on the road has been standing still (s; SUMO's waiting time, reset when it moves)."""
        return {v: float(self._veh.getWaitingTime(v)) for v in self._veh.getIDList()}

    def snapshot(self) -> Snapshot:
        """Every vehicle's box and speed now (SUMO's front-bumper position turned into the centre),
        in ``getIDList`` order.

        With libsumo the getters are called directly: a subscription there costs more inside
        ``simulationStep`` than it saves (``benchmarks/lockstep_rtf.py`` measures both). Through
        TraCI (``gui``), where every getter is a round trip, the values come from variable
        subscriptions (position, angle, speed; one result set per step), and a vehicle seen for the
        first time is subscribed then. Both give the same values."""
        veh = self._veh
        ids = list(veh.getIDList())
        get_pos, get_angle, get_speed = veh.getPosition, veh.getAngle, veh.getSpeed
        dims, to_yaw, cos, sin = self._dims, geometry.sumo_angle_to_yaw, math.cos, math.sin
        rows, speeds = [], []
        if self.subscribe_snapshot:
            results = veh.getAllSubscriptionResults()
            pos_key, angle_key, speed_key = self._pos, self._angle, self._speed
            reads = []
            for vid in ids:
                r = results.get(vid)
                if not r:  # first seen, or removed during this step: the getters (and a subscription, once)
                    r = {pos_key: get_pos(vid), angle_key: get_angle(vid), speed_key: get_speed(vid)}
                    if vid not in self._subscribed:
                        self._subscribed.add(vid)
                        veh.subscribe(vid, self._snapshot_vars)
                reads.append((r[pos_key], r[angle_key], r[speed_key]))
        else:
            reads = [(get_pos(vid), get_angle(vid), get_speed(vid)) for vid in ids]
        for vid, ((x, y), angle_deg, speed) in zip(ids, reads):
            dim = dims.get(vid)
            if dim is None:
                dim = dims[vid] = (veh.getLength(vid), veh.getWidth(vid))
            length, width = dim
            yaw = to_yaw(angle_deg)
            half = 0.5 * length  # the box centre lies half a length behind the front bumper (geometry.front_to_center)
            rows.append((x - half * cos(yaw), y - half * sin(yaw), yaw, length, width))
            speeds.append(speed)
        boxes = np.array(rows, dtype=float).reshape(-1, 5)
        return Snapshot(ids, boxes, np.array(speeds, dtype=float))

    def collisions(self) -> list[tuple[str, str]]:
        """``(collider, victim)`` of every collision SUMO registered in the last step."""
        return [(c.collider, c.victim) for c in self._api.simulation.getCollisions()]

    # ------------------------------------------------------------------ vehicle queries

    def lane_id(self, vid: str) -> str:
        """The lane the vehicle is on (``:``-prefixed inside a junction)."""
        return self._veh.getLaneID(vid)

    def lane_index(self, vid: str) -> int:
        """Index of the vehicle's lane on its edge (0 = rightmost)."""
        return int(self._veh.getLaneIndex(vid))

    def lane_pos_m(self, vid: str) -> float:
        """Distance of the front bumper from the lane start (m)."""
        return float(self._veh.getLanePosition(vid))

    def road_id(self, vid: str) -> str:
        """The edge the vehicle is on."""
        return self._veh.getRoadID(vid)

    def route(self, vid: str) -> tuple[str, ...]:
        """The vehicle's route (edge ids)."""
        return tuple(self._veh.getRoute(vid))

    def route_index(self, vid: str) -> int:
        """Index of the current edge in the route (-1 before departure)."""
        return int(self._veh.getRouteIndex(vid))

    def speed_mps(self, vid: str) -> float:
        """Speed (m/s)."""
        return float(self._veh.getSpeed(vid))

    def accel_mps2(self, vid: str) -> float:
        """Acceleration in the last step (m/s^2)."""
        return float(self._veh.getAcceleration(vid))

    def length_m(self, vid: str) -> float:
        """Vehicle length (m)."""
        return float(self._veh.getLength(vid))

    def set_tls_program(self, tls_id: str, program_id: str) -> None:
        """Switch a traffic light to one of its programs (``off``: dark)."""
        self._api.trafficlight.setProgram(tls_id, program_id)

    def next_tls(self, vid: str) -> list[TrafficLight]:
        """Traffic lights ahead of the vehicle, nearest first."""
        return [TrafficLight(*t) for t in self._veh.getNextTLS(vid)]

    def next_links_raw(self, vid: str) -> list[Link]:
        """The links ahead of the vehicle as TraCI lists them (without the exit of a junction it is in)."""
        return [Link(*link) for link in self._veh.getNextLinks(vid)]

    def next_links(self, vid: str, lane_id: str, n: int = 3) -> list[Link]:
        """The vehicle's next ``n`` links, starting with the exit of the junction it is in, if any
        (TraCI's getNextLinks skips it)."""
        links = self.next_links_raw(vid)
        if lane_id.startswith(":"):
            succ = self.internal_successor(lane_id)
            if succ and (not links or links[0].lane_id != succ.lane_id):
                links.insert(0, succ)
        return links[:n]

    def leader(self, vid: str, lookahead_m: float) -> tuple[str, float] | None:
        """The vehicle ahead in the same lane within ``lookahead_m``: ``(id, gap m)``, or None."""
        found = self._veh.getLeader(vid, lookahead_m)
        return (found[0], float(found[1])) if found and found[0] else None

    def driving_distance_m(self, vid: str, edge: str, pos_m: float, lane: int) -> float:
        """Route distance from the vehicle to ``pos_m`` on ``edge`` (m; negative or huge when unreachable)."""
        return float(self._veh.getDrivingDistance(vid, edge, pos_m, lane))

    # ------------------------------------------------------------------ lanes and edges (static, cached)

    @functools.lru_cache(maxsize=4096)
    def lane_shape(self, lane_id: str) -> tuple:
        """Centre line of a lane as a tuple of (x, y) points (cached: lanes do not move)."""
        return tuple(self._api.lane.getShape(lane_id))

    @functools.lru_cache(maxsize=4096)
    def lane_max_speed(self, lane_id: str) -> float:
        """Speed limit of a lane (m/s)."""
        return float(self._api.lane.getMaxSpeed(lane_id))

    @functools.lru_cache(maxsize=4096)
    def lane_length(self, lane_id: str) -> float:
        """Length of a lane (m)."""
        return float(self._api.lane.getLength(lane_id))

    @functools.lru_cache(maxsize=4096)
    def lane_width_m(self, lane_id: str) -> float:
        """Width of a lane (m)."""
        return float(self._api.lane.getWidth(lane_id))

    @functools.lru_cache(maxsize=4096)
    def edge_lane_count(self, edge_id: str) -> int:
        """Number of lanes of an edge."""
        return int(self._api.edge.getLaneNumber(edge_id))

    @functools.lru_cache(maxsize=4096)
    def edge_car_lanes(self, edge_id: str) -> tuple[int, int]:
        """``(lowest, highest)`` index of the edge's lanes that admit passenger cars (sidewalks and
        bike lanes excluded); ``(0, n - 1)`` when none is marked so."""
        n = self.edge_lane_count(edge_id)
        ok = [i for i in range(n) if network.vehicle_lane(" ".join(self._api.lane.getAllowed(f"{edge_id}_{i}")),
                                                          " ".join(self._api.lane.getDisallowed(f"{edge_id}_{i}")))]
        return (min(ok), max(ok)) if ok else (0, n - 1)

    @functools.lru_cache(maxsize=4096)
    def internal_successor(self, lane_id: str) -> Link | None:
        """For a junction-internal lane, its link to the next normal lane (no via lane, length 0)."""
        for link in self._api.lane.getLinks(lane_id):
            return Link(link[0], link[1], link[2], link[3], "", link[5], link[6], 0.0)
        return None

    # ------------------------------------------------------------------ commands

    def step(self) -> None:
        """Advance the simulation by one step."""
        self._api.simulationStep()

    def add_vehicle(self, vid: str, route: list[str], *, vtype: str, lane: int, pos_m: float, speed_mps: float) -> None:
        """Insert a vehicle now on its own route ``r_<vid>`` at ``lane`` / ``pos_m`` (m, clipped at 0)."""
        rid = f"r_{vid}"
        self._api.route.add(rid, route)
        self._veh.add(vid, rid, typeID=vtype, depart="now", departLane=str(lane),
                      departPos=f"{max(0.0, pos_m):.2f}", departSpeed=f"{speed_mps:.2f}")

    def remove(self, vid: str) -> None:
        """Take a vehicle off the road (its snapshot subscription first, on the TraCI path: SUMO would
        look it up after the removal; a vehicle later added under the same id is subscribed again)."""
        if vid in self._subscribed:
            self._veh.unsubscribe(vid)
            self._subscribed.discard(vid)
        self._veh.remove(vid)

    def set_speed(self, vid: str, speed_mps: float) -> None:
        """Hold the vehicle at ``speed_mps`` (subject to its speed mode) until released."""
        self._veh.setSpeed(vid, speed_mps)

    def release_speed(self, vid: str) -> None:
        """Hand the speed back to SUMO's car-following model."""
        self._veh.setSpeed(vid, -1)

    def set_speed_mode(self, vid: str, checks: SpeedCheck) -> None:
        """Which checks SUMO applies to speeds set through ``set_speed`` (``modes.SpeedCheck`` flags)."""
        self._veh.setSpeedMode(vid, int(checks))

    def set_lane_change_mode(self, vid: str, mode: int) -> None:
        """A lane-change mode built with ``modes.lane_change_mode`` (or one of its named constants)."""
        self._veh.setLaneChangeMode(vid, int(mode))

    def change_lane(self, vid: str, lane_index: int, duration_s: float) -> None:
        """Ask for a change to ``lane_index`` of the current edge, held for ``duration_s``."""
        self._veh.changeLane(vid, lane_index, duration_s)

    def set_color(self, vid: str, rgba: tuple[int, int, int, int]) -> None:
        """Colour in sumo-gui."""
        self._veh.setColor(vid, rgba)

    def close(self) -> None:
        """End the simulation (idempotent)."""
        if not self._closed:
            self._closed = True
            try:
                self._api.close()
            except Exception:
                pass
            for cached in (self.lane_shape, self.lane_max_speed, self.lane_length, self.lane_width_m,
                           self.edge_lane_count, self.edge_car_lanes, self.internal_successor):
                cached.cache_clear()
