"""The sim host: owns SUMO for one episode at a time and runs the lockstep loop.

Each step (DESIGN.md section 2): the crash engine acts, the host builds every active ego's
onboard view (state, path ahead on its route, the road users its sensors see with range and line
of sight, next traffic light and speed limits), sends it through an ``EgoLink`` and waits, bounded
in wall time, for that ego's plan for *this* step; it then makes the ego drive the plan (speed of
the plan at the next step), steps SUMO, and records collisions and clearances. Results depend only
on scenario and seed, never on machine speed.
"""
from __future__ import annotations

import functools
import math
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from . import conditions as conditions_mod
from . import geometry, lanepath, messages, netinfo, signing
from .attackers import RogueStation
from .channel import Channel
from .crash_engine import SPEED_MODE_NONE, CrashEngine
from .demand import VTYPE_PARAMS, background_departures
from .scenario import Ego, Scenario
from .seeds import rng_for
from .sumo_adapter import SumoSim, sumo_options

EGO_LC_MODE = 0b011000000001   # strategic lane changes only (no overtaking), safe TraCI requests
PATH_AHEAD_EXTRA_M = 30.0
TLS_LOOKAHEAD_M = 150.0
LIMIT_LOOKAHEAD_M = 150.0
CLEARANCE_RADIUS_M = 60.0
WRECK_HOLD_S = 1e6
FRAMEWISE_M = 5.0
LANE_CHANGE_LOOKAHEAD_S = 2.0


class RoleFailure(Exception):
    """A participant process (ego or RSU) died or did not answer in time; the episode is failed."""

    def __init__(self, pid, message: str):
        super().__init__(message)
        self.pid = pid


class EgoLink(Protocol):
    """How the host talks to the ego planners (Zenoh processes, or in-process for benchmarks)."""

    def start_episode(self, pid: tuple[str, str], msg: dict) -> None: ...

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float) -> dict: ...

    def end_episode(self, pid: tuple[str, str], seed: int, reason: str) -> None: ...


@dataclass
class EgoRecord:
    """Per-ego outcome of one episode (one row of episodes.csv)."""

    ego_id: str
    departed_s: float | None = None
    done: bool = False
    collided: bool = False
    collision_time_s: float | None = None
    collision_with: str = ""
    arrived: bool = False
    arrival_time_s: float | None = None
    min_clearance_m: float = math.inf
    tracking_err_sum_m: float = 0.0
    tracking_n: int = 0
    plan: np.ndarray | None = None
    v2x: dict = field(default_factory=dict)
    closest_hazard_m: float = math.inf
    closest_hazard_s: float | None = None
    react: dict = field(default_factory=dict)
    wall_ms: list = field(default_factory=list)  # wall time of each REACT query (ms; not deterministic)
    progress_m: float = 0.0
    accident_frames: int = 0
    framewise_collision_frames: int = 0
    mcd_sum_m: float = 0.0
    mcd_n: int = 0

    @property
    def alert_lead_time_s(self) -> float | None:
        """First valid alert to the closest approach to the hazard (s); None without both."""
        first = self.v2x.get("first_valid_t_s")
        if first is None or self.closest_hazard_s is None or first > self.closest_hazard_s:
            return None
        return round(self.closest_hazard_s - first, 3)


@dataclass
class EpisodeResult:
    scenario: str
    seed: int
    planner: str
    incidents: bool
    status: str
    message: str
    sim_time_s: float
    wall_time_s: float
    egos: list[EgoRecord] = field(default_factory=list)
    collisions: list[tuple[float, str, str]] = field(default_factory=list)
    log: list[tuple[float, str]] = field(default_factory=list)
    v2x_links: dict = field(default_factory=dict)  # receiver -> {"rsu": totals, "attack": totals}
    attacks_sent: int = 0
    failed_pid: tuple | None = None


@functools.lru_cache(maxsize=8)
def load_buildings(path: Path | None) -> np.ndarray:
    """Building outlines from a SUMO polygon file as (E, 2, 2) edges (empty when none; cached)."""
    if path is None:
        return np.zeros((0, 2, 2))
    edges = []
    for poly in ET.parse(path).getroot().iter("poly"):
        if poly.get("type", "building") != "building":
            continue
        pts = np.asarray([[float(v) for v in p.split(",")[:2]] for p in poly.get("shape", "").split()])
        if len(pts) >= 3:
            edges.append(geometry.polygon_edges(pts))
    return np.concatenate(edges) if edges else np.zeros((0, 2, 2))


