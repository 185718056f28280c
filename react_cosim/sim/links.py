"""The sim host's link to participant processes over Zenoh (sim process): ego planners and RSUs,
identified by ``(role, id)`` with role ``ego`` or ``rsu``; it implements
``sim.participants.ParticipantLink``. The in-process and null links live in the composition root
(``react_cosim.orchestrate.links``).

Every message is authenticated with the participant's own secret (``wire.auth``); the up key of
each participant is read through a filter that queues only its authentic, new messages, so a
flood or a forgery from elsewhere is dropped and counted and never pushes out a genuine reply.

While it waits, the link tells three cases apart (no wall-clock limit decides a result):

* *dead*: a spawned child has exited: the episode fails at once;
* *frozen*: a spawned child is stopped (read from the process table), or a remote participant
  has sent no heartbeat for ``liveness_timeout_s``: the episode fails (``forget`` then kills the
  child, and ``wait`` respawns it before the next episode);
* *slow but alive*: it waits, up to ``step_budget_s`` per step (``startup_timeout_s`` for hello
  and readiness), bounds no honest participant reaches on a loaded machine.

A participant may also fail its episode itself (``failed``: its planner service is gone, say);
the episode then fails with the participant's reason, and the process lives on.

*Paused, then resumed* (the sim or a participant suspended, a debugger, a laptop lid): Zenoh
drops a link whose peer stays silent past its lease and opens it again on resume, losing what was
in flight. The sim notices the pause, from a gap of GAP_S or more in a participant's heartbeats or
in its own waiting loop, and sends the awaited message again (every RESEND_S until answered, at
most MAX_RESENDS times per pause); a wait without such evidence resends too, after
FIRST_SAFETY_RESEND_S and then at doubling intervals (a loss nobody noticed). Participants answer a
resent message as they did the first time (``wire.participant``), so the lockstep picks up where it
was and no result changes.
"""
from __future__ import annotations

import sys
import threading
import time
from collections import Counter

from react_cosim.scenario import SimSettings
from react_cosim.sim.participants import EpisodeMessage, Pid, RoleFailure, Supervisor
from react_cosim.wire import auth, keys, messages

REPLY_TYPE = {"ego": "plan", "rsu": "rsu_out"}
POLL_S = 0.25
TELL_AFTER_S = 15.0  # say what the sim waits for when a wait gets long
GAP_S = 5.0          # heartbeats (every 1 s) or the sim's own polling this far apart: a pause; resend
RESEND_S = 2.0       # after a pause, the awaited message again this often until it is answered
MAX_RESENDS = 30     # at most this many times per pause (a lost message needs one)
FIRST_SAFETY_RESEND_S = 10.0  # any wait resends after this long, then after twice as long again, and so on


class _Peer:
    """The sim's view of one participant: its credentials, counters and inbox."""

    def __init__(self, session, creds: auth.Credentials, epoch: int, dropped: Counter, lock: threading.Lock):
        from react_cosim.wire import zsession  # noqa: PLC0415

        self.creds, self.epoch, self.dropped, self._lock = creds, epoch, dropped, lock
        self.pid = (creds.role, creds.pid)
        self.out_seq, self.in_seq = auth.Sequence(), auth.Sequence()
        self.last_alive = time.monotonic()
        self.heard = False  # anything authentic received yet (a remote participant may not have connected)
        self.gaps = 0  # pauses seen in its messages (GAP_S or more between two), counted on Zenoh's thread
        self.gaps_handled = 0  # of which the sim has resent for (a pause seen before a wait counts in it)
        self.down = zsession.Outbox(session, keys.down(creds.run_id, *self.pid))
        self.up = zsession.Inbox(session, keys.up(creds.run_id, *self.pid), accept=self._accept)

    def send(self, msg: messages.Message) -> None:
        self.down.put(messages.seal(msg, self.creds, self.epoch, self.out_seq.next(), "down"))

    def _count(self, reason: str, exc: Exception | None = None) -> None:
        with self._lock:
            self.dropped[reason] += 1
            first = self.dropped[reason] == 1
        if first and isinstance(exc, messages.SchemaMismatch):  # say it once, in one line
            print(f"{self.pid[0]} {self.pid[1]}: {exc}", file=sys.stderr, flush=True)

    def _accept(self, raw: bytes):
        c = self.creds
        try:
            msg = messages.unseal(raw, c, "up", self.in_seq)
        except Exception as exc:  # never let an exception out of Zenoh's callback
            self._count(auth.drop_reason(exc), exc)
            return None
        role, ident = msg.sender()
        if role not in (None, c.role) or ident not in (None, c.pid):
            self._count("misaddressed")
            return None
        now = time.monotonic()
        if self.heard and now - self.last_alive >= GAP_S:
            self.gaps += 1
        self.last_alive = now
        self.heard = True
        return None if isinstance(msg, messages.Alive) else msg


