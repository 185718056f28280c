"""Scripted incidents: stalled vehicles, rear-end crashes, side impacts in junctions, pile-ups.

Works through the SUMO adapter's named queries and commands (``SumoSim`` or ``FakeSim``), never TraCI itself.
An incident triggers at a sim time or when an ego comes within ``distance_m`` (along its route)
of the incident location, so that every seed meets the hazard. Its vehicles become *wrecks*:
held at speed 0 with lane changes off, blocking their lanes for ``duration_s``, then removed
(the lanes clear), or, with ``clearance: drive_away``, set free to drive on along their routes (a
breakdown that is fixed). A vehicle that collides with a wreck becomes a wreck too (pile-up). An
optional *occluder* actor hides the incident from a following ego and swerves to another lane at
the last moment, as the lead truck does in the REACT paper's problem statement.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from react_cosim.scenario import Incident, Scenario
from react_cosim.sim.modes import LC_NONE, LC_SUMO_DEFAULT, LC_TRACI_SAFE, SPEED_ALL_CHECKS, SPEED_NO_CHECKS
from react_cosim.world import geometry, lanepath

STRIKER_SPEED_MPS = 12.0
PILEUP_SPEED_MPS = 11.0
RENDEZVOUS_LOCK_S = 1.5


@dataclass
class IncidentState:
    """Progress of one incident: trigger time (s), cleared flag, its wreck and striker vehicle ids, the striker's
    locked speed (m/s) and the occluder's swerve state (start time in s)."""

    spec: Incident
    triggered_s: float | None = None
    cleared: bool = False
    vehicles: list[str] = field(default_factory=list)
    strikers: list[str] = field(default_factory=list)
    locked_speed_mps: float | None = None
    swerved: bool = False
    swerve_started_s: float | None = None


