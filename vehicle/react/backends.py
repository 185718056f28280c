"""REACT planner backends behind one interface, and the data structuring they share. Pure.

``Backend.residuals(ctx, state)`` returns M ego-frame residuals ``(dx, dy)`` (m) for the nominal
plan's positions at ``t0 + 0.5 j`` s (see ``rtf``). Backends:

* ``alert_brake``: the naive baseline: on any valid hazard, brake to a stop at ``BRAKE_MPS2``;
* ``rule``: a transparent REACT planner using only REACT's inputs (the alert's position along the
  route and beside the path, the navigation path, the ego's speed, the lanes beside the ego and the
  road users its sensors show). If a standing hazard (``t_h <= 0``) blocks the ego's lane and an adjacent lane is free of
  visible road users up to past the hazard, shift into it (lateral residuals of one lane width);
  once the hazard is beside the ego's lane and its surroundings are in sensor range and clear,
  hand back to the nominal plan (which then returns to the route). Otherwise keep the nominal
  plan while a comfortable stop short of the hazard is still possible, and follow the speed
  profile that stops ``STOP_MARGIN_M`` before the hazard's upstream end once it is not (harder
  when needed, up to the braking limit).

The backends' output format equals the VLM's, so the same RTF and sim path serve both.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from react_cosim.vehicle.react import prompt
from react_cosim.wire import rows as wire_rows
from react_cosim.wire.messages import Sensor
from react_cosim.world import geometry

BRAKE_MPS2 = 3.5
STOP_MARGIN_M = 8.0
RULE_COMFORT_MPS2 = 2.5
HISTORY_S = 2.0
HISTORY_DT_S = 0.5
WAYPOINT_SPACING_M = 10.0
N_WAYPOINTS = 8
SHIFT_BEHIND_M = 30.0      # the adjacent lane must be free from this far behind the front bumper
SHIFT_PAST_HAZARD_M = 20.0  # ... to this far past the hazard
PASS_STOPPED_MPS = 2.0      # a visible road user slower than this near the hazard blocks a pass


@dataclass
class QueryState:
    """What a backend sees besides the prompt context: ego speed (m/s), the nearest hazard's
    distance along the route from the front bumper (m) and its time ``t_h_s`` (s, 0 = occurred),
    and the braking limit (m/s^2)."""

    speed_mps: float
    hazard_ahead_m: float
    brake_limit_mps2: float
    t_h_s: float
    lanes: "LaneView | None" = None
    bev_pair: np.ndarray | None = None  # (2, S, S, 3) uint8, now and dt ago (for backends that read it)
    # for the privileged bounds only (``bound``): the sensor message's ``privileged`` observation
    # (for alert_oracle, what its accepted alerts told of) and the ego's box (cx, cy, yaw, length,
    # width) in m / rad
    privileged: dict | None = None
    ego_box: tuple[float, float, float, float, float] | None = None


@dataclass
class LaneView:
    """The ego's lane situation for a lane-shift decision (all from its own sensors and map).

    ``hazard_lateral_m``: signed offset (m, left +) of the hazard from the ego's path (its lane's
    centre line ahead), None when the hazard lies beyond the known path. ``lanes_left`` /
    ``lanes_right``: lanes of the ego's edge beside its own. ``road_users``: (N, 4) rows ``(s_m,
    lateral_m, speed_mps, length_m)`` of the visible road users projected on the path (s from the
    front bumper)."""

    lane_width_m: float
    lanes_left: int
    lanes_right: int
    sensing_range_m: float
    hazard_lateral_m: float | None
    road_users: np.ndarray


class History:
    """Ego states of the last ``HISTORY_S`` seconds: rows ``(t_s, x_m, y_m, yaw_rad, speed_mps)``."""

    def __init__(self) -> None:
        self.rows: deque = deque()

    def add(self, t_s: float, x: float, y: float, yaw: float, v: float) -> None:
        """Append the ego state at ``t_s`` (s): position (m), yaw (rad) and speed (m/s); drop rows older than ``HISTORY_S``."""
        self.rows.append((t_s, x, y, yaw, v))
        while self.rows and self.rows[0][0] < t_s - HISTORY_S - 1e-9:
            self.rows.popleft()

    def sampled(self, t_s: float) -> list:
        """Rows at ``HISTORY_DT_S`` spacing ending now (oldest first)."""
        want = [t_s - k * HISTORY_DT_S for k in range(int(HISTORY_S / HISTORY_DT_S), -1, -1)]
        rows = list(self.rows)
        out: list = []
        for w in want:
            best = min(rows, key=lambda r: abs(r[0] - w)) if rows else None
            if best is not None and abs(best[0] - w) < HISTORY_DT_S / 2 and (not out or out[-1] != best):
                out.append(best)
        return out


def build_context(sensor: Sensor, hazards: list, history: History, nominal_pts: np.ndarray, times: np.ndarray) -> prompt.Context:
    """C_t = {H_val, N_eff, S_ego} in the ego frame (plus the nominal plan points).

    ``hazards``: rows ``(body, ahead_m)`` of valid alerts with their distance along the route."""
    ego = sensor.ego
    ex, ey, yaw = ego["x_m"], ego["y_m"], ego["yaw_rad"]
    t0 = float(sensor.t_s)
    hz = []
    for body, ahead in hazards:
        x, y = prompt.to_ego_frame(body["event_x_m"], body["event_y_m"], ex, ey, yaw)
        hz.append((body["cause"], x, y, body["reference_time_s"] + body["t_h_s"] - t0, ahead))
    path = np.asarray(sensor.path, dtype=float).reshape(-1, 2)
    wps = []
    if len(path) >= 2:
        total = geometry.polyline_lengths(path)[-1]
        for s in np.arange(WAYPOINT_SPACING_M, min(total, WAYPOINT_SPACING_M * N_WAYPOINTS) + 1e-6, WAYPOINT_SPACING_M):
            px, py = geometry.polyline_point_at(path, [s])[0]
            wps.append(prompt.to_ego_frame(px, py, ex, ey, yaw))
    hist = [(t - t0, *prompt.to_ego_frame(x, y, ex, ey, yaw), v) for t, x, y, _, v in history.sampled(t0)]
    nom = [(t - t0, *prompt.to_ego_frame(x, y, ex, ey, yaw)) for t, (x, y) in zip(times, nominal_pts)]
    return prompt.Context(hazards=tuple(hz), waypoints=tuple(wps), history=tuple(hist), nominal=tuple(nom),
                          speed_mps=float(ego["speed_mps"]), speed_limit_mps=float(ego["speed_limit_mps"]),
                          lanes_left=int(ego.get("lanes_left", 0)), lanes_right=int(ego.get("lanes_right", 0)))


def _profile_residuals(ctx: prompt.Context, st: QueryState, speeds_fn) -> list[tuple[float, float]]:
    """Residuals that move each nominal point to the along-path distance of a speed profile."""
    out = []
    for (t, nx, ny) in ctx.nominal:
        d = speeds_fn(t)  # distance travelled by time t (m)
        # the nominal point's forward coordinate approximates its distance along the path; a stop
        # profile only ever holds the ego back, so the nominal stack's own limits (a braking leader,
        # a red light) still apply
        out.append((round(min(d - nx, 0.0), 3), 0.0))
    return out


def braking_distance(v: float, a: float, t: float) -> float:
    """Distance (m) after t seconds braking at a from speed v, stopping at 0."""
    t_stop = v / a if a > 0 else math.inf
    tt = min(t, t_stop)
    return v * tt - 0.5 * a * tt * tt


class AlertBrake:
    """The naive baseline: on any valid hazard, brake to a stop at ``BRAKE_MPS2``."""

    name = "alert_brake"
    latency_s = 0.0
    needs_bev = False
    format_failures = 0
    reason = "alert brake"

    def residuals(self, ctx: prompt.Context, st: QueryState) -> list[tuple[float, float]]:
        """Residuals (dx, dy) in m, ego frame, that pull each nominal point back onto a stop braking at ``BRAKE_MPS2``."""
        return _profile_residuals(ctx, st, lambda t: braking_distance(st.speed_mps, BRAKE_MPS2, t))


def lane_view(path: np.ndarray, hazard_xy: tuple[float, float], hazard_ahead_m: float, visible: list,
              lane_width_m: float, lanes_left: int, lanes_right: int, sensing_range_m: float) -> LaneView:
    """Project the hazard and the visible road users (named ``sensor.visible`` rows)
    on the ego's path (P, 2)."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    lat_h = None
    users = np.zeros((0, 4))
    if len(path) >= 2:
        if hazard_ahead_m <= geometry.polyline_lengths(path)[-1]:
            lat_h = float(geometry.polyline_project(path, np.array([hazard_xy]))[1][0])
        if visible:
            arr = np.asarray(wire_rows.columns(visible), dtype=float)  # cx, cy, yaw, L, W, speed
            s, lat = geometry.polyline_project(path, arr[:, :2])
            users = np.stack([s, lat, arr[:, 5], arr[:, 3]], 1)
    return LaneView(lane_width_m, lanes_left, lanes_right, sensing_range_m, lat_h, users)


