"""DENM codec and signing, alert validation by reason, fuzzing, channel model, RSU detection."""
import base64
import json
import random
import tracemalloc

import numpy as np
import pytest

from react_cosim.rsu.detector import Detector
from react_cosim.scenario.settings import ChannelSettings, DetectionSettings, V2xSettings
from react_cosim.sim.channel import Channel
from react_cosim.vehicle.v2x import AlertValidator, RoutePosition
from react_cosim.wire import denm, signing
from react_cosim.wire.rows import RSU_VEHICLE_FIELDS, make_row

KEY = signing.private_key(signing.derive_private_seed("test:rsu0"))
OTHER = signing.private_key(signing.derive_private_seed("test:rogue"))


def body(**kw):
    b = {"station_id": 1000, "sequence": 1, "signer": "rsu0", "cause": 2, "sub_cause": 0,
         "event_x_m": 100.0, "event_y_m": 0.0, "event_z_m": 0.0, "x_h_m": 1.0, "y_h_m": 2.0, "z_h_m": -6.0,
         "edge": "e1", "lane_index": 0, "lane_pos_m": 50.0, "detection_time_s": 10.0, "reference_time_s": 10.0,
         "generation_time_s": 10.0, "t_h_s": 0.0, "validity_s": 10.0, "relevance_distance_m": 500.0,
         "traffic_direction_rad": 0.0, "termination": False}
    b.update(kw)
    return b


def signed(b, key=KEY):
    return denm.encode(b, signing.sign(key, denm.canonical(b)))


def validator():
    route = RoutePosition([["e0", 0.0], ["e1", 60.0], ["e2", 200.0]])
    return AlertValidator({"rsu0": signing.public_hex(KEY)}, route, V2xSettings(max_age_s=1.0, delta_t_s=5.0,
                                                                                         lookahead_m=400.0))


def ingest(v, payload, t=10.2, ego=(20.0, 0.0), pos=20.0, idx=0):
    return v.ingest(payload, t, ego, pos, idx)


def test_round_trip_and_signature():
    b = body()
    got, sig, signed_bytes = denm.decode(signed(b))
    assert got == b
    assert signed_bytes == denm.canonical(got)  # the body in the payload is its canonical form: serialised once
    assert signing.verify(KEY.public_key(), sig, signed_bytes)
    assert not signing.verify(KEY.public_key(), sig, denm.canonical(dict(got, event_x_m=101.0)))
    assert signed(b) == signed(b)  # Ed25519 is deterministic
    assert denm.sign_and_encode(b, KEY.sign) == signed(b)


def test_alerts_are_bytes_end_to_end():
    """A DENM is bytes: text (even the same JSON) is malformed, and a payload whose body is laid out
    otherwise than it was signed fails its signature check."""
    with pytest.raises(denm.DenmError):
        denm.decode(signed(body()).decode("utf-8"))
    b = body()
    reordered = b'{"schema":1,"type":"denm","body":' + json.dumps(b, separators=(",", ":")).encode()
    sig = signing.sign(KEY, denm.canonical(b))
    alert = denm.decode(reordered + b',"sig":"' + base64.b64encode(sig) + b'"}')
    assert alert.body == b and not signing.verify(KEY.public_key(), alert.signature, alert.signed)


def test_one_list_of_rejection_reasons():
    """The validator counts, the plan message carries and the results columns show one list."""
    from react_cosim.vehicle import v2x
    from react_cosim.wire import rows

    assert v2x.REASONS is denm.REJECTION_REASONS and rows.ALERT_REASONS is denm.REJECTION_REASONS
    v = validator()
    assert tuple(v.rejected) == denm.REJECTION_REASONS
    rows.check_v2x_stats(v.stats())


def test_rsu_frame():
    x, y, z = denm.rsu_frame((10.0, 0.0), 0.0, (0.0, 0.0), 6.0, 0.0)
    assert (x, y, z) == pytest.approx((10.0, 0.0, -6.0))
    x, y, _ = denm.rsu_frame((0.0, -5.0), 0.0, (0.0, 0.0), 0.0, 0.0)  # 5 m to the right
    assert (x, y) == pytest.approx((0.0, 5.0))


