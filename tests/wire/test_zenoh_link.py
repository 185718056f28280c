"""The sim's Zenoh link against the shared participant loop, both in this process, on loopback."""
import threading

import pytest

from react_cosim.sim.links import ZenohLink
from react_cosim.sim.records import RoleFailure
from react_cosim.wire import keys, messages, zsession
from react_cosim.wire.participant import serve

pytestmark = pytest.mark.zenoh
PID = ("rsu", "r0")


class _Echo:
    """A participant agent that answers each observation with one alert naming its step."""

    def __init__(self, msg: dict):
        self.msg = msg

    def reply(self, obs: dict) -> dict:
        return messages.make("rsu_out", rsu_id="r0", seed=obs["seed"], step=obs["step"], alerts=[f"step {obs['step']}"])


def _rsu_episode(seed: int) -> dict:
    return messages.make("rsu_episode", rsu_id="r0", seed=seed, station_id=1, x_m=0.0, y_m=0.0, z_m=6.0,
                         heading_rad=0.0, repeat_interval_s=0.5, validity_s=10.0, relevance_distance_m=800.0,
                         detection={}, key_seed_hex="00" * 32, step_length_s=0.1)


def _obs(seed: int, step: int) -> dict:
    return messages.make("rsu_obs", rsu_id="r0", seed=seed, step=step, t_s=step * 0.1, vehicles=[], collisions=[])


@pytest.fixture
def link():
    endpoint = f"tcp/127.0.0.1:{zsession.free_port()}"
    session = zsession.open_session(listen=[endpoint])
    lk = ZenohLink(session, "t", [PID])
    worker = threading.Thread(target=serve, args=("rsu", "r0", "t", [endpoint]),
                              kwargs=dict(episode_type="rsu_episode", step_type="rsu_obs", make_agent=_Echo,
                                          reply=_Echo.reply, idle_exit_s=30.0), daemon=True)
    worker.start()
    try:
        yield lk, session
    finally:
        lk.shutdown()
        worker.join(10.0)
        zsession.close_all(session, lk.parts())
    assert not worker.is_alive()


def test_hello_episode_and_lockstep_replies(link):
    lk, _ = link
    lk.wait_for_participants(30.0)
    assert lk.hello_seen == {PID}
    lk.start_episode(PID, _rsu_episode(4))
    for step in range(3):
        replies = lk.exchange({PID: _obs(4, step)}, 4, step, 30.0)
        assert replies[PID]["alerts"] == [f"step {step}"] and replies[PID]["step"] == step


def test_stale_and_malformed_replies_are_dropped_and_counted(link):
    lk, session = link
    lk.wait_for_participants(30.0)
    lk.start_episode(PID, _rsu_episode(1))
    lk.exchange({PID: _obs(1, 0)}, 1, 0, 30.0)
    forger = zsession.Outbox(session, keys.up("t", *PID))
    forger.put(b"not json")
    forger.put(messages.encode(messages.make("rsu_out", rsu_id="r0", seed=1, step=0, alerts=["old"])))
    before = lk.dropped
    replies = lk.exchange({PID: _obs(1, 1)}, 1, 1, 30.0)
    forger.close()
    assert replies[PID]["alerts"] == ["step 1"]
    assert lk.dropped - before == 2


def test_no_reply_for_another_seed_fails_the_participant(link):
    lk, _ = link
    lk.wait_for_participants(30.0)
    lk.start_episode(PID, _rsu_episode(2))
    with pytest.raises(RoleFailure, match="did not answer step 0"):
        lk.exchange({PID: _obs(3, 0)}, 3, 0, 1.0)  # the participant drops an observation of another seed
