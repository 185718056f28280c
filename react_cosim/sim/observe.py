"""What each participant may see at one step, built in the sim process from the adapter.

An ego's ``sensor`` message holds its own state, the path ahead along its route, the road users its
onboard sensors see (range from the conditions preset, line of sight blocked by other vehicles'
footprints and by buildings), the next traffic light, speed limits, the next junction where it
must give way (SUMO's link state there) and the alerts delivered to it.
An RSU's ``rsu_obs`` holds the road users within its sensing radius and new collisions there.
Rows are named (``react_cosim.wire.rows``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from react_cosim.sim.adapter import Snapshot
from react_cosim.wire import messages
from react_cosim.wire.rows import RIGHT_OF_WAY_FIELDS, RSU_VEHICLE_FIELDS, VISIBLE_FIELDS, make_row
from react_cosim.world import geometry, lanepath

PATH_AHEAD_EXTRA_M = 30.0
TLS_LOOKAHEAD_M = 150.0
LIMIT_LOOKAHEAD_M = 150.0
RIGHT_OF_WAY_LOOKAHEAD_M = 80.0
YIELD_STATES = frozenset("m=swo")  # link states that give way: minor, right before left, stop, all-way stop, dark signal
PRIVILEGED_PATH_M = 400.0  # the bounds' path ahead: no sensing limit
PRIVILEGED_LINKS = 12
PRIVILEGED_RADIUS_M = 300.0  # the road users a bound is told of (it predicts those within 160 m)
COURSE_M = 150.0           # a moving incident vehicle's course ahead, for the bounds
MOVING_MPS = 0.5
MAX_CHAINS = 4096  # centre lines kept by (lane, links ahead); the lane shapes never change


def _visible_row(vid: str, b: list[float], speed_mps: float) -> dict:
    """``b``: the box as a list of Python floats (``ndarray.tolist``)."""
    return make_row(VISIBLE_FIELDS, (vid, round(b[0], 3), round(b[1], 3), round(b[2], 5), b[3], b[4], round(speed_mps, 3)))


@dataclass(frozen=True)
class Truth:
    """What the sim knows of this step's incidents, for the privileged observation:
    ``incidents`` rows ``{id, type, trigger_t_s, vehicles}`` of the triggered, not yet cleared
    ones, and the ids of every wreck, victim and striker (also wrecks of later collisions)."""

    incidents: tuple[dict, ...]
    vehicle_ids: frozenset[str]


class Observer:
    """Builds observation messages for one episode. ``sim`` is the adapter (``SumoSim`` or
    ``FakeSim``); ``buildings`` the building edges (m), as (E, 2, 2) segments or a ``SegmentGrid``;
    ``route_offsets`` per ego id the ``[[edge, offset_m], ...]`` of its route."""

    def __init__(self, sim, seed: int, sensing_range_m: float, buildings, route_offsets: dict):
        self.sim, self.seed, self.range_m = sim, seed, sensing_range_m
        self.buildings, self.route_offsets = buildings, route_offsets
        self._chains: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ ego

    def sensor(self, step: int, t_s: float, ego_id: str, i: int, snap: Snapshot, alerts: list[bytes],
               truth: "Truth | None" = None) -> messages.Sensor:
        """The ``sensor`` message of ego ``ego_id`` (row ``i`` of the snapshot); with ``truth``
        (only for an ego whose planner is a privileged bound) also its ``privileged`` observation."""
        sim = self.sim
        box = snap.boxes[i]
        lane_id, lane_pos = sim.lane_id(ego_id), sim.lane_pos_m(ego_id)
        links = sim.next_links(ego_id, lane_id)  # queried once per step, used for path and limits
        tls = None
        for tl in sim.next_tls(ego_id):
            if tl.dist_m <= TLS_LOOKAHEAD_M:
                tls = {"dist_m": round(float(tl.dist_m), 3), "state": tl.state}
            break
        route_index, route_pos = self._route_pos(ego_id, lane_id, lane_pos)
        return messages.Sensor(ego_id=ego_id, seed=self.seed, step=step, t_s=round(t_s, 6),
                               ego=self._ego_state(ego_id, box, float(snap.speeds_mps[i]), lane_id, lane_pos),
                               path=self._path_ahead(links, lane_id, lane_pos, self.range_m + PATH_AHEAD_EXTRA_M),
                               visible=self._visible(i, snap), tls=tls, limits=self._limits(links, lane_id, lane_pos),
                               right_of_way=self._right_of_way(links, lane_id, lane_pos), alerts=tuple(alerts),
                               route_index=route_index, route_pos_m=route_pos,
                               privileged=None if truth is None else self._privileged(ego_id, i, snap, lane_id, lane_pos, truth))

    def _privileged(self, ego_id: str, i: int, snap: Snapshot, lane_id: str, lane_pos: float, truth: "Truth") -> dict:
        """Ground truth for a bound planner: the path ahead over ``PRIVILEGED_PATH_M``, the
        triggered incidents and their vehicles' footprints (``hazards``), and every other road user
        within ``PRIVILEGED_RADIUS_M`` (``road_users``), as ``VISIBLE_FIELDS`` rows in snapshot order."""
        links = self.sim.next_links(ego_id, lane_id, PRIVILEGED_LINKS)
        boxes, speeds = snap.boxes.tolist(), snap.speeds_mps.tolist()
        near = geometry.row_norms(snap.boxes[:, :2] - snap.boxes[i, :2]) <= PRIVILEGED_RADIUS_M
        rows = [(j, _visible_row(vid, boxes[j], speeds[j])) for j, vid in enumerate(snap.ids)
                if j != i and (near[j] or vid in truth.vehicle_ids)]
        hazards = [r for j, r in rows if snap.ids[j] in truth.vehicle_ids]
        return {"path": self._path_ahead(links, lane_id, lane_pos, PRIVILEGED_PATH_M),
                "incidents": [dict(r) for r in truth.incidents], "hazards": hazards,
                "hazard_paths": [self._course(r["id"]) if r["speed_mps"] > MOVING_MPS else [] for r in hazards],
                "road_users": [r for j, r in rows if snap.ids[j] not in truth.vehicle_ids]}

    def _course(self, vid: str) -> list[list[float]]:
        """The lane centre line a moving incident vehicle (a striker) will drive, from its front
        bumper over ``COURSE_M`` (P, 2): where the scripted crash takes it."""
        lane_id = self.sim.lane_id(vid)
        return self._path_ahead(self.sim.next_links(vid, lane_id), lane_id, self.sim.lane_pos_m(vid), COURSE_M)

    def _visible(self, i: int, snap: Snapshot) -> list[dict]:
        """Road users within sensing range and line of sight of the ego's eye point, in snapshot order."""
        box, boxes = snap.boxes[i], snap.boxes
        eye = box[:2] + 0.3 * box[3] * np.array([math.cos(box[2]), math.sin(box[2])])
        near = np.nonzero(geometry.row_norms(boxes[:, :2] - eye) <= self.range_m + 20.0)[0]
        near = near[near != i]
        if not len(near):
            return []
        mask = geometry.visible_targets(eye, boxes[near], self.range_m, self.buildings)
        seen = near[mask]
        return [_visible_row(snap.ids[j], b, v) for j, b, v in zip(seen.tolist(), boxes[seen].tolist(),
                                                                   snap.speeds_mps[seen].tolist())]

    def _ego_state(self, ego_id: str, box: np.ndarray, speed_mps: float, lane_id: str, lane_pos: float) -> dict:
        sim = self.sim
        lane_index = sim.lane_index(ego_id)
        return {"x_m": round(float(box[0]), 3), "y_m": round(float(box[1]), 3), "yaw_rad": round(float(box[2]), 5),
                "speed_mps": round(speed_mps, 4), "accel_mps2": round(sim.accel_mps2(ego_id), 4),
                "length_m": float(box[3]), "width_m": float(box[4]), "lane_id": lane_id,
                "lane_index": lane_index, "lane_pos_m": round(float(lane_pos), 3),
                "speed_limit_mps": sim.lane_max_speed(lane_id), **self._lanes_beside(ego_id, lane_id, lane_index)}

    def _lanes_beside(self, ego_id: str, lane_id: str, idx: int) -> dict:
        """Width of the ego's lane and how many lanes of its edge that admit cars lie left / right
        of it (sidewalks and bike lanes not counted; 0 inside a junction)."""
        width = self.sim.lane_width_m(lane_id)
        if lane_id.startswith(":"):
            return {"lane_width_m": width, "lanes_left": 0, "lanes_right": 0}
        lo, hi = self.sim.edge_car_lanes(self.sim.road_id(ego_id))
        return {"lane_width_m": width, "lanes_left": max(0, hi - idx), "lanes_right": max(0, idx - lo)}

    def _path_ahead(self, links, lane_id: str, lane_pos: float, ahead_m: float) -> list[list[float]]:
        """Centre line from the front bumper along the next links, sampled every ~2 m (P, 2)."""
        key = (lane_id, tuple((link.via_lane_id, link.lane_id) for link in links))
        chain = self._chains.get(key)
        if chain is None:
            if len(self._chains) >= MAX_CHAINS:
                self._chains.clear()
            poly = lanepath.lane_chain(self.sim.lane_shape, lane_id, links)
            chain = self._chains[key] = (poly, geometry.polyline_lengths(poly))
        pts = lanepath.sample_ahead(chain[0], lane_pos, ahead_m, cum_m=chain[1])
        return [[round(x, 3), round(y, 3)] for x, y in pts.tolist()]

    def _limits(self, links, lane_id: str, lane_pos: float) -> list[dict]:
        """Upcoming speed limits ``{dist_m, speed_mps}`` (junction internal lanes, next lanes)."""
        sim = self.sim
        out = []
        dist = sim.lane_length(lane_id) - lane_pos
        for link in links:
            if dist > LIMIT_LOOKAHEAD_M:
                break
            for lane in (link.via_lane_id, link.lane_id) if link.via_lane_id else (link.lane_id,):
                out.append({"dist_m": round(max(dist, 0.0), 3), "speed_mps": sim.lane_max_speed(lane)})
                dist += sim.lane_length(lane)
        return out

    def _right_of_way(self, links, lane_id: str, lane_pos: float) -> dict | None:
        """The next junction, when the ego's link there gives way (``YIELD_STATES``) and its stop line
        is within ``RIGHT_OF_WAY_LOOKAHEAD_M``: a ``RIGHT_OF_WAY_FIELDS`` row; None otherwise (and
        inside a junction, where the decision is taken)."""
        if lane_id.startswith(":") or not links or links[0].state not in YIELD_STATES:
            return None
        dist = self.sim.lane_length(lane_id) - lane_pos
        if dist > RIGHT_OF_WAY_LOOKAHEAD_M:
            return None
        link = links[0]
        shape = np.asarray(self.sim.lane_shape(link.via_lane_id or link.lane_id), dtype=float)
        mid = geometry.polyline_point_at(shape, [0.5 * float(geometry.polyline_lengths(shape)[-1])])[0] \
            if link.via_lane_id else shape[0]
        return make_row(RIGHT_OF_WAY_FIELDS, (round(max(dist, 0.0), 3), link.state, round(float(mid[0]), 3),
                                              round(float(mid[1]), 3)))

    def _route_pos(self, ego_id: str, lane_id: str, lane_pos: float) -> tuple[int, float]:
        """(route index, arc length from the route start of the front bumper, m)."""
        offs = self.route_offsets[ego_id]
        idx = min(max(self.sim.route_index(ego_id), 0), len(offs) - 1)
        if lane_id.startswith(":"):
            base = offs[idx + 1][1] if idx + 1 < len(offs) else offs[idx][1]
            return idx, round(base - max(0.0, self.sim.lane_length(lane_id) - lane_pos), 3)
        return idx, round(offs[idx][1] + lane_pos, 3)

    # ------------------------------------------------------------------ RSU

    def rsu_obs(self, step: int, t_s: float, rsu, snap: Snapshot, new_pairs: list[tuple[str, str]]) -> messages.RsuObs:
        """What one RSU senses: road users within its sensing radius and new collisions there."""
        boxes = snap.boxes
        d = np.hypot(boxes[:, 0] - rsu.x_m, boxes[:, 1] - rsu.y_m)
        rows = [self._rsu_row(snap.ids[j], boxes[j], float(snap.speeds_mps[j]))
                for j in np.nonzero(d <= rsu.sensing_radius_m)[0]]
        inside = {r["id"] for r in rows}
        cols = [[a, b] for a, b in new_pairs if a in inside or b in inside]
        return messages.RsuObs(rsu_id=rsu.rsu_id, seed=self.seed, step=step, t_s=round(t_s, 6),
                               vehicles=rows, collisions=cols)

    def _rsu_row(self, vid: str, b: np.ndarray, speed_mps: float) -> dict:
        sim = self.sim
        lane_id = sim.lane_id(vid)
        edge, pos = sim.road_id(vid), sim.lane_pos_m(vid)
        if edge.startswith(":"):
            route, ri = sim.route(vid), sim.route_index(vid)
            edge, pos = (route[ri + 1], 0.0) if 0 <= ri + 1 < len(route) else (edge, pos)
        tls = sim.next_tls(vid)
        nxt = sim.next_links_raw(vid)[:1]  # turn indicator and right of way at the next junction
        return make_row(RSU_VEHICLE_FIELDS, (
            vid, round(float(b[0]), 3), round(float(b[1]), 3), round(float(b[2]), 5), float(b[3]), float(b[4]),
            round(speed_mps, 3), edge, sim.lane_index(vid), round(float(pos), 3),
            round(float(tls[0].dist_m), 3) if tls else None, tls[0].state if tls else None, lane_id,
            nxt[0].direction if nxt else None, nxt[0].state if nxt else None,
            0.0 if lane_id.startswith(":") else round(sim.lane_length(lane_id) - float(pos), 3)))
