"""Nominal AD stack of the ego: route following, car following on the *visible* leader, traffic
lights, speed limits and right of way at junctions, with a reaction (actuation) delay and a braking
limit. Pure numpy.

It sees only the ``sensor`` message (its own state, the path ahead along its route, the road users
its sensors can see, the next traffic light and speed limits), so a crash hidden behind a truck is
discovered only when the truck swerves away, as in the REACT paper's problem statement.

Car following is the Intelligent Driver Model (Treiber et al.): ``a = a_max (1 - (v/v0)^4 -
(s*/s)^2)`` with ``s* = s0 + v T + v dv / (2 sqrt(a_max b))``. The command computed at time t is
applied after the reaction time (a FIFO of commands), and the result is clipped to
``[-brake_limit, a_max]``.

Right of way: where the ego's next link must give way (``sensor.right_of_way``: a minor link of a
priority junction, right before left, a stop or all-way stop sign, a dark traffic light), it comes
to a halt at a stop or all-way stop line first, and it stops at the line while a *visible* road
user crossing its way (heading more than ``CROSSING_MIN_DEG`` away from the ego's) is inside the
junction or reaches the middle of the ego's way through it within ``YIELD_GAP_S``. Once stopping
would need more than ``YIELD_MAX_DECEL_FACTOR`` times the comfort deceleration, it goes on (it
does not brake into the junction).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from react_cosim.scenario.settings import PlannerSettings
from react_cosim.wire import rows
from react_cosim.wire.messages import EgoEpisode, Sensor
from react_cosim.world import geometry, seeds

WAYPOINT_DT_S = 0.25
STOP_LINE_MARGIN_M = 1.0
YELLOW_GO_DECEL_MPS2 = 3.5
STOP_SIGN_STATES = frozenset("sw")  # link states that require a halt at the line first
STOPPED_MPS = 0.3             # below this speed within STOP_ZONE_M (or min gap + 1.5 m) of the line, the ego has halted
STOP_ZONE_M = 4.0
CROSSING_MIN_DEG = 35.0       # a road user heading at least this far from the ego's heading crosses its way
FOE_RADIUS_M = 60.0           # road users farther than this from the junction are not considered
IN_JUNCTION_M = 8.0           # a road user this close to the middle of the ego's way is in the junction
YIELD_GAP_S = 4.0             # time gap (s) a crossing road user must leave before the ego goes
YIELD_MAX_DECEL_FACTOR = 2.0


@dataclass(frozen=True)
class StackConfig:
    """Planner settings (from the scenario) plus this episode's driver noise."""

    step_length_s: float
    desired_speed_mps: float | None
    time_headway_s: float
    min_gap_m: float
    max_accel_mps2: float
    comfort_decel_mps2: float
    horizon_s: float
    reaction_time_s: float
    brake_limit_mps2: float
    accel_noise_std_mps2: float
    seed: int

    @classmethod
    def from_episode(cls, msg: EgoEpisode, p: "PlannerSettings") -> "StackConfig":
        """From an ``episode`` message (step length, driver noise, seed) and its planner settings."""
        d = msg.driver
        return cls(step_length_s=float(msg.step_length_s), desired_speed_mps=p.desired_speed_mps,
                   time_headway_s=p.time_headway_s, min_gap_m=p.min_gap_m, max_accel_mps2=p.max_accel_mps2,
                   comfort_decel_mps2=p.comfort_decel_mps2, horizon_s=p.horizon_s,
                   reaction_time_s=float(d["reaction_time_s"]), brake_limit_mps2=float(d["brake_limit_mps2"]),
                   accel_noise_std_mps2=float(d["accel_noise_std_mps2"]), seed=int(msg.seed))


def idm_accel(v: float, v0: float, gap_m: float | None, v_lead: float, cfg: StackConfig) -> float:
    """IDM acceleration (m/s^2) for speed v behind a leader at ``gap_m`` moving at ``v_lead``."""
    v0 = max(v0, 0.1)
    free = 1.0 - (max(v, 0.0) / v0) ** 4
    if gap_m is None:
        return cfg.max_accel_mps2 * free
    dv = v - v_lead
    s_star = cfg.min_gap_m + max(0.0, v * cfg.time_headway_s + v * dv / (2.0 * math.sqrt(cfg.max_accel_mps2 * cfg.comfort_decel_mps2)))
    return cfg.max_accel_mps2 * (free - (s_star / max(gap_m, 0.1)) ** 2)


