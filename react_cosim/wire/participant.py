"""The process loop shared by the ego and RSU roles: one Zenoh session, authenticated lockstep replies.

Loop: while idle, say ``hello`` every 0.2 s. On the role's episode message, build a fresh agent
(the heavy set-up: imports, model, road raster) and then say ``ready`` for that seed; answer every
per-step message with the agent's reply for the same seed and step; ``end`` drops the agent (and
hello starts again, so a participant that was frozen and resumes rejoins); exit on ``shutdown``,
when the parent process is gone (if ``parent_pid`` is given) or after ``idle_exit_s`` without
messages. A heartbeat thread sends ``alive`` every ``HEARTBEAT_S`` seconds, also while the agent is
being built or is answering, so the sim can tell a slow participant from a dead or frozen one.

Resends are idempotent: the sim sends a message again when the link may have lost it (after it or
the participant was paused, see ``sim.links``); the same episode message before any step is
answered with ``ready`` again (the agent is not rebuilt), the step just answered with the same
reply (the agent is not asked twice). An error the role declares episode-fatal (``episode_errors``:
the ego's planner service gone) ends the episode with a ``failed`` message naming it, and the
process lives on. With ``parent_pid``, a watchdog ends the process when the parent is gone even
while the agent is busy (a planner that waits for its service, say).

Every message both ways is authenticated (``wire.auth``); anything unauthenticated, replayed,
malformed or stale is dropped and counted before it is queued, so a flood cannot push out the
sim's messages.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from collections import Counter
from typing import Any, Callable, cast

from react_cosim.wire import auth, keys, messages, zsession
from react_cosim.wire.endpoints import TlsFiles

HEARTBEAT_S = 1.0
HELLO_S = 0.2
ORPHAN_GRACE_S = 5.0  # the loop's own exit gets this long once the parent is gone; then the watchdog ends it


class Channel:
    """One participant's side of its link: signs what it sends, checks what it receives."""

    def __init__(self, session: zsession.Session, creds: auth.Credentials) -> None:
        self.creds = creds
        self.epoch = time.time_ns()  # a later process of the same participant has a larger epoch
        self.out_seq, self.in_seq = auth.Sequence(), auth.Sequence()
        self.dropped: Counter[str] = Counter()
        self._send_lock = threading.Lock()
        self._count_lock = threading.Lock()
        self.up = zsession.Outbox(session, keys.up(creds.run_id, creds.role, creds.pid))
        self.inbox = zsession.Inbox(session, keys.down(creds.run_id, creds.role, creds.pid), accept=self._accept)

    def send(self, msg: messages.Message) -> None:
        """Sign and publish one message."""
        with self._send_lock:
            self.up.put(messages.seal(msg, self.creds, self.epoch, self.out_seq.next(), "up"))

    def _accept(self, raw: bytes) -> messages.Message | None:
        """The decoded message when it is authentic and new; None (counted) otherwise."""
        try:
            return messages.unseal(raw, self.creds, "down", self.in_seq)
        except Exception as exc:  # never let an exception out of Zenoh's callback
            self._count(auth.drop_reason(exc), exc)
            return None

    def _count(self, reason: str, exc: Exception | None = None) -> None:
        with self._count_lock:  # not the send lock: a blocked send must never hold up Zenoh's receiving thread
            self.dropped[reason] += 1
            first = self.dropped[reason] == 1
        if first and isinstance(exc, messages.SchemaMismatch):  # say it once, in one line
            print(f"{self.creds.role} {self.creds.pid}: {exc}", file=sys.stderr, flush=True)

    def close(self, session: zsession.Session) -> None:
        """Undeclare the subscriber and publisher, then close the session."""
        zsession.close_all(session, [self.inbox, self.up])


def serve(creds: auth.Credentials, connect: list[str], *, episode_type: str, step_type: str,
          make_agent: Callable[[Any, auth.Credentials], object], reply: Callable[[Any, Any], messages.Message],
          parent_pid: int | None = None, idle_exit_s: float = 600.0, allow_remote: bool = False, tls: TlsFiles | None = None,
          episode_errors: tuple[type[BaseException], ...] = ()) -> int:
    """Run one participant until shutdown; returns the exit code. ``episode_errors``: exceptions of
    the agent that fail its episode (a ``failed`` message with the error's text) instead of the process."""
    session = zsession.open_session(connect=connect, allow_remote=allow_remote, tls=tls)
    ch = Channel(session, creds)
    stop = threading.Event()
    beat = threading.Thread(target=_heartbeat, args=(ch, stop), daemon=True)
    beat.start()
    if parent_pid is not None:
        threading.Thread(target=_watch_parent, args=(parent_pid, stop), daemon=True).start()
    try:
        _loop(ch, _Role(episode_type, step_type, make_agent, reply, tuple(episode_errors)), parent_pid, idle_exit_s)
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        beat.join(2.0)
        ch.close(session)
    if ch.dropped:
        print(f"{creds.role} {creds.pid}: dropped {sum(ch.dropped.values())} message(s): "
              + auth.describe_drops(ch.dropped), file=sys.stderr)
    return 0


def _heartbeat(ch: Channel, stop: threading.Event) -> None:
    msg = messages.Alive(role=ch.creds.role, id=ch.creds.pid)
    while not stop.is_set():
        try:
            ch.send(msg)
        except Exception:  # the session is closing
            return
        stop.wait(HEARTBEAT_S)