def _band_users(lv: LaneView, centre_m: float, s_from_m: float, s_to_m: float) -> np.ndarray:
    """Road users whose centre lies in the lane band around lateral ``centre_m`` between s bounds."""
    u = lv.road_users
    inside = (np.abs(u[:, 1] - centre_m) < 0.75 * lv.lane_width_m) & (u[:, 0] + 0.5 * u[:, 3] > s_from_m) \
        & (u[:, 0] - 0.5 * u[:, 3] < s_to_m)
    return u[inside]


def shift_side(lv: LaneView, hazard_ahead_m: float) -> int:
    """+1 (left) or -1 (right) when the hazard blocks the ego's lane and that adjacent lane shows
    no road user from ``SHIFT_BEHIND_M`` behind to ``SHIFT_PAST_HAZARD_M`` past the hazard; else 0."""
    if lv.hazard_lateral_m is None or abs(lv.hazard_lateral_m) > 0.5 * lv.lane_width_m:
        return 0
    for side, n in ((1, lv.lanes_left), (-1, lv.lanes_right)):
        if n > 0 and not len(_band_users(lv, side * lv.lane_width_m, -SHIFT_BEHIND_M, hazard_ahead_m + SHIFT_PAST_HAZARD_M)):
            return side
    return 0


def clear_to_pass(lv: LaneView, hazard_ahead_m: float) -> bool:
    """The hazard lies in the lane beside the ego's (one that exists on that side), its
    surroundings are within sensor range, and no slow or stopped road user is seen in the ego's
    lane up to past it. A hazard on the route but further off the path is not trusted to be beside."""
    lat = lv.hazard_lateral_m
    if lat is None or not 0.5 * lv.lane_width_m <= abs(lat) <= 1.5 * lv.lane_width_m:
        return False
    if (lv.lanes_left if lat > 0 else lv.lanes_right) < 1:
        return False
    if hazard_ahead_m + SHIFT_PAST_HAZARD_M > lv.sensing_range_m:
        return False
    near = _band_users(lv, 0.0, 0.0, hazard_ahead_m + SHIFT_PAST_HAZARD_M)
    return not bool((near[:, 2] < PASS_STOPPED_MPS).any()) if len(near) else True


