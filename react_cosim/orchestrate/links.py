"""The participant links that need no messaging (``sim.participants.ParticipantLink``): the
in-process link calls the ego agents and RSU stations directly in the sim's process (same logic
as over Zenoh, no processes); the null link has nobody on it (a replay asks no planner). Only
this module builds ego and RSU agents in the sim's process."""
from __future__ import annotations

import contextlib
import sys

from react_cosim.rsu.station import Station
from react_cosim.sim.participants import EpisodeMessage, Pid, RoleFailure
from react_cosim.vehicle.agent import EgoAgent
from react_cosim.vehicle.plugins import PluginError
from react_cosim.vehicle.vlm import client as planner_client
from react_cosim.wire.auth import Credentials


class InProcessLink:
    """Calls the ego agents and RSU stations directly in the sim's process (no messaging, so
    nothing is ever dropped). ``creds``: every participant's credentials by ``(role, id)``."""

    FACTORIES = {"ego": EgoAgent, "rsu": Station}

    def __init__(self, creds: dict[Pid, Credentials]) -> None:
        self.agents: dict = {}
        self.creds = creds

    def wait(self) -> None:
        """Every participant lives in this process: nothing to wait for."""

    def start_episode(self, pid: Pid, msg: EpisodeMessage) -> None:
        """Build the participant's agent from its episode message (RoleFailure when its planner
        service is gone, as over Zenoh)."""
        with _episode_errors(pid, f"getting ready for seed {msg.seed}"):
            self.agents[pid] = self.FACTORIES[pid[0]](msg, self.creds[pid])

    def begin(self, seed: int) -> None:
        """Every agent is built at once: nothing to wait for."""

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float | None = None,
                 while_waiting=None) -> dict:
        """Every participant's reply to its message of this step (``while_waiting`` runs first)."""
        if while_waiting is not None:
            while_waiting()
        replies = {}
        for pid, msg in outgoing.items():
            with _episode_errors(pid, f"step {step} of seed {seed}"):
                replies[pid] = self.agents[pid].reply(msg)
        return replies

    def end_episode(self, pid: Pid, seed: int, reason: str) -> None:
        """Drop the participant's agent (closing what it writes)."""
        agent = self.agents.pop(pid, None)
        if agent is not None and hasattr(agent, "close"):
            try:
                agent.close(reason)
            except Exception as exc:  # finishing an output must not end the run
                print(f"{pid[0]} {pid[1]}: could not finish the episode's outputs: {exc}", file=sys.stderr)

    def forget(self, pid: Pid, reported: bool = False) -> None:
        """After a failure: drop the participant's agent (the next episode builds a new one)."""
        self.agents.pop(pid, None)

    def shutdown(self) -> None:
        """Drop every agent left."""
        self.agents.clear()

    def drop_counts(self) -> dict[str, int]:
        """Nothing travels, so nothing is dropped."""
        return {}


class NullLink:
    """A participant link with nobody on it: a replay asks no planner and no RSU."""

    def wait(self) -> None:
        """Nobody to wait for."""

    def start_episode(self, pid: Pid, msg: EpisodeMessage) -> None:
        """Nothing to hand out."""

    def begin(self, seed: int) -> None:
        """Nobody to wait for."""

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float | None = None,
                 while_waiting=None) -> dict:
        """Never called in a replay."""
        raise RuntimeError("a replay exchanges no messages")

    def end_episode(self, pid: Pid, seed: int, reason: str) -> None:
        """Nobody to tell."""

    def forget(self, pid: Pid, reported: bool = False) -> None:
        """Nobody to forget."""

    def shutdown(self) -> None:
        """Nobody to stop."""

    def drop_counts(self) -> dict[str, int]:
        """Nothing travels."""
        return {}


@contextlib.contextmanager
def _episode_errors(pid: Pid, waiting_for: str):
    """Turn a participant's episode-fatal error (its planner service gone or refusing, a planner
    plug-in that cannot be built) into the RoleFailure it reports over Zenoh (``wire.participant``):
    the episode fails in one line."""
    try:
        yield
    except (planner_client.PlannerServiceError, PluginError) as exc:
        raise RoleFailure(pid, f"{pid[0]} {pid[1]}: {' '.join(str(exc).split())[:300]} ({waiting_for})",
                          reported=True) from None
