"""The sim's authenticated Zenoh link against the shared participant loop, in this process, on loopback."""
import threading
import time

import pytest

from react_cosim.scenario import Rsu, SimSettings
from react_cosim.sim.links import ZenohLink
from react_cosim.sim.records import RoleFailure
from react_cosim.wire import auth, keys, messages, zsession
from react_cosim.wire.participant import serve

pytestmark = pytest.mark.zenoh
PID = ("rsu", "r0")


class _Echo:
    """A participant agent that answers each observation with one alert naming its step."""

    def __init__(self, msg: dict, creds):
        self.msg = msg

    def reply(self, obs: dict) -> dict:
        return messages.RsuOut(rsu_id="r0", seed=obs.seed, step=obs.step, alerts=(f"step {obs.step}".encode(),))


def _rsu_episode(seed: int) -> messages.RsuEpisode:
    return messages.RsuEpisode(rsu=Rsu(rsu_id="r0", station_id=1), seed=seed, step_length_s=0.1)


def _obs(seed: int, step: int) -> messages.RsuObs:
    return messages.RsuObs(rsu_id="r0", seed=seed, step=step, t_s=step * 0.1, vehicles=[], collisions=[])


@pytest.fixture
def link():
    endpoint = f"tcp/127.0.0.1:{zsession.free_port()}"
    session = zsession.open_session(listen=[endpoint])
    creds = auth.Credentials("t", "rsu", "r0", auth.new_secret_hex())
    lk = ZenohLink(session, {PID: creds}, SimSettings(startup_timeout_s=60, step_budget_s=60, liveness_timeout_s=5))
    worker = threading.Thread(target=serve, args=(creds, [endpoint]),
                              kwargs=dict(episode_type="rsu_episode", step_type="rsu_obs", make_agent=_Echo,
                                          reply=_Echo.reply, idle_exit_s=30.0), daemon=True)
    worker.start()
    try:
        yield lk, session, creds
    finally:
        lk.shutdown()
        worker.join(10.0)
        zsession.close_all(session, lk.parts())
    assert not worker.is_alive()


def test_hello_ready_and_lockstep_replies(link):
    lk, _, _ = link
    lk.wait_for_participants()
    assert lk.hello_seen == {PID}
    lk.start_episode(PID, _rsu_episode(4))
    lk.begin(4)
    for step in range(3):
        replies = lk.exchange({PID: _obs(4, step)}, 4, step)
        assert replies[PID].alerts == (f"step {step}".encode(),) and replies[PID].step == step
    assert sum(lk.dropped.values()) == 0


def test_forged_replayed_and_flooded_replies_are_dropped_and_counted(link, capsys):
    lk, session, creds = link
    lk.wait_for_participants()
    lk.start_episode(PID, _rsu_episode(1))
    lk.begin(1)
    lk.exchange({PID: _obs(1, 0)}, 1, 0)
    up = keys.up("t", *PID)
    captured = []
    spy = zsession.Inbox(session, up, accept=lambda raw: captured.append(raw) or None)
    lk.exchange({PID: _obs(1, 1)}, 1, 1)
    deadline = time.monotonic() + 10.0
    while len(captured) < 2 and time.monotonic() < deadline:  # heartbeats come every second
        time.sleep(0.05)
    spy.close()
    replays = list(captured)  # genuine messages seen on the wire so far
    forger = zsession.Outbox(session, up)
    fake = messages.RsuOut(rsu_id="r0", seed=1, step=2, alerts=(b"forged",))
    forger.put(messages.encode(fake, 1, 10**9))                                               # no secret
    wrong = auth.Credentials("t", "rsu", "r0", "00" * 32)
    forger.put(messages.seal(fake, wrong, 1, 10**9, "up"))                                    # another secret
    for raw in replays:
        forger.put(raw)                                                                       # replays
    for _ in range(2000):
        forger.put(b"x")                                                                      # a flood
    for seq in range(3):                                                                      # an old peer
        forger.put(b'{"schema":4,"type":"rsu_out","rsu_id":"r0","seed":1,"step":2,"alerts":[],"seq":%d}' % seq)
    replies = lk.exchange({PID: _obs(1, 2)}, 1, 2)
    forger.close()
    assert replies[PID].alerts == (b"step 2",) and replays
    assert lk.dropped["unauthenticated"] == 2 and lk.dropped["malformed"] == 2000
    assert lk.dropped["replayed"] >= 1
    assert lk.dropped["wrong_schema"] == 3
    said = [line for line in capsys.readouterr().err.splitlines() if "schema" in line]
    assert said == ["rsu r0: a peer speaks wire schema 4, this react-cosim speaks schema 5: "
                    "run the same react-cosim version on every host"]  # once, in one line


def test_a_forged_message_to_the_participant_is_not_obeyed(link):
    """A forged episode (or observation) on the participant's down key changes nothing."""
    lk, session, _ = link
    lk.wait_for_participants()
    lk.start_episode(PID, _rsu_episode(2))
    lk.begin(2)
    forger = zsession.Outbox(session, keys.down("t", *PID))
    forger.put(messages.encode(_obs(2, 0), 1, 1, lambda data: b"f" * 32))
    forger.put(messages.encode(_rsu_episode(9), 10**20, 1, lambda data: b"f" * 32))
    forger.close()
    replies = lk.exchange({PID: _obs(2, 0)}, 2, 0)
    assert replies[PID].seed == 2 and replies[PID].alerts == (b"step 0",)


def test_a_silent_participant_fails_by_liveness_not_by_its_slowness(link):
    lk, _, _ = link
    lk.wait_for_participants()
    lk.start_episode(PID, _rsu_episode(2))
    lk.begin(2)
    with pytest.raises(RoleFailure, match="did not answer within 1 s"):
        lk.exchange({PID: _obs(3, 0)}, 3, 0, timeout_s=1.0)  # the participant drops an observation of another seed


def test_reflected_and_garbled_messages_neither_cut_off_nor_crash_the_participant(link):
    """A participant's own messages copied onto its down key (the MAC covers the direction), a
    wrong MAC, a type that is not a string and an old-schema message are dropped; the lockstep goes on."""
    lk, session, _ = link
    lk.wait_for_participants()
    lk.start_episode(PID, _rsu_episode(5))
    lk.begin(5)
    captured = []
    spy = zsession.Inbox(session, keys.up("t", *PID), accept=lambda raw: captured.append(raw) or None)
    deadline = time.monotonic() + 10.0
    while len(captured) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    spy.close()
    down = zsession.Outbox(session, keys.down("t", *PID))
    for raw in list(captured):
        down.put(raw)                                                    # reflected back to the participant
    down.put(messages.encode(_obs(5, 0), 1, 1, lambda data: "é".encode() * 16))
    down.put(messages.raw_frame({"type": [1], "epoch": 1, "seq": 2}))
    down.put(b'{"schema": 4, "type": "rsu_obs", "mac": "' + b"0" * 64 + b'"}')  # a peer of the old schema
    down.close()
    for step in range(3):
        assert lk.exchange({PID: _obs(5, step)}, 5, step)[PID].alerts == (f"step {step}".encode(),)
