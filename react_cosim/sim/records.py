"""What one episode produces in the sim process: per-ego records, the episode result, and the
interface through which the host talks to its participants. Pure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np


class RoleFailure(Exception):
    """A participant process (ego or RSU) died, is frozen, or did not answer within its budget;
    the episode is failed. ``frozen``: the process is alive but stopped (the runner restarts it);
    ``reported``: the participant failed the episode itself (its planner service is gone, say) and
    lives on (the runner keeps its process)."""

    def __init__(self, pid, message: str, frozen: bool = False, reported: bool = False):
        super().__init__(message)
        self.pid = pid
        self.frozen = frozen
        self.reported = reported


class ParticipantLink(Protocol):
    """How the host talks to its participants, ``(role, id)`` with role ``ego`` or ``rsu``: over
    Zenoh (``react_cosim.sim.links.ZenohLink``) or in-process (``react_cosim.runner.InProcessLink``)."""

    def start_episode(self, pid: tuple[str, str], msg: dict) -> None:
        """Hand a participant its episode message (``episode`` or ``rsu_episode``)."""

    def begin(self, seed: int) -> None:
        """Wait until every participant has built its agent for the episode (the clock starts after)."""

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float | None = None,
                 while_waiting: Callable[[], None] | None = None) -> dict:
        """Send every participant its message of this step and return their replies by pid;
        ``while_waiting`` (sim work that needs no reply) runs once the messages are out."""

    def end_episode(self, pid: tuple[str, str], seed: int, reason: str) -> None:
        """Tell a participant that its episode is over."""


@dataclass
class EgoRecord:
    """Per-ego outcome of one episode (one row of episodes.csv)."""

    ego_id: str
    departed_s: float | None = None
    done: bool = False
    collided: bool = False
    collision_time_s: float | None = None
    collision_with: str = ""
    arrived: bool = False
    arrival_time_s: float | None = None
    min_clearance_m: float = math.inf
    tracking_err_sum_m: float = 0.0
    tracking_n: int = 0
    plan: np.ndarray | None = None
    v2x: dict = field(default_factory=dict)
    closest_hazard_m: float = math.inf
    closest_hazard_s: float | None = None
    react: dict = field(default_factory=dict)
    wall_ms: list = field(default_factory=list)  # wall time of each REACT query (ms; not deterministic)
    progress_m: float = 0.0
    accident_frames: int = 0
    framewise_collision_frames: int = 0
    mcd_sum_m: float = 0.0
    mcd_n: int = 0

    @property
    def alert_lead_time_s(self) -> float | None:
        """First valid alert to the closest approach to the hazard (s); None without both."""
        first = self.v2x.get("first_valid_t_s")
        if first is None or self.closest_hazard_s is None or first > self.closest_hazard_s:
            return None
        return round(self.closest_hazard_s - first, 3)


@dataclass
class EpisodeResult:
    """One scenario x seed run: status, times (s), per-ego records, collisions and V2X totals."""

    scenario: str
    seed: int
    planner: str
    incidents: bool
    status: str
    message: str
    sim_time_s: float
    wall_time_s: float
    egos: list[EgoRecord] = field(default_factory=list)
    collisions: list[tuple[float, str, str]] = field(default_factory=list)
    log: list[tuple[float, str]] = field(default_factory=list)
    v2x_links: dict = field(default_factory=dict)  # receiver -> {"rsu": totals, "attack": totals}
    attacks_sent: int = 0
    failed_pid: tuple | None = None
    failed_frozen: bool = False
    failed_reported: bool = False  # the participant failed the episode itself and lives on (RoleFailure.reported)
    drawn: list = field(default_factory=list)  # the incidents drawn for this seed (scenario.draw.Drawn)
    stuck_vehicles: int | None = None  # background vehicles standing 60 s or more at the end (random trips only)
    messages_dropped: int = 0  # unauthenticated, replayed, malformed or stale messages during the episode (timing)
