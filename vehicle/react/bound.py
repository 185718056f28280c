"""The benchmark's privileged bound planners ``oracle`` and ``alert_oracle``. Pure numpy.

These are **bounds, not REACT**: they read the privileged observation the sim adds to the sensor
message of an ego whose planner is a bound (``Sensor.privileged``: every road user's state, the
incident vehicles' footprints from their incident's trigger time, and a long path ahead), with no
sensing limit and zero answer latency. ``oracle`` plans from the moment an incident exists;
``alert_oracle`` keeps the nominal plan until the ego accepts its first valid alert, then plans
with the same knowledge: the best a REACT planner could do with the alerts it received.

Each step the planner predicts over ``HORIZON_S`` at ``DT_S``:

* the ego for candidate plans in the fused-trajectory form (``rtf``): the nominal plan (``keep``),
  braking to a stop at each deceleration of ``DECELS_MPS2`` (and at the one that stops
  ``STOP_MARGIN_M`` short of the first blocking hazard) within the braking limit, each in the ego's
  lane or shifting one lane left or right (lanes that exist) at RTF's lateral speed;
* the incident vehicles (wrecks stand; a striker moves) and every other road user at constant
  velocity; vehicles behind the ego in its lane react: they keep their speed for
  ``FOLLOWER_REACTION_S``, then follow the ego's speed as it was that long ago, slowing at
  most at ``FOLLOWER_DECEL_MPS2``.

The nominal plan is kept while it stays clear of every incident vehicle and standing road user
(``STANDING_MPS``) for ``TRIGGER_S`` (so a bound never intervenes without a hazard), and taken
back after an intervention once it stays ``RELEASE_MARGIN_M`` clearer over the whole horizon.
Otherwise the candidates are tried in the order of a fixed cost (a lane change costs
``LANE_CHANGE_COST``, a stop in the lane ``STOP_COST``, braking its deceleration, a side other
than the one last answered ``COMMIT_COST`` more) and the first one predicted clear of incident
vehicles, other road users (``MARGIN_M`` between footprints; a lane change keeps ``LANE_GAP_M``
plus ``LANE_GAP_S`` of gap, also to a vehicle ahead in the ego's lane short of a blocking hazard,
which may swerve either way) and followers is answered; when none is clear, the first clear of
everything that starts ahead of the ego, else the one whose first predicted contact comes latest.
The answer is M residuals ``(dx, dy)`` (m, ego frame) like every backend's, clipped by RTF to the
vehicle's limits. ``docs/bounds.md`` explains it for users.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from react_cosim.vehicle.react import bound_predict as bp
from react_cosim.vehicle.react import prompt
from react_cosim.vehicle.react.rtf import MAX_LATERAL_SPEED_MPS
from react_cosim.world import geometry

HORIZON_S = 12.0
TRIGGER_S = 10.0             # the nominal plan is left when it touches an incident vehicle within this time ...
RELEASE_MARGIN_M = 0.7       # ... and taken back once it stays this much clearer over the whole horizon
DT_S = 0.25
DECELS_MPS2 = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0)
STOP_MARGIN_M = 4.0          # a planned stop ends this far short of the hazard (front bumper to its footprint)
STANDING_MPS = 1.0           # a road user slower than this stands: the nominal plan is left for it like for a wreck
MARGIN_M = 0.3               # footprints closer than this count as contact
BLOCK_LATERAL_M = 0.3        # a hazard blocks the lane when its footprint comes this close to the ego's lane band
NEAR_M = 160.0               # road users farther than this from the ego are not predicted
FOLLOWER_BEHIND_M = 80.0
FOLLOWER_REACTION_S = 1.0
FOLLOWER_DECEL_MPS2 = 4.0
LANE_GAP_M = 2.0             # a lane change keeps this gap ...
LANE_GAP_S = 0.5             # ... plus this time gap at their speed to road users ahead and behind
LANE_CHANGE_COST = 1.0
STOP_COST = 2.0              # a stop in the lane: the progress it gives up
COMMIT_COST = 2.0           # added to a candidate on another side than the last one answered (no dithering)


@dataclass(frozen=True)
class World:
    """The privileged observation, as arrays: ``path`` (P, 2) m from the ego's front bumper along
    its lanes; ``hazards`` and ``others`` (N, 6) rows ``(x_m, y_m, yaw_rad, length_m, width_m,
    speed_mps)`` (box centre) of the triggered incidents' vehicles and of every other road user."""

    path: np.ndarray
    hazards: np.ndarray
    others: np.ndarray
    hazard_paths: tuple[np.ndarray, ...] = ()  # per hazard row: its course ahead (P, 2) from its front bumper, or (0, 2)

    @classmethod
    def from_privileged(cls, priv: dict) -> "World":
        """Decode ``Sensor.privileged`` (``react_cosim.sim.observe.privileged``)."""
        def rows(key: str) -> np.ndarray:
            out = [[r["x_m"], r["y_m"], r["yaw_rad"], r["length_m"], r["width_m"], r["speed_mps"]] for r in priv.get(key, ())]
            return np.asarray(out, dtype=float).reshape(-1, 6)

        courses = tuple(np.asarray(c, dtype=float).reshape(-1, 2) for c in priv.get("hazard_paths", ()))
        return cls(np.asarray(priv.get("path", ()), dtype=float).reshape(-1, 2), rows("hazards"), rows("road_users"), courses)


