"""Wire format between the sim host and its participants (schema 5): one frozen dataclass per
message type, and a codec derived from their field specs (see docs/protocol.md).

Each message type declares its fields with the specs the settings use (``scenario.fields``:
``number``, ``integer``, ``text``, ``flag``) and the wire's own (``wire.specs``: settings
dataclasses, named rows, waypoints, statistics, raw DENM bytes). ``seal`` writes one binary frame::

    b"RCW" | schema (1 byte) | header length (4 bytes, big-endian) | header (compact UTF-8 JSON)
        | the DENM payloads (raw bytes, their lengths in the header) | HMAC-SHA256 (32 bytes)

so a DENM travels as the very bytes its RSU signed, never as text inside JSON, and the header is
serialised once (the MAC covers the frame's bytes as sent, not a re-serialisation). ``unseal``
checks the frame, its MAC (``wire.auth``), every field against its spec and the sender's
sequence, and raises MessageError (``SchemaMismatch`` for a peer of another schema, in one line)
or auth.AuthError: a receiver drops and counts, never fails. Floats round-trip exactly (``repr``),
which keeps the lockstep bit-identical with the in-process link, which hands these objects over
as they are. Containers inside a message (rows, paths) are plain lists and dicts: read them, never
change them. Pure.
"""
from __future__ import annotations

import dataclasses
import json
import struct
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, NamedTuple

from react_cosim.scenario.fields import choice, flag, integer, number, text
from react_cosim.scenario.model import Rsu
from react_cosim.scenario.settings import PlannerSettings, RecordSettings, V2xSettings
from react_cosim.wire import auth, rows, specs
from react_cosim.wire.specs import REQUIRED, check_waypoints

__all__ = ["SCHEMA", "MAX_BYTES", "Message", "MessageError", "SchemaMismatch", "TYPES", "check_waypoints", "seal",
           "unseal", "encode", "decode", "raw_frame"]

SCHEMA = 5  # 5: typed messages in a binary frame, DENMs as raw bytes, rsu_episode.rsu, sensor.privileged
# 4: plan.react.answers_without_reasoning; 3: plan.react.latency_s and applied_dxy, episode.dump_every and video
MAX_BYTES = 1 << 20  # 1 MiB: anything larger is rejected before parsing
MAGIC = b"RCW"
MAC_BYTES = 32
_PREFIX = struct.Struct(">3sBI")  # magic, schema, header length
EGO_FIELDS = ("x_m", "y_m", "yaw_rad", "speed_mps", "accel_mps2", "length_m", "width_m", "lane_id",
              "lane_index", "lane_pos_m", "speed_limit_mps")
"""Keys every ``sensor.ego`` holds (also ``lane_width_m``, ``lanes_left``, ``lanes_right``)."""
ROLES = ("ego", "rsu")


class MessageError(ValueError):
    """A payload is malformed, of another schema, or of an unexpected type."""


class SchemaMismatch(MessageError):
    """The peer speaks another wire schema (another react-cosim version)."""

    drop_reason = "wrong_schema"  # how ``auth.drop_reason`` counts it


class Message:
    """Base of every message type: ``TYPE`` is its name on the wire."""

    TYPE: ClassVar[str] = ""

    def sender(self) -> tuple[str | None, str | None]:
        """``(role, id)`` the message names as its sender or addressee (None where it names none)."""
        d = self.__dict__
        rsu = d.get("rsu")
        ident = d.get("id", d.get("ego_id", d.get("rsu_id", rsu.rsu_id if isinstance(rsu, Rsu) else None)))
        return d.get("role"), ident


def _role() -> Any:
    return choice(REQUIRED, ROLES)


@dataclass(frozen=True, kw_only=True)
class Hello(Message):
    """The participant process is up (every 0.2 s while it has no episode)."""

    TYPE: ClassVar[str] = "hello"
    role: str = _role()
    id: str = text(REQUIRED)
    pid: int = integer(REQUIRED, lo=0)  # OS process id


@dataclass(frozen=True, kw_only=True)
class Ready(Message):
    """The participant has built its agent for episode ``seed``."""

    TYPE: ClassVar[str] = "ready"
    role: str = _role()
    id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)


