"""Wire format (schema 5): every message type round-trips exactly, what does not fit its spec is
refused with a reason, a peer of the old schema is refused in one line, frames are authenticated."""
import dataclasses
import json
import random

import pytest

from react_cosim.scenario import PlannerSettings, RecordSettings, Rsu, V2xSettings
from react_cosim.scenario.settings import DetectionSettings
from react_cosim.wire import auth, keys
from react_cosim.wire import messages as m

V2X = {"accepted": 2, "terminations": 0, "rejected": {"stale": 1}, "first_valid_t_s": 12.5, "active": 1}
REACT = {"calls": 3, "active_steps": 4, "deadline_misses": 0, "wall_ms_sum": 9.5, "wall_ms_max": 4.0, "clipped": 0,
         "format_failures": 0, "answers_without_reasoning": 0, "wall_ms_new": [3.1], "latency_s": 0.1,
         "applied_dxy": [[0.0, -0.5], [1.25, -2.0]]}
EGO = {"x_m": 1.5, "y_m": -2.0, "yaw_rad": 0.25, "speed_mps": 10.0, "accel_mps2": 0.0, "length_m": 4.6, "width_m": 1.8,
       "lane_id": "e0_0", "lane_index": 0, "lane_pos_m": 20.0, "speed_limit_mps": 13.89, "lane_width_m": 3.2,
       "lanes_left": 1, "lanes_right": 0}
CREDS = auth.Credentials("run", "ego", "ego0", "ab" * 32)


def _plan(**over):
    return m.Plan(**{"ego_id": "ego0", "seed": 3, "step": 7, "waypoints": [[0.1, 1.0, 2.0, 3.0], [0.35, 1.5, 2.0, 3.1]],
                     "fused": False, "v2x": dict(V2X), "react": dict(REACT), **over})


def samples():
    """One message of every type."""
    denm_bytes = (b'{"schema":1,"type":"denm"}' + bytes(range(256)), b"", b"\xff\xfe\x00")
    return [
        m.Hello(role="ego", id="ego0", pid=123), m.Ready(role="rsu", id="rsu0", seed=4), m.Alive(role="ego", id="ego0"),
        m.Failed(role="ego", id="ego0", seed=4, reason="planner service gone"),
        m.EgoEpisode(ego_id="ego0", seed=4, step_length_s=0.1, planner=PlannerSettings(name="rule"),
                  driver={"reaction_time_s": 0.5, "brake_limit_mps2": 6.0, "accel_noise_std_mps2": 0.1},
                  sensing_range_m=80.0, route=[["e0", 0.0], ["e1", 101.25]], v2x=V2xSettings(), scenario="s",
                  network="/n.net.xml", buildings=None, dump_dir=None, dump_every=5, video=None,
                  record=RecordSettings(dir="/d")),
        m.Sensor(ego_id="ego0", seed=4, step=9, t_s=0.9, ego=dict(EGO), path=[[1.0, 2.0], [3.0, 4.0]],
                 visible=[{"id": "v", "x_m": 1.0, "y_m": 2.0, "yaw_rad": 0.0, "length_m": 4.0, "width_m": 2.0,
                           "speed_mps": 0.1 + 0.2}],
                 tls={"dist_m": 10.0, "state": "r"}, limits=[{"dist_m": 5.0, "speed_mps": 8.33}], alerts=denm_bytes,
                 route_index=0, route_pos_m=20.0, right_of_way=None),
        _plan(),
        m.RsuEpisode(rsu=Rsu(rsu_id="rsu0", station_id=1001, x_m=5.0, y_m=6.0, detection=DetectionSettings(delay_s=0.5)),
                     seed=4, step_length_s=0.1),
        m.RsuObs(rsu_id="rsu0", seed=4, step=9, t_s=0.9, vehicles=[], collisions=[["a", "b"]]),
        m.RsuOut(rsu_id="rsu0", seed=4, step=9, alerts=denm_bytes[:1]),
        m.End(id="ego0", seed=4, reason="arrived"), m.Shutdown(),
    ]


