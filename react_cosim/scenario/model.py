"""The scenario schema: frozen dataclasses with units in every name (see ``docs/scenario.md``).

Settings shared with other processes (sim, detection, V2X, channel, planner, VLM) are defined in
``react_cosim.scenario.settings``; this module holds what only the scenario file describes. Every
entity's fields carry their file key, default and limits (``react_cosim.scenario.fields``), read by
``fields.values`` in ``parts`` and ``incidents``, which add the checks against the network and the
other entities. A field without a spec is derived by that reader (an RSU's ``x_m`` from ``at:``).
Field order and names are the resolved record's (``report.provenance``): keep them. Pure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from react_cosim.scenario.conditions import PRESETS as CONDITIONS
from react_cosim.scenario.fields import choice, edge_ids, flag, integer, nested, number, special, text
from react_cosim.scenario.settings import ChannelSettings, DetectionSettings, PlannerSettings, SimSettings, V2xSettings

FAMILIES = ("intersection", "highway", "downtown", "other")
SCHEMA_VERSION = 1
INCIDENT_TYPES = ("stalled_vehicle", "rear_end", "side_impact", "pileup")
DRAWN_TYPES = ("stalled_vehicle", "rear_end", "pileup")  # the types a region may draw (they need no actor)
VTYPES = ("passenger", "van", "truck")
ATTACK_KINDS = ("forged", "unknown_key", "replayed", "stale", "out_of_area", "malformed")
CLEARANCES = ("remove", "drive_away")  # how an incident's vehicles leave when its duration_s is over
DEPART_LANES = ("best", "random", "free")  # a flow's depart lane, when not a lane index

MAX_TIME_S = 86400.0   # no time in a scenario lies beyond a day
MAX_POS_M = 100000.0   # nor a position beyond 100 km
MAX_LANES = 63


def _lane(default: int = 0, *, required: bool = False, key: str | None = None) -> Any:
    """A lane index 0..MAX_LANES (a whole float such as 1.0 refused); the reader checks it against the edge."""
    return integer(default, lo=0, hi=MAX_LANES, strict=True, required=required, key=key)


def _time(default: float | None = 0.0, *, required: bool = False) -> Any:
    """A time 0..MAX_TIME_S (s)."""
    return number(default, lo=0, hi=MAX_TIME_S, required=required)


def _pos(default: float = 0.0, *, required: bool = False) -> Any:
    """A position along an edge 0..MAX_POS_M (m); the reader checks it against the edge's length."""
    return number(default, lo=0, hi=MAX_POS_M, required=required)


@dataclass(frozen=True)
class Flow:
    """Background demand on one route (``demand.flows[i]``): Poisson departures at
    ``vehicles_per_hour`` in ``begin_s..end_s`` (s; ``end_s`` defaults to the scenario's duration);
    ``depart_lane`` best, random, free or a lane index of the route's first edge."""

    flow_id: str = text("", key="id", required=True)
    route: tuple[str, ...] = edge_ids(required=True)
    vehicles_per_hour: float = number(0.0, lo=0, lo_open=True, hi=4000, required=True)
    vtype: str = choice("passenger", VTYPES)
    begin_s: float = _time()
    end_s: float = _time()  # default: the scenario's duration_s
    depart_lane: str = special("best")


@dataclass(frozen=True)
class RandomTrips:
    """Background demand drawn per seed by SUMO's ``randomTrips.py`` and routed by ``duarouter``
    (``demand.random_trips``): ``vehicles_per_hour`` on average in ``begin_s..end_s`` (s, random
    departure times; ``end_s`` defaults to the scenario's duration), origin and destination at least
    ``min_distance_m`` apart, ``fringe_factor`` times likelier to start and end at the network's
    fringe; passenger cars."""

    vehicles_per_hour: float = number(0.0, lo=0, lo_open=True, hi=20000, required=True)
    begin_s: float = _time()
    end_s: float = _time()  # default: the scenario's duration_s
    min_distance_m: float = number(300.0, lo=0, hi=MAX_POS_M)
    fringe_factor: float = number(5.0, lo=1, hi=1000)


@dataclass(frozen=True)
class Actor:
    """A scripted road user with its own route and departure (s, lane, m, m/s)."""

    actor_id: str = text("", key="id", required=True)
    vtype: str = choice("passenger", VTYPES)
    route: tuple[str, ...] = edge_ids(required=True)
    depart_s: float = _time(required=True)
    depart_lane: int = _lane()
    depart_pos_m: float = _pos()
    depart_speed_mps: float = number(0.0, lo=0, hi=70)
    lane_changes: bool = flag(True)
    # its speed as a share of the lanes' limits (SUMO's speedFactor); None: its type's. Left out of the
    # resolved record while None, so scenarios without it keep the config_hash they had before it existed
    speed_factor: float | None = number(None, lo=0.3, hi=1.5, omit_if_default=True)
    # a driver of its own (SUMO's tau and actionStepLength, s): the time headway it keeps and how often
    # it decides (a reaction delay); and its braking limit (m/s^2, SUMO's decel and emergencyDecel:
    # worn brakes). None: its type's. Omitted from the resolved record while None
    tau_s: float | None = number(None, lo=0.1, hi=5, omit_if_default=True)
    action_step_s: float | None = number(None, lo=0.1, hi=2, omit_if_default=True)
    max_decel_mps2: float | None = number(None, lo=1, hi=10, omit_if_default=True)