@dataclass(frozen=True, kw_only=True)
class Alive(Message):
    """A heartbeat (every second, from a thread of its own)."""

    TYPE: ClassVar[str] = "alive"
    role: str = _role()
    id: str = text(REQUIRED)


@dataclass(frozen=True, kw_only=True)
class Failed(Message):
    """The participant cannot go on with episode ``seed`` (its planner service is gone, say)."""

    TYPE: ClassVar[str] = "failed"
    role: str = _role()
    id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)
    reason: str = text(REQUIRED, allow_empty=True)


@dataclass(frozen=True, kw_only=True)
class EgoEpisode(Message):
    """An ego's episode: its planner settings, driver noise, route and validation settings."""

    TYPE: ClassVar[str] = "episode"
    ego_id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)
    step_length_s: float = number(REQUIRED, lo=0, lo_open=True)
    planner: PlannerSettings = specs.settings(PlannerSettings)
    driver: dict[str, Any] = specs.state(("reaction_time_s", "brake_limit_mps2", "accel_noise_std_mps2"))
    sensing_range_m: float = number(REQUIRED, lo=0)
    route: list[Any] = specs.json_list()  # [[edge, offset_m], ...]: arc length from the route start to each edge
    v2x: V2xSettings = specs.settings(V2xSettings)
    scenario: str = text(REQUIRED)
    network: str = text(REQUIRED)  # .net.xml path (for the BEV raster)
    buildings: str | None = specs.opt_text()  # .poly.xml path or None
    dump_dir: str | None = specs.opt_text()
    dump_every: int = integer(REQUIRED, lo=1)
    video: dict[str, Any] | None = specs.json_object(optional=True)  # {path, format}
    record: RecordSettings | None = specs.settings(RecordSettings, optional=True)


@dataclass(frozen=True, kw_only=True)
class Sensor(Message):
    """What one ego may see at one step (``sim.observe``); map frame, m, rad, s.

    ``privileged`` is reserved for the benchmark's privileged bounds (``oracle``,
    ``alert_oracle``): ground truth that only such a planner is given (every road user, the
    incident). It is None for every other planner, and its content is checked by the issue that
    fills it."""

    TYPE: ClassVar[str] = "sensor"
    ego_id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)
    step: int = integer(REQUIRED, lo=0)
    t_s: float = number(REQUIRED)
    ego: dict[str, Any] = specs.state(EGO_FIELDS)
    path: list[Any] = specs.json_list()  # [[x_m, y_m], ...] from the front bumper along the lanes ahead
    visible: list[dict[str, Any]] = specs.row_list(rows.VISIBLE_FIELDS)
    tls: dict[str, Any] | None = specs.row(rows.TLS_FIELDS)
    limits: list[dict[str, Any]] = specs.row_list(rows.LIMIT_FIELDS)
    alerts: tuple[bytes, ...] = specs.alerts()  # DENMs the channel delivered now, verbatim
    route_index: int = integer(REQUIRED)
    route_pos_m: float = number(REQUIRED)
    right_of_way: dict[str, Any] | None = specs.row(rows.RIGHT_OF_WAY_FIELDS, optional_key=True)
    privileged: dict[str, Any] | None = specs.json_object(optional=True)


@dataclass(frozen=True, kw_only=True)
class Plan(Message):
    """An ego's answer to one ``sensor``: waypoints ``[t_s, x_m, y_m, speed_mps]``, whether REACT
    fused them, and its cumulative alert and REACT statistics."""

    TYPE: ClassVar[str] = "plan"
    ego_id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)
    step: int = integer(REQUIRED, lo=0)
    waypoints: list[list[float]] = specs.waypoints()
    fused: bool = flag(REQUIRED)  # a REACT-fused plan: the sim also follows its lateral offset
    v2x: dict[str, Any] = specs.v2x_stats()
    react: dict[str, Any] = specs.react_stats()


@dataclass(frozen=True, kw_only=True)
class RsuEpisode(Message):
    """An RSU's episode: its settings (``scenario.Rsu``, without key file and channel)."""

    TYPE: ClassVar[str] = "rsu_episode"
    rsu: Rsu = specs.entity(Rsu, skip=("key_file", "channel"))
    seed: int = integer(REQUIRED)
    step_length_s: float = number(REQUIRED, lo=0, lo_open=True)


