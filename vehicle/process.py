"""The ego role's process (``react-cosim vehicle``): an ``EgoAgent`` behind the shared participant loop."""
from __future__ import annotations

import sys

from react_cosim.vehicle.agent import EgoAgent
from react_cosim.vehicle.plugins import PluginError
from react_cosim.vehicle.vlm import client as planner_client
from react_cosim.wire.auth import Credentials, describe_drops
from react_cosim.wire.participant import serve as serve_participant


def serve(creds: Credentials, connect: list[str], parent_pid: int | None = None, idle_exit_s: float = 600.0,
          allow_remote: bool = False, tls=None) -> int:
    """Run the ego role until shutdown. Returns a process exit code. A planner service that is gone
    (or refuses a query) fails the episode in one line, not the process. At exit it prints the
    planner service's answers it dropped (forged, malformed, replayed, a rogue queryable's), if any.
    A planner plug-in that cannot be loaded or built fails the episode in one line as well."""
    code = serve_participant(creds, connect, episode_type="episode", step_type="sensor", make_agent=EgoAgent,
                             reply=EgoAgent.reply, parent_pid=parent_pid, idle_exit_s=idle_exit_s, allow_remote=allow_remote,
                             tls=tls, episode_errors=(planner_client.PlannerServiceError, PluginError))
    drops = planner_client.drops_since()
    if drops:
        print(f"{creds.role} {creds.pid}: dropped {sum(drops.values())} planner service answer(s): "
              + describe_drops(drops), file=sys.stderr)
    return code