def routes_xml(scenario: Scenario, seed: int, cond) -> str:
    """SUMO route file of one episode: vehicle types, background demand, actors and egos.

    Every vehicle here keeps SUMO's insertion checks (``insertionChecks="all"``).
    """
    rows = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>"]
    for name, (length, width, vmax, acc, dec, edec, gap, shape) in VTYPE_PARAMS.items():
        decel = min(dec, cond.background_decel_mps2) if name != "ego" else dec
        color = ' color="220,30,30"' if name == "ego" else ""
        if name in ("van", "truck"):
            color += ' speedFactor="1.0" speedDev="0"'  # professional drivers keep to the limit
        rows.append(f'    <vType id="{name}" length="{length}" width="{width}" maxSpeed="{vmax}" accel="{acc}" '
                    f'decel="{decel}" emergencyDecel="{edec}" minGap="{gap}" guiShape="{shape}"{color}/>')
    for f in scenario.flows:
        rows.append(f'    <route id="route_{f.flow_id}" edges="{" ".join(f.route)}"/>')
    for a in scenario.actors:
        rows.append(f'    <route id="route_{a.actor_id}" edges="{" ".join(a.route)}"/>')
    for e in scenario.egos:
        rows.append(f'    <route id="route_{e.ego_id}" edges="{" ".join(e.route)}"/>')
    vehicles = []
    for d in background_departures(scenario, seed, scenario.step_length_s):
        vehicles.append((d.depart_s, f'    <vehicle id="{d.vehicle_id}" type="{d.vtype}" route="route_{d.flow_id}" '
                         f'depart="{d.depart_s!r}" departLane="{d.depart_lane}" departSpeed="max" insertionChecks="all"/>'))
    for a in scenario.actors:
        vehicles.append((a.depart_s, f'    <vehicle id="{a.actor_id}" type="{a.vtype}" route="route_{a.actor_id}" '
                         f'depart="{a.depart_s!r}" departLane="{a.depart_lane}" departPos="{a.depart_pos_m!r}" '
                         f'departSpeed="{a.depart_speed_mps!r}" insertionChecks="all" color="60,60,200"/>'))
    for e in scenario.egos:
        vehicles.append((e.depart_s, f'    <vehicle id="{e.ego_id}" type="ego" route="route_{e.ego_id}" '
                         f'depart="{e.depart_s!r}" departLane="{e.depart_lane}" departPos="{e.depart_pos_m!r}" '
                         f'departSpeed="{e.depart_speed_mps!r}" insertionChecks="all"/>'))
    vehicles.sort(key=lambda v: v[0])
    rows.extend(v[1] for v in vehicles)
    rows.append("</routes>")
    return "\n".join(rows) + "\n"


def rsu_key_seed(scenario: Scenario, rsu) -> bytes:
    """The RSU's private key seed: from its key file, or derived from scenario name and id."""
    if rsu.key_file is not None:
        return signing.private_seed_of(signing.load_private_key_file(rsu.key_file))
    return signing.derive_private_seed(f"{scenario.name}:{rsu.rsu_id}")


def trusted_keys(scenario: Scenario) -> dict[str, str]:
    """RSU name -> public key (hex) that the egos trust."""
    names = scenario.v2x.trusted if scenario.v2x.trusted is not None else [r.rsu_id for r in scenario.rsus]
    by_id = {r.rsu_id: r for r in scenario.rsus}
    return {n: signing.public_hex(signing.private_key(rsu_key_seed(scenario, by_id[n]))) for n in names}


def route_offsets(scenario: Scenario, route: tuple[str, ...]) -> list[list]:
    """``[[edge, offset_m], ...]``: arc length (m) from the route start to each edge's start,
    counting the junction between consecutive edges as the straight gap between their lanes."""
    net = netinfo.load(netinfo.network_path(scenario.network))
    out, pos = [], 0.0
    for i, e in enumerate(route):
        out.append([e, round(pos, 3)])
        pos += net.edges[e].length_m
        if i + 1 < len(route):
            a, b = net.edges[e].lane0_shape, net.edges[route[i + 1]].lane0_shape
            if a and b:
                pos += math.hypot(b[0][0] - a[-1][0], b[0][1] - a[-1][1])
    return out