class ZenohLink:
    """Talks to participant processes over an open Zenoh session (authenticated lockstep).

    ``creds`` holds every participant's credentials by ``(role, id)``; ``supervisor`` (optional,
    for spawned children: ``orchestrate.processes.RoleProcesses``) tells ``"running"``,
    ``"stopped"`` or ``"exited"`` from the process table, kills and respawns. ``dropped`` counts
    the messages dropped by reason (they depend on timing: reported in timing.csv and
    summary.json, never in episodes.csv).
    """

    def __init__(self, session, creds: dict[tuple[str, str], auth.Credentials], settings: SimSettings,
                 supervisor: Supervisor | None = None):
        self.participants = list(creds)
        self.settings, self.supervisor = settings, supervisor
        self.dropped: Counter = Counter()
        self._lock = threading.Lock()
        epoch = time.time_ns()
        self.peers = {p: _Peer(session, c, epoch, self.dropped, self._lock) for p, c in creds.items()}
        self.hello_seen: set = set()
        self._episode_msg: dict = {}  # its episode message by participant (sent again after a pause)

    # ------------------------------------------------------------------ waiting

    def _check_alive(self, pid: tuple[str, str], waiting_for: str) -> None:
        """Raise RoleFailure for a dead or frozen participant (see the module docstring)."""
        role, name = pid
        st = self.supervisor.state(pid) if self.supervisor is not None else None
        if st == "exited":
            raise RoleFailure(pid, f"{role} process {name} died ({waiting_for})")
        if st == "stopped":
            raise RoleFailure(pid, f"{role} process {name} is stopped (frozen) ({waiting_for})", frozen=True)
        peer = self.peers[pid]
        if st is None and peer.heard and time.monotonic() - peer.last_alive > self.settings.liveness_timeout_s:
            raise RoleFailure(pid, f"{role} {name} sent no heartbeat for {self.settings.liveness_timeout_s:.0f} s "
                                   f"({waiting_for})", frozen=True)

    def _wait_for(self, pid: tuple[str, str], match, budget_s: float, waiting_for: str, resend=None,
                  seed: int | None = None) -> dict:
        """The first queued message of ``pid`` for which ``match(msg)`` holds (others are stale).
        ``resend()`` sends the awaited message again after a pause (see the module docstring);
        a ``failed`` message of the participant for episode ``seed`` fails it with its reason."""
        start = time.monotonic()
        deadline, told = start + budget_s, False
        peer = self.peers[pid]
        last_check = prev = start
        resends, next_resend, safety_s = 0, None, FIRST_SAFETY_RESEND_S
        next_safety = start + safety_s
        while True:
            now = time.monotonic()
            if now - prev >= GAP_S or peer.gaps != peer.gaps_handled:  # this process or the participant was paused
                peer.gaps_handled = peer.gaps
                resends, next_resend = 0, now
                deadline = max(deadline, now + budget_s)  # the pause is not the participant's time
            prev = now
            if resend is not None and next_resend is not None and now >= next_resend and resends < MAX_RESENDS:
                resend()
                resends += 1
                next_resend = now + RESEND_S
            elif resend is not None and now >= next_safety:
                resend()
                safety_s *= 2
                next_safety = now + safety_s
            if not told and now - start > TELL_AFTER_S:
                how = "it is alive (heartbeats)" if peer.heard else "it has not connected yet"
                print(f"still waiting for {pid[0]} {pid[1]} ({waiting_for}); {how}", file=sys.stderr, flush=True)
                told = True
            if now - last_check >= POLL_S:  # also while other messages keep arriving
                self._check_alive(pid, waiting_for)
                if now > deadline:
                    raise RoleFailure(pid, f"{pid[0]} {pid[1]} did not answer within {budget_s:.0f} s ({waiting_for})")
                last_check = now
            msg = peer.up.get(POLL_S)
            if msg is None:
                continue
            if match(msg):
                return msg
            if isinstance(msg, messages.Failed) and seed is not None and msg.seed == seed:
                raise RoleFailure(pid, f"{pid[0]} {pid[1]}: {msg.reason} ({waiting_for})", reported=True)
            if not isinstance(msg, messages.Hello):
                with self._lock:
                    self.dropped["stale"] += 1

    def wait_for_participants(self, timeout_s: float | None = None) -> None:
        """Block until every participant not yet seen has said hello (RoleFailure naming a missing one)."""
        budget = self.settings.startup_timeout_s if timeout_s is None else timeout_s
        for pid in sorted(set(self.participants) - self.hello_seen):
            self._wait_for(pid, lambda m: isinstance(m, messages.Hello), budget, "waiting for it to connect")
            self.hello_seen.add(pid)

    # ------------------------------------------------------------------ the participant link

    def wait(self) -> None:
        """Before an episode: respawn every supervised participant whose process has exited, then
        wait until every participant not yet seen has said hello."""
        if self.supervisor is not None:
            for pid in self.supervisor.respawn_dead():
                self.hello_seen.discard(pid)
        self.wait_for_participants()

    def start_episode(self, pid: tuple[str, str], msg: EpisodeMessage) -> None:
        """Hand a participant its episode message."""
        self._episode_msg[pid] = msg
        self.peers[pid].send(msg)

    def begin(self, seed: int) -> None:
        """Wait until every participant has built its agent for ``seed`` (the clock starts after)."""
        for pid in self.participants:
            self._wait_for(pid, lambda m: isinstance(m, messages.Ready) and m.seed == seed, self.settings.startup_timeout_s,
                           f"getting ready for seed {seed}", resend=self._resender(pid, self._episode_msg.get(pid)),
                           seed=seed)

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float | None = None,
                 while_waiting=None) -> dict:
        """Send every participant its message of this step and return the replies by pid.

        The egos' messages go out first (their planners take longest), then ``while_waiting``
        runs while the participants compute."""
        for p in sorted(outgoing, key=lambda pid: pid[0] != "ego"):
            self.peers[p].send(outgoing[p])
        if while_waiting is not None:
            while_waiting()
        budget = self.settings.step_budget_s if timeout_s is None else timeout_s
        replies = {}
        for p in outgoing:
            role = p[0]
            replies[p] = self._wait_for(p, lambda m: m.TYPE == REPLY_TYPE[role] and m.seed == seed
                                        and m.step == step, budget, f"step {step} of seed {seed}",
                                        resend=self._resender(p, outgoing[p]), seed=seed)
        return replies

    def _resender(self, pid: tuple[str, str], msg: messages.Message | None):
        """A callable that sends ``msg`` to ``pid`` again (None when there is nothing to resend)."""
        return None if msg is None else (lambda: self.peers[pid].send(msg))

    def end_episode(self, pid: tuple[str, str], seed: int, reason: str) -> None:
        """Tell a participant that its episode is over (it says hello again)."""
        self.peers[pid].send(messages.End(id=pid[1], seed=seed, reason=reason))

    def forget(self, pid: Pid, reported: bool = False) -> None:
        """After a failure: a supervised child is killed (dead, frozen, or hung past its budget) and
        respawned by the next ``wait``, unless it failed the episode itself and lives on
        (``reported``); the participant must say hello again before the next episode."""
        if self.supervisor is not None and not reported:
            self.supervisor.kill(pid)
        self.hello_seen.discard(pid)
        try:
            self.end_episode(pid, -1, "failed")
        except Exception:
            pass

    def shutdown(self) -> None:
        """Ask every participant process to exit."""
        for peer in self.peers.values():
            peer.send(messages.Shutdown())

    def drop_counts(self) -> dict[str, int]:
        """Messages dropped so far, by reason (a copy)."""
        with self._lock:
            return dict(self.dropped)

    def parts(self) -> list:
        """The publishers and subscribers to undeclare before the session closes."""
        return [x for peer in self.peers.values() for x in (peer.down, peer.up)]
