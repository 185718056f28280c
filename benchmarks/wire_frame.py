"""DENMs inside a message: raw bytes after the frame's header (what the wire does) against base64
inside the JSON header, and against the old way (the DENM as text escaped inside JSON).

Prints the bytes a sensor message with four DENMs takes each way (header and DENMs; the frame's
8-byte prefix and 32-byte MAC come on top of each) and the time to encode and decode it each way
(the MAC and the field checks are the same for all and left out).

    python benchmarks/wire_frame.py
"""
from __future__ import annotations

import base64
import dataclasses
import json
import time

from react_cosim.wire import denm, messages, signing

BODY = {"station_id": 1000, "sequence": 1, "signer": "rsu0", "cause": 2, "sub_cause": 0, "event_x_m": 100.0,
        "event_y_m": 0.0, "event_z_m": 0.0, "x_h_m": 1.0, "y_h_m": 2.0, "z_h_m": -6.0, "edge": "e1", "lane_index": 0,
        "lane_pos_m": 50.0, "detection_time_s": 10.0, "reference_time_s": 10.0, "generation_time_s": 10.0, "t_h_s": 0.0,
        "validity_s": 10.0, "relevance_distance_m": 500.0, "traffic_direction_rad": 0.0, "termination": False}
EGO = {"x_m": 1.5, "y_m": -2.0, "yaw_rad": 0.25, "speed_mps": 10.0, "accel_mps2": 0.0, "length_m": 4.6, "width_m": 1.8,
       "lane_id": "e0_0", "lane_index": 0, "lane_pos_m": 20.0, "speed_limit_mps": 13.89}


def _per_call_us(fn, n: int = 20000) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def main() -> int:
    alert = denm.sign_and_encode(BODY, signing.private_key(signing.derive_private_seed("bench")).sign)
    sensor = messages.Sensor(ego_id="ego0", seed=0, step=9, t_s=0.9, ego=EGO, path=[[float(i), 0.0] for i in range(60)],
                             visible=[], tls=None, limits=[], alerts=(alert,) * 4, route_index=0, route_pos_m=20.0)
    header = {k: v for k, v in dataclasses.asdict(sensor).items() if k != "alerts"}

    def raw_way() -> None:
        head = json.dumps({**header, "alerts": [len(a) for a in sensor.alerts]}, separators=(",", ":")).encode()
        data = head + b"".join(sensor.alerts)
        pos = len(head)
        for k in json.loads(data[:pos])["alerts"]:
            _ = data[pos:pos + k]
            pos += k

    def b64_way() -> None:
        data = json.dumps({**header, "alerts": [base64.b64encode(a).decode("ascii") for a in sensor.alerts]},
                          separators=(",", ":")).encode()
        [base64.b64decode(a, validate=True) for a in json.loads(data)["alerts"]]

    def text_way() -> None:
        data = json.dumps({**header, "alerts": [a.decode("utf-8", "surrogateescape") for a in sensor.alerts]},
                          separators=(",", ":")).encode()
        [a.encode("utf-8", "surrogatepass") for a in json.loads(data)["alerts"]]

    def size(alerts: list) -> int:
        return len(json.dumps({**header, "alerts": alerts}, separators=(",", ":")).encode())

    sizes = {"raw bytes after the header": size([len(a) for a in sensor.alerts]) + sum(map(len, sensor.alerts)),
             "base64 inside the header": size([base64.b64encode(a).decode("ascii") for a in sensor.alerts]),
             "text inside the header (schema 4)": size([a.decode("utf-8") for a in sensor.alerts])}
    times = {"raw bytes after the header": _per_call_us(raw_way), "base64 inside the header": _per_call_us(b64_way),
             "text inside the header (schema 4)": _per_call_us(text_way)}
    print(f"one DENM: {len(alert)} bytes; a sensor message with four:")
    for name in sizes:
        print(f"  {name:<36} {sizes[name]:6d} bytes  {times[name]:7.1f} us to encode and decode")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
