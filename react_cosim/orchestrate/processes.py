"""The ego and RSU processes that ``react-cosim run`` spawns, and the credentials files of roles
started by hand. A ``RoleProcesses`` is the ``sim.participants.Supervisor`` of the Zenoh link."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from react_cosim.sim.participants import Pid
from react_cosim.wire import auth
from react_cosim.wire.auth import Credentials

CHILD_IDLE_EXIT_S = 2 * 86400  # a spawned role ends with its parent; never for waiting on a slow peer


class RoleProcesses:
    """Ego and RSU processes spawned by ``react-cosim run`` (subprocesses: never fork a Zenoh session).

    Each child reads its credentials from a pipe it inherits (``--secret-fd``): its secret never
    touches the disk or the bus. ``tls``: a ``wire.endpoints.TlsFiles`` or None."""

    def __init__(self, creds: dict[Pid, Credentials], endpoint: str, allow_remote: bool = False, tls=None):
        self.creds, self.endpoint, self.allow_remote, self.tls = creds, endpoint, allow_remote, tls
        self.participants = list(creds)
        self.procs: dict[Pid, subprocess.Popen] = {}
        for p in self.participants:
            self.spawn(p)

    def _command(self, pid: Pid, read_fd: int) -> list[str]:
        """The command line of participant ``pid``'s process, reading its secret from ``read_fd``."""
        role, name = pid
        cmd = [sys.executable, "-m", "react_cosim.cli", "vehicle" if role == "ego" else "rsu", "--connect",
               self.endpoint, "--ego" if role == "ego" else "--rsu", name,
               "--secret-fd", str(read_fd), "--parent-pid", str(os.getpid()), "--idle-exit-s", str(CHILD_IDLE_EXIT_S)]
        if self.allow_remote:
            cmd.append("--allow-remote")
        if self.tls is not None:
            cmd += ["--tls-ca", self.tls.ca, "--tls-cert", self.tls.cert, "--tls-key", self.tls.key]
        return cmd

    def spawn(self, pid: Pid) -> None:
        """Start the ``react-cosim vehicle`` or ``rsu`` process of participant ``pid`` (role, name)."""
        read_fd, write_fd = os.pipe()
        try:
            # a session of its own: Ctrl-C in the terminal reaches the sim alone, which ends its children
            self.procs[pid] = subprocess.Popen(self._command(pid, read_fd), stdin=subprocess.DEVNULL,
                                               start_new_session=True, pass_fds=(read_fd,))
        finally:
            os.close(read_fd)
        with os.fdopen(write_fd, "w", encoding="utf-8") as w:
            w.write(self.creds[pid].to_json())

    def state(self, pid: Pid) -> str:
        """``running``, ``stopped`` (SIGSTOP, a debugger) or ``exited``, from the process table."""
        p = self.procs.get(pid)
        if p is None or p.poll() is not None:
            return "exited"
        try:
            with open(f"/proc/{p.pid}/stat", encoding="ascii") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            return "running"  # no /proc: a stopped child then fails the step only at its budget
        return "stopped" if fields[0] in ("T", "t") else "running"

    def kill(self, pid: Pid) -> None:
        """End a participant's process (frozen ones too: SIGKILL needs no cooperation)."""
        p = self.procs.get(pid)
        if p is not None and p.poll() is None:
            p.kill()
            p.wait()

    def respawn_dead(self) -> list[Pid]:
        """Restart every participant whose process has exited; return their ids."""
        dead = [e for e in self.participants if self.state(e) == "exited"]
        for e in dead:
            self.spawn(e)
        return dead

    def stop(self, timeout_s: float = 5.0) -> None:
        """Wait up to ``timeout_s`` (s) for the processes to exit, then kill the rest."""
        deadline = time.monotonic() + timeout_s
        for p in self.procs.values():
            while p.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()


def write_credentials(folder: Path, creds: dict[Pid, Credentials]) -> None:
    """One private credentials file per participant (``<role>_<id>.secret``) and the trusted RSU
    keys (``trust.json``) for separately started roles (``--secret-file``, ``--trust-file``)."""
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)
    for (role, name), c in creds.items():
        auth.write_private(folder / f"{role}_{name}.secret", c.to_json())
    trusted = next((c.trusted_keys for c in creds.values() if c.role == "ego"), {})
    (folder / "trust.json").write_text(json.dumps(trusted, indent=2, sort_keys=True) + "\n", encoding="utf-8")