def test_each_rejection_reason():
    v = validator()
    assert ingest(v, signed(body())) == "accepted"
    assert ingest(v, signed(body())) == "replay"
    assert ingest(v, b"{nope") == "malformed"
    assert ingest(v, signed(body(generation_time_s=2.0, reference_time_s=2.0))) == "stale"
    assert ingest(v, signed(body(event_x_m=5000.0, reference_time_s=10.1))) == "out_of_area"
    assert ingest(v, signed(body(signer="rogue", reference_time_s=10.1), OTHER)) == "unknown_key"
    assert ingest(v, signed(body(reference_time_s=10.1), OTHER)) == "bad_signature"
    assert ingest(v, signed(body(edge="elsewhere", reference_time_s=10.2))) == "not_ahead"
    assert ingest(v, signed(body(edge="e0", lane_pos_m=1.0, reference_time_s=10.3))) == "not_ahead"  # behind
    assert ingest(v, signed(body(reference_time_s=10.4, t_h_s=20.0))) == "outdated"
    assert v.hazards and v.first_valid_t_s == pytest.approx(10.2)
    assert ingest(v, signed(body(reference_time_s=10.5, termination=True))) == "terminated"
    assert not v.hazards
    assert v.rejected == {"malformed": 1, "stale": 1, "out_of_area": 1, "unknown_key": 1, "bad_signature": 1,
                          "replay": 1, "not_ahead": 2, "outdated": 1, "own_vehicle": 0}


def test_event_off_route_matched_by_path():
    v = validator()
    path = np.array([[20.0, 0.0], [200.0, 0.0]])
    ok = v.ingest(signed(body(edge=":junction")), 10.2, (20.0, 0.0), 20.0, 0, path)
    assert ok == "accepted"
    off = v.ingest(signed(body(edge=":junction", event_y_m=30.0, reference_time_s=10.1)), 10.2, (20.0, 0.0), 20.0, 0, path)
    assert off == "not_ahead"


def test_fuzz_ten_thousand_payloads_all_rejected_memory_bounded():
    rng = random.Random(1)
    v = validator()
    good = signed(body())
    tracemalloc.start()
    base, _ = tracemalloc.get_traced_memory()
    results = []
    for i in range(10000):
        kind = i % 5
        if kind == 0:
            p = bytes(rng.randrange(256) for _ in range(rng.randint(0, 300)))
        elif kind == 1:
            b = bytearray(good)
            while bytes(b) == good:  # flipping the same bit twice would give back the genuine alert
                for _ in range(rng.randint(1, 8)):
                    b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            p = bytes(b)
        elif kind == 2:
            p = good[: rng.randint(0, len(good) - 1)]
        elif kind == 3:
            bb = body(reference_time_s=rng.random())
            key = rng.choice(list(bb))
            bb[key] = rng.choice([None, "x", [], {}, True, 1e309 if False else -1, "9" * 50])
            p = denm.encode(bb, b"\0" * 64) if rng.random() < 0.5 else str(bb).encode()
        else:
            p = b'{"schema":1,"type":"denm","body":"' + b"A" * rng.randint(1000, 2_000_000) + b'"}'
        results.append(ingest(v, p))
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    assert "accepted" not in results and "terminated" not in results
    assert sum(v.rejected.values()) == 10000
    assert peak < 50_000_000
    assert len(v._seen) <= 4096


def test_channel_loss_range_and_determinism():
    def run(spec, seed=0, dist=10.0):
        ch = Channel(spec, seed)
        for k in range(2000):
            ch.transmit(k * 0.1, "rsu0", "ego0", dist, 300.0, b"x")
        ch.due(1e9)
        return ch.totals()
    assert run(ChannelSettings())["delivered"] == 2000
    assert run(ChannelSettings(loss_p=1.0))["delivered"] == 0
    t = run(ChannelSettings(loss_p=0.3))
    assert 0.6 <= t["delivered"] / t["sent"] <= 0.8
    assert run(ChannelSettings(), dist=400.0)["out_of_range"] == 2000
    assert run(ChannelSettings(loss_p=0.3), seed=4) == run(ChannelSettings(loss_p=0.3), seed=4)
    ge = run(ChannelSettings(loss_model="gilbert_elliott", ge_loss_bad=1.0))
    assert 0 < ge["lost"] < ge["sent"]


