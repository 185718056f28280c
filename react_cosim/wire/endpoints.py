"""Zenoh endpoints the project accepts: ``tcp/HOST:PORT`` or ``tls/HOST:PORT`` on loopback
(127.0.0.0/8, ::1, or a name such as ``localhost`` that resolves only to those); beyond loopback
(``0.0.0.0``, every interface, included) only ``tls/`` endpoints, and only with ``--allow-remote``.
Pure (standard library).
"""
from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass
from pathlib import Path

PROTOCOLS = ("tcp", "tls")


class SessionError(RuntimeError):
    """A Zenoh session could not be opened (the message is one line: what and why)."""


@dataclass(frozen=True)
class TlsFiles:
    """Certificates for ``tls/`` endpoints with mutual authentication: the CA that signed every
    participant's certificate, and this process's certificate and private key (PEM files)."""

    ca: str
    cert: str
    key: str

    def check(self) -> "TlsFiles":
        """The same files, after checking that each one exists (ValueError naming a missing one)."""
        for what, path in (("--tls-ca", self.ca), ("--tls-cert", self.cert), ("--tls-key", self.key)):
            if not Path(path).is_file():
                raise ValueError(f"{what} {path}: file not found")
        return self


def parse(endpoint: str) -> tuple[str, str, int]:
    """``(protocol, host, port)`` of an endpoint; ValueError naming the expected form."""
    form = "PROTO/HOST:PORT with PROTO tcp or tls (e.g. tcp/127.0.0.1:7447)"
    proto, sep, rest = str(endpoint).partition("/")
    if not sep or proto not in PROTOCOLS or ":" not in rest:
        raise ValueError(f"endpoint '{endpoint}' is not of the form {form}")
    host, _, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not host:
        raise ValueError(f"endpoint '{endpoint}' names no host; expected {form}")
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"endpoint '{endpoint}' has no valid port (1-65535)")
    return proto, host, int(port)


def addresses(host: str) -> list[ipaddress.IPv4Address | ipaddress.IPv6Address]:
    """The IP addresses a host stands for (an IP literal, or a name resolved now)."""
    try:
        return [ipaddress.ip_address(host)]
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None, proto=socket.IPPROTO_TCP)
    except (socket.gaierror, UnicodeError, OSError):
        raise ValueError(f"host '{host}' cannot be resolved") from None
    return sorted({ipaddress.ip_address(str(i[4][0]).split("%")[0]) for i in infos}, key=str)


def check(endpoint: str, allow_remote: bool = False) -> str:
    """Return ``endpoint`` when it is acceptable; ValueError saying why not."""
    proto, host, _ = parse(endpoint)
    addrs = addresses(host)
    if not all(a.is_loopback for a in addrs):
        if not allow_remote:
            raise ValueError(f"endpoint '{endpoint}' reaches beyond this machine ({', '.join(map(str, addrs))}); "
                             "only loopback is allowed unless you pass --allow-remote (then use tls/ with certificates)")
        if proto != "tls":
            raise ValueError(f"endpoint '{endpoint}': beyond loopback only tls/ endpoints are allowed (mutual TLS "
                             "with --tls-ca, --tls-cert and --tls-key)")
    return endpoint