def rsu_episode_message(scenario: Scenario, rsu, seed: int) -> dict:
    d = rsu.detection
    return messages.make("rsu_episode", rsu_id=rsu.rsu_id, seed=seed, station_id=rsu.station_id, x_m=rsu.x_m,
                         y_m=rsu.y_m, z_m=rsu.height_m, heading_rad=rsu.heading_rad,
                         repeat_interval_s=rsu.repeat_interval_s, validity_s=rsu.validity_s,
                         relevance_distance_m=rsu.relevance_distance_m, step_length_s=scenario.step_length_s,
                         detection={"stationary_delay_s": d.stationary_delay_s, "delay_s": d.delay_s,
                                    "miss_prob": d.miss_prob, "false_alarm_per_min": d.false_alarm_per_min,
                                    "conflict_ttc_s": d.conflict_ttc_s},
                         key_seed_hex=rsu_key_seed(scenario, rsu).hex())


def episode_message(scenario: Scenario, ego: Ego, seed: int, planner: str | None = None,
                    latency_s: float | None = None, dump_dir: str | None = None, vlm: dict | None = None,
                    record: dict | None = None) -> dict:
    """The ``episode`` message for one ego: planner settings, this seed's driver noise, its route
    (for alert validation), the trusted RSU keys and the validation settings. ``vlm`` overrides the
    scenario's ``planner.vlm`` options; ``record`` (``{"dir", "every_steps", "label"}``) makes the ego write
    its REACT queries as training samples (``react-cosim dataset``)."""
    cond = conditions_mod.get(scenario.conditions)
    driver = cond.sample_driver(rng_for(seed, f"driver:{ego.ego_id}"))
    p = ego.planner
    return messages.make("episode", ego_id=ego.ego_id, seed=seed, step_length_s=scenario.step_length_s,
                         sensing_range_m=cond.sensing_range_m,
                         planner={"name": planner or p.name, "desired_speed_mps": p.desired_speed_mps,
                                  "time_headway_s": p.time_headway_s, "min_gap_m": p.min_gap_m,
                                  "max_accel_mps2": p.max_accel_mps2, "comfort_decel_mps2": p.comfort_decel_mps2,
                                  "horizon_s": p.horizon_s,
                                  "latency_s": latency_s if latency_s is not None else p.latency_s,
                                  "vlm": {**p.vlm, **(vlm or {})}, "record": record},
                         driver={"reaction_time_s": driver.reaction_time_s,
                                 "brake_limit_mps2": driver.brake_limit_mps2,
                                 "accel_noise_std_mps2": driver.accel_noise_std_mps2},
                         route=route_offsets(scenario, ego.route), trusted_keys=trusted_keys(scenario),
                         v2x={"max_age_s": scenario.v2x.max_age_s, "delta_t_s": scenario.v2x.delta_t_s,
                              "lookahead_m": scenario.v2x.lookahead_m},
                         scenario=scenario.name, network=str(scenario.network),
                         buildings=str(scenario.buildings) if scenario.buildings else None, dump_dir=dump_dir)