def test_gilbert_elliott_losses_are_bursty():
    ch = Channel(ChannelSettings(loss_model="gilbert_elliott", ge_p_good_to_bad=0.05, ge_p_bad_to_good=0.2,
                             ge_loss_bad=1.0), 0)
    outcome = [ch.transmit(k, "a", "b", 1.0, 10.0, b"x") for k in range(5000)]
    ch.due(1e9)
    losses = [not o for o in outcome]
    p = sum(losses) / len(losses)
    after_loss = sum(1 for a, b in zip(losses, losses[1:]) if a and b) / max(1, sum(losses[:-1]))
    assert after_loss > p + 0.3  # a loss makes the next loss much more likely than average


def test_channel_delivers_in_time_order():
    ch = Channel(ChannelSettings(latency_s=0.05, jitter_s=0.0), 0)
    ch.transmit(1.0, "rsu0", "ego0", 1.0, 10.0, b"a")
    assert ch.due(1.0) == {}
    assert ch.due(1.1) == {"ego0": [b"a"]}
    ch.transmit(2.0, "rsu0", "ego0", 1.0, 10.0, b"b")
    assert ch.due(3.0, receivers=set()) == {}                  # the receiver has left: not delivered
    assert ch.totals() == {"sent": 2, "out_of_range": 0, "lost": 0, "delivered": 1, "undelivered": 1,
                           "latency_s_mean": 0.05}


def _row(vid, x, speed, lane="e1_0", pos=None, tls=(None, None)):
    return make_row(RSU_VEHICLE_FIELDS, (vid, x, 0.0, 0.0, 4.6, 1.8, speed, "e1", 0, pos if pos is not None else x,
                                         tls[0], tls[1], lane, None, None, 100.0))


def test_detector_collision_stationary_explanations_and_end():
    det = Detector(DetectionSettings(stationary_delay_s=2.0), np.random.default_rng(0), 0.1)
    det.update(0.0, [_row("a", 50, 0.0), _row("b", 45, 0.0)], [["a", "b"]])
    assert [(e.cause, e.vehicles) for e in det.events] == [(2, {"a", "b"})]
    assert det.due(0.0, 0.5)[0][1] is False
    # stalled car alone: reported after 2 s; the car queued behind it and a car at a red light are not
    det2 = Detector(DetectionSettings(stationary_delay_s=2.0), np.random.default_rng(0), 0.1)
    for k in range(31):
        t = k * 0.1
        det2.update(t, [_row("stall", 100, 0.0), _row("queued", 93, 0.0),
                        _row("red", 30, 0.0, lane="e9_0", tls=(5.0, "r"))], [])
        det2.due(t, 0.5)
    assert [(e.cause, e.vehicles) for e in det2.events] == [(94, {"stall"})]
    assert det2.events[0].detection_time_s == pytest.approx(2.0)
    det2.update(3.2, [], [])
    det2.update(4.4, [], [])
    sent = det2.due(4.4, 0.5)
    assert sent and sent[0][1] is True  # termination once the vehicle is gone


def test_detector_misses_and_delay():
    det = Detector(DetectionSettings(delay_s=1.0, miss_prob=0.0), np.random.default_rng(0), 0.1)
    det.update(0.0, [_row("a", 50, 0.0), _row("b", 45, 0.0)], [["a", "b"]])
    det.update(0.5, [_row("a", 50, 0.0), _row("b", 45, 0.0)], [])
    assert det.due(0.5, 0.5) == []
    det.update(1.0, [_row("a", 50, 0.0), _row("b", 45, 0.0)], [])
    assert len(det.due(1.0, 0.5)) == 1
    miss = Detector(DetectionSettings(miss_prob=1.0), np.random.default_rng(0), 0.1)
    miss.update(0.0, [_row("a", 50, 0.0), _row("b", 45, 0.0)], [["a", "b"]])
    assert miss.due(0.0, 0.5) == []


def test_conflict_prediction_flags_crossing_runner_not_a_car_braking_for_red():
    det = Detector(DetectionSettings(conflict_ttc_s=3.0), np.random.default_rng(0), 0.1)
    east = make_row(RSU_VEHICLE_FIELDS, ("e", 0.0, 0.0, 0.0, 4.6, 1.8, 10.0, "w2c", 0, 0.0, None, None, "w2c_0",
                                         None, None, 100.0))
    north = make_row(RSU_VEHICLE_FIELDS, ("n", 20.0, -20.0, np.pi / 2, 4.6, 1.8, 10.0, "s2c", 0, 0.0, 10.0, "r",
                                          "s2c_0", None, None, 100.0))  # cannot stop
    det.update(0.0, [east, north], [])
    assert [e.cause for e in det.events] == [97] and 0 < det.events[0].t_h_s <= 3.0
    det2 = Detector(DetectionSettings(conflict_ttc_s=3.0), np.random.default_rng(0), 0.1)
    gentle = {**north, "tls_dist_m": 60.0}  # 10 m/s, 60 m before a red light: can stop gently
    det2.update(0.0, [east, gentle], [])
    assert det2.events == []


