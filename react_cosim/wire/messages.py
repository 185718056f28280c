"""Wire format between sim host and ego processes: JSON objects with a schema version.

One module for every message (see docs/protocol.md). ``encode`` writes compact UTF-8 JSON;
``decode`` checks size, JSON, ``schema``, ``type`` and the required fields with their types and
raises MessageError for anything else, so that a receiver can drop and count bad input.
Floats round-trip exactly through JSON (``repr``), which keeps lockstep runs bit-identical.
"""
from __future__ import annotations

import json
import math
from typing import Any

from react_cosim.wire.rows import (
    LIMIT_FIELDS,
    RIGHT_OF_WAY_FIELDS,
    RSU_VEHICLE_FIELDS,
    TLS_FIELDS,
    VISIBLE_FIELDS,
    RowError,
    check_react_stats,
    check_rows,
    check_v2x_stats,
)

SCHEMA = 4  # 2: named rows (sensor.visible, .tls, .limits, rsu_obs.vehicles), plan.fused, settings as dataclass dicts;
# 3: plan.react.latency_s and plan.react.applied_dxy (for the per-step trace), episode.dump_every and .video;
# 4: plan.react.answers_without_reasoning
MAX_BYTES = 1 << 20  # 1 MiB: anything larger is rejected before parsing

# type -> {field: python type(s)}
_FIELDS: dict[str, dict[str, tuple]] = {
    "hello": {"role": (str,), "id": (str,), "pid": (int,)},
    "ready": {"role": (str,), "id": (str,), "seed": (int,)},
    "alive": {"role": (str,), "id": (str,)},
    "failed": {"role": (str,), "id": (str,), "seed": (int,), "reason": (str,)},
    "episode": {"ego_id": (str,), "seed": (int,), "step_length_s": (float, int), "planner": (dict,),
                "driver": (dict,), "sensing_range_m": (float, int), "route": (list,),
                "v2x": (dict,), "scenario": (str,), "network": (str,), "buildings": (str, type(None)),
                "dump_dir": (str, type(None)), "dump_every": (int,), "video": (dict, type(None)),
                "record": (dict, type(None))},
    "sensor": {"ego_id": (str,), "seed": (int,), "step": (int,), "t_s": (float, int), "ego": (dict,),
               "path": (list,), "visible": (list,), "tls": (dict, type(None)), "limits": (list,),
               "alerts": (list,), "route_index": (int,), "route_pos_m": (float, int)},
    "plan": {"ego_id": (str,), "seed": (int,), "step": (int,), "waypoints": (list,), "fused": (bool,),
             "v2x": (dict,), "react": (dict,)},
    "rsu_episode": {"rsu_id": (str,), "seed": (int,), "station_id": (int,), "x_m": (float, int), "y_m": (float, int),
                    "z_m": (float, int), "heading_rad": (float, int), "repeat_interval_s": (float, int),
                    "validity_s": (float, int), "relevance_distance_m": (float, int), "detection": (dict,),
                    "step_length_s": (float, int)},
    "rsu_obs": {"rsu_id": (str,), "seed": (int,), "step": (int,), "t_s": (float, int), "vehicles": (list,),
                "collisions": (list,)},
    "rsu_out": {"rsu_id": (str,), "seed": (int,), "step": (int,), "alerts": (list,)},
    "end": {"id": (str,), "seed": (int,), "reason": (str,)},
    "shutdown": {},
}
EGO_FIELDS = ("x_m", "y_m", "yaw_rad", "speed_mps", "accel_mps2", "length_m", "width_m", "lane_id",
              "lane_index", "lane_pos_m", "speed_limit_mps")


class MessageError(ValueError):
    """A payload is malformed, of another schema, or of an unexpected type."""


def make(msg_type: str, **fields: Any) -> dict:
    """Build a message dict with ``schema`` and ``type`` set; checks fields like decode does."""
    msg = {"schema": SCHEMA, "type": msg_type, **fields}
    _check(msg, msg_type)
    return msg