class Episode:
    """One scenario x seed run. ``run()`` returns an EpisodeResult."""

    def __init__(self, scenario: Scenario, seed: int, link: EgoLink, *, incidents: bool = True,
                 planner: str | None = None, gui: bool = False, progress=None, buildings: np.ndarray | None = None,
                 latency_s: float | None = None, dump_dir: str | None = None, vlm: dict | None = None,
                 record: dict | None = None):
        self.sc = scenario
        self.vlm = vlm
        self.record = record
        self.seed = seed
        self.link = link
        self.incidents = incidents
        self.planner_override = planner
        self.planner = planner or (scenario.egos[0].planner.name if scenario.egos else "nominal")
        self.latency_s = latency_s
        self.dump_dir = dump_dir
        self.gui = gui
        self.progress = progress
        self.cond = conditions_mod.get(scenario.conditions)
        self.buildings = load_buildings(scenario.buildings) if buildings is None else buildings
        self.ego_ids = [e.ego_id for e in scenario.egos]
        self.records = {e: EgoRecord(e) for e in self.ego_ids}
        self.dims: dict[str, tuple[float, float]] = {}
        self.pairs_seen: set[frozenset] = set()
        self.collisions: list[tuple[float, str, str]] = []
        self.new_pairs: list[tuple[str, str]] = []
        self.channel = Channel(scenario.channel, seed)
        names = list(trusted_keys(scenario)) if scenario.rsus else []
        self.attackers = [RogueStation(a, seed, names, rng_for(seed, f"attacker:{a.attacker_id}"))
                          for a in scenario.attackers]
        self.route_offsets = {e.ego_id: route_offsets(scenario, e.route) for e in scenario.egos}

    # ------------------------------------------------------------------ setup

    def _setup(self) -> None:
        sc = self.sc
        add = [sc.buildings] if (sc.buildings and self.gui) else None
        self._tmp = tempfile.TemporaryDirectory(prefix="react_cosim_")
        routes = Path(self._tmp.name) / "episode.rou.xml"
        routes.write_text(routes_xml(sc, self.seed, self.cond), encoding="utf-8")
        self.sim = SumoSim(sumo_options(sc.network, sc.step_length_s, self.seed, add, routes), gui=self.gui)
        self.api = self.sim.api
        for name, params in VTYPE_PARAMS.items():
            self.dims[name] = (params[0], params[1])
        self.actor_lc = {a.actor_id: a.lane_changes for a in sc.actors}
        self.crash = CrashEngine(self.api, sc, rng_for(self.seed, "incidents"), self.sim.lane_shape, enabled=self.incidents,
                                 next_links=self.sim.next_links)
        for r in sc.rsus:
            self.link.start_episode(("rsu", r.rsu_id), rsu_episode_message(sc, r, self.seed))
        for e in sc.egos:
            self.link.start_episode(("ego", e.ego_id), episode_message(sc, e, self.seed, self.planner_override,
                                                                       self.latency_s, self.dump_dir, self.vlm,
                                                                       self.record))

    # ------------------------------------------------------------------ world state

    def _snapshot(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """All vehicles now: ids, boxes (N, 5) and speeds (N,)."""
        veh = self.api.vehicle
        ids = list(veh.getIDList())
        boxes = np.empty((len(ids), 5))
        speeds = np.empty(len(ids))
        for i, vid in enumerate(ids):
            if vid not in self.dims:
                self.dims[vid] = (veh.getLength(vid), veh.getWidth(vid))
            length, width = self.dims[vid]
            x, y = veh.getPosition(vid)
            yaw = geometry.sumo_angle_to_yaw(veh.getAngle(vid))
            cx, cy = geometry.front_to_center(x, y, yaw, length)
            boxes[i] = (cx, cy, yaw, length, width)
            speeds[i] = veh.getSpeed(vid)
        return ids, boxes, speeds

    def _path_ahead(self, links, lane_id: str, lane_pos: float, ahead_m: float) -> list[list[float]]:
        """Centre line from the front bumper along the next links, sampled every ~2 m (P, 2)."""
        pts = lanepath.sample_ahead(lanepath.lane_chain(self.sim.lane_shape, lane_id, links), lane_pos, ahead_m)
        return [[round(float(x), 3), round(float(y), 3)] for x, y in pts]

    def _limits(self, links, lane_id: str, lane_pos: float) -> list[list[float]]:
        """Upcoming speed limits ``[dist_m, speed_mps]`` (junction internal lanes, next lanes)."""
        out = []
        dist = self.sim.lane_length(lane_id) - lane_pos
        for link in links:
            if dist > LIMIT_LOOKAHEAD_M:
                break
            if link[4]:
                out.append([round(max(dist, 0.0), 3), self.sim.lane_max_speed(link[4])])
                dist += self.sim.lane_length(link[4])
            out.append([round(max(dist, 0.0), 3), self.sim.lane_max_speed(link[0])])
            dist += self.sim.lane_length(link[0])
        return out

    def _route_pos(self, ego_id: str, lane_id: str, lane_pos: float) -> tuple[int, float]:
        """(route index, arc length from the route start of the front bumper, m)."""
        idx = int(self.api.vehicle.getRouteIndex(ego_id))
        offs = self.route_offsets[ego_id]
        idx = min(max(idx, 0), len(offs) - 1)
        if lane_id.startswith(":"):
            base = offs[idx + 1][1] if idx + 1 < len(offs) else offs[idx][1]
            return idx, round(base - max(0.0, self.sim.lane_length(lane_id) - lane_pos), 3)
        return idx, round(offs[idx][1] + lane_pos, 3)

    def _sensor(self, step: int, t_s: float, ego_id: str, i: int, ids, boxes, speeds, alerts: list) -> dict:
        veh = self.api.vehicle
        box = boxes[i]
        lane_id = veh.getLaneID(ego_id)
        lane_pos = veh.getLanePosition(ego_id)
        links = self.sim.next_links(ego_id, lane_id)  # queried once per step, used for path and limits
        rng_m = self.cond.sensing_range_m
        eye = box[:2] + 0.3 * box[3] * np.array([math.cos(box[2]), math.sin(box[2])])
        near = np.nonzero(np.linalg.norm(boxes[:, :2] - eye, axis=1) <= rng_m + 20.0)[0]
        near = near[near != i]
        visible = []
        if len(near):
            mask = geometry.visible_targets(eye, boxes[near], rng_m, self.buildings)
            for j in near[mask]:
                b = boxes[j]
                visible.append([ids[j], round(float(b[0]), 3), round(float(b[1]), 3), round(float(b[2]), 5),
                                float(b[3]), float(b[4]), round(float(speeds[j]), 3)])
        tls = None
        for tl in veh.getNextTLS(ego_id):
            if tl[2] <= TLS_LOOKAHEAD_M:
                tls = [round(float(tl[2]), 3), tl[3]]
            break
        lane_index = int(veh.getLaneIndex(ego_id))
        ego = {"x_m": round(float(box[0]), 3), "y_m": round(float(box[1]), 3), "yaw_rad": round(float(box[2]), 5),
               "speed_mps": round(float(speeds[i]), 4), "accel_mps2": round(float(veh.getAcceleration(ego_id)), 4),
               "length_m": float(box[3]), "width_m": float(box[4]), "lane_id": lane_id,
               "lane_index": lane_index, "lane_pos_m": round(float(lane_pos), 3),
               "speed_limit_mps": self.sim.lane_max_speed(lane_id), **self._lanes_beside(ego_id, lane_id, lane_index)}
        route_index, route_pos = self._route_pos(ego_id, lane_id, lane_pos)
        return messages.make("sensor", ego_id=ego_id, seed=self.seed, step=step, t_s=round(t_s, 6), ego=ego,
                             path=self._path_ahead(links, lane_id, lane_pos, rng_m + PATH_AHEAD_EXTRA_M),
                             visible=visible, tls=tls, limits=self._limits(links, lane_id, lane_pos),
                             alerts=[a.decode("utf-8", "surrogateescape") for a in alerts],
                             route_index=route_index, route_pos_m=route_pos)

    def _lanes_beside(self, ego_id: str, lane_id: str, idx: int) -> dict:
        """Width of the ego's lane and how many lanes of its edge lie left / right of it (0 inside
        a junction)."""
        width = float(self.api.lane.getWidth(lane_id))
        if lane_id.startswith(":"):
            return {"lane_width_m": width, "lanes_left": 0, "lanes_right": 0}
        n = int(self.api.edge.getLaneNumber(self.api.vehicle.getRoadID(ego_id)))
        return {"lane_width_m": width, "lanes_left": n - 1 - idx, "lanes_right": idx}

    def _rsu_obs(self, step: int, t_s: float, rsu, ids, boxes, speeds) -> dict:
        """What one RSU senses: road users within its sensing radius and new collisions there."""
        veh = self.api.vehicle
        d = np.hypot(boxes[:, 0] - rsu.x_m, boxes[:, 1] - rsu.y_m)
        rows, inside = [], set()
        for j in np.nonzero(d <= rsu.sensing_radius_m)[0]:
            vid = ids[j]
            inside.add(vid)
            lane_id = veh.getLaneID(vid)
            edge, pos = veh.getRoadID(vid), veh.getLanePosition(vid)
            if edge.startswith(":"):
                route, ri = veh.getRoute(vid), veh.getRouteIndex(vid)
                edge, pos = (route[ri + 1], 0.0) if 0 <= ri + 1 < len(route) else (edge, pos)
            tls = veh.getNextTLS(vid)
            nxt = veh.getNextLinks(vid)[:1]  # turn indicator and right of way at the next junction
            b = boxes[j]
            rows.append([vid, round(float(b[0]), 3), round(float(b[1]), 3), round(float(b[2]), 5), float(b[3]),
                         float(b[4]), round(float(speeds[j]), 3), edge, int(veh.getLaneIndex(vid)), round(float(pos), 3),
                         round(float(tls[0][2]), 3) if tls else None, tls[0][3] if tls else None, lane_id,
                         nxt[0][6] if nxt else None, nxt[0][5] if nxt else None,
                         0.0 if lane_id.startswith(":") else round(self.sim.lane_length(lane_id) - float(pos), 3)])
        cols = [[a, b] for a, b in self.new_pairs if a in inside or b in inside]
        return messages.make("rsu_obs", rsu_id=rsu.rsu_id, seed=self.seed, step=step, t_s=round(t_s, 6),
                             vehicles=rows, collisions=cols)

    def _broadcast(self, t_s: float, sender: str, xy: tuple[float, float], range_m: float, payloads: list[bytes],
                   index: dict, boxes: np.ndarray) -> None:
        """Send payloads from a transmitter to every ego on the road, through the channel model."""
        for e in self.ego_ids:
            if e not in index or self.records[e].done:
                continue
            b = boxes[index[e]]
            dist = math.hypot(b[0] - xy[0], b[1] - xy[1])
            for p in payloads:
                self.channel.transmit(t_s, sender, e, dist, range_m, p)

    # ------------------------------------------------------------------ plans

    def _drive(self, ego_id: str, plan: list, t_s: float, box: np.ndarray, path: list | None = None) -> None:
        """Make SUMO drive the plan: the plan's speed at the next step; for a REACT-fused plan
        (``path`` given) also its lateral offset, as a lane change."""
        rec = self.records[ego_id]
        t_next = t_s + self.sc.step_length_s
        wp = np.asarray(plan, dtype=float)
        v_cmd = float(np.interp(t_next, wp[:, 0], wp[:, 3]))
        self.api.vehicle.setSpeed(ego_id, max(0.0, v_cmd))
        if path is not None:
            self._lateral(ego_id, wp, t_s, np.asarray(path, dtype=float))
        if rec.plan is not None:
            prev = rec.plan
            if prev[0, 0] - 1e-9 <= t_s <= prev[-1, 0]:
                px, py = np.interp(t_s, prev[:, 0], prev[:, 1]), np.interp(t_s, prev[:, 0], prev[:, 2])
                rec.tracking_err_sum_m += float(math.hypot(px - box[0], py - box[1]))
                rec.tracking_n += 1
        rec.plan = wp

    def _lateral(self, ego_id: str, wp: np.ndarray, t_s: float, path: np.ndarray) -> None:
        """Follow the plan's lateral offset: request a lane change when the planned position one
        second ahead lies beyond half a lane width from the ego's path (its lane's centre line)."""
        veh = self.api.vehicle
        lane_id = veh.getLaneID(ego_id)
        if lane_id.startswith(":"):
            return
        t_look = min(t_s + LANE_CHANGE_LOOKAHEAD_S, float(wp[-1, 0]))
        target = np.array([[np.interp(t_look, wp[:, 0], wp[:, 1]), np.interp(t_look, wp[:, 0], wp[:, 2])]])
        if len(path) < 2:
            return
        _, lat = geometry.polyline_project(path, target)
        width = float(self.api.lane.getWidth(lane_id))
        if abs(lat[0]) > 0.5 * width:
            idx = int(veh.getLaneIndex(ego_id)) + (1 if lat[0] > 0 else -1)
            n_lanes = int(self.api.edge.getLaneNumber(veh.getRoadID(ego_id)))
            if 0 <= idx < n_lanes:
                veh.changeLane(ego_id, idx, 2.0)

    # ------------------------------------------------------------------ loop

    def run(self) -> EpisodeResult:
        wall0 = time.perf_counter()
        status, message, failed_pid = "ok", "", None
        t_s = 0.0
        try:
            self._setup()
            t_s = self._loop()
        except RoleFailure as exc:
            status, message, failed_pid = "failed", str(exc), exc.pid
            t_s = self.api.simulation.getTime() if hasattr(self, "api") else 0.0
        finally:
            if hasattr(self, "sim"):
                self.sim.close()
            if hasattr(self, "_tmp"):
                self._tmp.cleanup()
        for e in self.ego_ids:
            rec = self.records[e]
            if not rec.done and status == "ok":
                try:
                    self.link.end_episode(("ego", e), self.seed, "episode over")
                except Exception:
                    pass
        return EpisodeResult(scenario=self.sc.name, seed=self.seed, planner=self.planner, incidents=self.incidents,
                             status=status, message=message, sim_time_s=round(t_s, 6),
                             wall_time_s=time.perf_counter() - wall0, egos=[self.records[e] for e in self.ego_ids],
                             collisions=self.collisions, log=self.crash.log if hasattr(self, "crash") else [],
                             failed_pid=failed_pid, v2x_links=self._v2x_totals(), attacks_sent=sum(sum(a.sent.values()) for a in self.attackers))

    def _v2x_totals(self) -> dict:
        rsu_ids = {r.rsu_id for r in self.sc.rsus}
        att_ids = {a.attacker_id for a in self.sc.attackers}
        return {e: {"rsu": self.channel.totals(rsu_ids, e), "attack": self.channel.totals(att_ids, e)}
                for e in self.ego_ids}

    def _loop(self) -> float:
        api, sc = self.api, self.sc
        dt = sc.step_length_s
        t_s = 0.0
        for step in range(sc.steps):
            t_s = round(step * dt, 6)
            self.crash.before_step(t_s, set(api.vehicle.getIDList()))
            ids, boxes, speeds = self._snapshot()
            present = set(ids)
            index = {vid: i for i, vid in enumerate(ids)}
            delivered = self.channel.due(t_s, {e for e in self.ego_ids if e in present and not self.records[e].done})
            outgoing = {("rsu", r.rsu_id): self._rsu_obs(step, t_s, r, ids, boxes, speeds) for r in sc.rsus}
            for e in self.ego_ids:
                rec = self.records[e]
                if rec.done:
                    continue
                if e in present:
                    if rec.departed_s is None:
                        rec.departed_s = t_s
                        api.vehicle.setSpeedMode(e, SPEED_MODE_NONE)
                        api.vehicle.setLaneChangeMode(e, EGO_LC_MODE)
                    self._clearance(e, index[e], boxes)
                    self._hazard_distance(t_s, e, index[e], index, boxes)
                    outgoing[("ego", e)] = self._sensor(step, t_s, e, index[e], ids, boxes, speeds, delivered.get(e, []))
                elif rec.departed_s is not None:
                    rec.done, rec.arrived, rec.arrival_time_s = True, True, t_s
                    self.link.end_episode(("ego", e), self.seed, "arrived")
            for a in [a for a in self.actor_lc if a in present]:
                if not self.actor_lc.pop(a):
                    api.vehicle.setLaneChangeMode(a, 0)
            if outgoing:
                replies = self.link.exchange(outgoing, self.seed, step, sc.sim.reply_timeout_s)
                self._v2x_step(t_s, replies, index, boxes)
                for (role, pid), reply in replies.items():
                    if role == "ego":
                        rec = self.records[pid]
                        rec.v2x, rec.react = reply["v2x"], reply["react"]
                        rec.wall_ms.extend(float(w) for w in rec.react.get("wall_ms_new", ()))
                        rec.progress_m = float(outgoing[(role, pid)]["route_pos_m"])
                        self._frame_metrics(pid, index[pid], reply["waypoints"], t_s, boxes, speeds)
                        self._drive(pid, reply["waypoints"], t_s, boxes[index[pid]],
                                    outgoing[(role, pid)]["path"] if rec.react.get("fused_now") else None)
            if sc.sim.stop_when_egos_done and all(self.records[e].done for e in self.ego_ids):
                break
            api.simulationStep()
            self._collisions(round((step + 1) * dt, 6))
            if self.progress:
                self.progress(step + 1, sc.steps)
        return round(api.simulation.getTime(), 6)

    def _v2x_step(self, t_s: float, replies: dict, index: dict, boxes: np.ndarray) -> None:
        """Put this step's RSU alerts and attacker transmissions on the channel."""
        for r in self.sc.rsus:
            reply = replies.get(("rsu", r.rsu_id))
            if not reply or not reply["alerts"]:
                continue
            payloads = [a.encode("utf-8") for a in reply["alerts"]]
            self._broadcast(t_s, r.rsu_id, (r.x_m, r.y_m), r.comm_range_m, payloads, index, boxes)
            for att in self.attackers:
                if math.hypot(att.spec.x_m - r.x_m, att.spec.y_m - r.y_m) <= r.comm_range_m:
                    for p in payloads:
                        att.capture(t_s, p)
        for att in self.attackers:
            target = next((boxes[index[e], :2] for e in self.ego_ids if e in index), None)
            if target is None:
                continue
            sent = att.step(t_s, (float(target[0]), float(target[1])))
            if sent:
                self._broadcast(t_s, att.spec.attacker_id, (att.spec.x_m, att.spec.y_m), att.spec.comm_range_m,
                                [p for _, p in sent], index, boxes)

    def _frame_metrics(self, ego_id: str, i: int, plan: list, t_s: float, boxes: np.ndarray, speeds: np.ndarray) -> None:
        """In accident-related frames (an incident is active): the paper's frame-wise collision
        (ego centre within FRAMEWISE_M of another vehicle's centre, ``eq:collision2``) and MCD
        (``eq:mcd_overall``: minimum over the plan's horizon of the distance from the planned ego
        centre to every other vehicle, extrapolated at constant velocity)."""
        if not self.crash.active_hazards():
            return
        rec = self.records[ego_id]
        others = np.arange(len(boxes)) != i
        if not others.any():
            return
        rec.accident_frames += 1
        d_now = np.hypot(boxes[others, 0] - boxes[i, 0], boxes[others, 1] - boxes[i, 1])
        rec.framewise_collision_frames += int(d_now.min() < FRAMEWISE_M)
        near = np.nonzero(others & (np.hypot(boxes[:, 0] - boxes[i, 0], boxes[:, 1] - boxes[i, 1]) < 120.0))[0]
        if len(near):
            wp = np.asarray(plan, dtype=float)
            dtt = (wp[:, 0] - t_s)[:, None]
            ox = boxes[near, 0][None, :] + speeds[near][None, :] * np.cos(boxes[near, 2])[None, :] * dtt
            oy = boxes[near, 1][None, :] + speeds[near][None, :] * np.sin(boxes[near, 2])[None, :] * dtt
            rec.mcd_sum_m += float(np.hypot(ox - wp[:, 1:2], oy - wp[:, 2:3]).min())
            rec.mcd_n += 1

    def _hazard_distance(self, t_s: float, ego_id: str, i: int, index: dict, boxes: np.ndarray) -> None:
        """Track the ego's closest approach (m, s) to the vehicles of triggered incidents."""
        rec = self.records[ego_id]
        hazard = [index[v] for v in self.crash.wreck_release_s if v in index and v != ego_id]
        if not hazard:
            return
        d = float(geometry.box_clearance(boxes[i], boxes[hazard]).min())
        if d < rec.closest_hazard_m - 1e-9:
            rec.closest_hazard_m, rec.closest_hazard_s = d, t_s

    def _clearance(self, ego_id: str, i: int, boxes: np.ndarray) -> None:
        rec = self.records[ego_id]
        d = np.linalg.norm(boxes[:, :2] - boxes[i, :2], axis=1)
        near = np.nonzero((d <= CLEARANCE_RADIUS_M) & (np.arange(len(boxes)) != i))[0]
        if len(near):
            rec.min_clearance_m = min(rec.min_clearance_m, float(geometry.box_clearance(boxes[i], boxes[near]).min()))

    def _collisions(self, t_s: float) -> None:
        pairs = self.new_pairs = []
        for c in self.api.simulation.getCollisions():
            key = frozenset((c.collider, c.victim))
            if key in self.pairs_seen:
                continue
            self.pairs_seen.add(key)
            pairs.append((c.collider, c.victim))
            self.collisions.append((t_s, c.collider, c.victim))
        self.crash.after_step(t_s, pairs)
        for a, b in pairs:
            for ego, other in ((a, b), (b, a)):
                rec = self.records.get(ego)
                if rec is not None and not rec.collided:
                    rec.collided, rec.collision_time_s, rec.collision_with = True, t_s, other
                    rec.min_clearance_m = 0.0
                    if other in self.crash.wreck_release_s:
                        rec.closest_hazard_m, rec.closest_hazard_s = 0.0, t_s
                    rec.done = True
                    self.crash.make_wreck(ego, t_s, WRECK_HOLD_S)
                    self.link.end_episode(("ego", ego), self.seed, f"collided with {other}")