def _watch_parent(parent_pid: int, stop: threading.Event) -> None:
    """End the process when its parent is gone and the loop has not ended it within ORPHAN_GRACE_S
    (the loop checks the parent between messages; an agent can be busy far longer)."""
    while not stop.wait(0.5):
        if os.getppid() != parent_pid:
            if not stop.wait(ORPHAN_GRACE_S):
                os._exit(1)
            return


def _close(agent: object, reason: str) -> None:
    """Let an agent finish what it writes (an episode video) when its episode ends."""
    close = getattr(agent, "close", None)
    if close is not None:
        try:
            close(reason)
        except Exception as exc:  # an output that cannot be finished must not take the participant down
            print(f"could not finish the episode's outputs: {exc}", file=sys.stderr)


class _Role:
    """What a participant loop serves: message types, agent factory and reply, episode-fatal errors."""

    def __init__(self, episode_type: str, step_type: str, make_agent: Callable[[Any, auth.Credentials], object],
                 reply: Callable[[Any, Any], messages.Message], episode_errors: tuple[type[BaseException], ...]) -> None:
        self.episode_type, self.step_type = episode_type, step_type
        self.make_agent, self.reply, self.episode_errors = make_agent, reply, episode_errors


class _Episode:
    """The participant's current episode: its agent and seed, and the step last answered with its
    reply (kept to answer a resent step again without asking the agent twice)."""

    def __init__(self, agent: object, seed: int) -> None:
        self.agent, self.seed = agent, seed
        self.last_step: int | None = None
        self.last_reply: messages.Message | None = None


def _loop(ch: Channel, role: _Role, parent_pid: int | None, idle_exit_s: float) -> None:
    ep = None
    try:
        ep = _serve_loop(ch, role, parent_pid, idle_exit_s)
    finally:
        if ep is not None:
            _close(ep.agent, "shutdown")


def _serve_loop(ch: Channel, role: _Role, parent_pid: int | None, idle_exit_s: float) -> "_Episode | None":
    """Answer messages until shutdown; return the unfinished episode (or None)."""
    hello = messages.Hello(role=ch.creds.role, id=ch.creds.pid, pid=os.getpid())
    ep = None
    last_msg, last_hello = time.monotonic(), 0.0
    while True:
        if parent_pid is not None and os.getppid() != parent_pid:
            return ep
        now = time.monotonic()
        if ep is None and now - last_hello > HELLO_S:
            ch.send(hello)
            last_hello = now
        msg = ch.inbox.get(HELLO_S)
        if msg is None:
            if now - last_msg > idle_exit_s:
                return ep
            continue
        last_msg = time.monotonic()
        mtype = msg.TYPE
        if mtype == "shutdown":
            return ep
        if mtype == role.episode_type:
            ep = _on_episode(ch, role, ep, msg)
        elif mtype == role.step_type and ep is not None and cast(Any, msg).seed == ep.seed:  # the role's step type has a seed
            ep = _on_step(ch, role, ep, msg)
        elif isinstance(msg, messages.End):
            if ep is not None:
                _close(ep.agent, msg.reason)
            ep = None
        else:
            ch.dropped["stale"] += 1


def _on_episode(ch: Channel, role: _Role, ep: "_Episode | None", msg: Any) -> "_Episode | None":
    """Build the agent for the episode message's seed and say ``ready`` (again, without rebuilding,
    for a resent message of the current episode before any step); ``failed`` when building it
    raises an episode-fatal error."""
    seed = msg.seed
    if ep is not None and ep.seed == seed and ep.last_step is None:
        ch.send(messages.Ready(role=ch.creds.role, id=ch.creds.pid, seed=seed))
        return ep
    if ep is not None:
        _close(ep.agent, "")
    try:
        agent = role.make_agent(msg, ch.creds)
    except role.episode_errors as exc:
        _fail(ch, seed, exc)
        return None
    ch.send(messages.Ready(role=ch.creds.role, id=ch.creds.pid, seed=seed))
    return _Episode(agent, seed)


def _on_step(ch: Channel, role: _Role, ep: "_Episode", msg: Any) -> "_Episode | None":
    """Answer one step (the same reply again for the step just answered; older steps are stale);
    ``failed`` (and the episode dropped) when the agent raises an episode-fatal error."""
    step = msg.step
    if ep.last_step is not None and step <= ep.last_step:
        if step == ep.last_step:
            assert ep.last_reply is not None  # set together with last_step
            ch.send(ep.last_reply)
        else:
            ch.dropped["stale"] += 1
        return ep
    try:
        out = role.reply(ep.agent, msg)
    except role.episode_errors as exc:
        _fail(ch, ep.seed, exc)
        _close(ep.agent, "failed")
        return None
    ep.last_step, ep.last_reply = step, out
    ch.send(out)
    return ep


def _fail(ch: Channel, seed: int, exc: BaseException) -> None:
    """Tell the sim that this participant's episode ``seed`` failed, in one line."""
    reason = " ".join(str(exc).split())[:300] or type(exc).__name__
    print(f"{ch.creds.role} {ch.creds.pid}: episode of seed {seed} failed: {reason}", file=sys.stderr, flush=True)
    ch.send(messages.Failed(role=ch.creds.role, id=ch.creds.pid, seed=seed, reason=reason))
