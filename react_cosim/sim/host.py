"""The sim host: owns SUMO for one episode at a time and runs the lockstep loop (sim process).

Each step (``docs/architecture.md``): the crash engine acts, the host takes one snapshot of the
world, builds every RSU's and every active ego's observation (``observe``), sends them through
the participant link and waits, bounded in wall time, for every reply for *this* step; it then
puts the RSUs' alerts on the channel, makes each ego drive its plan (the plan's speed at the next
step, and a lane change for a REACT-fused plan), steps SUMO and records collisions and
clearances. Results depend only on scenario and seed, never on machine speed.
"""
from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from react_cosim.scenario import PlannerSettings, RecordSettings, Scenario, draw
from react_cosim.scenario import conditions as conditions_mod
from react_cosim.sim import episode_metrics, sumotools
from react_cosim.sim.adapter import Snapshot, SumoSim, save_configuration, sumo_options
from react_cosim.sim.attackers import RogueStation
from react_cosim.sim.channel import Channel
from react_cosim.sim.crash_engine import CrashEngine
from react_cosim.sim.demand import VTYPE_PARAMS
from react_cosim.sim.modes import LC_EGO, LC_NONE, SPEED_NO_CHECKS
from react_cosim.sim.observe import Observer
from react_cosim.sim.outputs import CommandLog, OutputOptions, TraceWriter, finish_sumo_outputs, sumo_output_options
from react_cosim.sim.records import EgoRecord, EpisodeResult, ParticipantLink, RoleFailure
from react_cosim.sim.setup import episode_message, route_offsets, routes_xml, rsu_episode_message, trusted_rsu_names
from react_cosim.world import geometry, network
from react_cosim.world.seeds import rng_for

WRECK_HOLD_S = 1e6
LANE_CHANGE_LOOKAHEAD_S = 2.0
LANE_CHANGE_DURATION_S = 2.0
TRACE_LEADER_LOOKAHEAD_M = 200.0
STUCK_WAIT_S = 60.0  # a background vehicle standing this long at the end of an episode counts as stuck


def episode_routes(sc: Scenario, seed: int, tmp_dir: Path) -> str:
    """The route file of one episode (flows, actors, egos and, with ``demand.random_trips``, the
    trips drawn for the seed, made in ``tmp_dir``): the same text for the same scenario and seed."""
    trips = []
    if sc.random_trips is not None:
        rt = sc.random_trips
        trips = sumotools.random_trips(Path(sc.network), tmp_dir, seed=int(rng_for(seed, "random_trips").integers(2**31 - 1)),
                                       vehicles_per_hour=rt.vehicles_per_hour, begin_s=rt.begin_s, end_s=rt.end_s,
                                       min_distance_m=rt.min_distance_m, fringe_factor=rt.fringe_factor, prefix="rt.")
    return routes_xml(sc, seed, conditions_mod.get(sc.conditions), trips)


