"""The benchmark's per-episode measurements of an ego (``docs/metrics.md``), pure numpy kernels
accumulated into its ``EgoRecord.bench`` (``records.BenchRecord``): collision type and fault
(nuPlan's geometric rule), braking-induced and secondary collisions, time with a low time to
collision, hard brakes, peak deceleration and jerk, lane changes.

Boxes are (N, 5) rows of centre x, y (m), yaw (rad), length, width (m); speeds (N,) in m/s along
the box's heading (SUMO's vehicles move along their heading).
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from react_cosim.sim.records import BenchRecord, EgoRecord
from react_cosim.world import geometry

HARD_BRAKE_MPS2 = 4.0           # a deceleration above this is a hard brake
BRAKING_INDUCED_S = 3.0         # struck within this long after the ego's own hard deceleration
SECONDARY_WINDOW_S = 10.0       # collisions behind the ego this long after a hard brake's end
TTC_THRESHOLD_S = 1.5           # time with a TTC under this is counted
TTC_SAMPLE_S = 0.1              # the constant-velocity projection is checked every this often (s), then bisected
STOPPED_MPS = 0.05              # nuPlan's stopped-speed threshold
CONTACT_TOL_M = 0.1             # an ego side this close to the other's footprint is in contact
LANE_CHANGE_FAULT_S = 2.0       # an ego whose lane changed this recently is changing lanes
JERK_WINDOW_S = 0.5             # jerk: second difference of speed over this spacing (docs/metrics.md)
BEHIND_RANGE_M = 150.0          # a vehicle behind: up to this far behind the ego's rear
BEHIND_HEADING_RAD = math.pi / 4  # ... heading within this of the ego's

KINDS = ("stopped_ego", "stopped_other", "front", "rear", "lateral")
"""Collision types (nuPlan's STOPPED_EGO, STOPPED_TRACK, ACTIVE_FRONT, ACTIVE_REAR, ACTIVE_LATERAL)."""


# ---------------------------------------------------------------- collision fault

def _clip(poly: list[tuple[float, float]], axis: int, limit: float, sign: float) -> list[tuple[float, float]]:
    """Sutherland-Hodgman: the part of polygon ``poly`` where ``sign * p[axis] <= limit``."""
    out: list[tuple[float, float]] = []
    for k, p in enumerate(poly):
        q = poly[k - 1]
        p_in, q_in = sign * p[axis] <= limit, sign * q[axis] <= limit
        if p_in != q_in:
            f = (limit - sign * q[axis]) / (sign * p[axis] - sign * q[axis])
            out.append((q[0] + f * (p[0] - q[0]), q[1] + f * (p[1] - q[1])))
        if p_in:
            out.append(p)
    return out


def _centroid(poly: list[tuple[float, float]]) -> tuple[float, float]:
    """Area centroid of a polygon (its vertices' mean when it has no area)."""
    pts = np.asarray(poly, dtype=float)
    x, y, xn, yn = pts[:, 0], pts[:, 1], np.roll(pts[:, 0], -1), np.roll(pts[:, 1], -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    if abs(area) < 1e-9:
        return float(x.mean()), float(y.mean())
    return float(((x + xn) * cross).sum() / (6 * area)), float(((y + yn) * cross).sum() / (6 * area))


def contact_point(ego: np.ndarray, other: np.ndarray) -> tuple[float, float]:
    """Where the other's footprint meets the ego's, in the ego's frame (forward, left; m): the
    centroid of their overlap, the ego's box grown by ``CONTACT_TOL_M`` (SUMO may register a
    collision a little before the boxes overlap); without one, the other's centre."""
    c, s = math.cos(ego[2]), math.sin(ego[2])
    cb = geometry.box_corners(other)[0]
    fwd, left = geometry.rotate_into(cb[:, 0] - ego[0], cb[:, 1] - ego[1], c, s)
    poly = list(zip(fwd.tolist(), left.tolist()))
    hl, hw = 0.5 * ego[3] + CONTACT_TOL_M, 0.5 * ego[4] + CONTACT_TOL_M
    for axis, limit, sign in ((0, hl, 1.0), (0, hl, -1.0), (1, hw, 1.0), (1, hw, -1.0)):
        poly = _clip(poly, axis, limit, sign) if poly else poly
    if not poly:
        return geometry.rotate_into(other[0] - ego[0], other[1] - ego[1], c, s)
    return _centroid(poly)


def collision_kind(ego: np.ndarray, ego_speed_mps: float, other: np.ndarray, other_speed_mps: float) -> str:
    """nuPlan's collision type of the ego (box (5,)) with another road user (box (5,)), at the
    collision: ``stopped_ego`` (the ego stands), ``stopped_other`` (the other stands), else by the
    ego's side that the other meets (``contact_point`` scaled by the ego's half length and half
    width): ``front`` or ``rear`` where the longitudinal part is the larger (a corner counts as
    front or rear, as nuPlan's bumper lines run to the corners), else ``lateral``."""
    if ego_speed_mps < STOPPED_MPS:
        return "stopped_ego"
    if other_speed_mps < STOPPED_MPS:
        return "stopped_other"
    ego, other = np.asarray(ego, float), np.asarray(other, float)
    fwd, left = contact_point(ego, other)
    u, v = fwd / (0.5 * ego[3]), left / (0.5 * ego[4])
    if abs(u) >= abs(v):
        return "front" if u > 0 else "rear"
    return "lateral"


def at_fault(kind: str, changing_lane: bool) -> bool:
    """nuPlan's rule: at fault for a front strike or a strike of a standing road user, and for a
    lateral one while changing lanes (nuPlan: in multiple lanes); not for being struck while
    standing, from behind, or from the side while keeping its lane."""
    if kind not in KINDS:
        raise ValueError(f"collision kind {kind!r}: expected one of {', '.join(KINDS)}")
    return kind in ("front", "stopped_other") or (kind == "lateral" and changing_lane)


def on_collision(b: BenchRecord, t_s: float, ego: np.ndarray, ego_speed_mps: float, other: np.ndarray,
                 other_speed_mps: float) -> None:
    """Classify the ego's collision at ``t_s`` (boxes (5,) and speeds just after it): type, fault,
    and braking-induced (struck, not striking, within ``BRAKING_INDUCED_S`` of its last hard deceleration)."""
    b.collision_type = collision_kind(ego, ego_speed_mps, other, other_speed_mps)
    changing = b.last_lane_change_s is not None and t_s - b.last_lane_change_s <= LANE_CHANGE_FAULT_S + 1e-9
    b.at_fault = at_fault(b.collision_type, changing)
    struck = b.collision_type in ("stopped_ego", "rear") or (b.collision_type == "lateral" and not changing)
    b.braking_induced = bool(struck and b.last_hard_decel_s is not None
                             and t_s - b.last_hard_decel_s <= BRAKING_INDUCED_S + 1e-9)


# ---------------------------------------------------------------- time to collision

def _hits(boxes: np.ndarray, speeds: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Whether box 0, moved at constant velocity, overlaps any other box (moved likewise) at each
    of ``times`` (K,): (K,) bool."""
    moved = np.repeat(boxes[None], len(times), axis=0)  # (K, M + 1, 5)
    step = times[:, None] * speeds[None, :]
    moved[..., 0] += step * np.cos(boxes[:, 2])[None, :]
    moved[..., 1] += step * np.sin(boxes[:, 2])[None, :]
    over = geometry.boxes_overlap(moved[:, :1], moved[:, 1:])  # (K, M)
    return np.asarray(over.any(axis=1))


def ttc_s(i: int, boxes: np.ndarray, speeds_mps: np.ndarray, horizon_s: float = TTC_THRESHOLD_S,
          sample_s: float = TTC_SAMPLE_S, refine: int = 10) -> float:
    """Time to collision (s) of box ``i``: the first time in [0, ``horizon_s``] at which its
    footprint overlaps another's, every box moved at its constant velocity (speed along its
    heading); ``inf`` when none does within the horizon. Checked every ``sample_s``, the first
    overlap then narrowed by ``refine`` bisections (to ``sample_s / 2**refine``). 2-D, so a
    crossing or cutting-in road user counts as well as one ahead or behind."""
    boxes, speeds = np.asarray(boxes, float), np.asarray(speeds_mps, float)
    half_diag = 0.5 * np.hypot(boxes[:, 3], boxes[:, 4])
    reach = (speeds + speeds[i]) * horizon_s + half_diag + half_diag[i]
    near = geometry.row_norms(boxes[:, :2] - boxes[i, :2]) <= reach
    near[i] = False
    sel = np.concatenate([[i], np.nonzero(near)[0]])
    if len(sel) == 1:
        return math.inf
    times = np.append(np.arange(0.0, horizon_s, sample_s), horizon_s)
    hit = _hits(boxes[sel], speeds[sel], times)
    if not hit.any():
        return math.inf
    k = int(np.argmax(hit))
    if k == 0:
        return 0.0
    lo, hi = float(times[k - 1]), float(times[k])
    for _ in range(refine):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _hits(boxes[sel], speeds[sel], np.array([mid]))[0] else (mid, hi)
    return hi


# ---------------------------------------------------------------- motion, lanes, followers

def behind(i: int, ids: list[str], boxes: np.ndarray, lane_width_m: float) -> frozenset[str]:
    """Ids of the road users behind box ``i`` in its lane: centre behind its rear, within
    ``BEHIND_RANGE_M``, laterally within half ``lane_width_m`` of its centre line, heading within
    ``BEHIND_HEADING_RAD`` of its heading."""
    ego = boxes[i]
    c, s = math.cos(ego[2]), math.sin(ego[2])
    lon, lat = geometry.rotate_into(boxes[:, 0] - ego[0], boxes[:, 1] - ego[1], c, s)
    dyaw = np.abs((boxes[:, 2] - ego[2] + math.pi) % (2 * math.pi) - math.pi)
    mask = (lon < -0.5 * ego[3]) & (lon > -0.5 * ego[3] - BEHIND_RANGE_M) & (np.abs(lat) <= 0.5 * lane_width_m)
    mask &= dyaw <= BEHIND_HEADING_RAD
    mask[i] = False
    return frozenset(ids[k] for k in np.nonzero(mask)[0])


def motion_step(b: BenchRecord, t_s: float, speed_mps: float, dt_s: float, behind_now=frozenset) -> None:
    """One step of the ego's speed (m/s) at ``t_s``: deceleration from the previous step (m/s^2),
    hard-brake events (contiguous steps over ``HARD_BRAKE_MPS2``; ``behind_now()`` gives the road
    users behind the ego when one starts), the peak deceleration, and the peak |jerk| (m/s^3): the
    second difference of speed at spacing w = ``JERK_WINDOW_S`` (rounded to steps), over w^2."""
    hist = b.speeds_mps
    if hist:
        decel = (hist[-1] - speed_mps) / dt_s
        b.max_decel_mps2 = max(b.max_decel_mps2, decel)
        if decel > HARD_BRAKE_MPS2:
            if not b.braking:
                b.hard_brakes += 1
                b.brake_windows.append([t_s, t_s, behind_now()])
            b.braking, b.last_hard_decel_s = True, t_s
            b.brake_windows[-1][1] = t_s
        else:
            b.braking = False
    hist.append(speed_mps)
    w = max(1, round(JERK_WINDOW_S / dt_s))
    if len(hist) > 2 * w + 1:
        del hist[0]
    if len(hist) == 2 * w + 1:
        jerk = (hist[-1] - 2.0 * hist[-1 - w] + hist[0]) / (w * dt_s) ** 2
        b.peak_jerk_mps3 = max(b.peak_jerk_mps3, abs(jerk))


def lane_step(b: BenchRecord, t_s: float, lane_id: str, lane_index: int) -> None:
    """The ego's lane at ``t_s``: a change of lane index on one edge (not a junction's internal
    lane) is a lane change (SUMO moves a vehicle across in one step)."""
    edge = lane_id.rsplit("_", 1)[0]
    if b.lane is not None and not edge.startswith(":") and b.lane[0] == edge and b.lane[1] != lane_index:
        b.lane_changes += 1
        b.last_lane_change_s = t_s
    b.lane = (edge, lane_index)


def ttc_step(b: BenchRecord, i: int, boxes: np.ndarray, speeds_mps: np.ndarray, dt_s: float) -> None:
    """Add ``dt_s`` to the ego's low-TTC time when its TTC (``ttc_s``) is under ``TTC_THRESHOLD_S``."""
    if ttc_s(i, boxes, speeds_mps) < TTC_THRESHOLD_S - 1e-9:
        b.low_ttc_time_s += dt_s


def secondary_step(b: BenchRecord, ego_id: str, t_s: float, pairs: list[tuple[str, str]]) -> None:
    """Count this step's new collision pairs that involve a road user that was behind the ego when
    one of its hard brakes began, from that brake's start to ``SECONDARY_WINDOW_S`` after its end;
    pairs with the ego itself are not counted, each pair once."""
    for a, c in pairs:
        key = frozenset((a, c))
        if ego_id in key or key in b.secondary_pairs:
            continue
        if any(start <= t_s <= end + SECONDARY_WINDOW_S + 1e-9 and key & ids for start, end, ids in b.brake_windows):
            b.secondary_pairs.add(key)


def observe(b: BenchRecord, t_s: float, i: int, ids: list[str], boxes: np.ndarray, speeds_mps: np.ndarray,
            ego_state: dict, dt_s: float) -> None:
    """Every step of an ego on the road: its lane (``ego_state``: the sensor message's ``ego``),
    speed and TTC, from the step's snapshot (``ids`` (N,), ``boxes`` (N, 5), ``speeds_mps`` (N,))."""
    lane_step(b, t_s, str(ego_state["lane_id"]), int(ego_state["lane_index"]))
    width_m = float(ego_state.get("lane_width_m") or 3.2)
    motion_step(b, t_s, float(speeds_mps[i]), dt_s, lambda: behind(i, ids, boxes, width_m))
    ttc_step(b, i, boxes, speeds_mps, dt_s)


def at_collision(b: BenchRecord, t_s: float, i: int, j: int, ids: list[str], boxes: np.ndarray,
                 speeds_mps: np.ndarray, lane_width_m: float, dt_s: float,
                 speeds_before_mps: tuple[float | None, float | None] = (None, None)) -> None:
    """The ego's (box ``i``) first collision, with road user ``j``, from the snapshot just after
    the step that registered it (``ids`` (N,), ``boxes`` (N, 5), ``speeds_mps`` (N,)): first the
    step's speed (``motion_step``: the command of the last step shows only now, and the ego is
    done after it, so a hard brake in its last 0.1 s counts), then the type and fault
    (``on_collision``) from the contact geometry after the step and the two speeds (m/s) of the
    step before, ``speeds_before_mps`` (ego, other), where known: an impact can stop a striker
    within the step, and a striker is not a standing road user."""
    motion_step(b, t_s, float(speeds_mps[i]), dt_s, lambda: behind(i, ids, boxes, lane_width_m))
    v_ego, v_other = (float(v) if v is not None else float(w) for v, w in zip(speeds_before_mps, (speeds_mps[i], speeds_mps[j])))
    on_collision(b, t_s, boxes[i], v_ego, boxes[j], v_other)


def collision_step(records: Mapping[str, EgoRecord], t_s: float, pairs: list[tuple[str, str]]) -> dict[str, str]:
    """This step's new collision pairs (collider, victim): counted as secondary collisions of each
    ego (``secondary_step``); returns each ego not yet collided that is in one -> the other party
    of its first pair (the host's order), whose collision the caller classifies (``on_collision``)."""
    first: dict[str, str] = {}
    for a, b in pairs:
        for ego, other in ((a, b), (b, a)):
            if ego in records and not records[ego].collided:
                first.setdefault(ego, other)
    for e, rec in records.items():
        secondary_step(rec.bench, e, t_s, pairs)
    return first