def test_two_rsus_reporting_one_event_are_one_hazard():
    """Reports of one crash from two trusted RSUs are one event (the first accepted kept); another
    cause, a place farther than SAME_EVENT_M, or a second event of the same RSU stay apart."""
    key_b = signing.private_key(signing.derive_private_seed("test:rsu1"))
    route = RoutePosition([["e0", 0.0], ["e1", 60.0], ["e2", 200.0]])
    v = AlertValidator({"rsu0": signing.public_hex(KEY), "rsu1": signing.public_hex(key_b)}, route,
                       V2xSettings(max_age_s=1.0, delta_t_s=5.0, lookahead_m=400.0))
    assert ingest(v, signed(body())) == "accepted"
    assert ingest(v, signed(body(station_id=1001, signer="rsu1", event_x_m=104.0), key_b)) == "accepted"
    assert len(v.hazards) == 2 and [b["station_id"] for b in v.events()] == [1000]
    assert ingest(v, signed(body(station_id=1001, signer="rsu1", sequence=2, cause=94, event_x_m=104.0), key_b)) == "accepted"
    assert ingest(v, signed(body(sequence=3, event_x_m=103.0))) == "accepted"  # rsu0's own second event
    assert ingest(v, signed(body(station_id=1001, signer="rsu1", sequence=4, event_x_m=130.0), key_b)) == "accepted"
    kept = [(b["station_id"], b["sequence"]) for b in v.events()]
    assert kept == [(1000, 1), (1001, 2), (1000, 3), (1001, 4)]


def _stop_then_drive(det, vid="car", stop_s=1.0, drive_s=1.0, dt=0.1):
    """Feed ``det`` one vehicle standing for ``stop_s`` then driving at 5 m/s for ``drive_s``;
    return [(t_s, [(sequence, termination), ...])] of what was due each step."""
    sent, x = [], 100.0
    for k in range(int(round((stop_s + drive_s) / dt)) + 1):
        t = round(k * dt, 6)
        speed = 0.0 if t < stop_s - 1e-9 else 5.0
        x += speed * dt
        det.update(t, [_row(vid, x, speed)], [])
        sent.append((t, [(e.sequence, term) for e, term in det.due(t, 0.5)]))
    return sent


def test_a_stop_that_no_crash_follows_is_terminated_once_the_vehicle_drives_again():
    """Issue 26: a vehicle that stood unexplained raised a stationary-vehicle alert that followed it
    down the road, repeated for as long as the RSU sensed it. Once it drives again the event ends,
    one termination goes out and nothing is repeated after it."""
    det = Detector(DetectionSettings(stationary_delay_s=0.3), np.random.default_rng(0), 0.1)
    sent = _stop_then_drive(det, stop_s=1.0, drive_s=2.0)
    first = [t for t, out in sent if (0, False) in out]
    assert first and first[0] == pytest.approx(0.3)  # reported while it stands
    terms = [t for t, out in sent if (0, True) in out]
    assert terms == [pytest.approx(1.0)]  # terminated the step it drives off
    assert all(not out for t, out in sent if t > 1.0 + 1e-9)  # no repetition after the termination
    assert det.events[0].ended and [e.cause for e in det.events] == [denm.CAUSE_STATIONARY_VEHICLE]


