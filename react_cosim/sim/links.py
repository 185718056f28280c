"""The sim host's link to participant processes over Zenoh (sim process): ego planners and RSUs,
identified by ``(role, id)`` with role ``ego`` or ``rsu``. The in-process link, which calls the
participants directly, lives in the composition root (``react_cosim.runner``)."""
from __future__ import annotations

import time

from react_cosim.sim.records import RoleFailure
from react_cosim.wire import keys, messages

REPLY_TYPE = {"ego": "plan", "rsu": "rsu_out"}
ID_FIELD = {"ego": "ego_id", "rsu": "rsu_id"}


class ZenohLink:
    """Talks to participant processes over an open Zenoh session (lockstep, bounded waits).

    Replies for another seed or step are stale: dropped and counted in ``dropped``. A participant
    that does not answer within ``timeout_s`` raises RoleFailure; ``alive(pid)`` may be supplied
    to fail fast when a process is known to be dead.
    """

    def __init__(self, session, run_id: str, participants: list[tuple[str, str]], alive=None):
        from react_cosim.wire import zsession  # noqa: PLC0415

        self.run_id = run_id
        self.participants = list(participants)
        self.down = {p: zsession.Outbox(session, keys.down(run_id, *p)) for p in self.participants}
        self.up = {p: zsession.Inbox(session, keys.up(run_id, *p)) for p in self.participants}
        self.ctl = zsession.Outbox(session, keys.control(run_id))
        self.alive = alive
        self.dropped = 0
        self.hello_seen: set = set()

    def wait_for_participants(self, timeout_s: float) -> None:
        """Block until every participant process has said hello (raise RoleFailure naming the missing)."""
        pending = set(self.participants) - self.hello_seen
        deadline = time.monotonic() + timeout_s
        while pending:
            for p in sorted(pending):
                raw = self.up[p].get(0.05)
                if raw is None:
                    continue
                try:
                    msg = messages.decode(raw)
                except messages.MessageError:
                    self.dropped += 1
                    continue
                if msg["type"] == "hello" and (msg["role"], msg["id"]) == p:
                    self.hello_seen.add(p)
                    pending.discard(p)
            names = ", ".join(f"{r} {i}" for r, i in sorted(pending))
            if pending and time.monotonic() > deadline:
                raise RoleFailure(sorted(pending)[0], f"process(es) {names} did not connect within {timeout_s:.0f} s")
            if pending and self.alive is not None:
                for p in pending:
                    if not self.alive(p):
                        raise RoleFailure(p, f"{p[0]} process {p[1]} exited before connecting")

    def start_episode(self, pid: tuple[str, str], msg: dict) -> None:
        """Drop the participant's unread replies, then send it the episode message."""
        while self.up[pid].get(0) is not None:  # discard anything left from an earlier episode
            pass
        self.down[pid].put(messages.encode(msg))

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float) -> dict:
        """Send each participant its message of this step; return every reply, waiting up to ``timeout_s`` (s) in all."""
        for p, m in outgoing.items():
            self.down[p].put(messages.encode(m))
        replies = {}
        deadline = time.monotonic() + timeout_s
        for p in outgoing:
            role, pid = p
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RoleFailure(p, f"{role} {pid} did not answer step {step} (seed {seed}) within {timeout_s:.1f} s")
                raw = self.up[p].get(min(left, 0.25))
                if raw is None:
                    if self.alive is not None and not self.alive(p):
                        raise RoleFailure(p, f"{role} process {pid} died at step {step} (seed {seed})")
                    continue
                try:
                    msg = messages.decode(raw)
                except messages.MessageError:
                    self.dropped += 1
                    continue
                if msg["type"] != REPLY_TYPE[role] or msg["seed"] != seed or msg["step"] != step \
                        or msg[ID_FIELD[role]] != pid:
                    self.dropped += 1
                    continue
                replies[p] = msg
                break
        return replies

    def end_episode(self, pid: tuple[str, str], seed: int, reason: str) -> None:
        """Tell an ego that episode ``seed`` has ended and why (RSUs get no message)."""
        if pid[0] == "ego":
            self.down[pid].put(messages.encode(messages.make("end", ego_id=pid[1], seed=seed, reason=reason)))

    def shutdown(self) -> None:
        """Tell every participant process on the control key to exit."""
        self.ctl.put(messages.encode(messages.make("shutdown")))

    def parts(self) -> list:
        """Every outbox and inbox of the link, the control outbox last."""
        return [*self.down.values(), *self.up.values(), self.ctl]
