"""The scenario schema: frozen dataclasses with units in every name (see ``docs/scenario.md``).

Settings shared with other processes (sim, detection, V2X, channel, planner, VLM) are defined in
``react_cosim.scenario.settings``; this module holds what only the scenario file describes. Pure.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from react_cosim.scenario.fields import integer, nested, number, text
from react_cosim.scenario.settings import ChannelSettings, DetectionSettings, PlannerSettings, SimSettings, V2xSettings

FAMILIES = ("intersection", "highway", "downtown", "other")
SCHEMA_VERSION = 1
INCIDENT_TYPES = ("stalled_vehicle", "rear_end", "side_impact", "pileup")
DRAWN_TYPES = ("stalled_vehicle", "rear_end", "pileup")  # the types a region may draw (they need no actor)
VTYPES = ("passenger", "van", "truck")
ATTACK_KINDS = ("forged", "unknown_key", "replayed", "stale", "out_of_area", "malformed")


@dataclass(frozen=True)
class Flow:
    """Background demand on one route: Poisson departures at ``vehicles_per_hour`` in ``begin_s..end_s``."""

    flow_id: str
    route: tuple[str, ...]
    vehicles_per_hour: float
    vtype: str
    begin_s: float
    end_s: float
    depart_lane: str


@dataclass(frozen=True)
class RandomTrips:
    """Background demand drawn per seed by SUMO's ``randomTrips.py`` and routed by ``duarouter``:
    ``vehicles_per_hour`` on average in ``begin_s..end_s`` (random departure times), origin and
    destination at least ``min_distance_m`` apart, ``fringe_factor`` times likelier to start and
    end at the network's fringe; passenger cars."""

    vehicles_per_hour: float
    begin_s: float
    end_s: float
    min_distance_m: float = 300.0
    fringe_factor: float = 5.0


@dataclass(frozen=True)
class Actor:
    """A scripted road user with its own route and departure."""

    actor_id: str
    vtype: str
    route: tuple[str, ...]
    depart_s: float
    depart_lane: int
    depart_pos_m: float
    depart_speed_mps: float
    lane_changes: bool
    # its speed as a share of the lanes' limits (SUMO's speedFactor); None: its type's. Left out of the
    # resolved record while None, so scenarios without it keep the config_hash they had before it existed
    speed_factor: float | None = field(default=None, metadata={"omit_if_default": True})


@dataclass(frozen=True)
class Ego:
    """An ego vehicle: its route, departure and planner settings."""

    ego_id: str
    route: tuple[str, ...]
    depart_s: float
    depart_lane: int
    depart_pos_m: float
    depart_speed_mps: float
    planner: PlannerSettings


@dataclass(frozen=True)
class Trigger:
    """Either at ``time_s`` or when ``ego`` is ``distance_m`` (along its route) from the incident."""

    time_s: float | None = None
    ego: str | None = None
    distance_m: float | None = None


@dataclass(frozen=True)
class Occluder:
    """A scripted actor that hides the incident and swerves to ``to_lane`` at the last moment."""

    actor: str
    swerve_distance_m: float
    to_lane: int


@dataclass(frozen=True)
class IncidentRegion:
    """Where and how a drawn incident may happen; each seed draws one place, type and trigger distance.

    ``edges``: the candidate edges (a ``route_span`` is resolved to the route's edges it touches);
    ``span_m``: for a route span, the range of arc length along ``span_ego``'s route (m), else None;
    ``pos_m``: the range of position along the drawn edge (m, clipped to the edge); ``lane``: a lane
    index or None (drawn among the edge's car lanes); ``types``: ``(type, weight)`` pairs;
    ``trigger_distance_m``: the range the trigger distance is drawn from (m); ``reroute``: the ids of
    the egos and actors whose routes are redrawn to pass the drawn edge (shortest paths from each
    one's first edge to the incident's and on to its last); with ``start_on_edge`` they start on the
    drawn edge instead (their depart lane, position and speed kept) and go on to their last edge,
    or with ``straight_on`` too, straight on from it as far as the road goes."""

    edges: tuple[str, ...]
    types: tuple[tuple[str, float], ...]
    trigger_distance_m: tuple[float, float] | None
    pos_m: tuple[float, float] | None = None
    lane: int | None = 0
    span_ego: str | None = None
    span_m: tuple[float, float] | None = None
    reroute: tuple[str, ...] = ()
    start_on_edge: bool = False
    straight_on: bool = False