@dataclass(frozen=True)
class Ego:
    """An ego vehicle: its route, departure (s, lane, m, m/s) and planner settings."""

    ego_id: str = text("", key="id", required=True)
    route: tuple[str, ...] = edge_ids(required=True)
    depart_s: float = _time(required=True)
    depart_lane: int = _lane()
    depart_pos_m: float = _pos()
    depart_speed_mps: float = number(0.0, lo=0, hi=70)
    planner: PlannerSettings = nested(PlannerSettings)


@dataclass(frozen=True)
class Trigger:
    """Either at ``time_s`` (s) or when ``ego`` is ``distance_m`` (m, along its route) from the
    incident; neither: at the start. The reader refuses both at once."""

    time_s: float | None = _time(None)
    ego: str | None = text(None)
    distance_m: float | None = number(None, lo=0, lo_open=True, hi=5000)


@dataclass(frozen=True)
class Occluder:
    """A scripted actor that hides the incident and swerves to ``to_lane`` at ``swerve_distance_m``
    (m) before it."""

    actor: str = text("", required=True)
    swerve_distance_m: float = number(20.0, lo=1, hi=200)
    to_lane: int = _lane(required=True)


@dataclass(frozen=True)
class RouteSpan:
    """``region.route_span``: arc length ``from_m..to_m`` (m) along ``ego``'s route (a file shape;
    the region keeps it as ``span_ego`` and ``span_m``)."""

    ego: str = text("", required=True)
    from_m: float = _pos(required=True)
    to_m: float = _pos(required=True)


@dataclass(frozen=True)
class At:
    """``at: {edge, pos_m, offset_m}``: a map position ``offset_m`` (m, positive: right) from the
    centre of lane 0 of ``edge`` at ``pos_m`` (m) along it (a file shape; the RSU or attacker keeps
    the map position)."""

    edge: str = text("", required=True)
    pos_m: float = _pos(required=True)
    offset_m: float = number(6.0, lo=-100, hi=100)


@dataclass(frozen=True)
class IncidentRegion:
    """Where and how a drawn incident may happen; each seed draws one place, type and trigger distance.

    ``edges``: the candidate edges (a ``route_span`` is resolved to the route's edges it touches);
    ``span_m``: for a route span, the range of arc length along ``span_ego``'s route (m), else None;
    ``pos_m``: the range of position along the drawn edge (m, clipped to the edge); ``lane``: a lane
    index or None (``any``: drawn among the edge's car lanes); ``types``: ``(type, weight)`` pairs;
    ``trigger_distance_m``: the range the trigger distance is drawn from (m); ``reroute``: the ids of
    the egos and actors whose routes are redrawn to pass the drawn edge (shortest paths from each
    one's first edge to the incident's and on to its last); with ``start_on_edge`` they start on the
    drawn edge instead (their depart lane, position and speed kept) and go on to their last edge,
    or with ``straight_on`` too, straight on from it as far as the road goes. ``types``,
    ``trigger_distance_m``, ``span_ego`` and ``span_m`` come from the incident and ``route_span``."""

    edges: tuple[str, ...] = edge_ids()  # or a route_span
    types: tuple[tuple[str, float], ...] = ()
    trigger_distance_m: tuple[float, float] | None = None
    pos_m: tuple[float, float] | None = special(None)  # [low, high] (m) or one number
    lane: int | None = special(0)  # a lane index or 'any' (None)
    span_ego: str | None = None
    span_m: tuple[float, float] | None = None
    reroute: tuple[str, ...] = special(())  # an id or a list of ids
    start_on_edge: bool = flag(False)
    straight_on: bool = flag(False)


@dataclass(frozen=True)
class Incident:
    """A scripted incident at ``edge``/``lane``/``pos_m`` (m) that blocks its lanes for
    ``duration_s`` (s) once triggered. With a ``region``, each seed draws the place, type and
    trigger distance first (``react_cosim.scenario.draw``); until then ``edge`` holds the region's
    first edge and ``pos_m`` the low end of its ``pos_m`` range (0 for a route span). Which keys
    each form takes: ``incidents.SCRIPTED`` and ``incidents.DRAWN``."""

    incident_id: str = text("", key="id", required=True)
    type: str = choice("", INCIDENT_TYPES, required=True)
    trigger: Trigger = special(Trigger(), required=True)
    edge: str = text("", required=True)
    lane: int = _lane()
    pos_m: float = _pos(required=True)
    duration_s: float = number(60.0, lo=0, lo_open=True, hi=MAX_TIME_S, required=True)
    lanes: tuple[int, ...] = special(())  # a pile-up's lanes; () gives (lane,)
    vehicles_per_lane: int = integer(2, lo=1, hi=8, strict=True)
    occluder: Occluder | None = special(None)
    victim: str | None = text(None)
    striker_route: tuple[str, ...] = edge_ids()
    striker_lane: int = _lane()
    striker_depart_pos_m: float = _pos()
    pull_out_ahead_m: float = number(9.0, lo=1, hi=200)
    region: IncidentRegion | None = special(None)
    # once duration_s is over: remove its vehicles, or let them drive away on their route (a
    # breakdown that is fixed). Omitted from the resolved record while remove (the former behaviour)
    clearance: str = choice("remove", CLEARANCES, omit_if_default=True)


