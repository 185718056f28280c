"""The planner service's lifecycle in a run or a study: which VLM settings one service can serve,
starting a ``react-cosim planner-server`` (or using a running one) for the duration of a block,
and checking it before each seed (``ServiceWatch``: a started service that exited is started
again, at most PLANNER_RESTARTS times)."""
from __future__ import annotations

import collections
import contextlib
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from react_cosim.vehicle.vlm import client as planner_client
from react_cosim.wire import zsession


class PlannerServerError(RuntimeError):
    """A planner service that was to be started did not come up."""


def vlm_settings(planners) -> list:
    """The VLM settings of every ego (in id order) that uses the vlm planner."""
    return [p.vlm for _, p in sorted(planners.items()) if p.name == "vlm"]


def service_vlm(vlm_settings: list):
    """The one VLM setting a started service can serve for all of ``vlm_settings`` (egos or study
    tasks), or None (each ego keeps its own model) when there are none, when they differ in model,
    dtype, attention, device or threads, or when they use int8 (whose answers depend on the batch)."""
    if not vlm_settings:
        return None
    first = vlm_settings[0]
    same = {(v.model, v.dtype, v.attn, v.device, v.threads) for v in vlm_settings}
    if len(same) > 1 or first.dtype == "int8":
        return None
    return first


@contextlib.contextmanager
def planner_service(choice, vlm, max_batch: int = 16, quiet: bool = False):
    """Within this block, every VLM ego of this process and of the processes it starts asks one
    planner service (``REACT_COSIM_PLANNER_SERVICE``): ``choice`` ``"start"`` starts a
    ``react-cosim planner-server`` for the VLM settings ``vlm`` and stops it at the end; a
    ``ServiceInfo`` uses that running service. ``choice`` None keeps every model in its ego (an
    inherited service setting is ignored); ``vlm`` None with ``"start"`` too (no VLM ego, or egos
    that one service cannot serve: see ``service_vlm``). Yields a line saying which ('' for none).
    Runs check the service before each seed (``ServiceWatch.check``)."""
    old = os.environ.get(planner_client.ENV_VAR)
    folder = watch = None
    try:
        if choice is None or (choice == "start" and vlm is None):
            os.environ.pop(planner_client.ENV_VAR, None)
            yield ""
            return
        folder = Path(tempfile.mkdtemp(prefix="react-planner-"))  # mode 0700
        watch, line = _open_service(choice, vlm, folder / "planner.service", max_batch, quiet)
        os.environ[planner_client.ENV_VAR] = str(watch.path)
        ACTIVE_SERVICE.append(line)
        ACTIVE_WATCH.append(watch)
        yield line
    finally:
        _close_service(watch, old, folder)


def _open_service(choice, vlm, path: Path, max_batch: int, quiet: bool) -> tuple["ServiceWatch", str]:
    """(watch, ready line) of the service ``choice`` names: one started here (``"start"``) or a
    running one (a ``ServiceInfo``), its service file written to ``path``."""
    if choice == "start":
        info = planner_client.new_service(f"tcp/127.0.0.1:{zsession.free_port()}")
        planner_client.write_service_file(path, info)
        watch = ServiceWatch(info, path, (vlm, max_batch), quiet)
        return watch, watch.start()
    planner_client.write_service_file(path, choice)
    return ServiceWatch(choice, path), f"using {choice.endpoint} ({choice.service_id})"


def _close_service(watch: "ServiceWatch | None", old_env: str | None, folder: Path | None) -> None:
    """End ``planner_service``'s block: the watch off the stacks, the environment as it was, a
    started service stopped, the service file's folder removed."""
    if watch is not None and ACTIVE_WATCH and ACTIVE_WATCH[-1] is watch:
        ACTIVE_WATCH.pop()
        ACTIVE_SERVICE.pop()
    if old_env is None:
        os.environ.pop(planner_client.ENV_VAR, None)
    else:
        os.environ[planner_client.ENV_VAR] = old_env
    if watch is not None:
        watch.stop()
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)


def active_watch(planners) -> "ServiceWatch | None":
    """The service this process's VLM egos ask (innermost block), when ``planners`` has a VLM ego."""
    return ACTIVE_WATCH[-1] if ACTIVE_WATCH and vlm_settings(planners) else None


def active_line(planners) -> str | None:
    """The ready line of that service (which one answered: model hash, device, threads), or None."""
    return ACTIVE_SERVICE[-1] if ACTIVE_SERVICE and vlm_settings(planners) else None


