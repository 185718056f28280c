"""The planner service's messages: a REACT query (prompt and BEV pair) and its answer. Pure
(standard library and numpy).

A message is ``4-byte big-endian header length | header JSON | body``. The header of a query
carries the client id, its ``epoch`` and ``seq`` (strictly increasing per client), the prompt text,
the BEV pair's shape and SHA-256 (the body is the raw uint8 pair), and ``want``: what the client
expects the service to run (model hash, dtype, decoding limits). An answer carries the query's
``epoch`` and ``seq``, the text, the tokens generated, and the service's model hash, device and
threads. Both carry ``mac``: HMAC-SHA256 with the service secret (``auth.sign``), over the service
id, the client id and the direction (``up`` for queries, ``down`` for answers), so an answer cannot
be forged by another queryable, replayed for another query or reflected as a query.
"""
from __future__ import annotations

import hashlib
import json
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from react_cosim.wire import auth

ROLE = "planner"
MAX_HEADER_BYTES = 64 * 1024
MAX_BEV_BYTES = 4 * 1024 * 1024
VERSION = 1


class WireError(ValueError):
    """A malformed planner-service message."""


@dataclass(frozen=True)
class Query:
    """A decoded, authenticated query."""

    client: str
    epoch: int
    seq: int
    prompt: str
    bev_pair: np.ndarray  # (2, S, S, 3) uint8
    want: dict[str, Any]


@dataclass(frozen=True)
class Answer:
    """A decoded, authenticated answer (``error`` set when the service refused the query)."""

    epoch: int
    seq: int
    text: str
    n_tokens: int
    served_by: dict[str, Any]  # model_sha256, device, threads, max_batch
    error: str = ""


def _pack(header: dict[str, Any], body: bytes = b"") -> bytes:
    raw = json.dumps(header, sort_keys=True, separators=(",", ":")).encode("utf-8")
    return struct.pack(">I", len(raw)) + raw + body


def _unpack(payload: bytes) -> tuple[dict[str, Any], bytes]:
    if len(payload) < 4:
        raise WireError("shorter than its length prefix")
    (n,) = struct.unpack(">I", payload[:4])
    if n > MAX_HEADER_BYTES or 4 + n > len(payload):
        raise WireError(f"header length {n} out of range")
    try:
        header = json.loads(payload[4:4 + n].decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise WireError(f"header is not JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("v") != VERSION:
        raise WireError("header is not a version-1 object")
    return header, payload[4 + n:]


def _int(h: dict[str, Any], key: str) -> int:
    v = h.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise WireError(f"'{key}' is not an integer")
    return v


def _str(h: dict[str, Any], key: str) -> str:
    v = h.get(key)
    if not isinstance(v, str):
        raise WireError(f"'{key}' is not a string")
    return v


def encode_query(secret: bytes, service_id: str, client: str, epoch: int, seq: int, prompt: str,
                 bev_pair: np.ndarray, want: dict[str, Any]) -> bytes:
    """A signed query of ``client`` for ``service_id`` (``bev_pair`` (2, S, S, 3) uint8)."""
    bev = np.ascontiguousarray(bev_pair, dtype=np.uint8)
    if bev.ndim != 4 or bev.shape[0] != 2 or bev.shape[3] != 3:
        raise ValueError(f"BEV pair of shape {bev.shape}: expected (2, S, S, 3)")
    body = bev.tobytes()
    header = {"v": VERSION, "type": "query", "client": client, "epoch": epoch, "seq": seq, "prompt": prompt,
              "bev_shape": list(bev.shape), "bev_sha256": hashlib.sha256(body).hexdigest(), "want": want}
    return _pack(auth.sign(secret, service_id, ROLE, client, header, "up"), body)


def decode_query(payload: bytes, secret: bytes, service_id: str, guards: dict[str, auth.Sequence]) -> Query:
    """Check and decode a query: WireError when malformed, auth.AuthError when forged or replayed
    (``guards``: client id -> ``auth.Sequence``, updated)."""
    header, body = _unpack(payload)
    if header.get("type") != "query":
        raise WireError("not a query")
    client = _str(header, "client")
    if not 0 < len(client) <= 128:
        raise WireError("client id length out of range")
    auth.verify(secret, service_id, ROLE, client, header, "up")
    shape = header.get("bev_shape")
    if (not isinstance(shape, list) or len(shape) != 4 or not all(isinstance(v, int) and 0 < v <= 4096 for v in shape)
            or shape[0] != 2 or shape[3] != 3 or shape[1] != shape[2] or shape[1] * shape[2] * 6 > MAX_BEV_BYTES):
        raise WireError("bev_shape is not (2, S, S, 3)")
    if len(body) != shape[0] * shape[1] * shape[2] * shape[3] or hashlib.sha256(body).hexdigest() != header.get("bev_sha256"):
        raise WireError("BEV bytes do not match their shape and hash")
    want = header.get("want")
    if not isinstance(want, dict):
        raise WireError("'want' is not an object")
    epoch, seq = _int(header, "epoch"), _int(header, "seq")
    guards.setdefault(client, auth.Sequence()).accept(epoch, seq)
    bev = np.frombuffer(body, dtype=np.uint8).reshape(shape)
    return Query(client, epoch, seq, _str(header, "prompt"), bev, want)


def encode_answer(secret: bytes, service_id: str, query: Query, text: str, n_tokens: int, served_by: dict[str, Any],
                  error: str = "") -> bytes:
    """The signed answer to ``query``."""
    header = {"v": VERSION, "type": "answer", "client": query.client, "epoch": query.epoch, "seq": query.seq,
              "text": text, "n_tokens": n_tokens, "served_by": served_by, "error": error}
    return _pack(auth.sign(secret, service_id, ROLE, query.client, header, "down"))


def decode_answer(payload: bytes, secret: bytes, service_id: str, client: str, epoch: int, seq: int) -> Answer:
    """Check and decode the answer to this client's query ``(epoch, seq)``: WireError when
    malformed, auth.AuthError when forged or not the answer to that query."""
    header, _ = _unpack(payload)
    if header.get("type") != "answer" or header.get("client") != client:
        raise WireError("not an answer to this client")
    auth.verify(secret, service_id, ROLE, client, header, "down")
    if _int(header, "epoch") != epoch or _int(header, "seq") != seq:
        raise auth.AuthError("replayed answer (not to the query outstanding)")
    served = header.get("served_by")
    if not isinstance(served, dict):
        raise WireError("'served_by' is not an object")
    return Answer(epoch, seq, _str(header, "text"), _int(header, "n_tokens"), served, _str(header, "error"))
