"""Wire format round trips and rejections."""
import random

import pytest

from react_cosim.wire import keys
from react_cosim.wire import messages as m


def _plan():
    return m.make("plan", ego_id="ego0", seed=3, step=7, waypoints=[[0.1, 1.0, 2.0, 3.0], [0.35, 1.5, 2.0, 3.1]],
                  fused=False, v2x={}, react={})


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