def test_every_type_has_a_sample_and_one_name():
    assert sorted(type(s).TYPE for s in samples()) == sorted(m.TYPES)
    with pytest.raises(ValueError):
        m._registry(m.Hello, m.Hello)


@pytest.mark.parametrize("msg", samples(), ids=lambda s: s.TYPE)
def test_round_trip_is_exact(msg):
    """What the Zenoh link delivers equals what the in-process link hands over (floats by repr,
    DENMs as raw bytes, settings dataclasses read back through their field specs)."""
    got = m.unseal(m.seal(msg, CREDS, 7, 1, "down"), CREDS, "down", auth.Sequence())
    assert got == msg and type(got) is type(msg)


def test_messages_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        _plan().step = 8


def test_rsu_episode_carries_the_rsu_settings_not_its_key_file(tmp_path):
    rsu = Rsu(rsu_id="rsu0", key_file=tmp_path / "k.pem")
    got = m.decode(m.encode(m.RsuEpisode(rsu=rsu, seed=0, step_length_s=0.1))).msg
    assert got.rsu == dataclasses.replace(rsu, key_file=None)
    assert b"k.pem" not in m.encode(m.RsuEpisode(rsu=rsu, seed=0, step_length_s=0.1))


def test_denms_travel_as_raw_bytes_after_the_header():
    alert = b'{"schema":1,"type":"denm","body":{}}'
    frame = m.encode(m.RsuOut(rsu_id="r", seed=0, step=0, alerts=(alert, alert)))
    assert frame.count(alert) == 2 and b'\\"schema\\"' not in frame  # once each, not escaped inside JSON


def _header(msg):
    raw = m.encode(msg)
    n = int.from_bytes(raw[4:8], "big")
    return json.loads(raw[8:8 + n])


@pytest.mark.parametrize("field, value", [
    ("react", {**REACT, "wall_ms_new": 5}), ("react", {**REACT, "calls": -1}), ("react", {**REACT, "extra": 1}),
    ("react", {**REACT, "applied_dxy": [[1.0]]}), ("react", {**REACT, "applied_dxy": [[1.0, 1e300]]}),
    ("react", {**REACT, "applied_dxy": [[0.0, 0.0]] * 65}), ("react", {**REACT, "latency_s": -1.0}),
    ("react", {**REACT, "answers_without_reasoning": -2}),
    ("v2x", {**V2X, "accepted": 777.5}), ("v2x", {**V2X, "rejected": {"forged_by_adversary": 5}}),
    ("v2x", {**V2X, "first_valid_t_s": -3.0}), ("fused", 1), ("seed", True), ("step", -1), ("step", 1.5),
    ("waypoints", [[0, 0, 0, "x"]]), ("waypoints", []), ("ego_id", ""), ("surplus", 1),
])
def test_self_reported_plan_fields_are_schema_checked(field, value):
    """A poisoned plan (the sim used to crash on ``wall_ms_new: 5`` or write invented reasons) is refused."""
    header = {**_header(_plan()), field: value}
    with pytest.raises(m.MessageError) as exc:
        m.decode(m.raw_frame(header))
    assert "\n" not in str(exc.value)


def test_nan_is_refused():
    raw = m.raw_frame({**_header(_plan()), "waypoints": [[0.1, 1.0, 2.0, 0]]}).replace(b"[0.1,1.0,2.0,0]", b"[0.1,1.0,2.0,NaN]")
    raw = raw[:4] + (int.from_bytes(raw[4:8], "big") + 2).to_bytes(4, "big") + raw[8:]
    with pytest.raises(m.MessageError, match="NaN"):
        m.decode(raw)


def test_missing_fields_and_bad_settings_are_refused_with_a_reason():
    header = _header(samples()[4])
    with pytest.raises(m.MessageError, match="lacks field 'planner'"):
        m.decode(m.raw_frame({k: v for k, v in header.items() if k != "planner"}))
    with pytest.raises(m.MessageError, match="episode'.planner.name"):
        m.decode(m.raw_frame({**header, "planner": {**header["planner"], "name": "magic"}}))
    sensor = _header(samples()[5])
    with pytest.raises(m.MessageError, match="lacks 'speed_mps'"):
        m.decode(m.raw_frame({**sensor, "ego": {k: v for k, v in EGO.items() if k != "speed_mps"}}, bytes(sum(sensor["alerts"]))))
    with pytest.raises(m.MessageError, match="payload bytes"):
        m.decode(m.raw_frame(sensor, b"short"))