@dataclass(frozen=True)
class Incident:
    """A scripted incident at ``edge``/``lane``/``pos_m`` that blocks its lanes for ``duration_s`` once triggered.
    With a ``region``, each seed draws the place, type and trigger distance first
    (``react_cosim.scenario.draw``); until then ``edge`` holds the region's first edge and ``pos_m``
    the low end of its ``pos_m`` range (0 for a route span)."""

    incident_id: str
    type: str
    trigger: Trigger
    edge: str
    lane: int
    pos_m: float
    duration_s: float
    lanes: tuple[int, ...] = ()
    vehicles_per_lane: int = 2
    occluder: Occluder | None = None
    victim: str | None = None
    striker_route: tuple[str, ...] = ()
    striker_lane: int = 0
    striker_depart_pos_m: float = 0.0
    pull_out_ahead_m: float = 9.0
    region: IncidentRegion | None = None


@dataclass(frozen=True)
class Rsu:
    """A roadside unit: map position of its antenna (m), heading (rad, counter-clockwise from +x),
    sensing and radio reach (m), detection and alert settings. The fields with a spec are the
    RSU's settings: the ``rsu_episode`` message carries this dataclass (``fields.to_wire`` /
    ``fields.from_wire``), so each property is declared here alone; ``key_file`` and ``channel``
    stay with the sim (the key seed reaches the RSU with its credentials)."""

    rsu_id: str = text("rsu0")
    station_id: int = integer(1000, lo=0, hi=2**32 - 1)
    x_m: float = number(0.0)
    y_m: float = number(0.0)
    height_m: float = number(6.0, lo=0, hi=100)
    heading_rad: float = number(0.0, lo=-7.0, hi=7.0)  # read from the scenario's heading_deg (-360..360)
    sensing_radius_m: float = number(150.0, lo=0, lo_open=True, hi=2000)
    comm_range_m: float = number(500.0, lo=0, lo_open=True, hi=10000)
    detection: DetectionSettings = nested(DetectionSettings)
    repeat_interval_s: float = number(0.5, lo=0.05, hi=60)
    validity_s: float = number(10.0, lo=0, lo_open=True, hi=3600)
    relevance_distance_m: float = number(800.0, lo=0, lo_open=True, hi=20000)
    key_file: Path | None = None
    channel: ChannelSettings | None = None  # its own channel settings; None: the scenario's


@dataclass(frozen=True)
class Attacker:
    """A rogue transmitter sending forged, replayed, stale, out-of-area and malformed alerts."""

    attacker_id: str
    x_m: float
    y_m: float
    comm_range_m: float
    rate_hz: float
    kinds: tuple[str, ...]
    start_s: float


@dataclass(frozen=True)
class Scenario:
    """One validated scenario file; paths are absolute."""

    path: Path
    name: str
    description: str
    network: Path
    buildings: Path | None
    family_declared: str | None  # the scenario's ``family:``; None: from the network's folder
    duration_s: float
    step_length_s: float
    seeds: range
    conditions: str
    flows: tuple[Flow, ...]
    actors: tuple[Actor, ...]
    egos: tuple[Ego, ...]
    incidents: tuple[Incident, ...]
    sim: SimSettings = field(default_factory=SimSettings)
    rsus: tuple[Rsu, ...] = ()
    channel: ChannelSettings = field(default_factory=ChannelSettings)
    v2x: V2xSettings = field(default_factory=V2xSettings)
    trusted_rsus: tuple[str, ...] | None = None  # v2x.trusted; None: every RSU of the scenario
    attackers: tuple[Attacker, ...] = ()
    tls_programs: tuple[tuple[str, str], ...] = ()  # traffic_lights: (traffic light id, program id) to switch to
    random_trips: RandomTrips | None = None  # demand.random_trips
    overrides: tuple[str, ...] = field(default=(), compare=False)  # the --set items applied before validation

    @property
    def family(self) -> str:
        """The scenario's family (intersection / highway / downtown / other): its ``family:``, else
        the network's folder when that is a family's name (the packaged networks), else ``other``."""
        if self.family_declared:
            return self.family_declared
        folder = self.network.parent.name
        return folder if folder in FAMILIES else "other"

    @property
    def steps(self) -> int:
        """Number of simulation steps in the episode (duration over step length, rounded)."""
        return int(round(self.duration_s / self.step_length_s))
