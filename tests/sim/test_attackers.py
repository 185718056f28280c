"""Rogue V2X transmitters (``react_cosim/sim/attackers.py``): payload rate, cycling through the
configured kinds, exact replays of a captured alert, determinism per seed, and that the ego's
``AlertValidator`` holding the genuine RSU key rejects every payload (and for which reason)."""
import numpy as np

from react_cosim.scenario import Attacker
from react_cosim.scenario.model import ATTACK_KINDS
from react_cosim.scenario.settings import V2xSettings
from react_cosim.sim.attackers import RogueStation
from react_cosim.vehicle.v2x import AlertValidator, RoutePosition
from react_cosim.wire import denm, signing

KEY = signing.private_key(signing.derive_private_seed("test:rsu0"))
EGO_XY = (20.0, 0.0)
DT = 0.1


def spec(kinds=ATTACK_KINDS, rate_hz=5.0, start_s=1.0):
    return Attacker(attacker_id="rogue0", x_m=0.0, y_m=0.0, comm_range_m=300.0, rate_hz=rate_hz,
                    kinds=tuple(kinds), start_s=start_s)


def station(seed=3, **kw):
    return RogueStation(spec(**kw), seed, ["rsu0"], np.random.default_rng(seed))


def run(st, t_from, t_to):
    """Step every DT in [t_from, t_to); rows (t, kind, payload)."""
    out = []
    for k in range(int(round(t_from / DT)), int(round(t_to / DT))):
        t = round(k * DT, 6)
        out.extend((t, kind, p) for kind, p in st.step(t, EGO_XY))
    return out


def genuine(t_s):
    body = {"station_id": 1000, "sequence": 1, "signer": "rsu0", "cause": 2, "sub_cause": 0,
            "event_x_m": 100.0, "event_y_m": 0.0, "event_z_m": 0.0, "x_h_m": 1.0, "y_h_m": 2.0, "z_h_m": -6.0,
            "edge": "e1", "lane_index": 0, "lane_pos_m": 40.0, "detection_time_s": t_s, "reference_time_s": t_s,
            "generation_time_s": t_s, "t_h_s": 0.0, "validity_s": 10.0, "relevance_distance_m": 500.0,
            "traffic_direction_rad": 0.0, "termination": False}
    return denm.encode(body, signing.sign(KEY, denm.canonical(body)))


def validator():
    return AlertValidator({"rsu0": signing.public_hex(KEY)}, RoutePosition([["e0", 0.0], ["e1", 60.0]]),
                          V2xSettings(max_age_s=1.0, delta_t_s=5.0, lookahead_m=400.0))


def test_nothing_before_start_then_rate_times_span():
    st = station()
    assert run(st, 0.0, 1.0) == []
    sent = run(st, 1.0, 5.0)  # 4 s at 5 Hz
    assert len(sent) == 20
    times = [t for t, _, _ in sent]
    assert times[0] == 1.0 and np.allclose(np.diff(times), 0.2)
    assert len(run(st, 5.0, 15.0)) == 50


def test_rate_higher_than_step_rate_sends_several_per_step():
    st = station(rate_hz=25.0)
    total = 0
    for k in range(10, 60):
        t = round(k * DT, 6)
        n = len(st.step(t, EGO_XY))
        assert n in ((1,) if k == 10 else (2, 3))  # 2.5 payloads per 0.1 s step after the first
        total += n
        assert total == int(np.floor((t - 1.0) * 25.0 + 1e-6)) + 1  # everything due up to now, no more


def test_late_first_step_catches_up():
    st = station()
    assert len(st.step(3.0, EGO_XY)) == 11  # due at 1.0, 1.2, ..., 3.0


def test_cycles_through_kinds_and_counts_them():
    st = station()
    sent = run(st, 1.0, 1.0 + 12 * 0.2)
    assert [k for _, k, _ in sent] == list(ATTACK_KINDS) * 2
    assert st.sent == {k: 2 for k in ATTACK_KINDS}


def test_replay_sends_exactly_the_captured_payload():
    st = station(kinds=("replayed",))
    first = genuine(0.5)
    last = genuine(0.9)
    st.capture(0.5, first)
    st.capture(0.9, last)
    sent = run(st, 1.0, 1.5)
    assert sent and all(p == last for _, _, p in sent)


def test_replay_without_capture_is_a_forgery_in_the_trusted_name():
    st = station(kinds=("replayed",))
    (_, _, p), = run(st, 1.0, 1.1)
    body, sig, _ = denm.decode(p)
    assert body["signer"] == "rsu0"
    assert not signing.verify(KEY.public_key(), sig, denm.canonical(body))


def test_deterministic_per_seed():
    a = [p for _, _, p in run(station(seed=7), 1.0, 10.0)]
    b = [p for _, _, p in run(station(seed=7), 1.0, 10.0)]
    c = [p for _, _, p in run(station(seed=8), 1.0, 10.0)]
    assert a == b
    assert a != c


def test_every_payload_rejected_by_the_genuine_validator():
    reasons = {}
    for seed in range(3):
        v = validator()
        st = station(seed=seed)
        real = genuine(0.9)
        assert v.ingest(real, 0.9, EGO_XY, 20.0, 0) == "accepted"  # the ego heard the genuine alert too
        st.capture(0.9, real)
        for t, kind, p in run(st, 1.0, 20.0):
            r = v.ingest(p, t, EGO_XY, 20.0, 0)
            assert r not in ("accepted", "terminated"), (seed, kind)
            reasons.setdefault(kind, set()).add(r)
        assert v.accepted == 1 and len(v.hazards) == 1
    assert reasons["unknown_key"] == {"unknown_key"}
    assert reasons["stale"] == {"stale"}
    assert reasons["out_of_area"] == {"out_of_area"}
    assert reasons["forged"] == {"bad_signature"}
    assert reasons["malformed"] <= {"malformed", "bad_signature", "unknown_key"}
    assert "malformed" in reasons["malformed"]
    # the captured alert is 0.1 s old when first replayed ("replay"), older than max_age later ("stale")
    assert reasons["replayed"] <= {"replay", "stale"} and "replay" in reasons["replayed"]
