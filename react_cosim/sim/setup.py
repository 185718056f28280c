"""What the sim host prepares for an episode: the SUMO route file and the episode messages that
hand each ego and RSU process its settings, route and keys. Pure (no libsumo).
"""
from __future__ import annotations

import secrets
from collections.abc import Sequence

from react_cosim.scenario import Actor, Ego, PlannerSettings, RecordSettings, Rsu, Scenario
from react_cosim.scenario import conditions as conditions_mod
from react_cosim.sim.demand import VTYPE_PARAMS, background_departures
from react_cosim.wire import auth, messages, signing
from react_cosim.world import network, routing
from react_cosim.world.seeds import rng_for


def routes_xml(scenario: Scenario, seed: int, cond, trips: Sequence[tuple[str, float, list[str]]] = ()) -> str:
    """SUMO route file of one episode: vehicle types, background demand (the flows' vehicles, and
    ``trips``: ``(id, departure s, edges)`` from ``demand.random_trips``), actors and egos.

    Every vehicle here keeps SUMO's insertion checks (``insertionChecks="all"``).
    """
    rows = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>"]
    for name, (length, width, vmax, acc, dec, edec, gap, shape) in VTYPE_PARAMS.items():
        decel = min(dec, cond.background_decel_mps2) if name != "ego" else dec
        color = ' color="220,30,30"' if name == "ego" else ""
        if name in ("van", "truck"):
            color += ' speedFactor="1.0" speedDev="0"'  # professional drivers keep to the limit
        rows.append(f'    <vType id="{name}" length="{length}" width="{width}" maxSpeed="{vmax}" accel="{acc}" '
                    f'decel="{decel}" emergencyDecel="{edec}" minGap="{gap}" guiShape="{shape}"{color}/>')
    for a in scenario.actors:  # an actor with a driver of its own gets a type of its own
        if _own_driver(a):
            rows.append(_own_vtype(a, cond))
    for f in scenario.flows:
        rows.append(f'    <route id="route_{f.flow_id}" edges="{" ".join(f.route)}"/>')
    for a in scenario.actors:
        rows.append(f'    <route id="route_{a.actor_id}" edges="{" ".join(a.route)}"/>')
    for e in scenario.egos:
        rows.append(f'    <route id="route_{e.ego_id}" edges="{" ".join(e.route)}"/>')
    vehicles = []
    for d in background_departures(scenario, seed, scenario.step_length_s):
        vehicles.append((d.depart_s, f'    <vehicle id="{d.vehicle_id}" type="{d.vtype}" route="route_{d.flow_id}" '
                         f'depart="{d.depart_s!r}" departLane="{d.depart_lane}" departSpeed="max" insertionChecks="all"/>'))
    for vid, depart_s, edges in trips:
        vehicles.append((depart_s, f'    <vehicle id="{vid}" type="passenger" depart="{depart_s!r}" departLane="best" '
                         f'departSpeed="max" insertionChecks="all"><route edges="{" ".join(edges)}"/></vehicle>'))
    for a in scenario.actors:
        vehicles.append((a.depart_s, f'    <vehicle id="{a.actor_id}" type="{_actor_vtype(a)}" route="route_{a.actor_id}" '
                         f'depart="{a.depart_s!r}" departLane="{a.depart_lane}" departPos="{a.depart_pos_m!r}" '
                         f'departSpeed="{a.depart_speed_mps!r}"{_speed_factor(a.speed_factor)} insertionChecks="all" '
                         'color="60,60,200"/>'))
    for e in scenario.egos:
        vehicles.append((e.depart_s, f'    <vehicle id="{e.ego_id}" type="ego" route="route_{e.ego_id}" '
                         f'depart="{e.depart_s!r}" departLane="{e.depart_lane}" departPos="{e.depart_pos_m!r}" '
                         f'departSpeed="{e.depart_speed_mps!r}" insertionChecks="all"/>'))
    vehicles.sort(key=lambda v: v[0])
    rows.extend(v[1] for v in vehicles)
    rows.append("</routes>")
    return "\n".join(rows) + "\n"


def _own_driver(a: Actor) -> bool:
    """Whether an actor sets a driver of its own (tau_s, action_step_s or max_decel_mps2)."""
    return a.tau_s is not None or a.action_step_s is not None or a.max_decel_mps2 is not None


def _actor_vtype(a: Actor) -> str:
    """The vehicle type an actor drives: its own (``_own_vtype``) when it sets a driver of its own."""
    return f"actor_{a.actor_id}" if _own_driver(a) else a.vtype


