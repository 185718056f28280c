"""The ego-vehicle role: ``EgoAgent`` behind the shared participant loop (one Zenoh session)."""
from __future__ import annotations

from react_cosim.participant import serve as serve_participant

from .agent import EgoAgent


def serve(run_id: str, ego_id: str, connect: list[str], parent_pid: int | None = None, idle_exit_s: float = 600.0) -> int:
    """Run the ego role until shutdown. Returns a process exit code."""
    return serve_participant("ego", ego_id, run_id, connect, episode_type="episode", step_type="sensor",
                             make_agent=EgoAgent, reply=lambda agent, msg: agent.sensor_reply(msg),
                             parent_pid=parent_pid, idle_exit_s=idle_exit_s)
