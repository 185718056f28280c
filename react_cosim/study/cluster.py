"""Where a study's episodes run: a local process pool (spawn), a Dask distributed local cluster on
127.0.0.1, or a running Dask scheduler (``--scheduler``).

Dask's own protocol carries pickles, which can run code on whoever unpickles them, so a scheduler
address is checked like a Zenoh endpoint (``wire.endpoints``): loopback ``tcp://`` or ``tls://``
by default; beyond loopback only with ``allow_remote`` and only ``tls://`` with certificates (Dask's
``Security``: the CA that signed the cluster's certificates, and this client's certificate and key;
encryption required).
"""
from __future__ import annotations

import ctypes
import ipaddress
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context

from react_cosim.study.worker import init_worker
from react_cosim.wire import endpoints
from react_cosim.wire.endpoints import TlsFiles

SCHEMES = ("tcp", "tls")
CONNECT_TIMEOUT_S = 30
MAX_JOBS = 256  # worker processes of one study (each holds a simulation, about 170 MB)
PARENT_POLL_S = 1.0  # how often a local worker checks that the study process is still there
STOP_GRACE_S = 5.0  # how long stopped workers get to exit after SIGTERM before SIGKILL
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def check_jobs(jobs: int) -> None:
    """ClusterError unless ``1 <= jobs <= MAX_JOBS``."""
    if not 1 <= jobs <= MAX_JOBS:
        raise ClusterError(f"--jobs {jobs}: expected 1 to {MAX_JOBS} worker processes")


def init_local_worker(parent_pid: int) -> None:
    """Initializer of a local pool's worker: one thread for torch and BLAS (``init_worker``); Ctrl-C
    left to the study process (which stops its workers); and the worker ends by itself when the
    study process that started it is gone (SIGKILL, OOM killer): the kernel's parent-death signal on
    Linux, and everywhere a thread that checks the parent's pid every ``PARENT_POLL_S``."""
    init_worker()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the thread below still ends the worker
    if os.getppid() != parent_pid:  # the parent died before the signal was asked for
        os._exit(1)
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), name="parent-watch", daemon=True).start()


def _exit_when_orphaned(parent_pid: int) -> None:
    """Exit the process at once when its parent is no longer ``parent_pid``."""
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


class ClusterError(RuntimeError):
    """The executor cannot be used (one line: what and why)."""


@dataclass(frozen=True)
class Scheduler:
    """A checked Dask scheduler address (``tcp://HOST:PORT`` or ``tls://HOST:PORT``), the TLS files
    for ``tls://``, and whether it lies beyond this machine."""

    address: str
    tls: TlsFiles | None
    remote: bool


def check_scheduler(address: str, allow_remote: bool = False, tls: TlsFiles | None = None) -> Scheduler:
    """The scheduler address when acceptable; ClusterError saying why not."""
    form = "tcp://HOST:PORT or tls://HOST:PORT (e.g. tls://scheduler.example.org:8786)"
    scheme, sep, rest = str(address).partition("://")
    host, _, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not sep or scheme not in SCHEMES or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ClusterError(f"--scheduler {address}: expected {form}")
    if scheme == "tcp":  # plain pickles: the host must be the address checked, not a name resolved again later
        if host == "localhost":
            host, address = "127.0.0.1", f"tcp://127.0.0.1:{port}"
        try:
            ipaddress.ip_address(host)
        except ValueError:
            raise ClusterError(f"--scheduler {address}: a tcp:// scheduler must be given by IP address (or "
                               "localhost); a name could resolve elsewhere when Dask connects") from None
    try:
        addrs = endpoints.addresses(host)
    except ValueError as exc:
        raise ClusterError(f"--scheduler {address}: {exc}") from None
    remote = not all(a.is_loopback for a in addrs)
    if remote and not allow_remote:
        raise ClusterError(f"--scheduler {address} reaches beyond this machine ({', '.join(map(str, addrs))}); Dask "
                           "sends pickles that can run code, so this needs --allow-remote and a tls:// scheduler "
                           "with certificates")
    if remote and scheme != "tls":
        raise ClusterError(f"--scheduler {address}: beyond loopback only tls:// schedulers are allowed (with "
                           "--tls-ca, --tls-cert and --tls-key)")
    if scheme == "tls" and tls is None:
        raise ClusterError(f"--scheduler {address}: a tls:// scheduler needs --tls-ca, --tls-cert and --tls-key")
    if scheme == "tcp" and tls is not None:
        raise ClusterError(f"--scheduler {address}: certificates were given for a plain tcp:// scheduler; use tls://")
    if tls is not None:
        try:
            tls.check()
        except ValueError as exc:
            raise ClusterError(str(exc)) from None
    return Scheduler(address, tls, remote)