@dataclass(frozen=True)
class Ego:
    """The ego as the planner needs it: its box ``(cx, cy, yaw, length, width)`` (m, rad), speed
    (m/s), lane width (m), the lanes beside it, and its braking limit (m/s^2)."""

    box: np.ndarray
    speed_mps: float
    lane_width_m: float
    lanes_left: int
    lanes_right: int
    brake_limit_mps2: float


@dataclass(frozen=True)
class Candidate:
    """One plan: ``decel_mps2`` None keeps the nominal speed profile, else a stop at that
    deceleration; ``side`` -1 / 0 / +1 shifts one lane right / stays / shifts left."""

    decel_mps2: float | None
    side: int
    cost: float


def _times() -> np.ndarray:
    return DT_S * np.arange(1, int(round(HORIZON_S / DT_S)) + 1)


def nominal_distance(ctx: prompt.Context, v_mps: float, t_s: np.ndarray) -> np.ndarray:
    """Distance (m) the nominal plan covers by ``t_s``: its points' forward coordinates (ego
    frame), held on at the last planned speed past the plan's end."""
    if not ctx.nominal:
        return v_mps * t_s
    tn = np.array([0.0] + [p[0] for p in ctx.nominal])
    xn = np.maximum.accumulate(np.array([0.0] + [max(p[1], 0.0) for p in ctx.nominal]))
    v_end = (xn[-1] - xn[-2]) / max(tn[-1] - tn[-2], 1e-9) if len(tn) > 1 else v_mps
    out: np.ndarray = np.where(t_s <= tn[-1], np.interp(t_s, tn, xn), xn[-1] + max(v_end, 0.0) * (t_s - tn[-1]))
    return out


def _near(rows: np.ndarray, box: np.ndarray) -> np.ndarray:
    return rows[geometry.row_norms(rows[:, :2] - box[None, :2]) <= NEAR_M] if len(rows) else rows


@dataclass(frozen=True)
class Scene:
    """What one plan is checked against: the extended path (front bumper at ``FOLLOWER_BEHIND_M``),
    the times (K,), incident vehicles and other road users predicted at constant velocity (K, N, 5),
    and the followers (F, 3) rows ``(centre arc length m, lateral m, speed m/s)`` with their boxes' (F, 2) length, width."""

    path: np.ndarray
    t_s: np.ndarray
    hazards: np.ndarray
    others: np.ndarray
    followers: np.ndarray
    follower_dims: np.ndarray
    block_s_m: float | None  # front-bumper distance (m) to the first hazard footprint blocking the ego's lane
    others_speed_mps: np.ndarray | None = None  # (N,) speeds of ``others``
    ghost: np.ndarray | None = None  # (N,) bool: an ``others`` row that only a lane change must keep clear of
    behind: np.ndarray | None = None  # (N,) bool: an ``others`` row that starts behind the ego's centre


def _block(path: np.ndarray, hz: np.ndarray, ego: Ego) -> float | None:
    """Front-bumper distance (m) to the first incident footprint that blocks the ego's lane ahead."""
    if not len(hz):
        return None
    s, lat = geometry.polyline_project(path, hz[:, :2])
    blocking = (np.abs(lat) - 0.5 * hz[:, 4] < 0.5 * ego.box[4] + BLOCK_LATERAL_M) & (s > FOLLOWER_BEHIND_M)
    return float((s[blocking] - 0.5 * hz[blocking, 3]).min() - FOLLOWER_BEHIND_M) if blocking.any() else None


