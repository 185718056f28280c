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
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from react_cosim.scenario import PlannerSettings, Scenario, draw
from react_cosim.scenario.settings import BOUND_PLANNERS
from react_cosim.sim import bench_metrics, episode_metrics
from react_cosim.sim.adapter import Snapshot, SumoSim
from react_cosim.sim.attackers import RogueStation
from react_cosim.sim.channel import Channel
from react_cosim.sim.crash_engine import CrashEngine
from react_cosim.sim.episode_outputs import EpisodeOutputs
from react_cosim.sim.modes import LC_EGO, LC_NONE, SPEED_NO_CHECKS
from react_cosim.sim.observe import Observer, Truth
from react_cosim.sim.participants import ParticipantLink, Pid, RoleFailure
from react_cosim.sim.records import EgoRecord, EpisodeResult
from react_cosim.sim.setup import trusted_rsu_names
from react_cosim.sim.staging import EpisodeOptions, EpisodePlace, Staged, build_world, episode_routes, start_participants
from react_cosim.wire import messages
from react_cosim.world import geometry
from react_cosim.world.seeds import rng_for

__all__ = ["Episode", "EpisodeOptions", "EpisodePlace", "episode_routes"]

WRECK_HOLD_S = 1e6
LANE_CHANGE_LOOKAHEAD_S = 2.0
LANE_CHANGE_DURATION_S = 2.0
STUCK_WAIT_S = 60.0  # a background vehicle standing this long at the end of an episode counts as stuck


