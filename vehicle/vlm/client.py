"""The ego's side of the planner service: ask a running ``react-cosim planner-server`` instead of a
model of its own. No torch here (a study worker that uses the service never loads the model).

A process uses the service when ``REACT_COSIM_PLANNER_SERVICE`` names a service file (written by
``planner-server --secret-file`` or by ``run``/``study`` when they start a service): its endpoint,
id and secret, readable by its owner alone. The secret never travels on the bus.

Per query the client signs the prompt, the BEV pair and what it expects the service to run (model
hash, dtype, decoding limits); it takes only an answer signed with the service secret for that very
query (a rogue queryable's replies are dropped and counted), and asks again as long as the service
is alive: how long the service takes never decides a result.

Alive means: its liveliness token is there, or, when the token is not seen (a service paused
longer than Zenoh's lease loses its link and its token until it resumes), its endpoint still
accepts TCP connections (the kernel accepts them for a stopped process too). Only a refused
connection (nothing listens: the process is gone) makes the service gone; a paused one is waited
for, and asked again once its token is back.
"""
from __future__ import annotations

import json
import os
import secrets
import socket
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from react_cosim.wire import auth, keys, planner_wire, zsession

ENV_VAR = "REACT_COSIM_PLANNER_SERVICE"
READY_WAIT_S = 600.0      # how long a client waits for a service that is starting (model load, warm-up)
QUERY_LIFETIME_S = 86400.0  # one query stays open this long: a live service is waited for, however slow
LIVENESS_EVERY_S = 10.0   # while waiting, look at the service's liveliness token this often
RE_ASKS = 3               # a query dropped unanswered by a present service is asked again at most this often
BACK_POLL_S = 1.0         # while the token is away (a paused service), look for it again this often
PROBE_TIMEOUT_S = 2.0     # a TCP connect to the endpoint that neither succeeds nor is refused by then: not gone


class PlannerServiceError(RuntimeError):
    """The planner service cannot be used (not there, gone, or refusing the query)."""


@dataclass(frozen=True)
class ServiceInfo:
    """How to reach one planner service: its Zenoh endpoint, its id and its secret (hex)."""

    endpoint: str
    service_id: str
    secret_hex: str

    @property
    def secret(self) -> bytes:
        """The MAC key."""
        return bytes.fromhex(self.secret_hex)

    def to_json(self) -> str:
        """The service file's content."""
        return json.dumps({"endpoint": self.endpoint, "service_id": self.service_id, "secret_hex": self.secret_hex},
                          sort_keys=True)

    @staticmethod
    def from_json(text: str, where: str) -> "ServiceInfo":
        """Read a service file's content; ValueError naming the file and what is wrong."""
        try:
            d = json.loads(text)
            info = ServiceInfo(str(d["endpoint"]), str(d["service_id"]), str(d["secret_hex"]))
            keys.planner_query(info.service_id)
            if len(info.secret) != auth.SECRET_BYTES:
                raise ValueError("secret_hex: expected 32 bytes")
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{where}: not a planner service file of react-cosim ({type(exc).__name__}: {exc})") from None
        return info


def new_service(endpoint: str) -> ServiceInfo:
    """A fresh service id and secret for a service that will listen on ``endpoint``."""
    return ServiceInfo(endpoint, "svc-" + secrets.token_hex(6), auth.new_secret_hex())


def write_service_file(path: Path, info: ServiceInfo) -> None:
    """Write ``info`` to ``path`` (mode 0600)."""
    auth.write_private(Path(path), info.to_json())


def read_service_file(path: Path) -> ServiceInfo:
    """Read a service file (ValueError when it is missing, readable by others or not one)."""
    return ServiceInfo.from_json(auth.read_private(Path(path)), str(path))


def configured() -> ServiceInfo | None:
    """The service this process is told to use (``REACT_COSIM_PLANNER_SERVICE``), or None."""
    path = os.environ.get(ENV_VAR, "")
    return read_service_file(Path(path)) if path else None