def find_leader(sensor: Sensor, path: np.ndarray, cum_m: np.ndarray | None = None) -> tuple[float, float, str] | None:
    """Nearest visible road user on the ego's path: ``(gap_m, speed_along_path_mps, id)`` or None.

    ``path`` starts at the ego's front bumper; a road user counts when its box centre lies within
    half the two widths (+0.3 m) of the path. Its speed is projected on the path direction.
    ``cum_m``: ``geometry.polyline_lengths(path)`` when the caller has it already.
    """
    vis = sensor.visible
    if not vis or len(path) < 2:
        return None
    ego = sensor.ego
    arr = np.asarray(rows.columns(vis), dtype=float)  # cx, cy, yaw, L, W, speed
    cum = geometry.polyline_lengths(path) if cum_m is None else cum_m
    s, lat = geometry.polyline_project(path, arr[:, :2], cum)
    half = 0.5 * (ego["width_m"] + arr[:, 4]) + 0.3
    total = cum[-1]
    rear = s - 0.5 * arr[:, 3]
    on_path = (np.abs(lat) < half) & (s + 0.5 * arr[:, 3] > 0.0) & (rear < total)
    if not on_path.any():
        return None
    idx = np.nonzero(on_path)[0]
    j = idx[np.argmin(rear[idx])]
    # path direction at the leader, to project its velocity
    p0, p1 = geometry.polyline_point_at(path, [max(0.0, s[j] - 1.0), s[j] + 1.0], cum)
    d = p1 - p0
    heading = math.atan2(d[1], d[0])
    v_along = arr[j, 5] * math.cos(arr[j, 2] - heading)
    return float(max(rear[j], 0.0)), float(v_along), str(vis[j]["id"])


def emergency_accel(v: float, gap_m: float, v_lead: float, cfg: StackConfig) -> float:
    """Hard braking (m/s^2) when stopping behind the leader needs more than comfort decel.

    Required deceleration to shed the closing speed within ``gap - min_gap / 2``; +inf (no
    constraint) when comfort braking suffices or the gap is opening.
    """
    closing = v - max(v_lead, 0.0)
    if closing <= 0:
        return math.inf
    room = max(gap_m - 0.5 * cfg.min_gap_m, 0.1)
    need = (v * v - max(v_lead, 0.0) ** 2) / (2.0 * room)
    return -1.2 * need if need > cfg.comfort_decel_mps2 else math.inf


def crossing_traffic(sensor: Sensor, x_m: float, y_m: float) -> bool:
    """Whether a visible road user crossing the ego's way (heading at least CROSSING_MIN_DEG away
    from the ego's) and moving (STOPPED_MPS or faster) is within IN_JUNCTION_M of the point
    (x_m, y_m) (m), or heads for it and would reach it within YIELD_GAP_S. Road users standing
    still are left to car following (one on the ego's path is its leader): one waiting at its own
    line for the ego must not make the ego wait for it in turn."""
    ego_yaw = float(sensor.ego["yaw_rad"])
    for r in sensor.visible:
        if float(r["speed_mps"]) < STOPPED_MPS:
            continue
        dx, dy = x_m - float(r["x_m"]), y_m - float(r["y_m"])
        d = math.hypot(dx, dy)
        if d > FOE_RADIUS_M:
            continue
        dh = abs((float(r["yaw_rad"]) - ego_yaw + math.pi) % (2.0 * math.pi) - math.pi)
        if math.degrees(dh) < CROSSING_MIN_DEG:
            continue
        if d < IN_JUNCTION_M:
            return True
        yaw, v = float(r["yaw_rad"]), float(r["speed_mps"])
        closing = v * (math.cos(yaw) * dx + math.sin(yaw) * dy) / d
        if closing > 0.5 and d / closing < YIELD_GAP_S:
            return True
    return False


def _clip(x: float, lo: float, hi: float) -> float:
    """``float(np.clip(x, lo, hi))`` for a scalar (the same value, NaN included), without numpy's overhead."""
    return float(min(max(x, lo), hi))