ACTIVE_SERVICE: list[str] = []  # the ready line of the service in use in this process (innermost last)
ACTIVE_WATCH: list["ServiceWatch"] = []  # that service, checked before each seed (innermost last)
PLANNER_READY_WAIT_S = 600.0  # a started service that is not ready by then (model load, warm-up) fails the run
PLANNER_RESTARTS = 3  # a started service that exits is started again at most this often per run


class ServiceWatch:
    """The planner service of a run, checked before each seed. ``start``: (VLM settings, max
    batch) of a service this process starts (and starts again when it has exited), None for one
    started elsewhere (then only told gone when its endpoint refuses connections)."""

    def __init__(self, info: "planner_client.ServiceInfo", path: Path, start: tuple | None = None, quiet: bool = False):
        self.info, self.path, self.start_args, self.quiet = info, path, start, quiet
        self.proc: _ServerProcess | None = None
        self.restarts = 0

    def start(self) -> str:
        """Start the service and wait for its ready line (printed unless quiet); PlannerServerError when it does not start."""
        assert self.start_args is not None, "only a service started here is started again"
        self.proc = _spawn_planner_server(self.path, *self.start_args)
        line = _wait_ready(self.proc)
        if not self.quiet:
            print(f"planner service: {line}", file=sys.stderr, flush=True)
        return line

    def check(self) -> str | None:
        """None when the service can answer the next seed's queries (a paused one too: its clients
        wait for it); a started one that has exited is started again first. Else the problem, in words."""
        if self.start_args is None:
            if planner_client.endpoint_refuses(self.info.endpoint):
                return f"the planner service {self.info.service_id} at {self.info.endpoint} is gone (connection refused)"
            return None
        code = self.proc.poll() if self.proc is not None else None
        if code is None:
            return None
        if self.restarts >= PLANNER_RESTARTS:
            return f"the planner service exited (code {code}) {self.restarts + 1} times"
        self.restarts += 1
        print(f"the planner service exited (code {code}); starting it again", file=sys.stderr, flush=True)
        try:
            self.start()
        except PlannerServerError as exc:
            return f"the planner service exited (code {code}) and could not be started again ({exc})"
        return None

    def stop(self) -> None:
        """Stop a started service and print its answered/dropped counts (unless quiet)."""
        if self.proc is None:
            return
        _stop(self.proc)
        counts = [w.strip() for w in self.proc.last_words if w.startswith("planner service: answered")]
        if counts and not self.quiet:
            print(counts[-1], file=sys.stderr)


class _ServerProcess(subprocess.Popen):
    """A started planner service's process, with the last lines of its stderr (``last_words``)."""

    last_words: collections.deque


def _spawn_planner_server(path: Path, vlm, max_batch: int) -> _ServerProcess:
    """Spawn ``planner-server --service-file path``; its stderr is read from the start (kept: the last lines)."""
    cmd = [sys.executable, "-m", "react_cosim.cli", "planner-server", "--service-file", str(path),
           "--model", vlm.model, "--dtype", vlm.dtype, "--attn", vlm.attn, "--device", vlm.device,
           "--threads", str(vlm.threads), "--max-new-tokens", str(vlm.max_new_tokens), "--max-batch", str(max_batch),
           "--parent-pid", str(os.getpid())]
    proc = _ServerProcess(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    proc.last_words = collections.deque(maxlen=20)
    threading.Thread(target=_drain, args=(proc.stderr, proc.last_words), daemon=True).start()
    return proc


def _wait_ready(proc: _ServerProcess) -> str:
    """The service's ``ready`` line (the model loaded and warmed up); PlannerServerError with its
    last words if it exits first or is not ready within PLANNER_READY_WAIT_S."""
    lines: queue.Queue = queue.Queue()

    def read() -> None:
        for line in proc.stdout or ():
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + PLANNER_READY_WAIT_S
    while True:
        try:
            line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
        except queue.Empty:
            raise PlannerServerError(f"the planner service was not ready within {PLANNER_READY_WAIT_S:.0f} s") from None
        if line is None:
            proc.wait()
            words = [w for w in proc.last_words if w.strip()]
            raise PlannerServerError(f"the planner service did not start (exit {proc.returncode}): "
                                     f"{words[-1].strip() if words else 'no message'}")
        if line.startswith("ready "):
            return line.strip()


def _drain(stream, keep: "collections.deque") -> None:
    """Read a started service's stderr to its end (so that it never blocks on a full pipe), keeping the last lines."""
    with contextlib.suppress(Exception):
        for line in stream:
            keep.append(line)


def _stop(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """Terminate a started service (SIGCONT first: a paused one could not act on SIGTERM), killing it after ``timeout_s``."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(OSError):
        proc.send_signal(signal.SIGCONT)
    proc.terminate()
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
