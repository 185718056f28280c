"""The ego-vehicle process: one Zenoh session, one ego, lockstep replies.

Loop: wait for ``episode`` (build the planner), then answer every ``sensor`` with a ``plan`` for
the same seed and step, until ``end``; repeat; exit on ``shutdown``, when the parent process is
gone (if ``parent_pid`` is given) or after ``idle_exit_s`` without messages. Malformed messages are
dropped and counted, never fatal. Says ``hello`` every 0.2 s until the first episode arrives.
"""
from __future__ import annotations

import os
import sys
import time

from react_cosim import keys, messages, zsession

from .planners import make_planner


def serve(run_id: str, ego_id: str, connect: list[str], listen: list[str] = (), parent_pid: int | None = None,
          idle_exit_s: float = 600.0) -> int:
    """Run the ego role until shutdown. Returns a process exit code."""
    session = zsession.open_session(listen=listen, connect=connect)
    inbox = zsession.Inbox(session, keys.ego_down(run_id, ego_id))
    ctl = zsession.Inbox(session, keys.control(run_id))
    up = zsession.Outbox(session, keys.ego_up(run_id, ego_id))
    hello = messages.encode(messages.make("hello", ego_id=ego_id, pid=os.getpid()))
    planner, seed = None, None
    dropped = 0
    episodes = 0
    last_msg = time.monotonic()
    last_hello = 0.0
    try:
        while True:
            if ctl.get(0) is not None:
                break
            if parent_pid is not None and os.getppid() != parent_pid:
                break
            now = time.monotonic()
            if planner is None and now - last_hello > 0.2:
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
            if msg["ego_id"] != ego_id:
                dropped += 1
                continue
            if msg["type"] == "episode":
                planner, seed = make_planner(msg), msg["seed"]
                episodes += 1
            elif msg["type"] == "sensor":
                if planner is None or msg["seed"] != seed:
                    dropped += 1
                    continue
                wps = planner.plan(msg)
                up.put(messages.encode(messages.make("plan", ego_id=ego_id, seed=seed, step=msg["step"], waypoints=wps)))
            elif msg["type"] == "end":
                planner = None
    finally:
        zsession.close_all(session, [inbox, ctl, up])
    if dropped:
        print(f"vehicle {ego_id}: dropped {dropped} malformed or stale message(s)", file=sys.stderr)
    return 0