@dataclass(frozen=True, kw_only=True)
class RsuObs(Message):
    """What one RSU senses at one step: road users in its radius and new collisions ``[a, b]``."""

    TYPE: ClassVar[str] = "rsu_obs"
    rsu_id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)
    step: int = integer(REQUIRED, lo=0)
    t_s: float = number(REQUIRED)
    vehicles: list[dict[str, Any]] = specs.row_list(rows.RSU_VEHICLE_FIELDS)
    collisions: list[Any] = specs.json_list()


@dataclass(frozen=True, kw_only=True)
class RsuOut(Message):
    """The signed DENMs an RSU sends after one observation (raw bytes each)."""

    TYPE: ClassVar[str] = "rsu_out"
    rsu_id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)
    step: int = integer(REQUIRED, lo=0)
    alerts: tuple[bytes, ...] = specs.alerts()


@dataclass(frozen=True, kw_only=True)
class End(Message):
    """The episode is over for participant ``id`` (arrived, collided, time up, failed)."""

    TYPE: ClassVar[str] = "end"
    id: str = text(REQUIRED)
    seed: int = integer(REQUIRED)
    reason: str = text(REQUIRED, allow_empty=True)


@dataclass(frozen=True, kw_only=True)
class Shutdown(Message):
    """The participant process is to exit."""

    TYPE: ClassVar[str] = "shutdown"


def _registry(*classes: type[Message]) -> dict[str, type[Message]]:
    out: dict[str, type[Message]] = {}
    for cls in classes:
        if cls.TYPE in out or not cls.TYPE:
            raise ValueError(f"message type {cls.TYPE!r} declared twice or unnamed")
        out[cls.TYPE] = cls
    return out


TYPES = _registry(Hello, Ready, Alive, Failed, EgoEpisode, Sensor, Plan, RsuEpisode, RsuObs, RsuOut, End, Shutdown)
"""Every message type by its wire name."""


class Decoded(NamedTuple):
    """A decoded frame: the message and its sender's ``epoch`` and ``seq``."""

    msg: Message
    epoch: int
    seq: int


def encode(msg: Message, epoch: int = 0, seq: int = 0, mac: Callable[[bytes], bytes] | None = None) -> bytes:
    """The frame of ``msg`` stamped with ``epoch`` and ``seq``; ``mac(frame without MAC)`` gives
    its 32-byte MAC (zeros without one: such a frame only passes ``decode`` unchecked)."""
    header: dict[str, Any] = {"type": msg.TYPE}
    blob: list[bytes] = []
    for f in dataclasses.fields(msg):  # type: ignore[arg-type]
        v = getattr(msg, f.name)
        if f.metadata["kind"] == "alerts":
            blob.extend(v)
            header[f.name] = [len(a) for a in v]
        else:
            header[f.name] = specs.to_json(f, v)
    header["epoch"], header["seq"] = epoch, seq
    return raw_frame(header, b"".join(blob), mac)


def raw_frame(header: dict[str, Any], blob: bytes = b"", mac: Callable[[bytes], bytes] | None = None) -> bytes:
    """A frame of any JSON ``header`` (unchecked: ``encode`` builds the real ones; tests forge
    with this) followed by ``blob`` and ``mac(frame without MAC)`` (zeros without one)."""
    head = json.dumps(header, separators=(",", ":"), allow_nan=False).encode("utf-8")
    body = _PREFIX.pack(MAGIC, SCHEMA, len(head)) + head + blob
    return body + (mac(body) if mac is not None else bytes(MAC_BYTES))


