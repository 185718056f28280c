"""Hazard-alert intake of the ego: decode, authenticate, de-duplicate and validate DENMs.

Checks, in order (the first that fails names the reason the alert is dropped and counted):

1. ``malformed``: not a well-formed schema-1 DENM;
2. ``stale``: generation time more than ``max_age_s`` away from now (old or from the future);
3. ``out_of_area``: the ego is farther than the alert's relevance distance from the event;
4. ``unknown_key``: the signer is not a trusted RSU; ``bad_signature``: it does not verify;
5. ``replay``: this action id with this reference time was seen before, or it is an update of an
   action whose termination (with a later reference time) was received already;
6. the paper's validity rule (``eq:valid1``) generalised to curved roads and junctions:
   ``not_ahead``: the event does not lie on the ego's remaining route within ``lookahead_m``
   (measured along the route, not along a straight axis; an event on an edge off the route, such
   as inside a junction, counts when it lies within ``PATH_MATCH_M`` of the path ahead); ``outdated``: ``|t_h - t_now| >=
   delta_t_s`` with ``t_h`` the absolute hazard time (reference time + ``t_h_s``);
7. ``own_vehicle`` (checked before 6): a stationary-vehicle alert placed on the ego's own
   footprint (within ``OWN_MARGIN_M``) reports the ego itself, stopped; braking for it would hold
   the ego still and keep the alert alive for good.

A termination that passes 1-5 removes its hazard. Accepted alerts form ``hazards`` (the paper's
H_val), keyed by action id, and expire after their validity. ``events()`` is what the planners
see: the hazards with reports of the same event from several RSUs (the same cause, within
``SAME_EVENT_M``) merged into the one accepted first, so the ego reacts once and keeps the earliest
alert. Nothing raises on bad input.
"""
from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from react_cosim.scenario.settings import V2xSettings
from react_cosim.wire import denm, signing
from react_cosim.world import geometry

PATH_MATCH_M = 8.0  # an event this close to the path ahead lies on it
SAME_EVENT_M = 10.0  # two RSUs reporting the same cause this close together report one event
OWN_MARGIN_M = 1.0  # a stationary-vehicle event this close around the ego's footprint reports the ego
REASONS = denm.REJECTION_REASONS  # the one list (``wire.denm``), also the keys ``plan.v2x.rejected`` may carry


def on_footprint(point_xy: tuple[float, float], box: tuple, margin_m: float = OWN_MARGIN_M) -> bool:
    """Whether a map point (m) lies on the box ``(x_m, y_m, yaw_rad, length_m, width_m)`` (centre,
    map frame) grown by ``margin_m`` (m) on every side."""
    x, y, yaw, length_m, width_m = (float(v) for v in box)
    dx, dy = float(point_xy[0]) - x, float(point_xy[1]) - y
    forward, left = geometry.rotate_into(dx, dy, math.cos(yaw), math.sin(yaw))
    return abs(forward) <= 0.5 * length_m + margin_m and abs(left) <= 0.5 * width_m + margin_m


class RoutePosition:
    """Arc-length positions along the ego's route: ``[[edge, offset_m], ...]`` (offset of the edge start)."""

    def __init__(self, route: list):
        self.edges = [str(e) for e, _ in route]
        self.offsets = [float(o) for _, o in route]

    def of(self, edge: str, lane_pos_m: float, from_index: int) -> float | None:
        """Route position (m) of a point on ``edge`` at or after route index ``from_index``."""
        for i in range(max(0, from_index), len(self.edges)):
            if self.edges[i] == edge:
                return self.offsets[i] + lane_pos_m
        return None


