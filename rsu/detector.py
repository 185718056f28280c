"""Incident detection of a roadside unit from what it senses each step. Pure.

Rules (units in names; the roles are in docs/architecture.md):

* a SUMO-registered collision in the sensing area raises an *accident* event (cause 2) at once;
  later collisions involving the same vehicles join it (pile-up);
* a vehicle stationary (speed < ``STOP_SPEED_MPS``) for ``stationary_delay_s`` that is not
  explained by a red/amber stop line or a give-way/stop line (within ``RED_LIGHT_EXPLAINS_M``),
  by waiting inside a junction, or by queueing behind another road user just ahead (gap < ``QUEUE_GAP_M``, lateral
  offset < ``QUEUE_LATERAL_M``) raises a *stationary vehicle* event (94);
* an event ends when none of its vehicles has been sensed for ``GONE_S``; a stationary-vehicle
  event that no crash joined also ends once every one of its sensed vehicles drives again (speed
  >= ``MOVING_AGAIN_MPS``): the stop was a false alert, so it is terminated instead of following
  the vehicle down the road;
* optionally (``conflict_ttc_s`` > 0) two moving vehicles on crossing paths whose closest
  approach is under ``CONFLICT_MISS_M`` within ``conflict_ttc_s`` raise a *collision risk* event
  (97) with ``t_h_s`` > 0; it becomes an accident if they do collide. A vehicle approaching a red
  light that brakes, or could still stop gently, is expected to stop and is left out;
* settable imperfections: ``delay_s`` before the first report, ``miss_prob`` per event (never
  reported), and ``false_alarm_per_min`` bogus stationary-vehicle events, all drawn from the
  seeded generator handed in.

Observation rows are the named ``rsu_obs.vehicles`` rows of ``react_cosim.wire.rows``
(``RSU_VEHICLE_FIELDS``); ``lane_pos_m`` is the front bumper; ``turn`` is SUMO's direction of the
vehicle's next link (``l`` left, ``s`` straight, ``r`` right: what its turn indicator shows) and
``link_state`` that link's state (``g`` = green but must yield).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from react_cosim.scenario.settings import DetectionSettings
from react_cosim.wire import denm
from react_cosim.world import geometry

STOP_SPEED_MPS = 0.3
RED_LIGHT_EXPLAINS_M = 8.0  # stopped at the stop line; those queued behind are explained by the queue rule
QUEUE_GAP_M = 15.0
QUEUE_LATERAL_M = 1.6
GONE_S = 1.0
MOVING_AGAIN_MPS = 1.0  # a stationary-vehicle event ends once its vehicles drive at least this fast
FALSE_ALARM_LIFETIME_S = 3.0
CONFLICT_MIN_SPEED_MPS = 2.0
CONFLICT_MISS_M = 2.5
RISK_GRACE_S = 2.0
RED_LIGHT_WATCH_M = 80.0
BRAKING_MPS2 = 0.5
GENTLE_STOP_MPS2 = 2.0
LTAP_WINDOW_S = 1.5


@dataclass
class Event:
    """One detected incident: DENM sequence and cause code, the vehicle ids involved, detection, last-seen and
    last-sent times (s), the reported place (map x, y in m; edge, lane, lane position in m; heading in rad),
    time to the hazard ``t_h_s`` (s, collision risks) and its missed / false-alarm / ended flags."""

    sequence: int
    cause: int
    vehicles: set
    detection_time_s: float
    x_m: float = 0.0
    y_m: float = 0.0
    edge: str = ""
    lane_index: int = 0
    lane_pos_m: float = 0.0
    direction_rad: float = 0.0
    last_seen_s: float = 0.0
    last_sent_s: float | None = None
    missed: bool = False
    false_alarm: bool = False
    ended: bool = False
    termination_sent: bool = False
    t_h_s: float = 0.0
    extra: dict = field(default_factory=dict)


class Detector:
    """Keeps the events of one RSU for one episode."""

    def __init__(self, settings: DetectionSettings, rng: np.random.Generator, step_length_s: float):
        self.s = settings
        self.rng = rng
        self.dt = step_length_s
        self.events: list[Event] = []
        self._since: dict[str, float] = {}
        self._prev_speed: dict[str, float] = {}
        self._accel: dict[str, float] = {}
        self._next_seq = 0

    def _new(self, cause: int, vehicles: set, t_s: float) -> Event:
        ev = Event(sequence=self._next_seq, cause=cause, vehicles=set(vehicles), detection_time_s=t_s, last_seen_s=t_s)
        self._next_seq = (self._next_seq + 1) % 65536
        ev.missed = bool(self.rng.random() < self.s.miss_prob)
        self.events.append(ev)
        return ev

    def _event_of(self, vid: str) -> Event | None:
        for ev in self.events:
            if not ev.ended and vid in ev.vehicles:
                return ev
        return None

    def update(self, t_s: float, vehicles: list, collisions: list) -> None:
        """Digest one step of observations."""
        rows = {r["id"]: r for r in vehicles}
        self._accel = {v: (r["speed_mps"] - self._prev_speed[v]) / self.dt for v, r in rows.items() if v in self._prev_speed}
        self._prev_speed = {v: r["speed_mps"] for v, r in rows.items()}
        self._collisions(t_s, collisions)
        self._stationary(t_s, rows)
        if self.s.conflict_ttc_s > 0:
            self._predict_conflicts(t_s, rows)
            self._left_turn_across_path(t_s, rows)
        if self.s.false_alarm_per_min > 0 and rows:
            self._false_alarm(t_s, rows)
        for ev in self.events:
            if not ev.ended:
                self._follow(ev, t_s, rows)

    def _collisions(self, t_s: float, collisions: list) -> None:
        """Accident events for this step's SUMO-registered collisions ``(a, b)`` (vehicle ids): a pair
        joins an open event of either vehicle (which becomes an accident) or starts one."""
        for a, b in collisions:
            ev = self._event_of(a) or self._event_of(b)
            if ev is None:
                ev = self._new(denm.CAUSE_ACCIDENT, {a, b}, t_s)
            elif ev.cause != denm.CAUSE_ACCIDENT:
                ev.cause, ev.t_h_s = denm.CAUSE_ACCIDENT, 0.0
            ev.vehicles |= {a, b}

    def _stationary(self, t_s: float, rows: dict) -> None:
        """Track how long each sensed vehicle has been stopped *and unexplained*; a stationary-vehicle
        event for one stopped ``stationary_delay_s`` or longer that no open event covers."""
        for vid, r in rows.items():  # time since stationary *and unexplained*
            if r["speed_mps"] < STOP_SPEED_MPS and not self._explained(r, rows):
                self._since.setdefault(vid, t_s)
            else:
                self._since.pop(vid, None)
        for vid in list(self._since):
            if vid not in rows:
                del self._since[vid]
                continue
            if t_s - self._since[vid] >= self.s.stationary_delay_s and self._event_of(vid) is None:
                self._new(denm.CAUSE_STATIONARY_VEHICLE, {vid}, t_s)

    def _false_alarm(self, t_s: float, rows: dict) -> None:
        """With probability ``false_alarm_per_min`` / 60 x step length, a false stationary-vehicle event
        placed at a sensed vehicle drawn at random (``rows``: not empty)."""
        if self.rng.random() < self.s.false_alarm_per_min / 60.0 * self.dt:
            vid = sorted(rows)[int(self.rng.integers(len(rows)))]
            ev = self._new(denm.CAUSE_STATIONARY_VEHICLE, set(), t_s)
            ev.false_alarm = True
            self._place(ev, [rows[vid]])

    def _follow(self, ev: Event, t_s: float, rows: dict) -> None:
        """Move an open event with its sensed vehicles, or end it: its vehicles drive on, its predicted
        collision did not happen, or it was not seen for ``GONE_S`` (a false alarm: after its lifetime)."""
        seen = [rows[v] for v in sorted(ev.vehicles) if v in rows]
        if seen:
            if self._moving_again(ev, seen):
                ev.ended = True  # no crash followed the stop: a false alert, cancelled
                return
            ev.last_seen_s = t_s
            self._place(ev, seen)
            if ev.cause == denm.CAUSE_COLLISION_RISK:
                ev.x_m, ev.y_m = ev.extra["conflict_xy"]
                if t_s > ev.detection_time_s + ev.t_h_s + RISK_GRACE_S:
                    ev.ended = True  # the predicted collision did not happen
                    return
        limit = FALSE_ALARM_LIFETIME_S if ev.false_alarm else GONE_S
        if t_s - (ev.detection_time_s if ev.false_alarm else ev.last_seen_s) > limit:
            ev.ended = True

    @staticmethod
    def _moving_again(ev: Event, seen: list) -> bool:
        """A stationary-vehicle event (not a false alarm, which expires by itself) whose sensed
        vehicles all drive at ``MOVING_AGAIN_MPS`` or faster: the stop is over, no crash joined it."""
        return (ev.cause == denm.CAUSE_STATIONARY_VEHICLE and not ev.false_alarm
                and all(r["speed_mps"] >= MOVING_AGAIN_MPS for r in seen))

    @staticmethod
    def _place(ev: Event, seen: list) -> None:
        ev.x_m = float(np.mean([r["x_m"] for r in seen]))
        ev.y_m = float(np.mean([r["y_m"] for r in seen]))
        ev.direction_rad = float(math.atan2(np.mean([math.sin(r["yaw_rad"]) for r in seen]),
                                            np.mean([math.cos(r["yaw_rad"]) for r in seen])))
        rear = min(seen, key=lambda r: (r["lane_pos_m"] - r["length_m"], r["id"]))  # upstream end of the blockage
        ev.edge, ev.lane_index, ev.lane_pos_m = (str(rear["edge"]), int(rear["lane_index"]),
                                                 max(0.0, float(rear["lane_pos_m"] - rear["length_m"])))

    @staticmethod
    def _explained(r: dict, rows: dict) -> bool:
        """A stop explained by traffic control: at a red/amber stop line, waiting inside a junction
        (yielding to oncoming traffic), or queued behind another road user just ahead of it."""
        tls_dist, tls_state = r["tls_dist_m"], r["tls_state"]
        if tls_state in ("r", "y", "u") and tls_dist is not None and tls_dist < RED_LIGHT_EXPLAINS_M:
            return True
        if str(r["lane_id"]).startswith(":"):
            return True
        if r["link_state"] in ("m", "s", "=", "g") and r["to_lane_end_m"] < RED_LIGHT_EXPLAINS_M:
            return True  # waiting at a give-way or stop line
        c, s = math.cos(r["yaw_rad"]), math.sin(r["yaw_rad"])
        for o in rows.values():
            if o["id"] == r["id"]:
                continue
            dx, dy = o["x_m"] - r["x_m"], o["y_m"] - r["y_m"]
            lon, lat = geometry.rotate_into(dx, dy, c, s)
            gap = lon - 0.5 * (r["length_m"] + o["length_m"])
            if 0.0 <= gap < QUEUE_GAP_M and abs(lat) < QUEUE_LATERAL_M:
                return True
        return False

    def _predict_conflicts(self, t_s: float, rows: dict) -> None:
        """Collision-risk events (cause 97, ``t_h > 0``) for moving pairs on crossing paths whose
        constant-velocity closest approach comes within ``CONFLICT_MISS_M`` in under
        ``conflict_ttc_s``. Pairs in the same lane (ordinary following) are left to the
        stationary/collision rules."""
        moving = [r for r in rows.values() if r["speed_mps"] > CONFLICT_MIN_SPEED_MPS and not self._will_stop(r)]
        for i, a in enumerate(moving):
            for b in moving[i + 1:]:
                if a["lane_id"] == b["lane_id"] or abs(math.cos(a["yaw_rad"] - b["yaw_rad"])) > 0.9:
                    continue  # same lane, or (anti)parallel traffic
                if self._event_of(a["id"]) or self._event_of(b["id"]):
                    continue
                if "y" in (a["tls_state"], b["tls_state"]) and "r" in (a["tls_state"], b["tls_state"]):
                    continue  # phase change: one clears on amber while the other anticipates its green
                pa, pb = np.array([a["x_m"], a["y_m"]]), np.array([b["x_m"], b["y_m"]])
                va = a["speed_mps"] * np.array([math.cos(a["yaw_rad"]), math.sin(a["yaw_rad"])])
                vb = b["speed_mps"] * np.array([math.cos(b["yaw_rad"]), math.sin(b["yaw_rad"])])
                dp, dv = pb - pa, vb - va
                tca = -float(dp @ dv) / max(float(dv @ dv), 1e-9)
                if not 0.0 < tca <= self.s.conflict_ttc_s:
                    continue
                miss = float(np.linalg.norm(dp + tca * dv))
                if miss < CONFLICT_MISS_M:
                    ev = self._new(denm.CAUSE_COLLISION_RISK, {a["id"], b["id"]}, t_s)
                    ev.t_h_s = round(tca, 3)
                    cp = pa + tca * va
                    ev.extra["conflict_xy"] = (float(cp[0]), float(cp[1]))
                    self._place(ev, [a, b])
                    ev.x_m, ev.y_m = ev.extra["conflict_xy"]

    def _left_turn_across_path(self, t_s: float, rows: dict) -> None:
        """Failure-to-yield risk (cause 97): a vehicle that must yield at the next junction (a left
        turn on a yield-green link, or a minor-road link ``m`` / stop ``s``) keeps its speed towards
        it while a vehicle with right of way (``G`` / ``M``) on a crossing or oncoming path will
        arrive within ``LTAP_WINDOW_S`` of it; ``t_h`` is the yielding vehicle's time to the junction."""
        def eta(r):
            if r["speed_mps"] <= CONFLICT_MIN_SPEED_MPS:
                return None
            return r["to_lane_end_m"] / r["speed_mps"]

        def must_yield(r):
            if r["turn"] == "l" and r["link_state"] == "g":
                return True
            # minor road / stop sign: only once it can no longer stop gently before the junction
            return (r["link_state"] in ("m", "s")
                    and r["speed_mps"] * r["speed_mps"] / (2.0 * max(r["to_lane_end_m"], 0.5)) > GENTLE_STOP_MPS2)

        yielding = [r for r in rows.values() if must_yield(r)
                    and self._accel.get(r["id"], 0.0) > -BRAKING_MPS2 and eta(r) is not None]
        for a in yielding:
            ta = eta(a)
            if ta > self.s.conflict_ttc_s or self._event_of(a["id"]):
                continue
            for b in rows.values():
                if b["id"] == a["id"] or b["link_state"] not in ("G", "M") or eta(b) is None:
                    continue
                if math.cos(a["yaw_rad"] - b["yaw_rad"]) > 0.7 or abs(eta(b) - ta) > LTAP_WINDOW_S:
                    continue  # same direction, or not arriving together
                ev = self._new(denm.CAUSE_COLLISION_RISK, {a["id"], b["id"]}, t_s)
                ev.t_h_s = round(ta, 3)
                self._place(ev, [b])
                ev.extra["conflict_xy"] = (ev.x_m + b["speed_mps"] * ta * math.cos(b["yaw_rad"]),
                                           ev.y_m + b["speed_mps"] * ta * math.sin(b["yaw_rad"]))
                ev.x_m, ev.y_m = ev.extra["conflict_xy"]
                break

    def _will_stop(self, r: dict) -> bool:
        """A vehicle approaching a red/amber light that is braking, or can still stop gently."""
        tls_dist, tls_state = r["tls_dist_m"], r["tls_state"]
        if tls_state not in ("r", "y", "u") or tls_dist is None or tls_dist > RED_LIGHT_WATCH_M:
            return False
        braking = self._accel.get(r["id"], 0.0) <= -BRAKING_MPS2
        need = r["speed_mps"] * r["speed_mps"] / (2.0 * max(tls_dist, 0.5))
        return braking or need <= GENTLE_STOP_MPS2

    def due(self, t_s: float, repeat_interval_s: float) -> list[tuple[Event, bool]]:
        """Events to send now: ``(event, termination)`` (first report, repetition or termination)."""
        out = []
        for ev in self.events:
            if ev.missed or t_s < ev.detection_time_s + self.s.delay_s:
                continue
            if ev.ended:
                if ev.last_sent_s is not None and not ev.termination_sent:
                    ev.termination_sent = True
                    out.append((ev, True))
                continue
            if ev.last_seen_s < t_s - 1e-9 and not ev.false_alarm:
                continue  # not sensed this step: no update until it is seen again or ends
            if ev.last_sent_s is None or t_s - ev.last_sent_s >= repeat_interval_s - 1e-9:
                ev.last_sent_s = t_s
                out.append((ev, False))
        return out
