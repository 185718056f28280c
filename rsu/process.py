"""The RSU role: incident detection and signed alerts, behind the shared participant loop."""
from __future__ import annotations

from react_cosim import messages
from react_cosim.participant import serve as serve_participant

from .station import Station


def _reply(station: Station, obs: dict) -> dict:
    return messages.make("rsu_out", rsu_id=station.rsu_id, seed=obs["seed"], step=obs["step"], alerts=station.step(obs))


def serve(run_id: str, rsu_id: str, connect: list[str], parent_pid: int | None = None, idle_exit_s: float = 600.0) -> int:
    """Run one RSU until shutdown. Returns a process exit code."""
    return serve_participant("rsu", rsu_id, run_id, connect, episode_type="rsu_episode", step_type="rsu_obs",
                             make_agent=Station, reply=_reply, parent_pid=parent_pid, idle_exit_s=idle_exit_s)
