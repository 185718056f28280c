"""Hazard alerts shaped after the ETSI DENM (Decentralized Environmental Notification Message).

Wire form (JSON, schema 1)::

    {"schema": 1, "type": "denm", "body": {...}, "sig": "<base64 Ed25519 over canonical body>"}

``body`` fields (units in names): ``station_id`` and ``sequence`` (the DENM actionID), ``signer``
(key name), ``cause`` / ``sub_cause`` (ETSI cause codes: 2 accident, 94 stationary vehicle,
97 collision risk), the event position in the map frame (``event_x_m``, ``event_y_m``,
``event_z_m``) and in the RSU frame (``x_h_m``, ``y_h_m``, ``z_h_m``: the paper's H, origin at the
RSU antenna, x along the RSU heading, y to the right, z up), ``edge`` / ``lane_index`` /
``lane_pos_m`` (map-matched position), ``detection_time_s``, ``reference_time_s`` (time of the
latest observation; a repetition is an update with a new reference time), ``generation_time_s``,
``t_h_s`` (seconds until the hazard from reference time: 0 = has occurred), ``validity_s``,
``relevance_distance_m``, ``traffic_direction_rad`` and ``termination``.

The canonical body encoding (sorted keys, compact separators) is what is signed. Pure: standard
library only; signing itself lives in ``signing``.
"""
from __future__ import annotations

import base64
import binascii
import json
import math
from typing import Any

from react_cosim.world import geometry

SCHEMA = 1
MAX_BYTES = 4096
CAUSE_ACCIDENT = 2
CAUSE_STATIONARY_VEHICLE = 94
CAUSE_COLLISION_RISK = 97
CAUSES = (CAUSE_ACCIDENT, CAUSE_STATIONARY_VEHICLE, CAUSE_COLLISION_RISK)

# field -> allowed python types
BODY_FIELDS: dict[str, tuple] = {
    "station_id": (int,), "sequence": (int,), "signer": (str,), "cause": (int,), "sub_cause": (int,),
    "event_x_m": (float, int), "event_y_m": (float, int), "event_z_m": (float, int),
    "x_h_m": (float, int), "y_h_m": (float, int), "z_h_m": (float, int),
    "edge": (str,), "lane_index": (int,), "lane_pos_m": (float, int),
    "detection_time_s": (float, int), "reference_time_s": (float, int), "generation_time_s": (float, int),
    "t_h_s": (float, int), "validity_s": (float, int), "relevance_distance_m": (float, int),
    "traffic_direction_rad": (float, int), "termination": (bool,),
}


class DenmError(ValueError):
    """Malformed alert payload."""


def canonical(body: dict) -> bytes:
    """The bytes that are signed: sorted keys, compact, no NaN."""
    return json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")


def check_body(body: Any) -> dict:
    """Validate field names, types and ranges of a body; return it or raise DenmError."""
    if not isinstance(body, dict):
        raise DenmError("body is not an object")
    if set(body) != set(BODY_FIELDS):
        missing = sorted(set(BODY_FIELDS) - set(body))
        extra = sorted(set(body) - set(BODY_FIELDS))
        raise DenmError(f"body fields differ (missing {missing}, unexpected {extra})")
    for k, types in BODY_FIELDS.items():
        v = body[k]
        if bool not in types and isinstance(v, bool):
            raise DenmError(f"{k} has type bool")
        if not isinstance(v, types):
            raise DenmError(f"{k} has type {type(v).__name__}")
        if isinstance(v, float) and not math.isfinite(v):
            raise DenmError(f"{k} is not finite")
    if body["cause"] not in CAUSES:
        raise DenmError(f"cause {body['cause']} is not one of {CAUSES}")
    if body["validity_s"] <= 0 or body["relevance_distance_m"] <= 0 or body["t_h_s"] < 0:
        raise DenmError("validity_s and relevance_distance_m must be > 0, t_h_s >= 0")
    if not (0 <= body["station_id"] < 2 ** 32 and 0 <= body["sequence"] < 2 ** 16):
        raise DenmError("station_id or sequence out of range")
    return body


def encode(body: dict, signature: bytes) -> bytes:
    """Wire bytes of a signed alert."""
    return json.dumps({"schema": SCHEMA, "type": "denm", "body": body,
                       "sig": base64.b64encode(signature).decode("ascii")},
                      separators=(",", ":"), allow_nan=False).encode("utf-8")


def decode(payload: Any) -> tuple[dict, bytes]:
    """Parse wire bytes (or str) into ``(body, signature)``; raise DenmError when malformed."""
    if isinstance(payload, str):
        payload = payload.encode("utf-8", "surrogatepass")
    if not isinstance(payload, (bytes, bytearray)):
        raise DenmError(f"payload is {type(payload).__name__}")
    if len(payload) > MAX_BYTES:
        raise DenmError(f"payload of {len(payload)} bytes exceeds {MAX_BYTES}")
    try:
        msg = json.loads(bytes(payload).decode("utf-8"), parse_constant=_no_constants)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise DenmError(f"not valid JSON: {exc}") from None
    if not isinstance(msg, dict) or msg.get("schema") != SCHEMA or msg.get("type") != "denm":
        raise DenmError("not a schema-1 denm object")
    if set(msg) != {"schema", "type", "body", "sig"} or not isinstance(msg["sig"], str):
        raise DenmError("unexpected top-level fields")
    body = check_body(msg["body"])
    try:
        sig = base64.b64decode(msg["sig"], validate=True)
    except (binascii.Error, ValueError):
        raise DenmError("signature is not base64") from None
    if len(sig) != 64:
        raise DenmError("signature is not 64 bytes")
    if base64.b64encode(sig).decode("ascii") != msg["sig"]:
        raise DenmError("signature is not in canonical base64")  # no malleable re-encodings
    return body, sig


def _no_constants(name: str) -> Any:
    raise ValueError(f"{name} is not allowed")


def rsu_frame(event_xy: tuple[float, float], event_z_m: float, rsu_xy: tuple[float, float], rsu_z_m: float,
              heading_rad: float) -> tuple[float, float, float]:
    """Event position in the RSU frame: x along the RSU heading, y to its right, z up (m)."""
    x, y = geometry.to_local_right(event_xy[0], event_xy[1], rsu_xy[0], rsu_xy[1], heading_rad)
    return x, y, event_z_m - rsu_z_m
