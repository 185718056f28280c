"""The process loop shared by the ego and RSU roles: one Zenoh session, lockstep replies.

Loop: say ``hello`` every 0.2 s while idle; on the role's episode message build a fresh agent;
answer every per-step message with the agent's reply for the same seed and step; exit on
``shutdown``, when the parent process is gone (if ``parent_pid`` is given) or after
``idle_exit_s`` without messages. Malformed or stale messages are dropped and counted.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Callable

from react_cosim.wire import keys, messages, zsession


def serve(role: str, pid: str, run_id: str, connect: list[str], *, episode_type: str, step_type: str,
          make_agent: Callable[[dict], object], reply: Callable[[object, dict], dict],
          parent_pid: int | None = None, idle_exit_s: float = 600.0, allow_remote: bool = False) -> int:
    """Run one participant until shutdown; returns the exit code."""
    session = zsession.open_session(connect=connect, allow_remote=allow_remote)
    inbox = zsession.Inbox(session, keys.down(run_id, role, pid))
    ctl = zsession.Inbox(session, keys.control(run_id))
    up = zsession.Outbox(session, keys.up(run_id, role, pid))
    hello = messages.encode(messages.make("hello", role=role, id=pid, pid=os.getpid()))
    id_field = "ego_id" if role == "ego" else "rsu_id"
    agent, seed = None, None
    dropped = 0
    last_msg = time.monotonic()
    last_hello = 0.0
    try:
        while True:
            if ctl.get(0) is not None:
                break
            if parent_pid is not None and os.getppid() != parent_pid:
                break
            now = time.monotonic()
            if agent is None and now - last_hello > 0.2:
                up.put(hello)
                last_hello = now
            raw = inbox.get(0.2)
            if raw is None:
                if now - last_msg > idle_exit_s:
                    break
                continue
            last_msg = time.monotonic()
            try:
                msg = messages.decode(raw)
            except messages.MessageError:
                dropped += 1
                continue
            if msg.get(id_field) != pid:
                dropped += 1
                continue
            if msg["type"] == episode_type:
                agent, seed = make_agent(msg), msg["seed"]
            elif msg["type"] == step_type:
                if agent is None or msg["seed"] != seed:
                    dropped += 1
                    continue
                up.put(messages.encode(reply(agent, msg)))
            elif msg["type"] == "end":
                agent = None
    finally:
        zsession.close_all(session, [inbox, ctl, up])
    if dropped:
        print(f"{role} {pid}: dropped {dropped} malformed or stale message(s)", file=sys.stderr)
    return 0