@dataclass(frozen=True)
class Rsu:
    """A roadside unit: map position of its antenna (m, from ``position`` or ``at``), sensing and
    radio reach (m), alert timing (s), its key file (relative to the scenario file) and its own
    channel settings (keys given replace the scenario's ``channel``; None: the scenario's).
    ``station_id`` defaults to 1000 + its index in ``rsus``; ``heading_rad`` is read from
    ``heading_deg`` (degrees)."""

    rsu_id: str = text("", key="id", required=True)
    station_id: int = integer(1000, lo=0, hi=2**32 - 1, strict=True)  # default: 1000 + the RSU's index
    x_m: float = 0.0
    y_m: float = 0.0
    height_m: float = number(6.0, lo=0, hi=100)
    heading_rad: float = number(0.0, key="heading_deg", lo=-360, hi=360, convert=math.radians)
    sensing_radius_m: float = number(150.0, lo=0, lo_open=True, hi=2000)
    comm_range_m: float = number(500.0, lo=0, lo_open=True, hi=10000)
    detection: DetectionSettings = nested(DetectionSettings)
    repeat_interval_s: float = number(0.5, lo=0.05, hi=60)
    validity_s: float = number(10.0, lo=0, lo_open=True, hi=3600)
    relevance_distance_m: float = number(800.0, lo=0, lo_open=True, hi=20000)
    key_file: Path | None = special(None)
    channel: ChannelSettings | None = special(None)


@dataclass(frozen=True)
class Attacker:
    """A rogue transmitter at a map position (m, from ``position`` or ``at``) sending forged,
    replayed, stale, out-of-area and malformed alerts (``kinds``) at ``rate_hz`` from ``start_s``."""

    attacker_id: str = text("", key="id", required=True)
    x_m: float = 0.0
    y_m: float = 0.0
    comm_range_m: float = number(500.0, lo=0, lo_open=True, hi=10000)
    rate_hz: float = number(5.0, lo=0, lo_open=True, hi=100)
    kinds: tuple[str, ...] = special(ATTACK_KINDS)  # a non-empty list drawn from ATTACK_KINDS
    start_s: float = _time()


@dataclass(frozen=True)
class Demand:
    """``demand:`` of a scenario file (a file shape): ``flows`` (a list of ``Flow``) and
    ``random_trips`` (``RandomTrips``)."""

    flows: tuple[Flow, ...] = special(())
    random_trips: RandomTrips | None = special(None)


@dataclass(frozen=True)
class ScenarioFile:
    """The top level of a scenario file (a file shape: the loader resolves it into ``Scenario``):
    which keys it takes, which are required, and the defaults of its scalars. ``special`` keys are
    read by the loader (files, seeds, the lists of entities, ``v2x``, ``traffic_lights``)."""

    version: int = special(SCHEMA_VERSION, required=True)  # the integer SCHEMA_VERSION
    name: str = text("", required=True)  # usable as a folder name (loader.SAFE_NAME)
    description: str = text("", allow_empty=True)
    network: str = special("", required=True)  # a .net.xml(.gz), relative to the scenario file
    buildings: str | None = special(None)  # a .poly.xml(.gz), relative to the scenario file
    family: str | None = choice(None, FAMILIES)  # None: from the network's folder
    duration_s: float = number(0.0, lo=0, lo_open=True, hi=3600, required=True)
    step_length_s: float = number(0.1, lo=0, lo_open=True, hi=1.0)
    seeds: str = special("0:20")  # a seed range START:STOP
    conditions: str = choice("clear_noon", tuple(CONDITIONS))
    demand: Any = special(None)  # flows: [Flow, ...], random_trips: RandomTrips
    actors: tuple[Actor, ...] = special(())
    egos: tuple[Ego, ...] = special((), required=True)
    incidents: tuple[Incident, ...] = special(())
    sim: SimSettings = nested(SimSettings)
    rsus: tuple[Rsu, ...] = special(())
    channel: ChannelSettings = nested(ChannelSettings)
    v2x: Any = special(None)  # V2xSettings and trusted: [RSU id, ...]
    attackers: tuple[Attacker, ...] = special(())
    traffic_lights: Any = special(None)  # {traffic light id: program id or off}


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