class Episode:
    """One scenario x seed run, staged (``sim.staging``), stepped here in lockstep, its files
    written by ``sim.episode_outputs``. ``planners`` holds each ego's resolved planner settings
    (by ego id); ``options``: what the run asks besides results; ``place``: the episode's folders
    and, for a replay, its kept files; ``progress``: a step callback ``cb(k, n)``;
    ``make_sim(options, gui, dims)`` builds the adapter (``SumoSim`` by default); ``stages``:
    wall seconds per stage of the step, accumulated (benchmarks only; never in results).
    ``run()`` returns an EpisodeResult. Build one through ``orchestrate.compose.compose_episode``."""

    def __init__(self, scenario: Scenario, seed: int, link: ParticipantLink, planners: Mapping[str, PlannerSettings], *,
                 incidents: bool = True, options: EpisodeOptions = EpisodeOptions(), place: EpisodePlace = EpisodePlace(),
                 progress=None, make_sim=SumoSim, stages: dict | None = None):
        scenario, self.drawn = draw.for_seed(scenario, seed)  # region incidents drawn (and egos rerouted) for this seed
        self.sc, self.seed, self.link, self.planners, self.incidents = scenario, seed, link, planners, incidents
        self.options, self.place, self.progress, self.make_sim, self.stages = options, place, progress, make_sim, stages
        self.replay = place.replay  # commands by step from a kept commands.csv: drive the egos with them, ask no planner
        self.files = EpisodeOutputs(options.outputs, place.folder)
        self._step = 0
        first = scenario.egos[0].ego_id if scenario.egos else None
        self.planner = planners[first].name if first else "nominal"
        self.ego_ids = [e.ego_id for e in scenario.egos]
        self.records = {e: EgoRecord(e) for e in self.ego_ids}
        self.pairs_seen: set[frozenset] = set()
        self.collisions: list[tuple[float, str, str]] = []
        self.new_pairs: list[tuple[str, str]] = []
        self.channel = Channel(scenario.channel, seed, {r.rsu_id: r.channel for r in scenario.rsus if r.channel is not None})
        names = list(trusted_rsu_names(scenario)) if scenario.rsus else []
        self.attackers = [RogueStation(a, seed, names, rng_for(seed, f"attacker:{a.attacker_id}"))
                          for a in scenario.attackers]
        self.sim: SumoSim = None  # type: ignore[assignment]  # the adapter (any make_sim's), None until staged
        self.crash: CrashEngine = None  # type: ignore[assignment]  # None until staged
        self.observer: Observer = None  # type: ignore[assignment]  # None until staged
        self.actor_lc: dict[str, bool] = {}
        self.stuck: int | None = None  # stuck background vehicles at the end (demand.random_trips only)

    # ------------------------------------------------------------------ setup

    def _setup(self, tmp_dir: Path) -> None:
        """Stage the world (``staging.build_world``) and start the participants."""
        def got_sim(sim) -> None:
            self.sim = sim

        staged: Staged = build_world(self.sc, self.seed, self.incidents, self.options, self.place, tmp_dir,
                                     self.make_sim, got_sim)
        self.crash, self.observer, self.actor_lc = staged.crash, staged.observer, staged.actor_lc
        start_participants(self.link, self.sc, self.seed, self.planners, self.options, self.place.folder)

    # ------------------------------------------------------------------ loop

    def run(self) -> EpisodeResult:
        """Run the episode to its end (or to a participant failure) and return its result."""
        wall0 = time.perf_counter()
        failure, t_s = self._run_staged()
        if failure is None:
            for e in self.ego_ids:
                if not self.records[e].done:
                    try:
                        self.link.end_episode(("ego", e), self.seed, "episode over")
                    except Exception:
                        pass
        return self._result(failure, t_s, time.perf_counter() - wall0)

    def _run_staged(self) -> tuple[RoleFailure | None, float]:
        """(the participant failure that ended the episode or None, sim time reached in s): staged
        and stepped in a temporary folder; SUMO closed and the episode's files written whatever happens."""
        with tempfile.TemporaryDirectory(prefix="react_cosim_", dir=self.place.tmp_root) as tmp:
            try:
                self._setup(Path(tmp))
                return None, self._loop()
            except RoleFailure as exc:
                return exc, self.sim.time_s() if self.sim is not None else 0.0
            finally:
                if self.sim is not None:
                    self.sim.close()
                self.files.write()

    def _result(self, failure: RoleFailure | None, t_s: float, wall_s: float) -> EpisodeResult:
        """The episode's result, ``ok`` or failed by ``failure``."""
        return EpisodeResult(scenario=self.sc.name, seed=self.seed, planner=self.planner, incidents=self.incidents,
                             status="ok" if failure is None else "failed", message="" if failure is None else str(failure),
                             sim_time_s=round(t_s, 6), wall_time_s=wall_s, egos=[self.records[e] for e in self.ego_ids],
                             collisions=self.collisions, log=self.crash.log if self.crash is not None else [],
                             failed_pid=None if failure is None else failure.pid,
                             failed_frozen=failure is not None and failure.frozen,
                             failed_reported=failure is not None and failure.reported, v2x_links=self._v2x_totals(),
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
        """Step until the scenario's end (or, with ``stop_when_egos_done``, every ego done); the sim time reached (s)."""
        sc = self.sc
        for step in range(sc.steps):
            if not self._step_once(step):
                break
            if self.progress:
                self.progress(step + 1, sc.steps)
        if sc.random_trips is not None:
            self.stuck = self._stuck_background()
        return round(self.sim.time_s(), 6)

    def _step_once(self, step: int) -> bool:
        """One lockstep step (``docs/architecture.md``); False when every ego is done before SUMO steps."""
        sim, sc = self.sim, self.sc
        self._step = step
        t_s = round(step * sc.step_length_s, 6)
        t0 = time.perf_counter() if self.stages is not None else 0.0
        self.crash.before_step(t_s, set(sim.vehicle_ids()))
        t0 = self._lap("crash engine", t0)
        snap = self._pre_step = sim.snapshot()  # the collision classifier reads its speeds (before any impact)
        t0 = self._lap("snapshot", t0)
        index = {vid: i for i, vid in enumerate(snap.ids)}
        outgoing = self._observations(step, t_s, snap, index)
        t0 = self._lap("observations (sensing, line of sight, RSU)", t0)
        for a in [a for a in self.actor_lc if a in index]:
            if not self.actor_lc.pop(a):
                sim.set_lane_change_mode(a, LC_NONE)
        if outgoing:
            t0 = self._answer(step, t_s, snap, index, outgoing, t0)
        if sc.sim.stop_when_egos_done and all(self.records[e].done for e in self.ego_ids):
            return False
        sim.step()
        t0 = self._lap("SUMO step", t0)
        self._collisions(round((step + 1) * sc.step_length_s, 6))
        self._lap("collisions", t0)
        return True

    def _answer(self, step: int, t_s: float, snap: Snapshot, index: dict, outgoing: dict, t0: float) -> float:
        """Get this step's replies (or, in a replay, the recorded commands) and act on them; returns
        the time stamp of the stage timing."""
        if self.replay is not None:
            self._ego_metrics(t_s, snap, index, outgoing)
            self._replay_commands(step, {e for role, e in outgoing if role == "ego"})
            return t0
        replies = self.link.exchange(outgoing, self.seed, step, self.sc.sim.step_budget_s,
                                     lambda: self._ego_metrics(t_s, snap, index, outgoing))
        t0 = self._lap("exchange (encode, MAC, send, answers)", t0)
        self._v2x_step(t_s, replies, index, snap.boxes)
        self._apply_plans(t_s, replies, outgoing, index, snap)
        self.files.trace_step(t_s, replies, outgoing, index, snap, self.sim, self.crash, self.observer)
        return self._lap("channel, metrics, drive", t0)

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
        outgoing: dict[Pid, messages.Message] = {("rsu", r.rsu_id): self.observer.rsu_obs(step, t_s, r, snap, self.new_pairs)
                                                 for r in self.sc.rsus}
        truth = None
        for e in self.ego_ids:
            rec = self.records[e]
            if rec.done:
                continue
            if e in index:
                bound = self.planners[e].name in BOUND_PLANNERS
                if bound and truth is None:
                    truth = self._truth()
                i = index[e]
                if rec.departed_s is None:
                    rec.departed_s = t_s
                    self.sim.set_speed_mode(e, SPEED_NO_CHECKS)
                    self.sim.set_lane_change_mode(e, LC_EGO)
                outgoing[("ego", e)] = self.observer.sensor(step, t_s, e, i, snap, delivered.get(e, []),
                                                            truth if bound else None)
            elif rec.departed_s is not None:
                rec.done, rec.arrived, rec.arrival_time_s = True, True, t_s
                self.link.end_episode(("ego", e), self.seed, "arrived")
        return outgoing

    def _truth(self) -> Truth:
        """This step's incidents for a privileged bound: the triggered, not yet cleared ones (from
        their trigger time) and the ids of every wreck, victim and striker."""
        active = [st for st in self.crash.states if st.triggered_s is not None and not st.cleared]
        ids = set(self.crash.wreck_release_s) | {v for st in active for v in st.vehicles + st.strikers}
        return Truth(tuple({"id": st.spec.incident_id, "type": st.spec.type, "trigger_t_s": round(float(st.triggered_s or 0.0), 6),
                            "vehicles": sorted(st.vehicles + st.strikers)} for st in active), frozenset(ids))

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
            bench_metrics.observe(self.records[e].bench, t_s, i, snap.ids, snap.boxes, snap.speeds_mps,
                                  outgoing[(role, e)].ego, self.sc.step_length_s)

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
        self.files.command(self._step, ego_id, "set_speed", v_cmd)
        lane_to = None
        if path is not None:
            lane_to = self._lateral(ego_id, wp, t_s, np.asarray(path, dtype=float))
        self.files.drove(ego_id, v_cmd, lane_to)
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
                self.files.command(self._step, ego_id, "change_lane", idx, LANE_CHANGE_DURATION_S)
                return idx
        return None

    # ------------------------------------------------------------------ replay

    def _replay_commands(self, step: int, driven: set[str]) -> None:
        """Give the egos on the road (``driven``) the commands recorded for this step, in their order
        (replay mode; ``outputs.RecordedCommands`` refuses a step that does not fit)."""
        if self.replay is None:
            return
        for ego_id, command, args in self.replay.for_step(step, driven):
            if command == "set_speed":
                self.sim.set_speed(ego_id, args[0])
            elif command == "change_lane":
                self.sim.change_lane(ego_id, args[0], args[1])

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
        self._bench_collisions(t_s, pairs)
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

    def _bench_collisions(self, t_s: float, pairs: list[tuple[str, str]]) -> None:
        """The benchmark's collision measures (``bench_metrics``): collisions behind each ego, and
        for an ego's first collision, from the world just after the step, its last speed (the
        step's braking) and the collision's type and fault."""
        first = bench_metrics.collision_step(self.records, t_s, pairs)
        snap = self.sim.snapshot() if first else None
        index = {vid: i for i, vid in enumerate(snap.ids)} if snap else {}
        pre = getattr(self, "_pre_step", None)  # the snapshot the step began with
        before = dict(zip(pre.ids, pre.speeds_mps.tolist())) if first and pre is not None else {}
        for ego, other in first.items():
            if snap and ego in index and other in index:
                b, lane_id = self.records[ego].bench, self.sim.lane_id(ego)
                bench_metrics.lane_step(b, t_s, lane_id, self.sim.lane_index(ego))
                bench_metrics.at_collision(b, t_s, index[ego], index[other], snap.ids, snap.boxes, snap.speeds_mps,
                                           self.sim.lane_width_m(lane_id), self.sc.step_length_s,
                                           (before.get(ego), before.get(other)))
