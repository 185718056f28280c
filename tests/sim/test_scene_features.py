"""The scenario features of issue 28's benchmark scenes: an incident whose vehicles drive away when
it clears, a channel that loses termination DENMs, and actors with a driver of their own."""
from dataclasses import replace

from conftest import ROOT
from test_crash_engine import STALLED, _engine, _run

from react_cosim import scenario
from react_cosim.scenario import ChannelSettings, conditions
from react_cosim.sim import setup
from react_cosim.sim.channel import Channel
from react_cosim.sim.modes import LC_SUMO_DEFAULT, SPEED_ALL_CHECKS
from react_cosim.wire import denm, signing


def test_a_cleared_incident_with_drive_away_hands_its_vehicle_back_to_sumo(tiny_net):
    sim, crash = _engine(tiny_net, replace(STALLED, clearance="drive_away"))
    _run(sim, crash, 11)  # triggered at 1.0
    crash.before_step(3.0, set(sim.vehicle_ids()))  # 1.0 + duration 2.0: cleared
    assert ("remove", "inc_s_stalled") not in sim.commands and "inc_s_stalled" in sim.vehicle_ids()
    assert sim.commands[-4:-1] == [("set_speed_mode", "inc_s_stalled", int(SPEED_ALL_CHECKS)),
                                   ("set_lane_change_mode", "inc_s_stalled", LC_SUMO_DEFAULT),
                                   ("release_speed", "inc_s_stalled")]
    assert crash.active_hazards() == [] and "inc_s_stalled" not in crash.wreck_release_s
    n = len(sim.commands)
    crash.before_step(3.1, set(sim.vehicle_ids()))  # no longer held at 0 m/s
    assert sim.commands[n:] == []


def test_the_default_clearance_still_removes_the_wreck(tiny_net):
    sim, crash = _engine(tiny_net, STALLED)
    assert STALLED.clearance == "remove"
    _run(sim, crash, 11)
    crash.before_step(3.0, set(sim.vehicle_ids()))
    assert ("remove", "inc_s_stalled") in sim.commands


def _denm(key, termination: bool, seq: int) -> bytes:
    body = {"station_id": 1000, "sequence": seq, "signer": "rsu0", "cause": denm.CAUSE_STATIONARY_VEHICLE,
            "sub_cause": 0, "event_x_m": 10.0, "event_y_m": 0.0, "event_z_m": 0.0, "x_h_m": 0.0, "y_h_m": 0.0,
            "z_h_m": 0.0, "edge": "e0", "lane_index": 0, "lane_pos_m": 10.0, "detection_time_s": 1.0,
            "reference_time_s": 1.0, "generation_time_s": 1.0, "t_h_s": 0.0, "validity_s": 10.0,
            "relevance_distance_m": 800.0, "traffic_direction_rad": 0.0, "termination": termination}
    return denm.sign_and_encode(body, key.sign)


def _fates(spec: ChannelSettings, payloads: list[bytes], seed: int = 3) -> list[bool]:
    ch = Channel(spec, seed)
    return [ch.transmit(0.1 * i, "rsu0", "ego0", 10.0, 500.0, p) for i, p in enumerate(payloads)]


def test_termination_loss_drops_terminations_only_and_leaves_other_messages_as_they_were():
    key = signing.private_key(bytes(range(32)))
    payloads = [_denm(key, i % 5 == 4, i) for i in range(60)]
    lossy = ChannelSettings(loss_p=0.3)
    before = _fates(lossy, payloads)
    after = _fates(replace(lossy, termination_loss_p=1.0), payloads)
    for i, (b, a) in enumerate(zip(before, after)):
        assert a == (b and i % 5 != 4), i  # every termination lost; every other message meets the same fate
    some = _fates(replace(lossy, loss_p=0.0, termination_loss_p=0.5), payloads)
    terms = [ok for i, ok in enumerate(some) if i % 5 == 4]
    assert all(ok for i, ok in enumerate(some) if i % 5 != 4) and 0 < sum(terms) < len(terms)
    assert some == _fates(replace(lossy, loss_p=0.0, termination_loss_p=0.5), payloads)  # seeded


def test_an_actor_with_a_driver_of_its_own_gets_a_vehicle_type_of_its_own():
    sc = scenario.load(ROOT / "scenarios" / "highway_wreck_ahead_with_tailgater.yaml")
    xml = setup.routes_xml(sc, 0, conditions.get(sc.conditions))
    assert '<vType id="actor_tail0" ' in xml and 'tau="0.4"' in xml and 'decel="4.0" emergencyDecel="4.0"' in xml
    assert '<vehicle id="tail0" type="actor_tail0"' in xml and '<vehicle id="truck0" type="truck"' in xml
    plain = scenario.load(ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml")
    assert "actor_" not in setup.routes_xml(plain, 0, conditions.get(plain.conditions))
