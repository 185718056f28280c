"""Rogue V2X transmitters (scenario ``attackers:``): forged, unknown-key, replayed, stale,
out-of-area and malformed hazard alerts at a set rate, cycling through the configured kinds.

The attacker hears the genuine alerts sent within its radio range (``capture``) and can replay
them; it never holds a trusted key. Deterministic per seed.
"""
from __future__ import annotations

import base64
import json
from collections import deque

import numpy as np

from react_cosim.scenario import Attacker
from react_cosim.wire import denm, signing
from react_cosim.world import seeds


class RogueStation:
    """One rogue transmitter of the scenario: sends bad alerts of its kinds in turn at ``rate_hz`` from ``start_s``."""

    def __init__(self, spec: Attacker, seed: int, trusted_names: list[str], rng: np.random.Generator):
        self.spec = spec
        self.key = signing.private_key(signing.derive_private_seed(seeds.attacker_key_label(seed, spec.attacker_id)))
        self.trusted_names = trusted_names or ["rsu0"]
        self.rng = rng
        self.captured: deque = deque(maxlen=32)
        self.sent = {k: 0 for k in spec.kinds}
        self._next_t = spec.start_s
        self._n = 0

    def capture(self, t_s: float, payload: bytes) -> None:
        """Keep a genuine alert heard at ``t_s`` (s) for replay (the last 32)."""
        self.captured.append((t_s, payload))

    def step(self, t_s: float, target_xy: tuple[float, float]) -> list[tuple[str, bytes]]:
        """Payloads to transmit now: ``(kind, bytes)``."""
        out = []
        while t_s + 1e-9 >= self._next_t:
            kind = self.spec.kinds[self._n % len(self.spec.kinds)]
            self._n += 1
            self._next_t += 1.0 / self.spec.rate_hz
            out.append((kind, self._make(kind, t_s, target_xy)))
            self.sent[kind] += 1
        return out

    def _body(self, t_s: float, xy: tuple[float, float], signer: str) -> dict:
        return {"station_id": 66000 + self._n, "sequence": self._n % 65536, "signer": signer,
                "cause": denm.CAUSE_ACCIDENT, "sub_cause": 0, "event_x_m": round(xy[0], 3), "event_y_m": round(xy[1], 3),
                "event_z_m": 0.0, "x_h_m": 0.0, "y_h_m": 0.0, "z_h_m": 0.0, "edge": "", "lane_index": 0, "lane_pos_m": 0.0,
                "detection_time_s": round(t_s, 6), "reference_time_s": round(t_s, 6), "generation_time_s": round(t_s, 6),
                "t_h_s": 0.0, "validity_s": 10.0, "relevance_distance_m": 2000.0, "traffic_direction_rad": 0.0,
                "termination": False}

    def _signed(self, body: dict) -> bytes:
        """A signed alert written by the rogue station's own encoder: the body's fields in its own
        order rather than the canonical one (these exact bytes feed its truncations and bit flips,
        so the rogue scenarios' results do not depend on how a genuine RSU lays out its alerts)."""
        sig = signing.sign(self.key, denm.canonical(body))
        return json.dumps({"schema": denm.SCHEMA, "type": "denm", "body": body,
                           "sig": base64.b64encode(sig).decode("ascii")}, separators=(",", ":")).encode("utf-8")

    def _make(self, kind: str, t_s: float, target_xy: tuple[float, float]) -> bytes:
        ahead = (target_xy[0] + 60.0, target_xy[1])
        if kind == "replayed" and self.captured:
            return self.captured[-1][1]
        if kind in ("forged", "replayed"):  # a replay with nothing captured yet is sent as a forgery
            body = self._body(t_s, ahead, self.trusted_names[0])
            if self.captured:
                genuine = denm.decode(self.captured[-1][1]).body
                body = dict(genuine, generation_time_s=round(t_s, 6), reference_time_s=round(t_s, 6),
                            cause=denm.CAUSE_ACCIDENT)
            return self._signed(body)
        if kind == "unknown_key":
            return self._signed(self._body(t_s, ahead, self.spec.attacker_id))
        if kind == "stale":
            return self._signed(dict(self._body(t_s - 30.0, ahead, self.trusted_names[0])))
        if kind == "out_of_area":
            body = self._body(t_s, (target_xy[0] + 5000.0, target_xy[1] + 5000.0), self.trusted_names[0])
            body["relevance_distance_m"] = 200.0
            return self._signed(body)
        return self._malformed(t_s, ahead)

    def _malformed(self, t_s: float, xy: tuple[float, float]) -> bytes:
        good = self._signed(self._body(t_s, xy, self.trusted_names[0]))
        choice = int(self.rng.integers(5))
        if choice == 0:
            return bytes(self.rng.integers(0, 256, int(self.rng.integers(1, 400)), dtype=np.uint8))
        if choice == 1:
            return good[: int(self.rng.integers(1, len(good) - 1))]
        if choice == 2:
            body = self._body(t_s, xy, self.trusted_names[0])
            body["event_x_m"] = "here"
            return json.dumps({"schema": 1, "type": "denm", "body": body, "sig": "AAAA"}).encode()
        if choice == 3:
            return b'{"schema":1,"type":"denm","pad":"' + b"x" * 3000 + b'"}'
        b = bytearray(good)
        b[int(self.rng.integers(len(b)))] ^= 0x40
        return bytes(b)
