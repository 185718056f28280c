"""Authenticated messages between the sim and each participant. Pure (standard library).

Every message frame on the bus (``wire.messages``) carries its sender's ``epoch`` and ``seq`` (a
counter of its sender on that link, strictly increasing) and ends in a MAC (``frame_mac``):
HMAC-SHA256, with the secret of that participant alone, over the run id, the participant's role
and id, the direction and the frame's bytes as sent. A message therefore cannot be forged without
the secret, moved to another participant, run, step, seed or direction, or replayed (its ``seq``
is not above the last one seen). ``sign``/``verify`` do the same for the planner service's JSON
headers (``wire.planner_wire``).

Secrets are 32 random bytes per participant and run. They never travel on the bus: a spawned
participant reads its ``Credentials`` from an inherited pipe, a separately started one from a file
only its user can read (``--secret-file``). The RSU's signing key seed travels the same way.
"""
from __future__ import annotations

import hashlib
import hmac
import json
import os
import re
import secrets
import stat
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

SECRET_BYTES = 32


class AuthError(ValueError):
    """A message is not authentic (bad MAC), or a replay (``seq`` not increasing)."""


@dataclass(frozen=True)
class Credentials:
    """What one participant needs to talk to its sim: run id, role (``ego`` or ``rsu``), id, the
    shared secret (hex), and for an RSU its signing key seed (hex), for an ego the trusted RSU
    public keys (``{rsu id: hex}``)."""

    run_id: str
    role: str
    pid: str
    secret_hex: str
    key_seed_hex: str = ""
    trusted_keys: dict[str, str] = field(default_factory=dict)

    @property
    def secret(self) -> bytes:
        """The MAC key (32 bytes)."""
        return bytes.fromhex(self.secret_hex)

    def to_json(self) -> str:
        """The credentials as one JSON object."""
        return json.dumps({"run_id": self.run_id, "role": self.role, "pid": self.pid, "secret_hex": self.secret_hex,
                           "key_seed_hex": self.key_seed_hex, "trusted_keys": self.trusted_keys}, sort_keys=True)

    @staticmethod
    def from_json(text: str, where: str = "credentials") -> "Credentials":
        """Read credentials back; ValueError naming what is wrong."""
        try:
            d = json.loads(text)
            c = Credentials(str(d["run_id"]), str(d["role"]), str(d["pid"]), str(d["secret_hex"]),
                            str(d.get("key_seed_hex", "")), dict(d.get("trusted_keys", {})))
            if c.role not in ("ego", "rsu") or len(c.secret) != SECRET_BYTES:
                raise ValueError("role or secret")
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{where}: not a credentials file of react-cosim ({type(exc).__name__}: {exc})") from None
        return c


def new_secret_hex() -> str:
    """A fresh random secret (hex)."""
    return secrets.token_hex(SECRET_BYTES)


def write_private(path: Path, text: str) -> None:
    """Write a file that only its owner can read (mode 0600), refusing to follow a symlink."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0), 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
    os.chmod(path, 0o600)


def read_private(path: Path) -> str:
    """Read a credentials file; ValueError when others may read it or it cannot be read."""
    try:
        st = os.stat(path)
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ValueError(f"{path}: readable by others (mode {stat.S_IMODE(st.st_mode):o}); expected 0600")
    return text


DIRECTIONS = ("down", "up")  # sim -> participant, participant -> sim
_HEX64 = re.compile(r"[0-9a-f]{64}")


def _canonical(run_id: str, role: str, pid: str, direction: str, msg: dict[str, Any]) -> bytes:
    if direction not in DIRECTIONS:
        raise ValueError(f"direction {direction}: expected down or up")
    body = {k: v for k, v in msg.items() if k != "mac"}
    return "\n".join((run_id, role, pid, direction, json.dumps(body, sort_keys=True, separators=(",", ":")))).encode("utf-8")


def sign(secret: bytes, run_id: str, role: str, pid: str, msg: dict[str, Any], direction: str) -> dict[str, Any]:
    """``msg`` with its ``mac`` set (``epoch`` and ``seq`` must already be in it); ``direction`` is
    ``down`` (sim to participant) or ``up``, so a message cannot be reflected the other way."""
    return {**msg, "mac": hmac.new(secret, _canonical(run_id, role, pid, direction, msg), hashlib.sha256).hexdigest()}


def verify(secret: bytes, run_id: str, role: str, pid: str, msg: dict[str, Any], direction: str) -> None:
    """Raise AuthError unless ``msg`` carries a valid MAC for this participant and direction."""
    mac = msg.get("mac")
    if not isinstance(mac, str) or not _HEX64.fullmatch(mac):
        raise AuthError("no MAC")
    want = hmac.new(secret, _canonical(run_id, role, pid, direction, msg), hashlib.sha256).hexdigest()
    if not hmac.compare_digest(mac, want):
        raise AuthError("bad MAC")


def frame_mac(creds: "Credentials", direction: str, data: bytes) -> bytes:
    """HMAC-SHA256 (32 bytes) of a message frame ``data`` as sent, for ``creds``' participant and
    ``direction`` (``wire.messages.seal``): run id, role, id and direction, then the frame's bytes."""
    if direction not in DIRECTIONS:
        raise ValueError(f"direction {direction}: expected down or up")
    context = "\n".join((creds.run_id, creds.role, creds.pid, direction, "")).encode("utf-8")
    return hmac.new(creds.secret, context + data, hashlib.sha256).digest()


def check_frame_mac(creds: "Credentials", direction: str, data: bytes, mac: bytes) -> None:
    """Raise AuthError unless ``mac`` is the frame MAC of ``data`` (``frame_mac``)."""
    if not hmac.compare_digest(mac, frame_mac(creds, direction, data)):
        raise AuthError("bad MAC")


def describe_drops(counts: Mapping[str, int]) -> str:
    """Dropped-message counts by reason in words: ``malformed 2, unauthenticated 4`` (sorted by reason)."""
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))


def drop_reason(exc: Exception) -> str:
    """How a dropped message is counted: ``replayed``, ``unauthenticated``, ``malformed`` or the
    reason the error names itself (``drop_reason``: ``wrong_schema`` for a peer of another schema)."""
    named = getattr(exc, "drop_reason", None)
    if isinstance(named, str):
        return named
    if isinstance(exc, AuthError):
        return "replayed" if "replay" in str(exc) else "unauthenticated"
    return "malformed"


class Sequence:
    """Outgoing counter and incoming replay guard of one direction of one link (thread-safe).

    A sender stamps each message with its process ``epoch`` (nanoseconds at start) and ``seq``; a
    message is new when its epoch is later than the last one seen (a restarted sender), or equal
    with a larger ``seq``."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._out = 0
        self._epoch = -1
        self._last_in = -1

    def next(self) -> int:
        """The ``seq`` of the next message sent."""
        with self._lock:
            self._out += 1
            return self._out

    def accept(self, epoch: object, seq: object) -> None:
        """Take an incoming ``(epoch, seq)``; AuthError when it is not newer than the last one accepted."""
        with self._lock:
            if any(isinstance(v, bool) or not isinstance(v, int) for v in (epoch, seq)):
                raise AuthError("replayed or out-of-order message (no epoch or seq)")
            assert isinstance(epoch, int) and isinstance(seq, int)  # checked just above
            if epoch < self._epoch or (epoch == self._epoch and seq <= self._last_in):
                raise AuthError("replayed or out-of-order message")
            self._epoch, self._last_in = epoch, seq
