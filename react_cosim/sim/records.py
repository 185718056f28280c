"""What one episode produces in the sim process: per-ego records and the episode result. Pure.

(``RoleFailure`` and the participant link's protocol live in ``sim.participants``; ``RoleFailure``
is importable from here too.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from react_cosim.sim.participants import RoleFailure

__all__ = ["BenchRecord", "EgoRecord", "EpisodeResult", "RoleFailure"]


@dataclass
class BenchRecord:
    """An ego's benchmark measurements (``sim.bench_metrics``, ``docs/metrics.md``) and the state
    they are accumulated from: recent speeds (m/s), the current hard-brake run, the brake windows
    ``[start_s, end_s, ids behind the ego at the start]``, its lane ``(edge, index)``."""

    collision_type: str = ""
    at_fault: bool | None = None
    braking_induced: bool | None = None
    secondary_pairs: set = field(default_factory=set)
    low_ttc_time_s: float = 0.0
    hard_brakes: int = 0
    max_decel_mps2: float = 0.0
    peak_jerk_mps3: float = 0.0
    lane_changes: int = 0
    speeds_mps: list = field(default_factory=list)
    braking: bool = False
    last_hard_decel_s: float | None = None
    brake_windows: list = field(default_factory=list)
    lane: tuple | None = None
    last_lane_change_s: float | None = None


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
    bench: BenchRecord = field(default_factory=BenchRecord)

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
