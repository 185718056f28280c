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
from . import geometry, lanepath, messages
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


class EgoFailure(Exception):
    """An ego process died or did not answer in time; the episode is failed."""

    def __init__(self, ego_id: str, message: str):
        super().__init__(message)
        self.ego_id = ego_id


class EgoLink(Protocol):
    """How the host talks to the ego planners (Zenoh processes, or in-process for benchmarks)."""

    def start_episode(self, ego_id: str, msg: dict) -> None: ...

    def exchange(self, sensors: dict[str, dict], seed: int, step: int, timeout_s: float) -> dict[str, list]: ...

    def end_episode(self, ego_id: str, seed: int, reason: str) -> None: ...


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
    plan: list | None = None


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


def episode_message(scenario: Scenario, ego: Ego, seed: int) -> dict:
    """The ``episode`` message for one ego: planner settings and this seed's driver noise."""
    cond = conditions_mod.get(scenario.conditions)
    driver = cond.sample_driver(rng_for(seed, f"driver:{ego.ego_id}"))
    p = ego.planner
    return messages.make("episode", ego_id=ego.ego_id, seed=seed, step_length_s=scenario.step_length_s,
                         sensing_range_m=cond.sensing_range_m,
                         planner={"name": p.name, "desired_speed_mps": p.desired_speed_mps,
                                  "time_headway_s": p.time_headway_s, "min_gap_m": p.min_gap_m,
                                  "max_accel_mps2": p.max_accel_mps2, "comfort_decel_mps2": p.comfort_decel_mps2,
                                  "horizon_s": p.horizon_s},
                         driver={"reaction_time_s": driver.reaction_time_s,
                                 "brake_limit_mps2": driver.brake_limit_mps2,
                                 "accel_noise_std_mps2": driver.accel_noise_std_mps2})


