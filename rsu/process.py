"""The RSU role's process (``react-cosim rsu``): a ``Station`` behind the shared participant loop."""
from __future__ import annotations

from react_cosim.rsu.station import Station
from react_cosim.wire.auth import Credentials
from react_cosim.wire.participant import serve as serve_participant


def serve(creds: Credentials, connect: list[str], parent_pid: int | None = None, idle_exit_s: float = 600.0,
          allow_remote: bool = False, tls=None) -> int:
    """Run one RSU until shutdown. Returns a process exit code."""
    return serve_participant(creds, connect, episode_type="rsu_episode", step_type="rsu_obs", make_agent=Station,
                             reply=Station.reply, parent_pid=parent_pid, idle_exit_s=idle_exit_s, allow_remote=allow_remote,
                             tls=tls)