def test_optional_fields_may_be_left_out():
    """``right_of_way`` and the reserved ``privileged`` observation read as None when absent."""
    sensor = samples()[5]
    header = {k: v for k, v in _header(sensor).items() if k not in ("right_of_way", "privileged")}
    got = m.decode(m.raw_frame(header, b"".join(sensor.alerts))).msg
    assert got.right_of_way is None and got.privileged is None and got == sensor


def test_a_peer_of_the_old_schema_is_refused_in_one_line():
    old = json.dumps({"schema": 4, "type": "plan", "ego_id": "ego0", "seed": 0, "step": 0}).encode()
    for payload in (old, m.raw_frame({"type": "shutdown", "epoch": 0, "seq": 0}).replace(b"RCW\x05", b"RCW\x04", 1)):
        with pytest.raises(m.SchemaMismatch) as exc:
            m.decode(payload)
        text = str(exc.value)
        assert "schema 4" in text and "schema 5" in text and "\n" not in text
        assert auth.drop_reason(exc.value) == "wrong_schema"


def test_frames_are_authenticated_and_new():
    frame = m.seal(_plan(), CREDS, 5, 1, "up")
    guard = auth.Sequence()
    assert m.unseal(frame, CREDS, "up", guard) == _plan()
    with pytest.raises(auth.AuthError, match="replay"):
        m.unseal(frame, CREDS, "up", guard)
    with pytest.raises(auth.AuthError, match="bad MAC"):
        m.unseal(frame, CREDS, "down", auth.Sequence())  # reflected
    other = auth.Credentials("run", "ego", "ego1", "ab" * 32)
    with pytest.raises(auth.AuthError, match="bad MAC"):
        m.unseal(frame, other, "up", auth.Sequence())  # moved to another participant
    flipped = bytearray(frame)
    flipped[20] ^= 1
    with pytest.raises(auth.AuthError):
        m.unseal(bytes(flipped), CREDS, "up", auth.Sequence())


def test_sender_names_the_participant():
    assert m.Hello(role="ego", id="e", pid=1).sender() == ("ego", "e")
    assert _plan().sender() == (None, "ego0")
    assert samples()[7].sender() == (None, "rsu0")
    assert m.Shutdown().sender() == (None, None)


@pytest.mark.parametrize("payload", [b"", b"not json", b"[1,2]", b"RCW", b"RCW\x05\xff\xff\xff\xff" + bytes(40),
                                     b'{"schema":5,"type":"plan"}', b"\xff\xfe", b"{" * 100000, "text"])
def test_malformed_rejected(payload):
    with pytest.raises(m.MessageError):
        m.decode(payload)


def test_waypoint_rules():
    for bad in ([], [[1, 0, 0]], [[1, 0, 0, 1], [1, 0, 0, 1]], [[1, 0, 0, -1]]):
        with pytest.raises(ValueError):
            m.check_waypoints(bad)


def test_random_mutations_never_crash():
    rng = random.Random(0)
    for base in (m.encode(_plan()), m.encode(samples()[5]), m.encode(samples()[4])):
        for _ in range(700):
            b = bytearray(base)
            for _ in range(rng.randint(1, 5)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            try:
                m.decode(bytes(b[: rng.randint(0, len(b))]))
            except m.MessageError:
                pass


def test_keys():
    assert keys.down("r1", "ego", "ego0") == "react/r1/ego/ego0/down"
    assert keys.up("r1", "ego", "ego0") == "react/r1/ego/ego0/up"
    assert keys.down("r1", "rsu", "rsu0") == "react/r1/rsu/rsu0/down"
    with pytest.raises(ValueError):
        keys.up("r/1", "ego", "ego0")
    with pytest.raises(ValueError):
        keys.up("r1", "attacker", "x")
