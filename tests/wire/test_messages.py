"""Wire format round trips and rejections."""
import random

import pytest

from react_cosim.wire import keys
from react_cosim.wire import messages as m

V2X = {"accepted": 2, "terminations": 0, "rejected": {"stale": 1}, "first_valid_t_s": 12.5, "active": 1}
REACT = {"calls": 3, "active_steps": 4, "deadline_misses": 0, "wall_ms_sum": 9.5, "wall_ms_max": 4.0, "clipped": 0,
         "format_failures": 0, "answers_without_reasoning": 0, "wall_ms_new": [3.1], "latency_s": 0.1,
         "applied_dxy": [[0.0, -0.5], [1.25, -2.0]]}


def _plan(**over):
    return m.make("plan", ego_id="ego0", seed=3, step=7, waypoints=[[0.1, 1.0, 2.0, 3.0], [0.35, 1.5, 2.0, 3.1]],
                  fused=False, v2x=dict(V2X), react=dict(REACT), **over)


@pytest.mark.parametrize("field, value", [
    ("react", {**REACT, "wall_ms_new": 5}), ("react", {**REACT, "calls": -1}), ("react", {**REACT, "extra": 1}),
    ("react", {**REACT, "applied_dxy": [[1.0]]}), ("react", {**REACT, "applied_dxy": [[1.0, 1e300]]}),
    ("react", {**REACT, "applied_dxy": [[0.0, 0.0]] * 65}), ("react", {**REACT, "latency_s": -1.0}),
    ("react", {**REACT, "answers_without_reasoning": -2}),
    ("v2x", {**V2X, "accepted": 777.5}), ("v2x", {**V2X, "rejected": {"forged_by_adversary": 5}}),
    ("v2x", {**V2X, "first_valid_t_s": -3.0}), ("fused", 1),
])
def test_self_reported_plan_fields_are_schema_checked(field, value):
    """A poisoned plan (the sim used to crash on ``wall_ms_new: 5`` or write invented reasons) is refused."""
    with pytest.raises(m.MessageError):
        m.decode(m.encode({**_plan(), field: value}))


def test_round_trip_is_exact():
    msg = _plan()
    msg["waypoints"][0][1] = 0.1 + 0.2  # a float with a long repr
    assert m.decode(m.encode(msg), "plan") == msg


@pytest.mark.parametrize("payload", [b"", b"not json", b"[1,2]", b'{"schema":3,"type":"plan"}',
                                     b'{"schema":2,"type":"nope"}', b'{"schema":2,"type":"plan","ego_id":"e"}',
                                     b'{"schema":2,"type":"plan","ego_id":"e","seed":1,"step":1,"waypoints":[[0,0,0,NaN]],"v2x":{},"react":{}}',
                                     b'{"schema":2,"type":"plan","ego_id":"e","seed":true,"step":1,"waypoints":[[0,0,0,1]]}',
                                     b'\xff\xfe', b"{" * 100000])
def test_malformed_rejected(payload):
    with pytest.raises(m.MessageError):
        m.decode(payload)


def test_waypoint_rules():
    for bad in ([], [[1, 0, 0]], [[1, 0, 0, 1], [1, 0, 0, 1]], [[1, 0, 0, -1]]):
        with pytest.raises(m.MessageError):
            m.check_waypoints(bad)


def test_random_mutations_never_crash():
    rng = random.Random(0)
    base = m.encode(_plan())
    for _ in range(2000):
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