def _own_vtype(a: Actor, cond) -> str:
    """The ``vType`` of an actor with a driver of its own: its type's parameters, with SUMO's ``tau``
    (its time headway, s), ``actionStepLength`` (how often it decides, s) and ``decel`` and
    ``emergencyDecel`` (its braking limit, m/s^2) where the actor sets them."""
    length, width, vmax, acc, dec, edec, gap, shape = VTYPE_PARAMS[a.vtype]
    dec = min(dec, cond.background_decel_mps2)
    if a.max_decel_mps2 is not None:
        dec = edec = a.max_decel_mps2
    extra = (f' tau="{a.tau_s!r}"' if a.tau_s is not None else "") + (
        f' actionStepLength="{a.action_step_s!r}"' if a.action_step_s is not None else "")
    if a.vtype in ("van", "truck"):
        extra += ' speedFactor="1.0" speedDev="0"'
    return (f'    <vType id="{_actor_vtype(a)}" length="{length}" width="{width}" maxSpeed="{vmax}" accel="{acc}" '
            f'decel="{dec!r}" emergencyDecel="{edec!r}" minGap="{gap}" guiShape="{shape}"{extra}/>')


def _speed_factor(factor: float | None) -> str:
    """A vehicle's ``speedFactor`` attribute (its speed as a share of the lanes' limits), or nothing for its type's."""
    return "" if factor is None else f' speedFactor="{factor!r}"'


def rsu_key_seed(rsu) -> bytes:
    """A signing key seed for one run of this RSU: from its key file, else 32 random bytes
    (results do not depend on the keys, only on which alerts verify)."""
    if rsu.key_file is not None:
        return signing.private_seed_of(signing.load_private_key_file(rsu.key_file))
    return secrets.token_bytes(32)


def trusted_rsu_names(scenario: Scenario) -> list[str]:
    """The RSUs whose keys the egos trust (``v2x.trusted``, by default all)."""
    return list(scenario.trusted_rsus) if scenario.trusted_rsus is not None else [r.rsu_id for r in scenario.rsus]


def credentials(scenario: Scenario, run_id: str) -> dict[tuple[str, str], auth.Credentials]:
    """Every participant's credentials for one run: a fresh secret each, the RSUs' signing key
    seeds, and for the egos the public keys of the trusted RSUs. They never travel on the bus."""
    seeds = {r.rsu_id: rsu_key_seed(r) for r in scenario.rsus}
    trusted = {n: signing.public_hex(signing.private_key(seeds[n])) for n in trusted_rsu_names(scenario)}
    out = {("rsu", r.rsu_id): auth.Credentials(run_id, "rsu", r.rsu_id, auth.new_secret_hex(), seeds[r.rsu_id].hex())
           for r in scenario.rsus}
    out.update({("ego", e.ego_id): auth.Credentials(run_id, "ego", e.ego_id, auth.new_secret_hex(), trusted_keys=trusted)
                for e in scenario.egos})
    return out


def route_offsets(scenario: Scenario, route: tuple[str, ...]) -> list[list]:
    """``[[edge, offset_m], ...]``: arc length (m) from the route start to each edge's start,
    counting the junction between consecutive edges as the straight gap between their lanes."""
    net = network.load(network.network_path(scenario.network))
    return [[e, round(off, 3)] for e, off in zip(route, routing.edge_offsets_m(net, route))]


def rsu_episode_message(scenario: Scenario, rsu: Rsu, seed: int) -> messages.RsuEpisode:
    """The ``rsu_episode`` message: the RSU's settings (its signing key comes with its
    credentials, never in a message; see docs/protocol.md)."""
    return messages.RsuEpisode(rsu=rsu, seed=seed, step_length_s=scenario.step_length_s)


def episode_message(scenario: Scenario, ego: Ego, seed: int, planner: PlannerSettings,
                    dump_dir: str | None = None, record: RecordSettings | None = None, dump_every: int = 5,
                    video: dict | None = None) -> messages.EgoEpisode:
    """The ``episode`` message for one ego: its planner settings (the scenario's with the run's
    overrides applied), this seed's driver noise, its route (for alert validation) and the
    validation settings (the trusted RSU keys come with its credentials); ``record`` makes the ego write its REACT queries as
    training samples (``react-cosim dataset``); ``dump_dir`` and ``dump_every`` ask for annotated
    BEV dumps every ``dump_every`` steps, ``video`` (``{path, format}``) for an episode video."""
    cond = conditions_mod.get(scenario.conditions)
    driver = cond.sample_driver(rng_for(seed, f"driver:{ego.ego_id}"))
    return messages.EgoEpisode(ego_id=ego.ego_id, seed=seed, step_length_s=scenario.step_length_s,
                            sensing_range_m=cond.sensing_range_m, planner=planner, record=record,
                            driver={"reaction_time_s": driver.reaction_time_s,
                                    "brake_limit_mps2": driver.brake_limit_mps2,
                                    "accel_noise_std_mps2": driver.accel_noise_std_mps2},
                            route=route_offsets(scenario, ego.route),
                            v2x=scenario.v2x, scenario=scenario.name, network=str(scenario.network),
                            buildings=str(scenario.buildings) if scenario.buildings else None, dump_dir=dump_dir,
                            dump_every=int(dump_every), video=video)
