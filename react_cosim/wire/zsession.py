"""Zenoh session helpers: the only module that imports zenoh.

Defaults keep every session on loopback: peer mode, multicast scouting off, and either a listen
endpoint (the sim) or a connect endpoint (other roles), both ``tcp/127.0.0.1:PORT`` unless the user
passes another endpoint explicitly. Sessions must be opened inside the process that uses them
(a session inherited through fork delivers nothing), so roles are started as subprocesses.
"""
from __future__ import annotations

import json
import queue
import socket
import threading
from typing import Any, Callable, Generic, Iterable, Protocol, TypeVar, cast, overload

import zenoh

from react_cosim.wire import endpoints, fair
from react_cosim.wire.endpoints import SessionError as SessionError  # re-exported: callers catch it here
from react_cosim.wire.endpoints import TlsFiles

DEFAULT_HOST = "127.0.0.1"

Session = zenoh.Session
"""An open Zenoh session (``open_session``): how other modules name its type without importing zenoh."""

_T = TypeVar("_T")


class _Undeclarable(Protocol):
    """A Zenoh subscriber, publisher or queryable."""

    def undeclare(self) -> object: ...


class _Closable(Protocol):
    """An ``Inbox``, ``Outbox``, ``Queryable`` or anything else that closes itself."""

    def close(self) -> None: ...