class CrashEngine:
    """Drives every incident of one episode. Call ``before_step`` then, after stepping,
    ``after_step`` with that step's collisions."""

    def __init__(self, sim, scenario: Scenario, rng: np.random.Generator, enabled: bool = True):
        self.sim = sim
        self.scenario = scenario
        self.rng = rng
        self.enabled = enabled
        self.states = [IncidentState(spec=i) for i in scenario.incidents] if enabled else []
        self.wreck_release_s: dict[str, float] = {}
        self.log: list[tuple[float, str]] = []

    # ------------------------------------------------------------------ lifecycle

    def before_step(self, t_s: float, present: set[str]) -> None:
        """Trigger, steer or clear each incident at sim time ``t_s`` (s) and hold every wreck still on the road."""
        for st in self.states:
            if st.cleared:
                continue
            if st.triggered_s is None:
                if self._should_trigger(st.spec, t_s, present):
                    self._spawn(st, t_s)
                continue
            if t_s >= st.triggered_s + st.spec.duration_s:
                self._clear(st, t_s)
                continue
            if st.spec.type == "side_impact":
                self._rendezvous(st, present)
            if st.spec.occluder is not None:
                self._occluder(st, t_s, present)
        for vid in list(self.wreck_release_s):
            if vid in present:
                self._hold(vid)

    def after_step(self, t_s: float, pairs: list[tuple[str, str]]) -> None:
        """Turn both parties of a collision that involves an incident vehicle or a wreck into wrecks."""
        incident_ids = {v for st in self.states for v in st.vehicles + st.strikers}
        for a, b in pairs:
            if a in self.wreck_release_s or b in self.wreck_release_s or a in incident_ids or b in incident_ids:
                release = self._release_for(a, b, t_s)
                for v in (a, b):
                    if v not in self.wreck_release_s:
                        self.wreck_release_s[v] = release
                        self._hold(v)

    def make_wreck(self, vid: str, t_s: float, hold_s: float) -> None:
        """Freeze one vehicle (an ego that crashed, say) for ``hold_s`` seconds."""
        self.wreck_release_s.setdefault(vid, t_s + hold_s)
        self._hold(vid)

    def active_hazards(self) -> list[str]:
        """Ids of the incidents that have triggered and not yet cleared."""
        return [st.spec.incident_id for st in self.states if st.triggered_s is not None and not st.cleared]

    # ------------------------------------------------------------------ triggers

    def _should_trigger(self, inc: Incident, t_s: float, present: set[str]) -> bool:
        trig = inc.trigger
        if trig.time_s is not None:
            return t_s >= trig.time_s
        if trig.ego is None:
            return t_s >= 0.0
        if trig.ego not in present:
            return False
        d = self.sim.driving_distance_m(trig.ego, inc.edge, inc.pos_m, inc.lane)
        return 0.0 <= d <= trig.distance_m

    # ------------------------------------------------------------------ spawning

    def _add(self, vid: str, route: list[str], lane: int, pos_m: float, speed_mps: float, vtype: str = "passenger") -> str:
        self.sim.add_vehicle(vid, route, vtype=vtype, lane=lane, pos_m=pos_m, speed_mps=speed_mps)
        self.sim.set_lane_change_mode(vid, LC_NONE)
        self.sim.set_speed_mode(vid, SPEED_NO_CHECKS)
        self.sim.set_color(vid, (255, 140, 0, 255))
        return vid

    def _route_from(self, edge: str, vehicle: str | None = None) -> list[str]:
        """The incident edge, followed by the rest of a route through it (the given vehicle's, or an ego's)."""
        routes = [list(self.sim.route(vehicle))] if vehicle else []
        routes += [list(e.route) for e in self.scenario.egos]
        for route in routes:
            if edge in route:
                return route[route.index(edge):]
        return [edge]

    def _spawn(self, st: IncidentState, t_s: float) -> None:
        inc = st.spec
        st.triggered_s = t_s
        self.log.append((t_s, f"incident {inc.incident_id} ({inc.type}) triggered"))
        base = f"inc_{inc.incident_id}"
        route = self._route_from(inc.edge)
        release = t_s + inc.duration_s
        if inc.type == "stalled_vehicle":
            v = self._add(f"{base}_stalled", route, inc.lane, inc.pos_m, 0.0)
            st.vehicles.append(v)
            self.wreck_release_s[v] = release
        elif inc.type == "rear_end" and inc.victim:
            # a car pulls out in front of the victim (an actor ahead of the ego), which rams it
            lane_id = self.sim.lane_id(inc.victim)
            pos = self.sim.lane_pos_m(inc.victim) + inc.pull_out_ahead_m
            edge = self.sim.road_id(inc.victim)
            if edge.startswith(":") or pos > self.sim.lane_length(lane_id) - 1.0:
                st.triggered_s = None  # wait until the victim is on a normal edge with room ahead
                self.log.pop()
                return
            blocker = self._add(f"{base}_pulled_out", self._route_from(edge, inc.victim), int(lane_id.rsplit("_", 1)[1]),
                                pos, 0.0)
            self.sim.set_speed_mode(inc.victim, SPEED_NO_CHECKS)
            self.sim.set_lane_change_mode(inc.victim, LC_NONE)
            self.sim.set_speed(inc.victim, self.sim.speed_mps(inc.victim))
            st.vehicles.append(blocker)
            st.strikers.append(inc.victim)
            self.wreck_release_s[blocker] = release
        elif inc.type == "rear_end":
            victim = self._add(f"{base}_victim", route, inc.lane, inc.pos_m, 0.0)
            striker = self._add(f"{base}_striker", route, inc.lane, inc.pos_m - 22.0, STRIKER_SPEED_MPS)
            self.sim.set_speed(striker, STRIKER_SPEED_MPS)
            st.vehicles.append(victim)
            st.strikers.append(striker)
            self.wreck_release_s[victim] = release
        elif inc.type == "pileup":
            for lane in inc.lanes:
                head = self._add(f"{base}_l{lane}_0", route, lane, inc.pos_m - 2.0 * lane, 0.0)
                st.vehicles.append(head)
                self.wreck_release_s[head] = release
                for k in range(1, inc.vehicles_per_lane + 1):
                    v = self._add(f"{base}_l{lane}_{k}", route, lane, inc.pos_m - 2.0 * lane - 14.0 * k,
                                  PILEUP_SPEED_MPS)
                    self.sim.set_speed(v, PILEUP_SPEED_MPS)
                    st.strikers.append(v)
        elif inc.type == "side_impact":
            striker = self._add(f"{base}_striker", list(inc.striker_route), inc.striker_lane,
                                inc.striker_depart_pos_m, STRIKER_SPEED_MPS)
            self.sim.set_speed(striker, STRIKER_SPEED_MPS)
            st.strikers.append(striker)
            if inc.victim:
                st.vehicles.append(inc.victim)

    def _release_for(self, a: str, b: str, t_s: float) -> float:
        for st in self.states:
            if a in st.vehicles + st.strikers or b in st.vehicles + st.strikers:
                return (st.triggered_s or t_s) + st.spec.duration_s
        known = [self.wreck_release_s[v] for v in (a, b) if v in self.wreck_release_s]
        return max(known) if known else t_s + 60.0

    def _hold(self, vid: str) -> None:
        try:
            self.sim.set_speed_mode(vid, SPEED_NO_CHECKS)
            self.sim.set_lane_change_mode(vid, LC_NONE)
            self.sim.set_speed(vid, 0.0)
        except Exception:  # vehicle not inserted yet or already gone
            pass

    def _clear(self, st: IncidentState, t_s: float) -> None:
        st.cleared = True
        self.log.append((t_s, f"incident {st.spec.incident_id} cleared"))
        present = set(self.sim.vehicle_ids())
        drive_away = st.spec.clearance == "drive_away"
        for vid, rel in list(self.wreck_release_s.items()):
            if rel <= t_s + 1e-9:
                del self.wreck_release_s[vid]
                if vid in present and not self._is_ego(vid):
                    if drive_away:
                        self._set_free(vid)
                    else:
                        self.sim.remove(vid)

    def _set_free(self, vid: str) -> None:
        """Hand a held vehicle back to SUMO's driver model: it drives on along its route."""
        self.sim.set_speed_mode(vid, SPEED_ALL_CHECKS)
        self.sim.set_lane_change_mode(vid, LC_SUMO_DEFAULT)
        self.sim.release_speed(vid)
        self.sim.set_color(vid, (90, 160, 90, 255))

    def _is_ego(self, vid: str) -> bool:
        return any(e.ego_id == vid for e in self.scenario.egos)

    # ------------------------------------------------------------------ side impact

    def _path(self, vid: str, ahead_m: float = 150.0) -> np.ndarray:
        """Centre line ahead of a vehicle's front bumper along its next links (60, 2)."""
        lane = self.sim.lane_id(vid)
        poly = lanepath.lane_chain(self.sim.lane_shape, lane, self.sim.next_links(vid, lane))
        return lanepath.sample_ahead(poly, self.sim.lane_pos_m(vid), ahead_m, n_points=60)

    def _rendezvous(self, st: IncidentState, present: set[str]) -> None:
        """Set the striker's speed so that its front meets the victim's side at the conflict point."""
        if not st.strikers or not st.vehicles:
            return
        striker, victim = st.strikers[0], st.vehicles[0]
        if striker not in present or victim not in present or striker in self.wreck_release_s:
            return
        if st.locked_speed_mps is not None:
            self.sim.set_speed(striker, st.locked_speed_mps)
            return
        cross = geometry.first_crossing(self._path(victim), self._path(striker))
        if cross is None:
            return
        d_victim, d_striker = cross
        v_victim = max(self.sim.speed_mps(victim), 1.0)
        t_meet = (d_victim + 0.5 * self.sim.length_m(victim)) / v_victim
        speed = float(np.clip(d_striker / max(t_meet, 0.1), 3.0, 22.0))
        if self._is_ego(victim) and d_striker / max(speed, 0.1) <= RENDEZVOUS_LOCK_S:
            st.locked_speed_mps = speed  # an ego may react: the striker no longer adapts to it
        self.sim.set_speed(striker, speed)

    # ------------------------------------------------------------------ occluder

    def _occluder(self, st: IncidentState, t_s: float, present: set[str]) -> None:
        occ = st.spec.occluder
        assert occ is not None  # called only for incidents with an occluder
        vid = occ.actor
        if vid not in present or st.swerved and st.swerve_started_s is None:
            return
        sim = self.sim
        if st.swerved:
            assert st.swerve_started_s is not None  # returned above otherwise
            if sim.lane_index(vid) == occ.to_lane or t_s - st.swerve_started_s > 1.5:
                sim.set_speed_mode(vid, SPEED_ALL_CHECKS)
                sim.release_speed(vid)
                st.swerve_started_s = None
            return
        leader = sim.leader(vid, 400.0)
        hazard_ids = set(self.wreck_release_s) | set(st.vehicles) | set(st.strikers)
        if not leader or leader[0] not in hazard_ids:
            sim.set_speed_mode(vid, SPEED_ALL_CHECKS)
            sim.release_speed(vid)
            return
        gap = leader[1]
        if gap > occ.swerve_distance_m:
            # keep cruising: the truck driver notices the wreck late
            sim.set_speed_mode(vid, SPEED_NO_CHECKS)
            sim.set_speed(vid, sim.speed_mps(vid))
            return
        sim.set_lane_change_mode(vid, LC_TRACI_SAFE)
        sim.change_lane(vid, occ.to_lane, 3.0)
        st.swerved = True
        st.swerve_started_s = t_s
        self.log.append((t_s, f"occluder {vid} swerves to lane {occ.to_lane} {gap:.1f} m before the wreck"))