def open_pool(jobs: int, executor: str, scheduler: Scheduler | None = None):
    """An executor with ``submit`` and ``wait(pending)``: a spawned process pool of ``jobs`` workers
    (``local``), a Dask local cluster of ``jobs`` single-threaded worker processes on 127.0.0.1 with
    its dashboard off (``dask``), or a client of ``scheduler`` (its workers are the cluster's)."""
    if executor == "local" and scheduler is None:
        return _LocalPool(ProcessPoolExecutor(max_workers=max(1, jobs), mp_context=get_context("spawn"),
                                              initializer=init_local_worker, initargs=(os.getpid(),)))
    if executor not in ("local", "dask"):
        raise ClusterError(f"executor {executor!r}: expected local or dask")
    try:
        from distributed import Client, LocalCluster, Security  # noqa: PLC0415
    except ImportError:
        raise ClusterError("--executor dask and --scheduler need the 'distributed' package "
                           "(pip install 'react-cosim[cluster]')") from None
    if scheduler is not None:
        security = None
        if scheduler.tls is not None:
            security = Security(tls_ca_file=scheduler.tls.ca, tls_client_cert=scheduler.tls.cert,
                                tls_client_key=scheduler.tls.key, require_encryption=True)
        try:
            client = Client(scheduler.address, security=security, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"--scheduler {scheduler.address}: cannot connect "
                               f"({' '.join(str(exc).split())[:200]})") from None
        return _DaskPool(client, None)
    init_worker()  # the workers inherit the one-thread environment
    cluster = LocalCluster(host="127.0.0.1", n_workers=max(1, jobs), threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=40)
    return _DaskPool(Client(cluster), cluster)


class _LocalPool:
    """A ``ProcessPoolExecutor`` with the ``wait`` the study loop uses."""

    def __init__(self, pool: ProcessPoolExecutor):
        self.pool = pool

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def wait(self, pending):
        return wait(pending, return_when=FIRST_COMPLETED)

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:  # noqa: A002 (concurrent.futures' name)
        self.pool.shutdown(wait=wait, cancel_futures=cancel_futures)

    def stop(self) -> None:
        """Cancel what has not started and end the workers now, the running episodes with them
        (SIGTERM, then SIGKILL after ``STOP_GRACE_S``): an interrupted study leaves no process."""
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        deadline = time.monotonic() + STOP_GRACE_S
        for p in procs:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(STOP_GRACE_S)


class _DaskPool:
    """The same calls over a Dask client; the local cluster, when it is ours, closes with it."""

    def __init__(self, client, cluster):
        self.client, self.cluster = client, cluster
        self.unfinished: dict[str, object] = {}  # by key: what to cancel; finished ones are let go

    def submit(self, fn, *args):
        fut = self.client.submit(fn, *args, pure=False)
        self.unfinished[fut.key] = fut
        return fut

    def wait(self, pending):
        from distributed import wait as dask_wait  # noqa: PLC0415

        finished, rest = dask_wait(list(pending), return_when="FIRST_COMPLETED")
        for fut in finished:
            self.unfinished.pop(fut.key, None)
        return finished, rest

    def stop(self) -> None:
        """Cancel the unfinished tasks and close the client (and our local cluster with its workers)."""
        self.shutdown(wait=False, cancel_futures=True)

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:  # noqa: A002
        if self.client is None:
            return
        if cancel_futures and self.unfinished:
            self.client.cancel(list(self.unfinished.values()))
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None