def scene(world: World, ego: Ego) -> Scene:
    """Split and predict the road users of ``world`` around ``ego``. Besides the module
    docstring's predictions: a road user ahead in the ego's lane short of a blocking hazard may
    swerve either way, so a lane change keeps its gaps to it as if it drove in both lanes beside."""
    path = bp.extended(world.path, FOLLOWER_BEHIND_M)
    t = _times()
    near_hz = geometry.row_norms(world.hazards[:, :2] - ego.box[None, :2]) <= NEAR_M if len(world.hazards) else np.zeros(0, bool)
    hz, oth = world.hazards[near_hz], _near(world.others, ego.box)
    courses = [c for c, keep in zip(world.hazard_paths, near_hz) if keep] if world.hazard_paths else []
    block = _block(path, hz, ego)
    followers, dims, ghosts = np.zeros((0, 3)), np.zeros((0, 2)), np.zeros((0, 6))
    back = np.zeros(0, dtype=bool)
    if len(oth):
        s, lat, along = bp.on_path(path, oth)
        in_lane = (np.abs(lat) < 0.5 * ego.lane_width_m) & along
        behind = (s < FOLLOWER_BEHIND_M - 0.5 * ego.box[3]) & (s > 0.0) & in_lane
        followers, dims = np.stack([s[behind], lat[behind], oth[behind, 5]], 1), oth[behind, 3:5]
        back = (s < FOLLOWER_BEHIND_M - 0.5 * ego.box[3])[~behind]
        if block is not None:
            lead = oth[in_lane & (s > FOLLOWER_BEHIND_M) & (s < FOLLOWER_BEHIND_M + block)]
            ghosts = np.concatenate([bp.beside(path, lead, side * ego.lane_width_m) for side in (1, -1)], 0)
        oth = oth[~behind]
    hz_boxes = bp.predict_along(hz, path, t)
    for j, course in enumerate(courses):
        if len(course) >= 2:  # a striker follows its scripted course
            hz_boxes[:, j, :3] = bp.poses(course, hz[j, 5] * t, np.zeros(len(t)), hz[j, 3])
    bp.freeze_on_contact(hz_boxes)
    others = np.concatenate([oth, ghosts], 0)
    return Scene(path, t, hz_boxes, bp.predict_along(others, path, t), followers, dims, block, others[:, 5],
                 np.arange(len(others)) >= len(oth), np.concatenate([back, np.zeros(len(ghosts), dtype=bool)]))


def candidates(ego: Ego, block_s_m: float | None, last_side: int | None = None) -> list[Candidate]:
    """Every candidate but ``keep``, in cost order (ties: left before right, as the rule planner);
    ``last_side``: the side of the last answer (None: none yet)."""
    decels = sorted({a for a in DECELS_MPS2 if a < ego.brake_limit_mps2} | {ego.brake_limit_mps2})
    if block_s_m is not None and ego.speed_mps > 0.1:
        exact = ego.speed_mps ** 2 / (2.0 * max(block_s_m - STOP_MARGIN_M, 0.1))
        if exact <= ego.brake_limit_mps2:
            decels = sorted(set(decels) | {round(exact, 3)})
    sides = [s for s, n in ((1, ego.lanes_left), (-1, ego.lanes_right)) if n > 0]
    def extra(side: int) -> float:
        return (LANE_CHANGE_COST if side else STOP_COST) + 0.01 * (side < 0) + (COMMIT_COST if last_side not in (None, side) else 0.0)

    out = [Candidate(None, s, extra(s)) for s in sides]
    out += [Candidate(a, s, extra(s) + a) for s in [*sides, 0] for a in decels]
    return sorted(out, key=lambda c: c.cost)


def distance(c: Candidate, ctx: prompt.Context, v_mps: float, t_s: np.ndarray, brake_limit_mps2: float) -> np.ndarray:
    """Front-bumper distance (m) the candidate covers by ``t_s``: the nominal plan, held back by its stop."""
    d = nominal_distance(ctx, v_mps, t_s)
    if c.decel_mps2 is not None:
        d = np.minimum(d, bp.stop_distance(v_mps, c.decel_mps2, t_s))
    return np.maximum(d, bp.stop_distance(v_mps, brake_limit_mps2, t_s))  # no plan stops faster than the brakes can


