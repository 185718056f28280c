"""The participants' link of a run: in-process, or over a Zenoh session with the roles spawned
here (``processes.RoleProcesses``, the link's supervisor) or started elsewhere (their
credentials written to a private folder). ``connect`` is a context manager: on the way out the
participants are asked to exit, spawned processes are stopped and the session is closed."""
from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path

from react_cosim.orchestrate.links import InProcessLink
from react_cosim.orchestrate.options import Topology
from react_cosim.orchestrate.processes import RoleProcesses, write_credentials
from react_cosim.scenario import Scenario
from react_cosim.sim import setup
from react_cosim.sim.links import ZenohLink
from react_cosim.sim.participants import ParticipantLink
from react_cosim.wire import zsession


@contextlib.contextmanager
def connect(scenario: Scenario, topology: Topology, quiet: bool = False) -> Iterator[ParticipantLink]:
    """The link to the scenario's participants for the block (see the module docstring)."""
    creds = setup.credentials(scenario, topology.run_id)
    if topology.in_process:
        link = InProcessLink(creds)
        try:
            yield link
        finally:
            link.shutdown()
        return
    endpoint = topology.endpoint or f"tcp/127.0.0.1:{zsession.free_port()}"
    session = zsession.open_session(listen=[endpoint], allow_remote=topology.allow_remote, tls=topology.tls)
    zlink: ZenohLink | None = None
    procs: RoleProcesses | None = None
    try:
        zlink = ZenohLink(session, creds, scenario.sim)  # subscribed before any participant starts
        if topology.spawn:
            procs = RoleProcesses(creds, endpoint, topology.allow_remote, topology.tls)
            zlink.supervisor = procs
        else:
            assert topology.secrets_dir is not None  # Topology refuses joined roles without one
            write_credentials(Path(topology.secrets_dir), creds)
            if not quiet:
                names = ", ".join(f"{r} {i}" for r, i in creds)
                print(f"sim listening on {endpoint}; waiting for {names}; their credentials are in "
                      f"{topology.secrets_dir}/", file=sys.stderr)
        yield zlink
    finally:
        _disconnect(session, zlink, procs)


def _disconnect(session, link: ZenohLink | None, procs: RoleProcesses | None) -> None:
    """Ask the participants to exit, stop the spawned processes and close the Zenoh session (each
    step tolerates the others failing)."""
    if link is not None:
        with contextlib.suppress(Exception):
            link.shutdown()
    if procs is not None:
        procs.stop()
    zsession.close_all(session, link.parts() if link is not None else [])