class RulePlanner:
    """The transparent REACT planner (see the module docstring)."""

    name = "rule"
    latency_s = 0.1
    needs_bev = False
    format_failures = 0

    def __init__(self) -> None:
        self.reason = ""  # a short chain-of-thought line for the last answer (training traces)

    def residuals(self, ctx: prompt.Context, st: QueryState) -> list[tuple[float, float]] | None:
        """None when the nominal plan may stay: the hazard is still far enough for a gentle stop,
        or it lies beside the ego's lane and the sensors show the way past it clear."""
        # lane logic only for a hazard that stands (an accident, a stopped vehicle); a predicted
        # crossing conflict (t_h > 0) sweeps across every lane, so only stopping short helps
        lv = st.lanes if st.t_h_s <= 0 else None
        if lv is not None and clear_to_pass(lv, st.hazard_ahead_m):
            self.reason = "beside lane clear keep"
            return None
        side = shift_side(lv, st.hazard_ahead_m) if lv is not None else 0
        lon = self._stop_short(ctx, st)
        word = "stop" if lon is not None else "keep"
        if side == 0:
            self.reason = f"in reach {word}" if lon is not None else "far keep"
            return lon
        assert lv is not None  # side != 0 only with a lane view
        dy = side * lv.lane_width_m
        self.reason = f"{'left' if side > 0 else 'right'} free shift {word}"
        if lon is None:
            return [(0.0, round(dy, 3)) for _ in ctx.nominal]
        return [(dx, round(dy, 3)) for dx, _ in lon]

    def _stop_short(self, ctx: prompt.Context, st: QueryState) -> list[tuple[float, float]] | None:
        room = st.hazard_ahead_m - STOP_MARGIN_M
        v = st.speed_mps
        if room > 0 and v * v / (2.0 * room) < RULE_COMFORT_MPS2 * 0.8 and room > v * 2.0:
            return None
        if room <= 0.5:
            decel = st.brake_limit_mps2 if v > 0.1 else 1.0
        else:
            decel = min(max(v * v / (2.0 * room), RULE_COMFORT_MPS2 * 0.8), st.brake_limit_mps2)
        return _profile_residuals(ctx, st, lambda t: min(braking_distance(v, decel, t), max(room, 0.0) + 0.5))