def _follower_boxes(sc: Scene, ego_d_m: np.ndarray, v0_mps: float) -> np.ndarray:
    """(K, F, 5) boxes of the followers reacting to the ego's distance profile (see module docstring)."""
    t = sc.t_s
    v_ego = np.diff(np.concatenate([[0.0], ego_d_m])) / DT_S
    v_seen = np.interp(t - FOLLOWER_REACTION_S, np.concatenate([[-1e9, 0.0], t]), np.concatenate([[v0_mps, v0_mps], v_ego]))
    out = np.zeros((len(t), len(sc.followers), 5))
    for j, (s0, lat, v0) in enumerate(sc.followers):
        v, s = float(v0), float(s0)
        ss = np.zeros(len(t))
        for k in range(len(t)):
            if t[k] > FOLLOWER_REACTION_S:
                v = min(v, max(float(v_seen[k]), v - FOLLOWER_DECEL_MPS2 * DT_S))
            s += v * DT_S
            ss[k] = s
        length, width = sc.follower_dims[j]
        poses = bp.poses(sc.path, ss + 0.5 * length, np.full(len(t), lat), length)
        out[:, j] = np.concatenate([poses, np.broadcast_to([length, width], (len(t), 2))], 1)
    return out


def first_contact(c: Candidate, sc: Scene, ego: Ego, ctx: prompt.Context, with_traffic: bool = True,
                  within_s: float = HORIZON_S, margin_m: float = MARGIN_M, ahead_only: bool = False) -> float | None:
    """The first predicted time (s, up to ``within_s``) the candidate's footprint touches an
    incident vehicle or a standing road user (and, with ``with_traffic``, any other road user or a
    follower; with ``ahead_only`` not those that start behind the ego); None when it stays clear."""
    d = distance(c, ctx, ego.speed_mps, sc.t_s, ego.brake_limit_mps2)
    lat = c.side * np.minimum(MAX_LATERAL_SPEED_MPS * sc.t_s, ego.lane_width_m)
    poses = bp.poses(sc.path, FOLLOWER_BEHIND_M + d, lat, float(ego.box[3]))
    boxes = np.concatenate([poses, np.broadcast_to(ego.box[3:5], (len(sc.t_s), 2))], 1)
    groups = [sc.hazards]
    if not with_traffic and sc.others_speed_mps is not None and sc.ghost is not None:
        groups.append(sc.others[:, (sc.others_speed_mps < STANDING_MPS) & ~sc.ghost])  # a queue behind a wreck
    if with_traffic:
        others = sc.others
        if c.side and others.shape[1] and sc.others_speed_mps is not None:  # a lane change keeps its gaps
            others = others.copy()
            others[..., 3] += 2.0 * (LANE_GAP_M + LANE_GAP_S * sc.others_speed_mps)[None, :]
        elif sc.ghost is not None:
            others = others[:, ~sc.ghost]
            if ahead_only and sc.behind is not None:
                others = others[:, ~sc.behind[~sc.ghost]]
        if c.side and ahead_only and sc.behind is not None:
            others = others[:, ~sc.behind]
        groups += [others] if ahead_only else [others, _follower_boxes(sc, d, ego.speed_mps)]
    hit = np.zeros(len(sc.t_s), dtype=bool)
    for g in groups:
        if g.shape[1]:
            hit |= bp.overlaps(boxes, g, margin_m).any(1)
    hit &= sc.t_s <= within_s + 1e-9
    if hit.any():
        return float(sc.t_s[np.argmax(hit)])
    if c.side == 0 and c.decel_mps2 is not None and sc.block_s_m is not None \
            and ego.speed_mps ** 2 / (2.0 * c.decel_mps2) > sc.block_s_m - MARGIN_M:
        return float(sc.t_s[-1])  # the stop comes after the horizon, past the blocking hazard
    return None


def plan(world: World, ego: Ego, ctx: prompt.Context, last_side: int | None = None) -> tuple[Candidate | None, str]:
    """The bound's choice: None (keep the nominal plan) while it stays clear of the incident
    vehicles, else the cheapest candidate predicted clear (or the latest contact); and a short
    reason. ``last_side``: the side of the previous answer (None after keeping the nominal plan)."""
    if len(world.path) < 2 or not len(world.hazards):
        return None, "no hazard keep"
    sc = scene(world, ego)
    keep = Candidate(None, 0, 0.0)
    releasing = last_side is not None
    if first_contact(keep, sc, ego, ctx, with_traffic=False, within_s=HORIZON_S if releasing else TRIGGER_S,
                     margin_m=MARGIN_M + RELEASE_MARGIN_M * releasing) is None:
        return None, "hazard clear keep"
    cands = candidates(ego, sc.block_s_m, last_side)
    for c in cands:
        if first_contact(c, sc, ego, ctx) is None:
            return c, _reason(c)
    # nothing is clear of everyone: rather risk being struck from behind (the constant-velocity
    # prediction of a vehicle behind is pessimistic: it brakes too) than strike what lies ahead
    best, best_t = keep, -1.0
    for c in cands:
        hit = first_contact(c, sc, ego, ctx, ahead_only=True)
        if hit is None:
            return c, _reason(c) + " clear ahead"
        if hit > best_t + 1e-9:
            best, best_t = c, hit
    return best, _reason(best) + " least bad"