def test_a_crash_and_a_stalled_vehicle_are_not_ended_by_the_rule_for_moving_again():
    """A wreck (accident) keeps its event whatever speed SUMO reports for a vehicle that joins it,
    and a stalled vehicle that keeps standing is repeated for as long as it stands."""
    det = Detector(DetectionSettings(stationary_delay_s=0.3), np.random.default_rng(0), 0.1)
    det.update(0.0, [_row("a", 50, 3.0), _row("b", 45, 3.0)], [["a", "b"]])  # struck while still rolling
    det.update(0.1, [_row("a", 50.3, 3.0), _row("b", 45.3, 3.0)], [])
    assert not det.events[0].ended and det.events[0].cause == denm.CAUSE_ACCIDENT
    stall = Detector(DetectionSettings(stationary_delay_s=0.3), np.random.default_rng(0), 0.1)
    reports = 0
    for k in range(101):
        stall.update(k * 0.1, [_row("s", 100, 0.0)], [])
        reports += sum(1 for _, term in stall.due(k * 0.1, 0.5) if not term)
    assert not stall.events[0].ended and reports == 20  # every 0.5 s from 0.3 s to 10 s


def test_the_ego_drops_a_stationary_vehicle_alert_about_itself():
    """Issue 26: the RSU reported the stopped ego as a stationary vehicle; the ego accepted it (the
    event's upstream end lies within the behind margin), braked for it, stayed still, and so kept
    the alert alive for good. An alert placed on the ego's own footprint is dropped as
    ``own_vehicle``; the same alert one car length ahead, or an accident there, is not."""
    v = validator()
    ego_box = (20.0, 0.0, 0.0, 4.6, 1.8)  # centre at x = 20, front bumper at 22.3 (route position 22.3)
    own = body(cause=denm.CAUSE_STATIONARY_VEHICLE, edge="e0", lane_pos_m=17.7, event_x_m=20.0, event_y_m=0.3)
    assert v.ingest(signed(own), 10.2, (20.0, 0.0), 22.3, 0, None, ego_box) == "own_vehicle"
    assert v.ingest(signed(dict(own, reference_time_s=10.1)), 10.2, (20.0, 0.0), 22.3, 0) == "accepted"  # the old path
    v2 = validator()
    ahead = body(cause=denm.CAUSE_STATIONARY_VEHICLE, edge="e0", lane_pos_m=23.5, event_x_m=25.8, event_y_m=0.0)
    assert v2.ingest(signed(ahead), 10.2, (20.0, 0.0), 22.3, 0, None, ego_box) == "accepted"
    crash = body(sequence=2, edge="e0", lane_pos_m=17.7, event_x_m=20.0, event_y_m=0.0)
    assert v2.ingest(signed(crash), 10.2, (20.0, 0.0), 22.3, 0, None, ego_box) == "accepted"
    assert v.rejected["own_vehicle"] == 1 and v2.rejected["own_vehicle"] == 0


def test_an_ended_alert_stops_acting_in_the_ego():
    """The hazard the planners see goes with the RSU's termination, or, when the termination is
    lost, once its validity has run out after the last report."""
    v = validator()
    assert ingest(v, signed(body(cause=denm.CAUSE_STATIONARY_VEHICLE))) == "accepted" and v.events()
    assert ingest(v, signed(body(cause=denm.CAUSE_STATIONARY_VEHICLE, reference_time_s=10.5, generation_time_s=10.5,
                                 termination=True)), t=10.6) == "terminated"
    assert v.events() == []
    lost = validator()
    assert ingest(lost, signed(body(cause=denm.CAUSE_STATIONARY_VEHICLE))) == "accepted"
    lost.expire(19.9)
    assert lost.events()
    lost.expire(20.1)  # reference time 10 s + validity 10 s
    assert lost.events() == []


def _station(**detection):
    from react_cosim.rsu.station import Station
    from react_cosim.scenario import Rsu
    from react_cosim.wire.auth import Credentials
    from react_cosim.wire.messages import RsuEpisode

    rsu = Rsu(rsu_id="rsu0", station_id=1000, x_m=100.0, y_m=8.0, height_m=6.0, heading_rad=0.0, repeat_interval_s=0.5,
              validity_s=10.0, relevance_distance_m=500.0, detection=DetectionSettings(**detection))
    msg = RsuEpisode(rsu=rsu, seed=0, step_length_s=0.1)
    creds = Credentials("run", "rsu", "rsu0", "00" * 32, key_seed_hex=signing.derive_private_seed("test:rsu0").hex())
    return Station(msg, creds)


def _obs(t_s, vehicles):
    from react_cosim.wire.messages import RsuObs

    return RsuObs(rsu_id="rsu0", seed=0, step=int(round(t_s * 10)), t_s=t_s, vehicles=vehicles, collisions=[])