class Episode:
    """One scenario x seed run. ``run()`` returns an EpisodeResult."""

    def __init__(self, scenario: Scenario, seed: int, link: EgoLink, *, incidents: bool = True,
                 planner: str = "nominal", gui: bool = False, progress=None, buildings: np.ndarray | None = None):
        self.sc = scenario
        self.seed = seed
        self.link = link
        self.incidents = incidents
        self.planner = planner
        self.gui = gui
        self.progress = progress
        self.cond = conditions_mod.get(scenario.conditions)
        self.buildings = load_buildings(scenario.buildings) if buildings is None else buildings
        self.ego_ids = [e.ego_id for e in scenario.egos]
        self.records = {e: EgoRecord(e) for e in self.ego_ids}
        self.dims: dict[str, tuple[float, float]] = {}
        self.pairs_seen: set[frozenset] = set()
        self.collisions: list[tuple[float, str, str]] = []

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
        self.crash = CrashEngine(self.api, sc, rng_for(self.seed, "incidents"), self.sim.lane_shape, enabled=self.incidents)
        for e in sc.egos:
            self.link.start_episode(e.ego_id, episode_message(sc, e, self.seed))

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

    def _sensor(self, step: int, t_s: float, ego_id: str, i: int, ids, boxes, speeds) -> dict:
        veh = self.api.vehicle
        box = boxes[i]
        lane_id = veh.getLaneID(ego_id)
        lane_pos = veh.getLanePosition(ego_id)
        links = veh.getNextLinks(ego_id)[:3]  # queried once per step, used for path and limits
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
        ego = {"x_m": round(float(box[0]), 3), "y_m": round(float(box[1]), 3), "yaw_rad": round(float(box[2]), 5),
               "speed_mps": round(float(speeds[i]), 4), "accel_mps2": round(float(veh.getAcceleration(ego_id)), 4),
               "length_m": float(box[3]), "width_m": float(box[4]), "lane_id": lane_id,
               "lane_index": int(veh.getLaneIndex(ego_id)), "lane_pos_m": round(float(lane_pos), 3),
               "speed_limit_mps": self.sim.lane_max_speed(lane_id)}
        return messages.make("sensor", ego_id=ego_id, seed=self.seed, step=step, t_s=round(t_s, 6), ego=ego,
                             path=self._path_ahead(links, lane_id, lane_pos, rng_m + PATH_AHEAD_EXTRA_M),
                             visible=visible, tls=tls, limits=self._limits(links, lane_id, lane_pos))

    # ------------------------------------------------------------------ plans

    def _drive(self, ego_id: str, plan: list, t_s: float, box: np.ndarray) -> None:
        """Make SUMO drive the plan: the plan's speed at the next step (lateral: lane keeping)."""
        rec = self.records[ego_id]
        t_next = t_s + self.sc.step_length_s
        wp = np.asarray(plan, dtype=float)
        v_cmd = float(np.interp(t_next, wp[:, 0], wp[:, 3]))
        self.api.vehicle.setSpeed(ego_id, max(0.0, v_cmd))
        if rec.plan is not None:
            prev = np.asarray(rec.plan, dtype=float)
            if prev[0, 0] - 1e-9 <= t_s <= prev[-1, 0]:
                px, py = np.interp(t_s, prev[:, 0], prev[:, 1]), np.interp(t_s, prev[:, 0], prev[:, 2])
                rec.tracking_err_sum_m += float(math.hypot(px - box[0], py - box[1]))
                rec.tracking_n += 1
        rec.plan = plan

    # ------------------------------------------------------------------ loop

    def run(self) -> EpisodeResult:
        wall0 = time.perf_counter()
        status, message = "ok", ""
        t_s = 0.0
        try:
            self._setup()
            t_s = self._loop()
        except EgoFailure as exc:
            status, message = "failed", str(exc)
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
                    self.link.end_episode(e, self.seed, "episode over")
                except Exception:
                    pass
        return EpisodeResult(scenario=self.sc.name, seed=self.seed, planner=self.planner, incidents=self.incidents,
                             status=status, message=message, sim_time_s=round(t_s, 6),
                             wall_time_s=time.perf_counter() - wall0, egos=[self.records[e] for e in self.ego_ids],
                             collisions=self.collisions, log=self.crash.log if hasattr(self, "crash") else [])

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
            sensors = {}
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
                    sensors[e] = self._sensor(step, t_s, e, index[e], ids, boxes, speeds)
                elif rec.departed_s is not None:
                    rec.done, rec.arrived, rec.arrival_time_s = True, True, t_s
                    self.link.end_episode(e, self.seed, "arrived")
            for a in [a for a in self.actor_lc if a in present]:
                if not self.actor_lc.pop(a):
                    api.vehicle.setLaneChangeMode(a, 0)
            if sensors:
                plans = self.link.exchange(sensors, self.seed, step, sc.sim.reply_timeout_s)
                for e, plan in plans.items():
                    self._drive(e, plan, t_s, boxes[index[e]])
            if sc.sim.stop_when_egos_done and all(self.records[e].done for e in self.ego_ids):
                break
            api.simulationStep()
            self._collisions(round((step + 1) * dt, 6))
            if self.progress:
                self.progress(step + 1, sc.steps)
        return round(api.simulation.getTime(), 6)

    def _clearance(self, ego_id: str, i: int, boxes: np.ndarray) -> None:
        rec = self.records[ego_id]
        d = np.linalg.norm(boxes[:, :2] - boxes[i, :2], axis=1)
        near = np.nonzero((d <= CLEARANCE_RADIUS_M) & (np.arange(len(boxes)) != i))[0]
        if len(near):
            rec.min_clearance_m = min(rec.min_clearance_m, float(geometry.box_clearance(boxes[i], boxes[near]).min()))

    def _collisions(self, t_s: float) -> None:
        pairs = []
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
                    rec.done = True
                    self.crash.make_wreck(ego, t_s, WRECK_HOLD_S)
                    self.link.end_episode(ego, self.seed, f"collided with {other}")