def _reason(c: Candidate) -> str:
    side = {1: "shift left", -1: "shift right", 0: "stay in lane"}[c.side]
    return f"{side} {'keep speed' if c.decel_mps2 is None else f'brake {c.decel_mps2:g}'}"


def residuals(c: Candidate, ctx: prompt.Context, ego: Ego) -> list[tuple[float, float]]:
    """The candidate as M residuals ``(dx, dy)`` (m, ego frame) on the nominal points of ``ctx``."""
    times = np.array([p[0] for p in ctx.nominal])
    d = distance(c, ctx, ego.speed_mps, times, ego.brake_limit_mps2)
    dy = round(c.side * ego.lane_width_m, 3)
    return [(round(min(float(dk) - nx, 0.0), 3), dy) for dk, (_, nx, _) in zip(d, ctx.nominal)]


KNOW_RADIUS_M = 60.0  # an accepted alert's event this close to an incident's vehicle tells alert_oracle of it


def known_part(priv: dict, events_xy: list[tuple[float, float]], known: set[str]) -> dict:
    """What ``alert_oracle`` may know of ``priv`` (``Sensor.privileged``): the incidents that an
    accepted alert has told of so far (``known``, ids, updated in place: an incident is known once
    an accepted alert's event ``events_xy`` (m) lies within ``KNOW_RADIUS_M`` of one of its
    vehicles, and stays known), their vehicles and any other wreck within ``KNOW_RADIUS_M`` of
    those (a collision they caused); the road users and the path as they are."""
    rows = {r["id"]: r for r in priv.get("hazards", ())}
    courses = dict(zip(rows, priv.get("hazard_paths", ()))) if priv.get("hazard_paths") else {}

    def near(ids, points) -> bool:
        return any(math.hypot(rows[v]["x_m"] - x, rows[v]["y_m"] - y) <= KNOW_RADIUS_M for v in ids if v in rows for x, y in points)

    for inc in priv.get("incidents", ()):
        if inc["id"] not in known and near(inc.get("vehicles", ()), events_xy):
            known.add(inc["id"])
    own = [v for inc in priv.get("incidents", ()) if inc["id"] in known for v in inc.get("vehicles", ()) if v in rows]
    anchors = [(rows[v]["x_m"], rows[v]["y_m"]) for v in own]
    member = {v for inc in priv.get("incidents", ()) for v in inc.get("vehicles", ())}
    keep = set(own) | {v for v in rows if v not in member and near((v,), anchors)}
    ids = [v for v in rows if v in keep]
    return {**priv, "incidents": [i for i in priv.get("incidents", ()) if i["id"] in known],
            "hazards": [rows[v] for v in ids], "hazard_paths": [courses.get(v, []) for v in ids]}


class BoundPlanner:
    """``oracle`` or ``alert_oracle`` behind the ``Backend`` protocol. It needs
    ``QueryState.privileged`` (the agent passes it every step for a bound; for ``alert_oracle``
    only ``known_part`` of it) and ``QueryState.ego_box``."""

    latency_s = 0.0
    needs_bev = False
    format_failures = 0
    privileged = True  # the agent queries it every step, alert or not, with zero latency

    def __init__(self, name: str) -> None:
        self.name = name
        self.reason = ""
        self.last_side: int | None = None  # the side of the last answer; None after a nominal step

    def residuals(self, ctx: prompt.Context, st) -> list[tuple[float, float]] | None:
        """None keeps the nominal plan; else the chosen candidate's residuals."""
        if st.privileged is None or st.ego_box is None:
            self.reason = "no knowledge keep"
            return None
        lv = st.lanes
        ego = Ego(np.asarray(st.ego_box, dtype=float), st.speed_mps, lv.lane_width_m if lv else 3.2,
                  lv.lanes_left if lv else 0, lv.lanes_right if lv else 0, st.brake_limit_mps2)
        chosen, self.reason = plan(World.from_privileged(st.privileged), ego, ctx, self.last_side)
        self.last_side = None if chosen is None else chosen.side
        return None if chosen is None else residuals(chosen, ctx, ego)
