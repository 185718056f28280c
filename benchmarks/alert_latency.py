"""Benchmark: wall-clock latency of a hazard alert from RSU publish to vehicle receipt.

Three OS processes on loopback, as in a run: an RSU process signs a DENM and publishes it, the
sim process receives it and relays it to the ego (as the channel model does, without added
simulated latency), and the ego process decodes, verifies the signature and validates it. The
RSU stamps ``time.time_ns()`` on publish (outside the signed alert); the ego subtracts it after
validation. Prints p50 / p99 / max in milliseconds; target p99 < 2 ms.

    python benchmarks/alert_latency.py [--rate-hz 2] [--count 100]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from react_cosim.wire import denm, signing, zsession

KEY_LABEL = "bench:rsu0"


def rsu(endpoint: str, rate_hz: float, count: int) -> None:
    s = zsession.open_session(connect=[endpoint])
    out = zsession.Outbox(s, "bench/rsu0/up")
    ready = zsession.Inbox(s, "bench/ready")
    ready.get(30)
    key = signing.private_key(signing.derive_private_seed(KEY_LABEL))
    for k in range(count):
        t_sim = 10.0 + k / rate_hz
        body = {"station_id": 1000, "sequence": 0, "signer": "rsu0", "cause": 2, "sub_cause": 0,
                "event_x_m": 100.0, "event_y_m": 0.0, "event_z_m": 0.0, "x_h_m": 0.0, "y_h_m": 0.0, "z_h_m": -6.0,
                "edge": "e1", "lane_index": 0, "lane_pos_m": 50.0, "detection_time_s": 10.0,
                "reference_time_s": t_sim, "generation_time_s": t_sim, "t_h_s": 0.0, "validity_s": 10.0,
                "relevance_distance_m": 800.0, "traffic_direction_rad": 0.0, "termination": False}
        alert = denm.sign_and_encode(body, key.sign)  # bytes end to end: a JSON line, then the DENM as it was signed
        out.put(json.dumps({"t_pub_ns": time.time_ns(), "t_sim": t_sim}).encode() + b"\n" + alert)
        time.sleep(1.0 / rate_hz)
    out.put(b"done")
    time.sleep(0.5)
    zsession.close_all(s, [out, ready])


def vehicle(endpoint: str) -> None:
    from react_cosim.scenario.settings import V2xSettings  # noqa: PLC0415
    from react_cosim.vehicle.v2x import AlertValidator, RoutePosition  # noqa: PLC0415

    s = zsession.open_session(connect=[endpoint])
    inbox = zsession.Inbox(s, "bench/ego0/down")
    ready = zsession.Outbox(s, "bench/ego_ready")
    pub = signing.public_hex(signing.private_key(signing.derive_private_seed(KEY_LABEL)))
    v = AlertValidator({"rsu0": pub}, RoutePosition([["e0", 0.0], ["e1", 60.0]]), V2xSettings())
    lat, results = [], []
    for _ in range(100):
        ready.put(b"up")
        raw = inbox.get(0.1)
        if raw is not None:
            break
    while raw is not None and raw != b"done":
        if raw != b"warmup":
            head, alert = raw.split(b"\n", 1)
            msg = json.loads(head)
            results.append(v.ingest(alert, msg["t_sim"], (20.0, 0.0), 20.0, 0))
            lat.append((time.time_ns() - msg["t_pub_ns"]) / 1e6)
        raw = inbox.get(30)
    print(json.dumps({"latency_ms": lat, "results": results}))
    zsession.close_all(s, [inbox, ready])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate-hz", type=float, default=2.0, help="alert rate (the RSU repeats every 0.5 s)")
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--role", choices=["rsu", "vehicle"], help=argparse.SUPPRESS)
    ap.add_argument("--endpoint", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "rsu":
        rsu(args.endpoint, args.rate_hz, args.count)
        return 0
    if args.role == "vehicle":
        vehicle(args.endpoint)
        return 0
    endpoint = f"tcp/127.0.0.1:{zsession.free_port()}"
    s = zsession.open_session(listen=[endpoint])  # the sim: relays RSU -> ego
    up = zsession.Inbox(s, "bench/rsu0/up")
    down = zsession.Outbox(s, "bench/ego0/down")
    ego_ready = zsession.Inbox(s, "bench/ego_ready")
    go = zsession.Outbox(s, "bench/ready")
    veh = subprocess.Popen([sys.executable, __file__, "--role", "vehicle", "--endpoint", endpoint],
                           stdout=subprocess.PIPE, text=True)
    rsu_p = subprocess.Popen([sys.executable, __file__, "--role", "rsu", "--endpoint", endpoint, "--rate-hz",
                              str(args.rate_hz), "--count", str(args.count)])
    ego_ready.get(30)
    down.put(b"warmup")
    time.sleep(0.5)
    for _ in range(50):
        go.put(b"go")
        raw = up.get(0.1)
        if raw is not None:
            break
    while raw is not None:
        down.put(raw)
        if raw == b"done":
            break
        raw = up.get(30)
    out, _ = veh.communicate(timeout=60)
    rsu_p.wait(30)
    zsession.close_all(s, [up, down, ego_ready, go])
    data = json.loads(out.strip().splitlines()[-1])
    lat = sorted(data["latency_ms"])
    if not lat:
        print("no alerts received")
        return 1
    pct = lambda q: lat[min(len(lat) - 1, int(q * len(lat)))]  # noqa: E731
    ok = sum(1 for r in data["results"] if r == "accepted")
    print(f"alerts: {len(lat)} received at {args.rate_hz} Hz, {ok} accepted after signature check and validation")
    print(f"RSU publish -> sim -> vehicle receipt (validated): p50 {pct(0.5):.3f} ms, p99 {pct(0.99):.3f} ms, "
          f"max {lat[-1]:.3f} ms (target p99 < 2 ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
