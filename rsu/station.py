"""One RSU for one episode: detector + DENM building + signing (no I/O)."""
from __future__ import annotations

import numpy as np

from react_cosim import denm, signing

from .detector import DetectionSettings, Detector


class Station:
    """Built from an ``rsu_episode`` message; ``step(obs)`` returns the signed alerts to send."""

    def __init__(self, msg: dict):
        self.msg = msg
        self.rsu_id = msg["rsu_id"]
        self.station_id = int(msg["station_id"])
        self.pos = (float(msg["x_m"]), float(msg["y_m"]), float(msg["z_m"]))
        self.heading = float(msg["heading_rad"])
        self.repeat_s = float(msg["repeat_interval_s"])
        self.validity_s = float(msg["validity_s"])
        self.relevance_m = float(msg["relevance_distance_m"])
        self.key = signing.private_key(bytes.fromhex(msg["key_seed_hex"]))
        d = msg["detection"]
        self.detector = Detector(DetectionSettings(stationary_delay_s=float(d["stationary_delay_s"]),
                                                   delay_s=float(d["delay_s"]), miss_prob=float(d["miss_prob"]),
                                                   false_alarm_per_min=float(d["false_alarm_per_min"]),
                                                   conflict_ttc_s=float(d.get("conflict_ttc_s", 0.0))),
                                 np.random.default_rng([int(msg["seed"]), self.station_id]), float(msg["step_length_s"]))

    def step(self, obs: dict) -> list[str]:
        t = float(obs["t_s"])
        self.detector.update(t, obs["vehicles"], obs["collisions"])
        out = []
        for ev, term in self.detector.due(t, self.repeat_s):
            out.append(self.alert(ev, t, term).decode("utf-8"))
        return out

    def alert(self, ev, t_s: float, termination: bool) -> bytes:
        x_h, y_h, z_h = denm.rsu_frame((ev.x_m, ev.y_m), 0.0, self.pos[:2], self.pos[2], self.heading)
        body = {
            "station_id": self.station_id, "sequence": ev.sequence, "signer": self.rsu_id,
            "cause": ev.cause, "sub_cause": 0,
            "event_x_m": round(ev.x_m, 3), "event_y_m": round(ev.y_m, 3), "event_z_m": 0.0,
            "x_h_m": round(x_h, 3), "y_h_m": round(y_h, 3), "z_h_m": round(z_h, 3),
            "edge": ev.edge, "lane_index": ev.lane_index, "lane_pos_m": round(ev.lane_pos_m, 3),
            "detection_time_s": round(ev.detection_time_s, 6),
            "reference_time_s": round(t_s if termination else ev.last_seen_s, 6),
            "generation_time_s": round(t_s, 6),
            "t_h_s": max(0.0, round(ev.t_h_s - (t_s - ev.detection_time_s), 3)) if ev.cause == denm.CAUSE_COLLISION_RISK else 0.0, "validity_s": self.validity_s,
            "relevance_distance_m": self.relevance_m, "traffic_direction_rad": round(ev.direction_rad, 5),
            "termination": bool(termination),
        }
        return denm.encode(body, signing.sign(self.key, denm.canonical(body)))
