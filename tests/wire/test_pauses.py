"""Lockstep liveness under pauses: the sim suspended (SIGSTOP, a debugger, a laptop lid) past
Zenoh's lease picks up where it was and gives the rows of an unpaused run; no process is left.
Participants answer a resent message as the first time, and fail an episode themselves (``failed``)
without dying."""
import csv
import os
import signal
import subprocess
import sys
import threading
import time

import psutil
import pytest
from conftest import ROOT

from react_cosim.scenario import Rsu, SimSettings
from react_cosim.sim import links
from react_cosim.sim.links import ZenohLink
from react_cosim.sim.records import RoleFailure
from react_cosim.wire import auth, messages, zsession
from react_cosim.wire.participant import serve

pytestmark = [pytest.mark.zenoh, pytest.mark.sumo]
HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"  # 110 s episodes
PAUSE_S = 20.0  # past Zenoh's lease (10 s), which drops the link and what was in flight


PID = ("rsu", "r0")


class _ServiceGone(RuntimeError):
    """Stands for the ego's PlannerServiceError (an episode-fatal error of the role)."""


class _Counting:
    """An RSU agent that counts its builds and replies, and fails at step 3 of seed 7."""

    built = 0
    replies = 0

    def __init__(self, msg: dict, creds):
        type(self).built += 1

    def reply(self, obs: dict) -> dict:
        if obs.seed == 7 and obs.step == 3:
            raise _ServiceGone("planner service svc-x at tcp/127.0.0.1:1 is gone")
        type(self).replies += 1
        return messages.RsuOut(rsu_id="r0", seed=obs.seed, step=obs.step, alerts=(f"n{type(self).replies}".encode(),))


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
    _Counting.built = _Counting.replies = 0
    worker = threading.Thread(target=serve, args=(creds, [endpoint]),
                              kwargs=dict(episode_type="rsu_episode", step_type="rsu_obs", make_agent=_Counting,
                                          reply=_Counting.reply, idle_exit_s=30.0, episode_errors=(_ServiceGone,)),
                              daemon=True)
    worker.start()
    try:
        yield lk
    finally:
        lk.shutdown()
        worker.join(10.0)
        zsession.close_all(session, lk.parts())
    assert not worker.is_alive()


def test_resent_messages_are_answered_again_without_rebuilding_or_asking_twice(link):
    """What the sim sends again after a pause (a lost message) changes nothing in the participant."""
    lk = link
    lk.wait_for_participants()
    lk.start_episode(PID, _rsu_episode(4))
    lk.start_episode(PID, _rsu_episode(4))  # resent before any step: ready again, the agent is not rebuilt
    lk.begin(4)
    first = lk.exchange({PID: _obs(4, 0)}, 4, 0)[PID]
    lk.peers[PID].send(_obs(4, 0))  # the same step again: the same reply, the agent is not asked again
    again = lk._wait_for(PID, lambda m: m.TYPE == "rsu_out" and m.step == 0, 30, "resent step")
    assert again.alerts == first.alerts == (b"n1",)
    assert lk.exchange({PID: _obs(4, 1)}, 4, 1)[PID].alerts == (b"n2",)
    assert _Counting.built == 1 and _Counting.replies == 2


def test_a_pause_seen_in_the_heartbeats_resends_the_awaited_message(link, monkeypatch):
    """A step message lost on the way (as when a paused sim's link is re-opened) is sent again once
    a gap in the participant's heartbeats shows the pause, and the lockstep goes on."""
    lk = link
    lk.wait_for_participants()
    lk.start_episode(PID, _rsu_episode(5))
    lk.begin(5)
    peer = lk.peers[PID]
    real_send, lost = peer.send, []
    monkeypatch.setattr(peer, "send", lambda msg: lost.append(msg) if not lost else real_send(msg))  # lose the first
    monkeypatch.setattr(links, "FIRST_SAFETY_RESEND_S", 1e6)  # only the pause may resend
    peer.gaps += 1  # what _accept counts when two heartbeats come GAP_S apart
    replies = lk.exchange({PID: _obs(5, 0)}, 5, 0, timeout_s=30)
    assert lost and replies[PID].step == 0 and peer.gaps_handled == peer.gaps


def test_a_participant_fails_its_episode_itself_and_lives_on(link):
    """An episode-fatal error of the agent (the ego's planner service gone) fails the episode with
    its reason, in one line; the participant says hello again and serves the next episode."""
    lk = link
    lk.wait_for_participants()
    lk.start_episode(PID, _rsu_episode(7))
    lk.begin(7)
    for step in range(3):
        lk.exchange({PID: _obs(7, step)}, 7, step)
    with pytest.raises(RoleFailure, match=r"rsu r0: planner service svc-x .* is gone \(step 3 of seed 7\)") as failure:
        lk.exchange({PID: _obs(7, 3)}, 7, 3)
    assert failure.value.reported and not failure.value.frozen
    lk.forget(PID)
    lk.wait_for_participants(timeout_s=30)  # hello again: the process lives on
    lk.start_episode(PID, _rsu_episode(8))
    lk.begin(8)
    assert lk.exchange({PID: _obs(8, 0)}, 8, 0)[PID].step == 0


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def _start(args: list, out) -> tuple:
    """Start ``react-cosim run ARGS --out OUT``; (process, its stderr lines, event set once the first episode ended)."""
    proc = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "run", *map(str, args), "--out", str(out)],
                            cwd=ROOT, stderr=subprocess.PIPE, text=True)
    lines, first = [], threading.Event()

    def read() -> None:
        for line in proc.stderr:
            lines.append(line)
            if line.startswith("[1/"):
                first.set()
        first.set()

    threading.Thread(target=read, daemon=True).start()
    return proc, lines, first


def _descendants(pid: int) -> list:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _end(proc, children) -> list:
    """Kill what is left of the run (the test's own processes), returning the children still alive before."""
    alive = [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    for c in alive:
        c.kill()
    if proc.poll() is None:
        proc.kill()
        proc.wait(30)
    return alive


@pytest.mark.slow
def test_a_paused_sim_picks_up_where_it_was(tmp_path):
    """SIGSTOP of the sim mid-episode for longer than the link's lease: the old lockstep lost the
    reply in flight and waited out the step budget (then failed the seed blaming the RSU)."""
    ref = tmp_path / "ref"
    args = [HIGHWAY, "--seeds", "0:3", "--no-incidents", "--set", "sim.step_budget_s=120"]
    r = _cli("run", *args, "--in-process", "--quiet", "--out", ref)
    assert r.returncode == 0, r.stderr[-2000:]
    out = tmp_path / "paused"
    proc, lines, first = _start(args, out)
    children = []
    try:
        assert first.wait(180) and proc.poll() is None, "".join(lines)[-2000:]
        time.sleep(1.5)  # inside seed 1's lockstep (an episode takes seconds of wall time)
        children = _descendants(proc.pid)
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(PAUSE_S)
        os.kill(proc.pid, signal.SIGCONT)
        proc.wait(400)  # bounds the test only; the old lockstep gave up on seed 1 after its 120 s budget
    finally:
        left = _end(proc, children)
    assert proc.returncode == 0, "".join(lines)[-3000:]
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert [r["status"] for r in rows] == ["ok", "ok", "ok"], rows
    assert (out / "episodes.csv").read_bytes() == (ref / "episodes.csv").read_bytes()
    assert children and not left, left