def free_port(host: str = DEFAULT_HOST) -> int:
    """A TCP port that is free right now on ``host``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return cast(int, s.getsockname()[1])  # typeshed types the address as Any


def check_endpoint(endpoint: str, allow_remote: bool = False) -> str:
    """Accept a loopback ``tcp/`` or ``tls/`` endpoint (any host with ``allow_remote``); raise ValueError otherwise."""
    return endpoints.check(endpoint, allow_remote)


def make_config(listen: Iterable[str] = (), connect: Iterable[str] = (), allow_remote: bool = False,
                tls: TlsFiles | None = None) -> "zenoh.Config":
    """Peer-mode config with multicast scouting off and only the given endpoints; with ``tls``,
    ``tls/`` links authenticate both ends with certificates signed by ``tls.ca`` (mutual TLS)."""
    listen = [check_endpoint(e, allow_remote) for e in listen]
    connect = [check_endpoint(e, allow_remote) for e in connect]
    if any(e.startswith("tls/") for e in [*listen, *connect]) and tls is None:
        raise ValueError("a tls/ endpoint needs --tls-ca, --tls-cert and --tls-key")
    conf = cast(zenoh.Config, zenoh.Config())  # the stub's typing.Self is Any under python_version 3.10
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    if tls is not None:
        t = tls.check()
        for key, value in (("root_ca_certificate", t.ca), ("listen_certificate", t.cert), ("listen_private_key", t.key),
                           ("connect_certificate", t.cert), ("connect_private_key", t.key), ("enable_mtls", True)):
            conf.insert_json5(f"transport/link/tls/{key}", json.dumps(value))
    return conf


def config_summary(conf: "zenoh.Config") -> dict[str, Any]:
    """The settings that matter for loopback-only operation, read back from a config."""
    return {k: json.loads(conf.get_json(k)) for k in
            ("mode", "scouting/multicast/enabled", "listen/endpoints", "connect/endpoints")}


def open_session(listen: Iterable[str] = (), connect: Iterable[str] = (), allow_remote: bool = False,
                 tls: TlsFiles | None = None) -> "zenoh.Session":
    """Open a session with ``make_config``; SessionError (one line) when Zenoh refuses."""
    try:
        conf = make_config(listen, connect, allow_remote, tls)
    except ValueError as exc:
        raise SessionError(str(exc)) from None
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh.ZError and friends: a port in use, an address that cannot be bound
        reason = " ".join(str(exc).split())[:300] or type(exc).__name__
        raise SessionError(f"cannot open a Zenoh session (listen {list(listen)}, connect {list(connect)}): {reason}") from None


def _take(q: queue.Queue[_T], timeout_s: float | None) -> _T | None:
    """The oldest item of ``q``, waiting up to ``timeout_s`` (s; None waits forever); None when none came."""
    try:
        return q.get(timeout=timeout_s)
    except queue.Empty:
        return None


def _undeclare(entity: _Undeclarable) -> None:
    """Undeclare a Zenoh subscriber, publisher or queryable, ignoring any error (it may be gone)."""
    try:
        entity.undeclare()
    except Exception:
        pass


class Inbox(Generic[_T]):
    """Subscribe to one key; what ``accept(payload bytes)`` returns (None: drop) lands in a bounded
    queue (oldest kept). By default the raw bytes are queued.

    ``accept`` runs on Zenoh's thread as each sample arrives, so a receiver that authenticates
    there queues only authentic messages and a flood of others cannot fill the queue.
    ``get(timeout_s)`` returns the next item or None. Overflow drops new items and counts them.
    """

    @overload
    def __init__(self: Inbox[bytes], session: "zenoh.Session", key: str, maxsize: int = 10000,
                 accept: None = None) -> None: ...
    @overload
    def __init__(self, session: "zenoh.Session", key: str, maxsize: int = 10000, *,
                 accept: Callable[[bytes], _T | None]) -> None: ...
    @overload
    def __init__(self, session: "zenoh.Session", key: str, maxsize: int,
                 accept: Callable[[bytes], _T | None]) -> None: ...

    def __init__(self, session: "zenoh.Session", key: str, maxsize: int = 10000,
                 accept: Callable[[bytes], _T | None] | None = None) -> None:
        self.queue: queue.Queue[_T] = queue.Queue(maxsize=maxsize)
        self.dropped = 0
        self._accept = accept
        self._sub = session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: "zenoh.Sample") -> None:
        raw = sample.payload.to_bytes()
        # without ``accept`` the inbox is an ``Inbox[bytes]`` (the overloads of ``__init__`` say so)
        item = cast(_T, raw) if self._accept is None else self._accept(raw)
        if item is None:
            return
        try:
            self.queue.put_nowait(item)
        except queue.Full:
            self.dropped += 1

    def get(self, timeout_s: float | None) -> _T | None:
        """The oldest queued payload, waiting up to ``timeout_s`` (s; None waits forever); None when none came."""
        return _take(self.queue, timeout_s)

    def close(self) -> None:
        """Undeclare the subscriber, ignoring any error."""
        _undeclare(self._sub)


class Outbox:
    """A declared publisher on one key."""

    def __init__(self, session: "zenoh.Session", key: str):
        self._pub = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK,
                                              reliability=zenoh.Reliability.RELIABLE)

    def put(self, payload: bytes) -> None:
        """Publish ``payload`` (reliable; blocks under congestion)."""
        self._pub.put(payload)

    def close(self) -> None:
        """Undeclare the publisher, ignoring any error."""
        _undeclare(self._pub)


def close_all(session: "zenoh.Session", parts: Iterable[_Closable]) -> None:
    """Undeclare publishers/subscribers, then close the session (never from atexit)."""
    for p in parts:
        p.close()
    try:
        session.close()  # type: ignore[no-untyped-call]  # zenoh's stub leaves Session.close unannotated
    except Exception:
        pass


class Queryable(Generic[_T]):
    """Answer queries on one key later, from any thread. ``accept(payload bytes)`` runs on Zenoh's
    thread as each query arrives (None: drop it at once, unanswered), so that only what it accepts
    (authentic queries) is queued: a flood of others cannot fill the queue. Accepted queries wait
    in a ``fair.FairBacklog`` keyed by ``client_of(accepted item)``: at most ``per_client`` per
    client and ``maxsize`` in all, taken round robin over clients, so one client that floods the
    key cannot starve the others. ``get`` gives ``(accepted item, Pending reply)``; a query that
    finds no room is dropped unanswered and counted in ``dropped`` (by reason)."""

    def __init__(self, session: "zenoh.Session", key: str, accept: Callable[[bytes], _T | None], maxsize: int = 1024,
                 client_of: Callable[[_T], str] = lambda item: "", per_client: int | None = None) -> None:
        self.queue = fair.FairBacklog(per_client or maxsize, maxsize)
        self.dropped: dict[str, int] = {}
        self._accept = accept
        self._client_of = client_of
        self._q = session.declare_queryable(key, self._on_query)

    def _on_query(self, query: "zenoh.Query") -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        item = self._accept(payload)
        if item is None:
            query.drop()  # type: ignore[no-untyped-call]  # zenoh's stub leaves Query.drop unannotated
            return
        why = self.queue.put(self._client_of(item), (item, Pending(query)))
        if why:
            self.dropped[why] = self.dropped.get(why, 0) + 1
            query.drop()  # type: ignore[no-untyped-call]  # zenoh's stub leaves Query.drop unannotated

    def get(self, timeout_s: float | None) -> tuple[_T, "Pending"] | None:
        """The next (item, pending reply) in round-robin order over clients, waiting up to
        ``timeout_s`` (s); None when none came."""
        item = self.queue.get(timeout_s)
        return item if item is None else cast("tuple[_T, Pending]", item)

    def close(self) -> None:
        """Undeclare the queryable, ignoring any error."""
        _undeclare(self._q)


class Pending:
    """A query still to be answered: ``reply`` once (or ``drop`` to answer nothing)."""

    def __init__(self, query: "zenoh.Query"):
        self._query: "zenoh.Query | None" = query

    def reply(self, payload: bytes) -> None:
        """Send ``payload`` as the reply and finish the query."""
        q, self._query = self._query, None
        if q is not None:
            try:
                q.reply(q.key_expr, payload)
            finally:
                q.drop()  # type: ignore[no-untyped-call]  # zenoh's stub leaves Query.drop unannotated

    def drop(self) -> None:
        """Finish the query without a reply."""
        q, self._query = self._query, None
        if q is not None:
            q.drop()  # type: ignore[no-untyped-call]  # zenoh's stub leaves Query.drop unannotated


class Asking:
    """One query on ``key`` to every queryable, no reply merged away (so a rogue queryable cannot
    hide the genuine answer): replies are queued as they come; ``finished`` is set once every
    queryable has finished answering (or after ``timeout_s``)."""

    def __init__(self, session: "zenoh.Session", key: str, payload: bytes, timeout_s: float):
        self.replies: queue.Queue[bytes] = queue.Queue()
        self.finished = threading.Event()
        session.get(key, zenoh.handlers.Callback(self._on_reply, self.finished.set), payload=payload,
                    timeout=timeout_s, target=zenoh.QueryTarget.ALL, consolidation=zenoh.ConsolidationMode.NONE)

    def _on_reply(self, reply: "zenoh.Reply") -> None:
        if reply.ok is not None:
            self.replies.put(reply.ok.payload.to_bytes())

    def next(self, timeout_s: float) -> bytes | None:
        """The next reply payload, waiting up to ``timeout_s`` (s); None when none came by then."""
        return _take(self.replies, timeout_s)


def ask(session: "zenoh.Session", key: str, payload: bytes, timeout_s: float) -> list[bytes]:
    """Every reply payload to one query on ``key``, once all queryables have finished (or after
    ``timeout_s``)."""
    a = Asking(session, key, payload, timeout_s)
    a.finished.wait(timeout_s + 5.0)
    out = []
    while (r := a.next(0)) is not None:
        out.append(r)
    return out


def declare_token(session: "zenoh.Session", key: str) -> "zenoh.LivelinessToken":
    """A liveliness token on ``key`` (alive while the session and the token live)."""
    return session.liveliness().declare_token(key)


def is_alive(session: "zenoh.Session", key: str, timeout_s: float = 2.0) -> bool:
    """Whether a liveliness token on ``key`` is alive now."""
    return any(r.ok is not None for r in session.liveliness().get(key, timeout=timeout_s))