class NominalStack:
    """One ego's nominal planner for one episode. ``plan(sensor)`` -> waypoints rows."""

    name = "nominal"

    def __init__(self, cfg: StackConfig):
        self.cfg = cfg
        n_delay = max(0, int(round(cfg.reaction_time_s / cfg.step_length_s)))
        self._pending: deque[float] = deque([0.0] * n_delay)
        self._rng = seeds.nominal_stack_rng(cfg.seed)
        self._halted_at: set[tuple[float, float]] = set()  # stop lines (junction middles, m) already halted at

    def desired_accel(self, sensor: Sensor, path: np.ndarray, cum_m: np.ndarray | None = None) -> float:
        """Acceleration command (m/s^2) from what is seen now, before delay and clipping.
        ``cum_m``: ``geometry.polyline_lengths(path)`` when the caller has it already."""
        cfg = self.cfg
        ego = sensor.ego
        v = float(ego["speed_mps"])
        limit = float(ego["speed_limit_mps"])
        target = min(cfg.desired_speed_mps or limit, limit)
        v0 = 1.15 * target  # IDM approaches v0 only asymptotically; the cap below holds the target
        leader = find_leader(sensor, path, cum_m)
        if leader is None:
            acc = idm_accel(v, v0, None, 0.0, cfg)
        else:
            acc = min(idm_accel(v, v0, leader[0], leader[1], cfg), emergency_accel(v, leader[0], leader[1], cfg))
        acc = min(acc, (target - v) / cfg.step_length_s)
        tls = sensor.tls
        if tls:
            dist, state = float(tls["dist_m"]), str(tls["state"])
            stop_gap = dist - STOP_LINE_MARGIN_M
            if state in ("r", "u") or (state == "y" and v * v / (2.0 * max(stop_gap, 0.1)) <= YELLOW_GO_DECEL_MPS2):
                acc = min(acc, idm_accel(v, v0, max(stop_gap, 0.1), 0.0, cfg))
        for dist, v_lim in ((lim["dist_m"], lim["speed_mps"]) for lim in sensor.limits):
            if v > v_lim:
                acc = min(acc, (v_lim * v_lim - v * v) / (2.0 * max(float(dist), 1.0)))
        rw = sensor.right_of_way
        if rw:
            acc = min(acc, self._give_way_accel(sensor, rw, v, v0))
        return acc

    def _give_way_accel(self, sensor: Sensor, rw: dict, v: float, v0: float) -> float:
        """The acceleration (m/s^2) that stops the ego at the line of a link that gives way, or +inf
        when it may go (see the module docstring)."""
        cfg = self.cfg
        stop_gap = float(rw["dist_m"]) - STOP_LINE_MARGIN_M
        stop_here = idm_accel(v, v0, max(stop_gap, 0.1), 0.0, cfg)
        key = (round(float(rw["x_m"]), 1), round(float(rw["y_m"]), 1))
        if rw["state"] in STOP_SIGN_STATES and key not in self._halted_at:
            if v < STOPPED_MPS and stop_gap < max(STOP_ZONE_M, cfg.min_gap_m + 1.5):  # IDM halts min_gap short
                self._halted_at.add(key)
            else:
                return stop_here
        if v * v / (2.0 * max(stop_gap, 0.1)) > YIELD_MAX_DECEL_FACTOR * cfg.comfort_decel_mps2:
            return math.inf  # too late to stop before the junction: clear it
        return stop_here if crossing_traffic(sensor, float(rw["x_m"]), float(rw["y_m"])) else math.inf

    def plan(self, sensor: Sensor) -> list[list[float]]:
        """Waypoints ``[t_s, x_m, y_m, speed_mps]`` (box centre, map frame) over the horizon."""
        cfg = self.cfg
        dt = cfg.step_length_s
        ego = sensor.ego
        path = np.asarray(sensor.path, dtype=float).reshape(-1, 2)
        cum = geometry.polyline_lengths(path)
        a_des = self.desired_accel(sensor, path, cum)
        self._pending.append(a_des)
        a_now = self._pending.popleft()
        if cfg.accel_noise_std_mps2 > 0:
            a_now += float(self._rng.normal(0.0, cfg.accel_noise_std_mps2))
        lo, hi = -cfg.brake_limit_mps2, cfg.max_accel_mps2
        a_now = _clip(a_now, lo, hi)
        a_held = _clip(a_des, lo, hi)
        # roll out: queued commands first, then hold the newest command
        accels = [a_now, *self._pending]
        t0 = float(sensor.t_s)
        v = float(ego["speed_mps"])
        s = 0.0
        times, speeds, dists = [], [], []
        n_steps = int(round(cfg.horizon_s / dt))
        for k in range(n_steps):
            a = accels[k] if k < len(accels) else a_held
            v_next = max(0.0, v + a * dt)
            s += v_next * dt
            v = v_next
            times.append(t0 + (k + 1) * dt)
            speeds.append(v)
            dists.append(s)
        stride = max(1, int(round(WAYPOINT_DT_S / dt)))
        keep = [0] + [k for k in range(1, n_steps) if (k + 1) % stride == 0 or k == n_steps - 1]
        half_len = 0.5 * float(ego["length_m"])
        if len(path) >= 2:
            pts = geometry.polyline_point_at(path, np.asarray([dists[k] for k in keep]) - half_len, cum)
        else:
            yaw = float(ego["yaw_rad"])
            pts = np.asarray([[ego["x_m"] + dists[k] * math.cos(yaw), ego["y_m"] + dists[k] * math.sin(yaw)] for k in keep])
        return [[round(times[k], 6), float(p[0]), float(p[1]), float(speeds[k])] for k, p in zip(keep, pts)]