def encode(msg: dict) -> bytes:
    """Serialise a message to compact UTF-8 JSON bytes."""
    return json.dumps(msg, separators=(",", ":"), allow_nan=False).encode("utf-8")


def decode(payload: bytes, expected_type: str | None = None) -> dict:
    """Parse and validate; raise MessageError naming what is wrong."""
    if not isinstance(payload, (bytes, bytearray, memoryview)):
        raise MessageError(f"payload is {type(payload).__name__}, expected bytes")
    if len(payload) > MAX_BYTES:
        raise MessageError(f"payload of {len(payload)} bytes exceeds {MAX_BYTES}")
    try:
        msg = json.loads(bytes(payload).decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise MessageError(f"not valid JSON: {exc}") from None
    if not isinstance(msg, dict):
        raise MessageError("payload is not a JSON object")
    mtype = msg.get("type")
    if expected_type is not None and mtype != expected_type:
        raise MessageError(f"expected a '{expected_type}' message, got type {mtype!r}")
    _check(msg, mtype)
    return msg


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not allowed")


def _check(msg: dict, mtype: Any) -> None:
    if msg.get("schema") != SCHEMA:
        raise MessageError(f"schema {msg.get('schema')!r} is not supported (expected {SCHEMA})")
    if not isinstance(mtype, str) or mtype not in _FIELDS:
        raise MessageError(f"unknown message type {str(mtype)[:40]!r}")
    for name, types in _FIELDS[mtype].items():
        if name not in msg:
            raise MessageError(f"'{mtype}' message lacks field '{name}'")
        v = msg[name]
        if isinstance(v, bool) != (bool in types) or not isinstance(v, types):
            raise MessageError(f"'{mtype}'.{name} has type {type(v).__name__}")
    if mtype == "plan":
        check_waypoints(msg["waypoints"])
        try:
            check_v2x_stats(msg["v2x"])
            check_react_stats(msg["react"])
        except RowError as exc:
            raise MessageError(str(exc)) from None
    if mtype in ("sensor", "rsu_out") and not all(isinstance(a, str) for a in msg["alerts"]):
        raise MessageError(f"'{mtype}'.alerts must be a list of strings")
    try:
        if mtype == "sensor":
            check_rows(msg["visible"], VISIBLE_FIELDS, "'sensor'.visible")
            check_rows(msg["limits"], LIMIT_FIELDS, "'sensor'.limits")
            if msg["tls"] is not None:
                check_rows([msg["tls"]], TLS_FIELDS, "'sensor'.tls")
            if msg.get("right_of_way") is not None:  # optional: absent or null when the next link has priority
                check_rows([msg["right_of_way"]], RIGHT_OF_WAY_FIELDS, "'sensor'.right_of_way")
        elif mtype == "rsu_obs":
            check_rows(msg["vehicles"], RSU_VEHICLE_FIELDS, "'rsu_obs'.vehicles")
    except RowError as exc:
        raise MessageError(str(exc)) from None
    if mtype == "sensor":
        ego = msg["ego"]
        for k in EGO_FIELDS:
            if k not in ego:
                raise MessageError(f"'sensor'.ego lacks '{k}'")


def check_waypoints(wps: list) -> None:
    """Waypoints: 1..200 rows of 4 finite numbers ``[t_s, x_m, y_m, speed_mps]`` with rising time."""
    if not 1 <= len(wps) <= 200:
        raise MessageError(f"plan has {len(wps)} waypoints, expected 1..200")
    last_t = -math.inf
    for row in wps:
        if not isinstance(row, list) or len(row) != 4:
            raise MessageError("each waypoint must be [t_s, x_m, y_m, speed_mps]")
        for v in row:
            t = type(v)
            if (t is float or t is int) and math.isfinite(v):
                continue  # the common case (bool and subclasses go on below)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise MessageError("waypoint values must be finite numbers")
        if row[0] <= last_t:
            raise MessageError("waypoint times must increase")
        if row[3] < 0:
            raise MessageError("waypoint speed must be >= 0")
        last_t = row[0]
