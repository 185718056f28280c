"""One RSU for one episode: detector + DENM building + signing (no I/O)."""
from __future__ import annotations

from react_cosim.rsu.detector import Detector
from react_cosim.wire import denm, messages, signing
from react_cosim.wire.auth import Credentials
from react_cosim.world import seeds


class Station:
    """Built from an ``rsu_episode`` message; ``step(obs)`` returns the signed alerts to send."""

    def __init__(self, msg: messages.RsuEpisode, creds: Credentials):
        self.msg = msg
        rsu = self.rsu = msg.rsu
        self.rsu_id = rsu.rsu_id
        self.station_id = int(rsu.station_id)
        self.pos = (float(rsu.x_m), float(rsu.y_m), float(rsu.height_m))
        self.heading = float(rsu.heading_rad)
        self.key = signing.private_key(bytes.fromhex(creds.key_seed_hex))
        self.detector = Detector(rsu.detection, seeds.detector_rng(int(msg.seed), self.station_id), float(msg.step_length_s))

    def reply(self, obs: messages.RsuObs) -> messages.RsuOut:
        """The participant interface: the ``rsu_out`` message answering one ``rsu_obs`` message."""
        return messages.RsuOut(rsu_id=self.rsu_id, seed=obs.seed, step=obs.step, alerts=self.step(obs))

    def step(self, obs: messages.RsuObs) -> tuple[bytes, ...]:
        """The signed alerts (DENM bytes) to send after this observation."""
        t = float(obs.t_s)
        self.detector.update(t, obs.vehicles, obs.collisions)
        return tuple(self.alert(ev, t, term) for ev, term in self.detector.due(t, float(self.rsu.repeat_interval_s)))

    def alert(self, ev, t_s: float, termination: bool) -> bytes:
        """One signed DENM for an event (a termination message when the hazard is gone)."""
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
            "t_h_s": max(0.0, round(ev.t_h_s - (t_s - ev.detection_time_s), 3)) if ev.cause == denm.CAUSE_COLLISION_RISK else 0.0,
            "validity_s": float(self.rsu.validity_s),
            "relevance_distance_m": float(self.rsu.relevance_distance_m), "traffic_direction_rad": round(ev.direction_rad, 5),
            "termination": bool(termination),
        }
        return denm.sign_and_encode(body, self.key.sign)