class ServiceClient:
    """Asks one planner service; ``generate`` has the in-ego runner's signature. ``connect``: the
    endpoints to connect to (default: the service's own)."""

    def __init__(self, info: ServiceInfo, want: dict, ready_wait_s: float = READY_WAIT_S,
                 connect: list[str] | None = None):
        self.info, self.want = info, dict(want)
        self.client_id = f"{socket.gethostname()[:40]}-{os.getpid()}-{secrets.token_hex(4)}".replace(".", "-")
        self.epoch = time.time_ns()
        self.seq = 0
        self.dropped: Counter = Counter()
        self.served_by: dict = {}
        self._key = keys.planner_query(info.service_id)
        self._alive_key = keys.planner_alive(info.service_id)
        try:
            self.session = zsession.open_session(connect=connect or [info.endpoint])
        except zsession.SessionError as exc:
            raise PlannerServiceError(f"planner service at {info.endpoint}: {exc}") from None
        deadline = time.monotonic() + ready_wait_s
        while not zsession.is_alive(self.session, self._alive_key, timeout_s=1.0):
            if time.monotonic() > deadline:
                self.close()
                raise PlannerServiceError(f"planner service {info.service_id} at {info.endpoint} did not become "
                                          f"ready within {ready_wait_s:.0f} s")
            time.sleep(0.2)

    def generate(self, prompt: str, bev_pair) -> tuple[str, int, float]:
        """(answer text, generated tokens, wall ms) for one query, from the service. Waits as long
        as the service is alive; asks again (a new ``seq``) when every queryable has finished
        without an authentic answer: once the service is back after it was away (paused), or at
        most ``RE_ASKS`` times in a row while it was there all along (it dropped the query)."""
        t0 = time.perf_counter()
        re_asks = 0
        while True:
            self.seq += 1
            payload = planner_wire.encode_query(self.info.secret, self.info.service_id, self.client_id, self.epoch,
                                                self.seq, prompt, bev_pair, self.want)
            ans = self._await(zsession.Asking(self.session, self._key, payload, QUERY_LIFETIME_S))
            if ans is not None:
                self.served_by = ans.served_by
                return ans.text, ans.n_tokens, (time.perf_counter() - t0) * 1e3
            if self._wait_until_back():
                continue  # the service was away: its link (and the query) was lost, not refused
            re_asks += 1
            if re_asks > RE_ASKS:
                raise PlannerServiceError(f"planner service {self.info.service_id} at {self.info.endpoint} dropped "
                                          f"the query {RE_ASKS + 1} times without an answer")

    def _await(self, asking: "zsession.Asking") -> "planner_wire.Answer | None":
        """The authentic answer to ``asking``, or None once every queryable has finished without
        one; PlannerServiceError when the service refuses the query or is gone meanwhile."""
        quiet_s = 0.0
        while True:
            raw = asking.next(1.0)
            if raw is None:
                if asking.finished.is_set() and asking.replies.empty():
                    return None
                quiet_s += 1.0
                if quiet_s >= LIVENESS_EVERY_S:
                    quiet_s = 0.0
                    self._check_alive()
                continue
            try:
                ans = planner_wire.decode_answer(raw, self.info.secret, self.info.service_id, self.client_id,
                                                 self.epoch, self.seq)
            except (planner_wire.WireError, auth.AuthError) as exc:
                self.dropped[auth.drop_reason(exc)] += 1
                continue
            if ans.error:
                raise PlannerServiceError(f"planner service {self.info.service_id}: {ans.error}")
            return ans

    def _token_seen(self) -> bool:
        """Whether the service's liveliness token is there (three looks)."""
        return any(zsession.is_alive(self.session, self._alive_key, timeout_s=5.0) for _ in range(3))

    def _check_alive(self) -> None:
        """PlannerServiceError when the service is gone: no token and nothing listening on its endpoint."""
        if not self._token_seen() and endpoint_refuses(self.info.endpoint):
            raise self._gone()

    def _wait_until_back(self) -> bool:
        """False when the token is there now (the service never went away); else wait while the
        endpoint still listens (a paused service) until the token is back, and return True;
        PlannerServiceError once nothing listens any more."""
        if self._token_seen():
            return False
        while not zsession.is_alive(self.session, self._alive_key, timeout_s=5.0):
            if endpoint_refuses(self.info.endpoint):
                raise self._gone()
            time.sleep(BACK_POLL_S)
        return True

    def _gone(self) -> PlannerServiceError:
        return PlannerServiceError(f"planner service {self.info.service_id} at {self.info.endpoint} is gone "
                                   "(its endpoint refuses connections)")

    def close(self) -> None:
        """Close the session."""
        zsession.close_all(self.session, [])


def endpoint_refuses(endpoint: str, timeout_s: float = PROBE_TIMEOUT_S) -> bool:
    """Whether a TCP connection to ``endpoint`` (``tcp/HOST:PORT`` or ``tls/HOST:PORT``) is refused
    now (nothing listens there); a connection made, a timeout or any other error says no."""
    host, _, port = endpoint.split("/", 1)[-1].rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            return False
    except ConnectionRefusedError:
        return True
    except (OSError, ValueError):
        return False


_CLIENTS: dict = {}


def get_client(info: ServiceInfo, want: dict) -> ServiceClient:
    """One client (one Zenoh session) per process, service and expectation."""
    key = (info, json.dumps(want, sort_keys=True))
    if key not in _CLIENTS:
        _CLIENTS[key] = ServiceClient(info, want)
    return _CLIENTS[key]


def drop_counts() -> Counter:
    """Answers dropped by every planner-service client of this process so far, by reason (forged,
    malformed or replayed answers; a rogue queryable's): counts only, never fatal."""
    total: Counter = Counter()
    for c in _CLIENTS.values():
        total.update(c.dropped)
    return total


def drops_since(before: Counter | None = None) -> dict[str, int]:
    """``{reason: answers dropped}`` by this process's clients since ``before`` (an earlier
    ``drop_counts()``; default: since the process started), sorted by reason."""
    return dict(sorted((drop_counts() - (before or Counter())).items()))


def want_of(opts, m_residuals: int, model_sha256: str) -> dict:
    """What a query expects the service to run: the model's weights hash and the decoding settings
    that shape an answer (``opts``: ``VlmSettings``)."""
    return {"model_sha256": model_sha256, "dtype": opts.dtype, "attn": opts.attn, "max_new_tokens": opts.max_new_tokens,
            "max_reason_tokens": opts.max_reason_tokens, "m_residuals": m_residuals}