def test_station_to_ego_a_false_stationary_alert_ends_and_the_hazard_goes():
    """End to end with hand-placed states: a car ahead of the ego stands 1 s (the RSU reports it),
    then drives away at 5 m/s. The station sends a signed termination; the ego's hazard goes at
    once and later steps bring no new report of it. Before the fix the alert followed the car and
    the ego kept a hazard for as long as the RSU sensed the car."""
    st, v = _station(stationary_delay_s=0.3), validator()
    x, kinds = 100.0, []
    for k in range(31):
        t = round(k * 0.1, 6)
        speed = 0.0 if t < 1.0 else 5.0
        x += speed * 0.1
        for payload in st.step(_obs(t, [_row("car", x, speed)])):
            kinds.append(v.ingest(payload, t, (20.0, 0.0), 20.0, 0, None, (20.0, 0.0, 0.0, 4.6, 1.8)))
        if t >= 1.0:
            assert v.events() == [], t
    assert kinds == ["accepted", "accepted", "terminated"]  # at 0.3 s, 0.8 s, then the termination at 1.0 s


def test_station_a_predicted_conflict_that_no_crash_follows_is_terminated():
    """A collision risk (cause 97) between two crossing cars that then pass each other ends 2 s past
    its predicted time: one termination, then silence."""
    st = _station(conflict_ttc_s=3.0)
    sent = []
    for k in range(60):
        t = round(k * 0.1, 6)
        east = make_row(RSU_VEHICLE_FIELDS, ("e", 80.0 + 10.0 * t, 0.0, 0.0, 4.6, 1.8, 10.0, "w2c", 0, 10.0 * t, None, None,
                                             "w2c_0", None, None, 100.0))
        north = make_row(RSU_VEHICLE_FIELDS, ("n", 100.0, -20.0 + 10.0 * t, np.pi / 2, 4.6, 1.8, 10.0, "s2c", 0, 10.0 * t,
                                              None, None, "s2c_0", None, None, 100.0))
        for payload in st.step(_obs(t, [east, north])):
            b = denm.decode(payload).body
            sent.append((t, b["cause"], b["termination"]))
    assert sent[0][1:] == (denm.CAUSE_COLLISION_RISK, False)
    terms = [t for t, _, term in sent if term]
    assert len(terms) == 1 and sent[-1][2] is True  # nothing after the termination
    assert terms[0] == pytest.approx(sent[0][0] + 2.0 + 2.0, abs=0.15)  # t_h = 2 s, plus the 2 s grace


def test_an_update_that_arrives_after_its_termination_does_not_bring_the_hazard_back():
    """With a large jitter a repetition sent before the termination can arrive after it; it is
    dropped (``replay``) instead of reviving the ended hazard until its validity runs out. A later
    report under the same action id (the 16-bit sequence wrapped) is a new event and counts."""
    v = validator()
    assert ingest(v, signed(body(cause=94))) == "accepted"
    assert ingest(v, signed(body(cause=94, reference_time_s=10.5, termination=True))) == "terminated"
    assert ingest(v, signed(body(cause=94, reference_time_s=10.4))) == "replay" and v.events() == []
    assert ingest(v, signed(body(cause=94, reference_time_s=10.6, generation_time_s=10.6)), t=10.7) == "accepted"


def test_ahead_m_is_computed_once_per_step(monkeypatch):
    """The distance along the route found when an alert is accepted is the one the planner's query
    uses in the same step; the next step (the ego moved) computes it once again."""
    v = validator()
    calls = []
    real = AlertValidator.ahead_m
    monkeypatch.setattr(AlertValidator, "ahead_m", lambda self, *a: calls.append(a[1]) or real(self, *a))
    path = np.array([[20.0, 0.0], [200.0, 0.0]])
    assert v.ingest(signed(body()), 10.2, (20.0, 0.0), 20.0, 0, path) == "accepted"
    (hazard, ahead), = v.hazards_ahead(20.0, 0, path)
    assert hazard["event_x_m"] == 100.0 and ahead == pytest.approx(110.0 - 20.0) and calls == [20.0]
    next_path = path + [1.0, 0.0]
    (_, ahead), = v.hazards_ahead(21.0, 0, next_path)
    assert ahead == pytest.approx(89.0) and calls == [20.0, 21.0]
    v.hazards_ahead(21.0, 0, next_path)
    assert calls == [20.0, 21.0]
