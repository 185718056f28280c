"""The process loop shared by the ego and RSU roles: one Zenoh session, authenticated lockstep replies.

Loop: while idle, say ``hello`` every 0.2 s. On the role's episode message, build a fresh agent
(the heavy set-up: imports, model, road raster) and then say ``ready`` for that seed; answer every
per-step message with the agent's reply for the same seed and step; ``end`` drops the agent (and
hello starts again, so a participant that was frozen and resumes rejoins); exit on ``shutdown``,
when the parent process is gone (if ``parent_pid`` is given) or after ``idle_exit_s`` without
messages. A heartbeat thread sends ``alive`` every ``HEARTBEAT_S`` seconds, also while the agent is
being built or is answering, so the sim can tell a slow participant from a dead or frozen one.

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
from typing import Callable

from react_cosim.wire import auth, keys, messages, zsession

HEARTBEAT_S = 1.0
HELLO_S = 0.2


class Channel:
    """One participant's side of its link: signs what it sends, checks what it receives."""

    def __init__(self, session, creds: auth.Credentials):
        self.creds = creds
        self.epoch = time.time_ns()  # a later process of the same participant has a larger epoch
        self.out_seq, self.in_seq = auth.Sequence(), auth.Sequence()
        self.dropped: Counter = Counter()
        self._send_lock = threading.Lock()
        self._count_lock = threading.Lock()
        self.up = zsession.Outbox(session, keys.up(creds.run_id, creds.role, creds.pid))
        self.inbox = zsession.Inbox(session, keys.down(creds.run_id, creds.role, creds.pid), accept=self._accept)

    def send(self, msg: dict) -> None:
        """Sign and publish one message."""
        c = self.creds
        with self._send_lock:
            self.up.put(messages.encode(auth.seal(c, msg, self.epoch, self.out_seq.next(), "up")))

    def _accept(self, raw: bytes):
        """The decoded message when it is authentic and new; None (counted) otherwise."""
        try:
            msg = messages.decode(raw)
            auth.open_envelope(self.creds, msg, "down", self.in_seq)
        except Exception as exc:  # never let an exception out of Zenoh's callback
            self._count(auth.drop_reason(exc))
            return None
        return msg

    def _count(self, reason: str) -> None:
        with self._count_lock:  # not the send lock: a blocked send must never hold up Zenoh's receiving thread
            self.dropped[reason] += 1

    def close(self, session) -> None:
        """Undeclare the subscriber and publisher, then close the session."""
        zsession.close_all(session, [self.inbox, self.up])


def serve(creds: auth.Credentials, connect: list[str], *, episode_type: str, step_type: str,
          make_agent: Callable[[dict, auth.Credentials], object], reply: Callable[[object, dict], dict],
          parent_pid: int | None = None, idle_exit_s: float = 600.0, allow_remote: bool = False, tls=None) -> int:
    """Run one participant until shutdown; returns the exit code."""
    session = zsession.open_session(connect=connect, allow_remote=allow_remote, tls=tls)
    ch = Channel(session, creds)
    stop = threading.Event()
    beat = threading.Thread(target=_heartbeat, args=(ch, stop), daemon=True)
    beat.start()
    try:
        _loop(ch, episode_type, step_type, make_agent, reply, parent_pid, idle_exit_s)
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
    msg = messages.make("alive", role=ch.creds.role, id=ch.creds.pid)
    while not stop.is_set():
        try:
            ch.send(msg)
        except Exception:  # the session is closing
            return
        stop.wait(HEARTBEAT_S)


def _close(agent, reason: str) -> None:
    """Let an agent finish what it writes (an episode video) when its episode ends."""
    close = getattr(agent, "close", None)
    if close is not None:
        try:
            close(reason)
        except Exception as exc:  # an output that cannot be finished must not take the participant down
            print(f"could not finish the episode's outputs: {exc}", file=sys.stderr)


def _loop(ch: Channel, episode_type: str, step_type: str, make_agent, reply, parent_pid, idle_exit_s) -> None:
    agent = None
    try:
        agent = _serve_loop(ch, episode_type, step_type, make_agent, reply, parent_pid, idle_exit_s)
    finally:
        if agent is not None:
            _close(agent, "shutdown")


def _serve_loop(ch: Channel, episode_type: str, step_type: str, make_agent, reply, parent_pid, idle_exit_s):
    """Answer messages until shutdown; return the agent of an unfinished episode (or None)."""
    role, pid = ch.creds.role, ch.creds.pid
    hello = messages.make("hello", role=role, id=pid, pid=os.getpid())
    agent, seed = None, None
    last_msg, last_hello = time.monotonic(), 0.0
    while True:
        if parent_pid is not None and os.getppid() != parent_pid:
            return agent
        now = time.monotonic()
        if agent is None and now - last_hello > HELLO_S:
            ch.send(hello)
            last_hello = now
        msg = ch.inbox.get(HELLO_S)
        if msg is None:
            if now - last_msg > idle_exit_s:
                return agent
            continue
        last_msg = time.monotonic()
        mtype = msg["type"]
        if mtype == "shutdown":
            return agent
        if mtype == episode_type:
            if agent is not None:
                _close(agent, "")
            agent, seed = None, msg["seed"]
            agent = make_agent(msg, ch.creds)
            ch.send(messages.make("ready", role=role, id=pid, seed=seed))
        elif mtype == step_type and agent is not None and msg["seed"] == seed:
            ch.send(reply(agent, msg))
        elif mtype == "end":
            if agent is not None:
                _close(agent, msg["reason"])
            agent = None
        else:
            ch.dropped["stale"] += 1