def decode(payload: Any, check_mac: Callable[[bytes, bytes], None] | None = None,
           expected_type: str | None = None) -> Decoded:
    """Parse and validate a frame: ``check_mac(frame without MAC, MAC)`` raises for a bad MAC
    (before the header is parsed); MessageError naming what is wrong otherwise."""
    if not isinstance(payload, (bytes, bytearray, memoryview)):
        raise MessageError(f"payload is {type(payload).__name__}, expected bytes")
    raw = bytes(payload)
    if len(raw) > MAX_BYTES:
        raise MessageError(f"payload of {len(raw)} bytes exceeds {MAX_BYTES}")
    if len(raw) < _PREFIX.size + MAC_BYTES or raw[:3] != MAGIC:
        raise _foreign(raw)
    _, schema, n = _PREFIX.unpack_from(raw)
    if schema != SCHEMA:
        raise SchemaMismatch(_mismatch(schema))
    if _PREFIX.size + n + MAC_BYTES > len(raw):
        raise MessageError(f"header length {n} out of range")
    if check_mac is not None:
        check_mac(raw[:-MAC_BYTES], raw[-MAC_BYTES:])
    try:
        header = json.loads(raw[_PREFIX.size:_PREFIX.size + n].decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise MessageError(f"header is not valid JSON: {exc}") from None
    if not isinstance(header, dict):
        raise MessageError("header is not a JSON object")
    mtype = header.get("type")
    cls = TYPES.get(mtype) if isinstance(mtype, str) else None
    if cls is None:
        raise MessageError(f"unknown message type {str(mtype)[:40]!r}")
    if expected_type is not None and mtype != expected_type:
        raise MessageError(f"expected a '{expected_type}' message, got type {mtype!r}")
    msg = _fields(cls, header, raw[_PREFIX.size + n:-MAC_BYTES])
    epoch, seq = header.get("epoch"), header.get("seq")
    if type(epoch) is not int or type(seq) is not int:
        raise MessageError("frame lacks an integer epoch and seq")
    return Decoded(msg, epoch, seq)


def _fields(cls: type[Message], header: dict[str, Any], blob: bytes) -> Message:
    """The message of type ``cls`` from its header and DENM bytes, every field checked."""
    known = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    extra = sorted(set(header) - set(known) - {"type", "epoch", "seq"})
    if extra:
        raise MessageError(f"'{cls.TYPE}' message has unknown field(s) {', '.join(extra)[:80]}")
    values: dict[str, Any] = {}
    pos = 0
    for name, f in known.items():
        where = f"'{cls.TYPE}'.{name}"
        if name not in header:
            if f.default is dataclasses.MISSING:
                raise MessageError(f"'{cls.TYPE}' message lacks field '{name}'")
            continue
        v = header[name]
        if f.metadata["kind"] == "alerts":
            if not isinstance(v, list) or not all(type(k) is int and 0 <= k <= MAX_BYTES for k in v):
                raise MessageError(f"{where} must list the lengths of its DENM payloads")
            parts = []
            for k in v:
                parts.append(blob[pos:pos + k])
                pos += k
            v = tuple(parts)
        try:
            values[name] = specs.check(f, v, where)
        except specs.SpecError as exc:
            raise MessageError(str(exc)) from None
    if pos != len(blob):
        raise MessageError(f"'{cls.TYPE}' frame carries {len(blob)} payload bytes, its header lists {pos}")
    return cls(**values)


def seal(msg: Message, creds: auth.Credentials, epoch: int, seq: int, direction: str) -> bytes:
    """The frame of ``msg`` from ``epoch``/``seq``, authenticated for ``creds``' participant and
    ``direction`` (``down``: sim to participant, ``up``: back)."""
    return encode(msg, epoch, seq, lambda data: auth.frame_mac(creds, direction, data))


def unseal(payload: Any, creds: auth.Credentials, direction: str, guard: auth.Sequence) -> Message:
    """The message of an authentic, new frame; MessageError (malformed, another schema) or
    auth.AuthError (bad MAC, replayed) otherwise."""
    decoded = decode(payload, lambda data, mac: auth.check_frame_mac(creds, direction, data, mac))
    guard.accept(decoded.epoch, decoded.seq)
    return decoded.msg


def _mismatch(schema: Any) -> str:
    return (f"a peer speaks wire schema {repr(schema)[:20]}, this react-cosim speaks schema {SCHEMA}: "
            "run the same react-cosim version on every host")


def _foreign(raw: bytes) -> MessageError:
    """The error for a payload that is no schema-5 frame: a JSON message of an older schema names it."""
    if raw[:1] == b"{":
        try:
            old = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            old = None
        if isinstance(old, dict) and "schema" in old:
            return SchemaMismatch(_mismatch(old["schema"]))
    return MessageError("not a react-cosim frame")


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not allowed")
