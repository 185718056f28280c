"""Hazard alerts shaped after the ETSI DENM (Decentralized Environmental Notification Message).

Wire form (JSON, schema 1), bytes end to end (never a ``str``)::

    {"schema": 1, "type": "denm", "body": {...}, "sig": "<base64 Ed25519 over canonical body>"}

The body inside the payload *is* its canonical encoding (sorted keys, compact separators), so it is
serialised once: ``encode`` signs those bytes and splices them into the payload, and ``decode``
hands the very bytes it found back (``Alert.signed``) for the signature check, without
serialising the body again.

``body`` fields (units in names): ``station_id`` and ``sequence`` (the DENM actionID), ``signer``
(key name), ``cause`` / ``sub_cause`` (ETSI cause codes: 2 accident, 94 stationary vehicle,
97 collision risk), the event position in the map frame (``event_x_m``, ``event_y_m``,
``event_z_m``) and in the RSU frame (``x_h_m``, ``y_h_m``, ``z_h_m``: the paper's H, origin at the
RSU antenna, x along the RSU heading, y to the right, z up), ``edge`` / ``lane_index`` /
``lane_pos_m`` (map-matched position), ``detection_time_s``, ``reference_time_s`` (time of the
latest observation; a repetition is an update with a new reference time), ``generation_time_s``,
``t_h_s`` (seconds until the hazard from reference time: 0 = has occurred), ``validity_s``,
``relevance_distance_m``, ``traffic_direction_rad`` and ``termination``.

``REJECTION_REASONS`` is the one list of the reasons an ego drops an alert (``vehicle.v2x`` counts
them, ``plan.v2x.rejected`` carries them). Pure: standard library only; signing itself lives in
``signing``.
"""
from __future__ import annotations

import base64
import binascii
import json
import math
from typing import Any, Callable, NamedTuple

from react_cosim.world import geometry

SCHEMA = 1
MAX_BYTES = 4096
CAUSE_ACCIDENT = 2
CAUSE_STATIONARY_VEHICLE = 94
CAUSE_COLLISION_RISK = 97
CAUSES = (CAUSE_ACCIDENT, CAUSE_STATIONARY_VEHICLE, CAUSE_COLLISION_RISK)

REJECTION_REASONS = ("malformed", "stale", "out_of_area", "unknown_key", "bad_signature", "replay", "not_ahead",
                     "outdated", "own_vehicle")
"""Why an ego drops an alert (``react_cosim.vehicle.v2x``; the order of its checks is in docs/protocol.md): the only keys of
``plan.v2x.rejected`` (``wire.rows``) and of the ``rejected_by_reason`` column."""

_HEAD = b'{"schema":1,"type":"denm","body":'
_MID = b',"sig":"'
_TAIL = b'"}'

# field -> allowed python types
BODY_FIELDS: dict[str, tuple[type, ...]] = {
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


class Alert(NamedTuple):
    """A decoded alert: its checked ``body``, the 64-byte ``signature`` and the exact bytes
    ``signed`` that the signature must cover (the body as it lies in the payload)."""

    body: dict[str, Any]
    signature: bytes
    signed: bytes


def canonical(body: dict[str, Any]) -> bytes:
    """The bytes that are signed: sorted keys, compact, no NaN."""
    return json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")


def check_body(body: Any) -> dict[str, Any]:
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


def encode(body: dict[str, Any], signature: bytes) -> bytes:
    """Wire bytes of an alert whose ``signature`` covers ``canonical(body)``."""
    return frame(canonical(body), signature)


def frame(signed: bytes, signature: bytes) -> bytes:
    """Wire bytes from the canonical body bytes ``signed`` and their 64-byte signature."""
    return _HEAD + signed + _MID + base64.b64encode(signature) + _TAIL


def sign_and_encode(body: dict[str, Any], sign: Callable[[bytes], bytes]) -> bytes:
    """Wire bytes of ``body`` signed by ``sign`` (bytes -> 64-byte signature): the body is
    serialised once, and those bytes are both signed and sent."""
    signed = canonical(body)
    return frame(signed, sign(signed))


def decode(payload: Any) -> Alert:
    """Parse wire bytes into an ``Alert``; raise DenmError when malformed (a ``str`` is malformed:
    alerts are bytes end to end)."""
    if not isinstance(payload, (bytes, bytearray)):
        raise DenmError(f"payload is {type(payload).__name__}, expected bytes")
    payload = bytes(payload)
    if len(payload) > MAX_BYTES:
        raise DenmError(f"payload of {len(payload)} bytes exceeds {MAX_BYTES}")
    try:
        msg = json.loads(payload.decode("utf-8"), parse_constant=_no_constants)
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
    tail = _MID + msg["sig"].encode("ascii") + _TAIL
    if base64.b64encode(sig).decode("ascii") != msg["sig"] or not (payload.startswith(_HEAD) and payload.endswith(tail)):
        raise DenmError("signature is not in canonical base64, or the payload is not laid out as a DENM")
    return Alert(body, sig, payload[len(_HEAD):len(payload) - len(tail)])


def _no_constants(name: str) -> Any:
    raise ValueError(f"{name} is not allowed")


def rsu_frame(event_xy: tuple[float, float], event_z_m: float, rsu_xy: tuple[float, float], rsu_z_m: float,
              heading_rad: float) -> tuple[float, float, float]:
    """Event position in the RSU frame: x along the RSU heading, y to its right, z up (m)."""
    x, y = geometry.to_local_right(event_xy[0], event_xy[1], rsu_xy[0], rsu_xy[1], heading_rad)
    return x, y, event_z_m - rsu_z_m
