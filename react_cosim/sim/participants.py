"""The interface through which the sim host talks to its participants, and the failure it raises.
Pure.

A participant is ``(role, id)`` with role ``ego`` or ``rsu``. Three links implement the protocol:
over Zenoh to processes (``react_cosim.sim.links.ZenohLink``), in the sim's own process
(``react_cosim.orchestrate.links.InProcessLink``) and to nobody (``NullLink`` there, for a replay).
The composition root drives every one of them the same way, never asking which it holds:

    link.wait()                      # before each episode: every participant is there
    link.start_episode(pid, msg)     # per participant, then
    link.begin(seed)                 # the clock starts when every agent is built
    link.exchange(outgoing, ...)     # per step
    link.end_episode(pid, seed, why) # an ego that is done
    link.forget(pid, reported)       # after a failure: restart or re-greet the participant
    link.shutdown()                  # at the end of the run
    link.drop_counts()               # messages dropped, by reason (timing only)
"""
from __future__ import annotations

from typing import Callable, Protocol, Union

from react_cosim.wire import messages

Pid = tuple[str, str]  # (role, id): role "ego" or "rsu"
EpisodeMessage = Union[messages.EgoEpisode, messages.RsuEpisode]  # what starts a participant's episode


class RoleFailure(Exception):
    """A participant process (ego or RSU) died, is frozen, or did not answer within its budget;
    the episode is failed. ``frozen``: the process is alive but stopped (its supervisor restarts
    it); ``reported``: the participant failed the episode itself (its planner service is gone,
    say) and lives on (its process is kept)."""

    def __init__(self, pid, message: str, frozen: bool = False, reported: bool = False):
        super().__init__(message)
        self.pid = pid
        self.frozen = frozen
        self.reported = reported


class ParticipantLink(Protocol):
    """How the host and the composition root talk to the participants of a run (see the module
    docstring for the order of the calls)."""

    def wait(self) -> None:
        """Before an episode: block until every participant is there (a restarted one has said
        hello again); RoleFailure naming one that is not."""

    def start_episode(self, pid: Pid, msg: EpisodeMessage) -> None:
        """Hand a participant its episode message (``episode`` or ``rsu_episode``)."""

    def begin(self, seed: int) -> None:
        """Wait until every participant has built its agent for the episode (the clock starts after)."""

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float | None = None,
                 while_waiting: Callable[[], None] | None = None) -> dict:
        """Send every participant its message of this step and return their replies by pid;
        ``while_waiting`` (sim work that needs no reply) runs once the messages are out;
        ``timeout_s``: the step's wall budget (s; the link's own when None)."""

    def end_episode(self, pid: Pid, seed: int, reason: str) -> None:
        """Tell a participant that its episode is over."""

    def forget(self, pid: Pid, reported: bool = False) -> None:
        """After ``pid`` failed an episode: a supervised process is killed (dead, frozen or hung)
        and started again before the next episode, unless the participant failed the episode
        itself and lives on (``reported``); it must then say hello again."""

    def shutdown(self) -> None:
        """Ask every participant to exit (the end of the run)."""

    def drop_counts(self) -> dict[str, int]:
        """Messages dropped so far, by reason (unauthenticated, replayed, malformed, stale, ...):
        they depend on timing, so they go to timing.csv and summary.json, never to episodes.csv."""
        ...


class Supervisor(Protocol):
    """The processes of spawned participants, as a link sees them (``orchestrate.processes``)."""

    def state(self, pid: Pid) -> str:
        """``running``, ``stopped`` (frozen) or ``exited``."""
        ...

    def kill(self, pid: Pid) -> None:
        """End the participant's process (a frozen one too)."""

    def respawn_dead(self) -> list[Pid]:
        """Start again every participant whose process has exited; return their ids."""
        ...