class Episode:
    """One scenario x seed run. ``planners`` holds each ego's resolved planner settings (by ego
    id); ``make_sim(options, gui, dims)`` builds the adapter (``SumoSim`` by default). ``run()``
    returns an EpisodeResult."""

    def __init__(self, scenario: Scenario, seed: int, link: ParticipantLink, *, planners: dict[str, PlannerSettings],
                 incidents: bool = True, gui: bool = False, progress=None, dump_dir: str | None = None, dump_every: int = 5,
                 record: RecordSettings | None = None, make_sim=SumoSim, tmp_root: Path | None = None,
                 stages: dict | None = None, outputs: OutputOptions | None = None, folder: Path | None = None,
                 replay: dict[int, list[tuple]] | None = None, routes_file: Path | None = None):
        scenario, self.drawn = draw.for_seed(scenario, seed)  # region incidents drawn (and egos rerouted) for this seed
        self.sc, self.seed, self.link = scenario, seed, link
        self.incidents, self.gui, self.progress = incidents, gui, progress
        self.planners, self.dump_dir, self.record, self.make_sim = planners, dump_dir, record, make_sim
        self.dump_every = dump_every
        self.tmp_root = tmp_root  # where the episode's route file lives (the system's temp folder by default)
        self.stages = stages  # wall seconds per stage of the step, accumulated (benchmarks only; never in results)
        self.outputs = outputs or OutputOptions()
        self.folder = folder  # the episode's own folder (DIR/episodes/<seed>), needed when outputs are on
        if self.outputs.any() and folder is None:
            raise ValueError("episode outputs need the episode's folder")
        self.replay = replay  # commands by step from a kept commands.csv: drive the egos with them, ask no planner
        self.routes_file = routes_file  # a kept route file (replay) instead of a new one
        self.commands = CommandLog() if self.outputs.keep_replay else None
        self.trace = TraceWriter() if self.outputs.trace else None
        self._step = 0
        self._last_drive: dict[str, tuple[float, int | None]] = {}
        self._last_stats: dict[str, tuple[dict, int]] = {}
        first = scenario.egos[0].ego_id if scenario.egos else None
        self.planner = planners[first].name if first else "nominal"
        self.cond = conditions_mod.get(scenario.conditions)
        self.ego_ids = [e.ego_id for e in scenario.egos]
        self.records = {e: EgoRecord(e) for e in self.ego_ids}
        self.pairs_seen: set[frozenset] = set()
        self.collisions: list[tuple[float, str, str]] = []
        self.new_pairs: list[tuple[str, str]] = []
        self.channel = Channel(scenario.channel, seed, {r.rsu_id: r.channel for r in scenario.rsus if r.channel is not None})
        names = list(trusted_rsu_names(scenario)) if scenario.rsus else []
        self.attackers = [RogueStation(a, seed, names, rng_for(seed, f"attacker:{a.attacker_id}"))
                          for a in scenario.attackers]
        self.sim = None
        self.crash: CrashEngine | None = None
        self.observer: Observer | None = None
        self.actor_lc: dict[str, bool] = {}
        self.stuck: int | None = None  # stuck background vehicles at the end (demand.random_trips only)

    # ------------------------------------------------------------------ setup

    def _setup(self, tmp_dir: Path) -> None:
        sc = self.sc
        add = [sc.buildings] if (sc.buildings and self.gui) else None
        options_extra: list[str] = []
        if self.outputs.any():
            self.folder.mkdir(parents=True, exist_ok=True)
            options_extra = sumo_output_options(self.folder, self.outputs.sumo, self.ego_ids)
        if self.routes_file is not None:
            routes = self.routes_file
        else:
            routes = (self.folder if self.outputs.keep_replay else tmp_dir) / "episode.rou.xml"
            routes.write_text(episode_routes(sc, self.seed, tmp_dir), encoding="utf-8")
        if self.outputs.keep_replay:  # the run's own SUMO options, without its output files
            save_configuration(sumo_options(Path(sc.network).resolve(), sc.step_length_s, self.seed,
                                            [Path(sc.buildings).resolve()] if sc.buildings else None, routes.resolve()),
                               self.folder / "replay.sumocfg")
        dims = {name: (params[0], params[1]) for name, params in VTYPE_PARAMS.items()}
        self.sim = self.make_sim(sumo_options(sc.network, sc.step_length_s, self.seed, add, routes) + options_extra,
                                 self.gui, dims)
        for tls_id, program in sc.tls_programs:
            self.sim.set_tls_program(tls_id, program)
        self.actor_lc = {a.actor_id: a.lane_changes for a in sc.actors}
        self.crash = CrashEngine(self.sim, sc, rng_for(self.seed, "incidents"), enabled=self.incidents)
        offsets = {e.ego_id: route_offsets(sc, e.route) for e in sc.egos}
        self.observer = Observer(self.sim, self.seed, self.cond.sensing_range_m, network.building_grid(sc.buildings),
                                 offsets)
        for r in sc.rsus:
            self.link.start_episode(("rsu", r.rsu_id), rsu_episode_message(sc, r, self.seed))
        for e in sc.egos:
            fmt = self.outputs.video
            video = {"path": str((self.folder / f"{e.ego_id}.{fmt}").resolve()), "format": fmt} if fmt else None
            self.link.start_episode(("ego", e.ego_id), episode_message(sc, e, self.seed, self.planners[e.ego_id],
                                                                       self.dump_dir, self.record, self.dump_every, video))
        self.link.begin(self.seed)

    # ------------------------------------------------------------------ loop

    def run(self) -> EpisodeResult:
        """Run the episode to its end (or to a participant failure) and return its result."""
        wall0 = time.perf_counter()
        status, message, failed_pid, frozen, reported = "ok", "", None, False, False
        t_s = 0.0
        with tempfile.TemporaryDirectory(prefix="react_cosim_", dir=self.tmp_root) as tmp:
            try:
                self._setup(Path(tmp))
                t_s = self._loop()
            except RoleFailure as exc:
                status, message, failed_pid, frozen, reported = "failed", str(exc), exc.pid, exc.frozen, exc.reported
                t_s = self.sim.time_s() if self.sim is not None else 0.0
            finally:
                if self.sim is not None:
                    self.sim.close()
                self._write_outputs()
        if status == "ok":
            for e in self.ego_ids:
                if not self.records[e].done:
                    try:
                        self.link.end_episode(("ego", e), self.seed, "episode over")
                    except Exception:
                        pass
        return EpisodeResult(scenario=self.sc.name, seed=self.seed, planner=self.planner, incidents=self.incidents,
                             status=status, message=message, sim_time_s=round(t_s, 6),
                             wall_time_s=time.perf_counter() - wall0, egos=[self.records[e] for e in self.ego_ids],
                             collisions=self.collisions, log=self.crash.log if self.crash is not None else [],
                             failed_pid=failed_pid, failed_frozen=frozen, failed_reported=reported, v2x_links=self._v2x_totals(),
                             attacks_sent=sum(sum(a.sent.values()) for a in self.attackers), drawn=self.drawn,
                             stuck_vehicles=self.stuck)

    def _v2x_totals(self) -> dict:
        rsu_ids = {r.rsu_id for r in self.sc.rsus}
        att_ids = {a.attacker_id for a in self.sc.attackers}
        return {e: {"rsu": self.channel.totals(rsu_ids, e), "attack": self.channel.totals(att_ids, e)}
                for e in self.ego_ids}

    def _lap(self, name: str, t0: float) -> float:
        """Add the wall time since ``t0`` to stage ``name`` (when timing is on); return now."""
        if self.stages is None:
            return t0
        now = time.perf_counter()
        self.stages[name] = self.stages.get(name, 0.0) + now - t0
        return now

    def _loop(self) -> float:
        sim, sc = self.sim, self.sc
        dt = sc.step_length_s
        for step in range(sc.steps):
            self._step = step
            t_s = round(step * dt, 6)
            t0 = time.perf_counter() if self.stages is not None else 0.0
            self.crash.before_step(t_s, set(sim.vehicle_ids()))
            t0 = self._lap("crash engine", t0)
            snap = sim.snapshot()
            t0 = self._lap("snapshot", t0)
            index = {vid: i for i, vid in enumerate(snap.ids)}
            outgoing = self._observations(step, t_s, snap, index)
            t0 = self._lap("observations (sensing, line of sight, RSU)", t0)
            for a in [a for a in self.actor_lc if a in index]:
                if not self.actor_lc.pop(a):
                    sim.set_lane_change_mode(a, LC_NONE)
            if outgoing and self.replay is not None:
                self._ego_metrics(t_s, snap, index, outgoing)
                self._replay_commands(step, {e for role, e in outgoing if role == "ego"})
            elif outgoing:
                replies = self.link.exchange(outgoing, self.seed, step, sc.sim.step_budget_s,
                                             lambda: self._ego_metrics(t_s, snap, index, outgoing))
                t0 = self._lap("exchange (encode, MAC, send, answers)", t0)
                self._v2x_step(t_s, replies, index, snap.boxes)
                self._apply_plans(t_s, replies, outgoing, index, snap)
                if self.trace is not None:
                    self._trace_step(t_s, replies, outgoing, index, snap)
                t0 = self._lap("channel, metrics, drive", t0)
            if sc.sim.stop_when_egos_done and all(self.records[e].done for e in self.ego_ids):
                break
            sim.step()
            t0 = self._lap("SUMO step", t0)
            self._collisions(round((step + 1) * dt, 6))
            self._lap("collisions", t0)
            if self.progress:
                self.progress(step + 1, sc.steps)
        if sc.random_trips is not None:
            self.stuck = self._stuck_background()
        return round(sim.time_s(), 6)

    def _stuck_background(self) -> int:
        """Background vehicles standing still for STUCK_WAIT_S or more at the end of the episode
        (a gridlocked junction keeps them there; the scenario's own vehicles and wrecks are not counted)."""
        own = set(self.ego_ids) | {a.actor_id for a in self.sc.actors} | set(self.crash.wreck_release_s)
        own |= {v for st in self.crash.states for v in st.vehicles + st.strikers}
        return sum(1 for vid, wait_s in self.sim.waiting_times_s().items() if vid not in own and wait_s >= STUCK_WAIT_S)

    def _observations(self, step: int, t_s: float, snap: Snapshot, index: dict) -> dict:
        """This step's messages by participant; also departures and arrivals."""
        active = {e for e in self.ego_ids if e in index and not self.records[e].done}
        delivered = self.channel.due(t_s, active)
        outgoing = {("rsu", r.rsu_id): self.observer.rsu_obs(step, t_s, r, snap, self.new_pairs) for r in self.sc.rsus}
        for e in self.ego_ids:
            rec = self.records[e]
            if rec.done:
                continue
            if e in index:
                i = index[e]
                if rec.departed_s is None:
                    rec.departed_s = t_s
                    self.sim.set_speed_mode(e, SPEED_NO_CHECKS)
                    self.sim.set_lane_change_mode(e, LC_EGO)
                outgoing[("ego", e)] = self.observer.sensor(step, t_s, e, i, snap, delivered.get(e, []))
            elif rec.departed_s is not None:
                rec.done, rec.arrived, rec.arrival_time_s = True, True, t_s
                self.link.end_episode(("ego", e), self.seed, "arrived")
        return outgoing

    def _ego_metrics(self, t_s: float, snap: Snapshot, index: dict, outgoing: dict) -> None:
        """Clearance and closest approach to the hazard of every ego sent a sensor message this
        step (needs no reply: runs while the participants compute)."""
        for role, e in outgoing:
            if role != "ego":
                continue
            i = index[e]
            episode_metrics.clearance(self.records[e], i, snap.boxes)
            hazard = [index[v] for v in self.crash.wreck_release_s if v in index and v != e]
            episode_metrics.hazard_distance(self.records[e], t_s, i, hazard, snap.boxes)

    def _apply_plans(self, t_s: float, replies: dict, outgoing: dict, index: dict, snap: Snapshot) -> None:
        """Record each ego's reply and make SUMO drive its plan."""
        for (role, pid), reply in replies.items():
            if role != "ego":
                continue
            rec, i = self.records[pid], index[pid]
            rec.v2x, rec.react = reply.v2x, reply.react
            rec.wall_ms.extend(float(w) for w in rec.react.get("wall_ms_new", ()))
            rec.progress_m = float(outgoing[(role, pid)].route_pos_m)
            if self.crash.active_hazards():
                episode_metrics.frame_metrics(rec, i, reply.waypoints, t_s, snap.boxes, snap.speeds_mps)
            self._drive(pid, reply.waypoints, t_s, snap.boxes[i], outgoing[(role, pid)].path if reply.fused else None)

    def _v2x_step(self, t_s: float, replies: dict, index: dict, boxes: np.ndarray) -> None:
        """Put this step's RSU alerts and attacker transmissions on the channel."""
        for r in self.sc.rsus:
            reply = replies.get(("rsu", r.rsu_id))
            if not reply or not reply.alerts:
                continue
            payloads = list(reply.alerts)  # DENM bytes, as the RSU signed them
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
        wp = np.asarray(plan, dtype=float)
        v_cmd = max(0.0, float(np.interp(t_s + self.sc.step_length_s, wp[:, 0], wp[:, 3])))
        self.sim.set_speed(ego_id, v_cmd)
        if self.commands is not None:
            self.commands.add(self._step, ego_id, "set_speed", v_cmd)
        lane_to = None
        if path is not None:
            lane_to = self._lateral(ego_id, wp, t_s, np.asarray(path, dtype=float))
        self._last_drive[ego_id] = (v_cmd, lane_to)
        episode_metrics.track_plan(self.records[ego_id], wp, t_s, box)

    def _lateral(self, ego_id: str, wp: np.ndarray, t_s: float, path: np.ndarray) -> int | None:
        """Follow the plan's lateral offset: request a lane change when the planned position
        LANE_CHANGE_LOOKAHEAD_S ahead lies beyond half a lane width from the ego's path (its lane's
        centre line). Returns the lane index asked for, or None."""
        sim = self.sim
        lane_id = sim.lane_id(ego_id)
        if lane_id.startswith(":") or len(path) < 2:
            return None
        t_look = min(t_s + LANE_CHANGE_LOOKAHEAD_S, float(wp[-1, 0]))
        target = np.array([[np.interp(t_look, wp[:, 0], wp[:, 1]), np.interp(t_look, wp[:, 0], wp[:, 2])]])
        _, lat = geometry.polyline_project(path, target)
        if abs(lat[0]) > 0.5 * sim.lane_width_m(lane_id):
            idx = sim.lane_index(ego_id) + (1 if lat[0] > 0 else -1)
            lo, hi = sim.edge_car_lanes(sim.road_id(ego_id))  # never onto a sidewalk or bike lane
            if lo <= idx <= hi:
                sim.change_lane(ego_id, idx, LANE_CHANGE_DURATION_S)
                if self.commands is not None:
                    self.commands.add(self._step, ego_id, "change_lane", idx, LANE_CHANGE_DURATION_S)
                return idx
        return None

    # ------------------------------------------------------------------ replay, trace, outputs

    def _replay_commands(self, step: int, driven: set[str]) -> None:
        """Give the egos on the road (``driven``) the commands recorded for this step, in their order
        (replay mode; ``outputs.RecordedCommands`` refuses a step that does not fit)."""
        for ego_id, command, args in self.replay.for_step(step, driven):
            if command == "set_speed":
                self.sim.set_speed(ego_id, args[0])
            elif command == "change_lane":
                self.sim.change_lane(ego_id, args[0], args[1])

    def _trace_step(self, t_s: float, replies: dict, outgoing: dict, index: dict, snap: Snapshot) -> None:
        """One ``trace.csv.gz`` row per ego answered this step (``outputs.TRACE_FIELDS``)."""
        for (role, e), reply in replies.items():
            if role != "ego":
                continue
            sensor, ego = outgoing[(role, e)], outgoing[(role, e)].ego
            v2x, react = reply.v2x, reply.react
            before, calls_before = self._last_stats.get(e, ({}, 0))
            prev_clipped = before.get("clipped", 0)
            rejected_new = {k: n - before.get("rejected", {}).get(k, 0) for k, n in v2x["rejected"].items()}
            self._last_stats[e] = ({"clipped": react["clipped"], "rejected": dict(v2x["rejected"])}, react["calls"])
            leader = self.sim.leader(e, TRACE_LEADER_LOOKAHEAD_M)
            hazard = self._nearest_hazard(e, index, snap, float(sensor.route_pos_m))
            v_cmd, lane_to = self._last_drive.get(e, (None, None))
            self.trace.add({
                "t_s": t_s, "ego_id": e, "x_m": ego["x_m"], "y_m": ego["y_m"], "speed_mps": ego["speed_mps"],
                "accel_mps2": ego["accel_mps2"], "lane_id": ego["lane_id"], "route_pos_m": sensor.route_pos_m,
                "leader_id": leader[0] if leader else None, "leader_gap_m": round(leader[1], 3) if leader else None,
                **hazard, "alerts_received": len(sensor.alerts), "alerts_accepted_total": v2x["accepted"],
                "alerts_rejected_new": ";".join(f"{k}:{n}" for k, n in sorted(rejected_new.items()) if n > 0),
                "hazards_known": v2x["active"], "react_active": int(bool(reply.fused)),
                "react_queries_total": react["calls"], "rtf_clipped": int(react["clipped"] > prev_clipped),
                "planner_latency_s": react["latency_s"], "v_cmd_mps": None if v_cmd is None else round(v_cmd, 4),
                "lane_change_to": lane_to,
                "residuals_dxy": " ".join(f"{dx}:{dy}" for dx, dy in react["applied_dxy"])})

    def _nearest_hazard(self, ego_id: str, index: dict, snap: Snapshot, route_pos_m: float) -> dict:
        """The triggered incident vehicle nearest the ego: its id, footprint gap (m) and, when it
        stands on a normal edge of the ego's route, how far ahead along the route (front bumpers, m)."""
        rows = [(v, index[v]) for v in self.crash.wreck_release_s if v in index and v != ego_id]
        if not rows:
            return {}
        gaps = geometry.box_clearance(snap.boxes[index[ego_id]], snap.boxes[[j for _, j in rows]])
        k = int(np.argmin(gaps))
        vid = rows[k][0]
        out = {"hazard_id": vid, "hazard_clearance_m": round(float(gaps[k]), 3)}
        edge = self.sim.road_id(vid)
        for e, offset_m in self.observer.route_offsets[ego_id]:
            if e == edge:
                out["hazard_ahead_m"] = round(offset_m + self.sim.lane_pos_m(vid) - route_pos_m, 3)
                break
        return out

    def _write_outputs(self) -> None:
        """Write the command log and the trace of the episode (also after a failure: what there is;
        a file that cannot be written is reported, never raised over the episode's own outcome)."""
        for log, name in ((self.commands, "commands.csv"), (self.trace, "trace.csv.gz")):
            if log is None:
                continue
            try:
                log.write(self.folder / name)
            except OSError as exc:
                print(f"could not write {self.folder / name}: {exc.strerror or exc}", file=sys.stderr)
        try:
            finish_sumo_outputs(self.folder, self.outputs.sumo)  # fcd.csv beside SUMO's fcd.xml
        except (OSError, ValueError) as exc:
            print(f"could not write {self.folder}/fcd.csv: {exc}", file=sys.stderr)

    # ------------------------------------------------------------------ collisions

    def _collisions(self, t_s: float) -> None:
        """Register this step's new collision pairs (once per pair); a colliding ego is done and
        becomes a wreck."""
        pairs = self.new_pairs = []
        for collider, victim in self.sim.collisions():
            key = frozenset((collider, victim))
            if key in self.pairs_seen:
                continue
            self.pairs_seen.add(key)
            pairs.append((collider, victim))
            self.collisions.append((t_s, collider, victim))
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