class AlertValidator:
    """Per-ego alert validation state for one episode."""

    def __init__(self, trusted_keys: dict[str, str], route: RoutePosition, settings: V2xSettings,
                 replay_cache: int = 4096):
        self.keys = {}
        for name, hex_key in trusted_keys.items():
            try:
                self.keys[name] = signing.public_key(hex_key)
            except ValueError:
                pass
        self.route = route
        self.s = settings
        self._seen: OrderedDict = OrderedDict()
        self._ended: OrderedDict = OrderedDict()  # action id -> reference time (s) of its termination
        self._cache = replay_cache
        self.hazards: dict[tuple[int, int], dict] = {}
        self.accepted = 0
        self.terminations = 0
        self.rejected = {r: 0 for r in REASONS}
        self.first_valid_t_s: float | None = None
        self._where: tuple | None = None  # (route position, route index, path) the cached distances hold for
        self._ahead: dict[tuple[int, int], tuple[dict, float | None]] = {}  # action id -> (body, ahead_m) there

    def ingest(self, payload, t_now_s: float, ego_xy: tuple[float, float], ego_route_pos_m: float,
               route_index: int, path_xy: np.ndarray | None = None, ego_box: tuple | None = None) -> str:
        """Process one received payload; return ``accepted``, ``terminated`` or the rejection reason.

        ``path_xy`` (P, 2), the ego's path ahead from its front bumper, places events whose edge
        is not on the route (inside a junction, say) by their map position instead. ``ego_box``
        ``(x_m, y_m, yaw_rad, length_m, width_m)``, the ego's footprint (centre, map frame),
        recognises alerts about the ego itself (``own_vehicle``)."""
        reason = self._check(payload, t_now_s, ego_xy, ego_route_pos_m, route_index, path_xy, ego_box)
        if reason in REASONS:
            self.rejected[reason] += 1
        return reason

    def _check(self, payload, t_now, ego_xy, ego_pos, route_index, path_xy, ego_box=None) -> str:
        try:
            alert = denm.decode(payload)
        except denm.DenmError:
            return "malformed"
        body = alert.body
        if abs(body["generation_time_s"] - t_now) > self.s.max_age_s:
            return "stale"
        if math.hypot(body["event_x_m"] - ego_xy[0], body["event_y_m"] - ego_xy[1]) > body["relevance_distance_m"]:
            return "out_of_area"
        key = self.keys.get(body["signer"])
        if key is None:
            return "unknown_key"
        if not signing.verify(key, alert.signature, alert.signed):
            return "bad_signature"
        rid = (body["station_id"], body["sequence"], body["reference_time_s"], body["termination"])
        action = (body["station_id"], body["sequence"])
        if rid in self._seen or (not body["termination"] and body["reference_time_s"] <= self._ended.get(action, -1.0)):
            return "replay"  # seen before, or an update older than the termination already received
        self._seen[rid] = True
        if len(self._seen) > self._cache:
            self._seen.popitem(last=False)
        if body["termination"]:
            self.terminations += 1
            self.hazards.pop(action, None)
            self._ended[action] = max(body["reference_time_s"], self._ended.pop(action, -1.0))
            if len(self._ended) > self._cache:
                self._ended.popitem(last=False)
            return "terminated"
        if (ego_box is not None and body["cause"] == denm.CAUSE_STATIONARY_VEHICLE
                and on_footprint((body["event_x_m"], body["event_y_m"]), ego_box)):
            return "own_vehicle"
        ahead = self._ahead_here(action, body, ego_pos, route_index, path_xy)
        if ahead is None:
            return "not_ahead"
        if abs(body["reference_time_s"] + body["t_h_s"] - t_now) >= self.s.delta_t_s:
            return "outdated"
        self.hazards[action] = body
        self.accepted += 1
        if self.first_valid_t_s is None:
            self.first_valid_t_s = t_now
        return "accepted"

    def ahead_m(self, body: dict, ego_route_pos_m: float, route_index: int, path_xy: np.ndarray | None) -> float | None:
        """Distance (m) along the route from the ego's front bumper to the event, or None when the
        event is not on the remaining route within the look-ahead."""
        ev = self.route.of(body["edge"], body["lane_pos_m"], route_index)
        ahead = None if ev is None else ev - ego_route_pos_m
        if ahead is None and path_xy is not None and len(path_xy) >= 2:
            s, lat = geometry.polyline_project(path_xy, np.array([[body["event_x_m"], body["event_y_m"]]]))
            if abs(lat[0]) <= PATH_MATCH_M and s[0] <= geometry.polyline_lengths(path_xy)[-1]:
                ahead = float(s[0])
        if ahead is None or not (-self.s.behind_margin_m <= ahead <= self.s.lookahead_m):
            return None
        return ahead

    def _ahead_here(self, action: tuple[int, int], body: dict, ego_route_pos_m: float, route_index: int,
                    path_xy: np.ndarray | None) -> float | None:
        """``ahead_m`` of one hazard where the ego is this step, computed once per step (the
        alert's acceptance and the planner's query share it)."""
        where = self._where
        if where is None or where[0] != ego_route_pos_m or where[1] != route_index or where[2] is not path_xy:
            self._where, self._ahead = (ego_route_pos_m, route_index, path_xy), {}
        hit = self._ahead.get(action)
        if hit is not None and hit[0] is body:
            return hit[1]
        ahead = self.ahead_m(body, ego_route_pos_m, route_index, path_xy)
        self._ahead[action] = (body, ahead)
        return ahead

    def hazards_ahead(self, ego_route_pos_m: float, route_index: int,
                      path_xy: np.ndarray | None) -> list[tuple[dict, float]]:
        """``(body, ahead_m)`` of every event (``events``) that lies ahead on the route, with its
        distance (m) from the ego's front bumper; ``path_xy`` (P, 2) must be the array given to
        ``ingest`` this step for the distances found at acceptance to be reused."""
        ahead_of: dict[int, float] = {}

        def usable(body: dict) -> bool:
            action = (body["station_id"], body["sequence"])
            ahead = self._ahead_here(action, body, ego_route_pos_m, route_index, path_xy)
            if ahead is not None:
                ahead_of[id(body)] = ahead
            return ahead is not None

        return [(body, ahead_of[id(body)]) for body in self.events(usable)]

    def events(self, usable=None) -> list[dict]:
        """The active hazards, one per event: in the order they were first accepted, a hazard is
        left out when one kept already comes from another station with the same cause within
        ``SAME_EVENT_M`` (several RSUs seeing one crash). One RSU's own events stay apart.
        ``usable(body)``: only hazards it accepts take part (the ones ahead on the route), so a
        report that is usable is never hidden behind one that is not."""
        kept: list[dict] = []
        for body in self.hazards.values():
            if usable is not None and not usable(body):
                continue
            if not any(k["station_id"] != body["station_id"] and k["cause"] == body["cause"]
                       and math.hypot(k["event_x_m"] - body["event_x_m"], k["event_y_m"] - body["event_y_m"]) <= SAME_EVENT_M
                       for k in kept):
                kept.append(body)
        return kept

    def expire(self, t_now_s: float) -> None:
        """Drop hazards whose validity ran out."""
        for action, body in list(self.hazards.items()):
            if body["reference_time_s"] + body["validity_s"] < t_now_s:
                del self.hazards[action]

    def stats(self) -> dict:
        """Counts of accepted alerts, terminations and rejections by reason, the first valid alert's time (s) and active hazards."""
        return {"accepted": self.accepted, "terminations": self.terminations, "rejected": dict(self.rejected),
                "first_valid_t_s": self.first_valid_t_s, "active": len(self.hazards)}
