"""EgoLink implementations: over Zenoh (the real topology) and in-process (benchmarks, tests)."""
from __future__ import annotations

import time

from . import keys, messages
from .simhost import EgoFailure


class InProcessLink:
    """Calls the vehicle planners directly: same logic, no processes, no messaging."""

    def __init__(self) -> None:
        from vehicle.planners import make_planner  # noqa: PLC0415

        self._make = make_planner
        self.planners: dict = {}

    def start_episode(self, ego_id: str, msg: dict) -> None:
        self.planners[ego_id] = self._make(msg)

    def exchange(self, sensors: dict, seed: int, step: int, timeout_s: float) -> dict:
        return {e: self.planners[e].plan(s) for e, s in sensors.items()}

    def end_episode(self, ego_id: str, seed: int, reason: str) -> None:
        self.planners.pop(ego_id, None)


class ZenohLink:
    """Talks to ego processes over an open Zenoh session (lockstep, bounded waits).

    Plans for another seed or step are stale: dropped and counted in ``dropped``. An ego that
    does not answer within ``timeout_s`` raises EgoFailure; ``alive(ego_id)`` may be supplied to
    fail fast when a process is known to be dead.
    """

    def __init__(self, session, run_id: str, ego_ids: list[str], alive=None):
        from . import zsession  # noqa: PLC0415

        self.run_id = run_id
        self.ego_ids = list(ego_ids)
        self.down = {e: zsession.Outbox(session, keys.ego_down(run_id, e)) for e in ego_ids}
        self.up = {e: zsession.Inbox(session, keys.ego_up(run_id, e)) for e in ego_ids}
        self.ctl = zsession.Outbox(session, keys.control(run_id))
        self.alive = alive
        self.dropped = 0
        self.hello_seen: set[str] = set()

    def wait_for_egos(self, timeout_s: float, egos: list[str] | None = None) -> None:
        """Block until every ego process has said hello (raise EgoFailure naming the missing)."""
        pending = set(egos or self.ego_ids) - self.hello_seen
        deadline = time.monotonic() + timeout_s
        while pending:
            for e in sorted(pending):
                raw = self.up[e].get(0.05)
                if raw is None:
                    continue
                try:
                    msg = messages.decode(raw)
                except messages.MessageError:
                    self.dropped += 1
                    continue
                if msg["type"] == "hello" and msg["ego_id"] == e:
                    self.hello_seen.add(e)
                    pending.discard(e)
            if pending and time.monotonic() > deadline:
                raise EgoFailure(sorted(pending)[0], f"ego process(es) {', '.join(sorted(pending))} did not "
                                 f"connect within {timeout_s:.0f} s")
            if pending and self.alive is not None:
                for e in pending:
                    if not self.alive(e):
                        raise EgoFailure(e, f"ego process {e} exited before connecting")

    def start_episode(self, ego_id: str, msg: dict) -> None:
        # discard anything left over from an earlier episode
        while self.up[ego_id].get(0) is not None:
            pass
        self.down[ego_id].put(messages.encode(msg))

    def exchange(self, sensors: dict, seed: int, step: int, timeout_s: float) -> dict:
        for e, s in sensors.items():
            self.down[e].put(messages.encode(s))
        plans = {}
        deadline = time.monotonic() + timeout_s
        for e in sensors:
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise EgoFailure(e, f"ego {e} did not answer step {step} (seed {seed}) within {timeout_s:.1f} s")
                raw = self.up[e].get(min(left, 0.25))
                if raw is None:
                    if self.alive is not None and not self.alive(e):
                        raise EgoFailure(e, f"ego process {e} died at step {step} (seed {seed})")
                    continue
                try:
                    msg = messages.decode(raw)
                except messages.MessageError:
                    self.dropped += 1
                    continue
                if msg["type"] != "plan" or msg["seed"] != seed or msg["step"] != step or msg["ego_id"] != e:
                    self.dropped += 1
                    continue
                plans[e] = msg["waypoints"]
                break
        return plans

    def end_episode(self, ego_id: str, seed: int, reason: str) -> None:
        self.down[ego_id].put(messages.encode(messages.make("end", ego_id=ego_id, seed=seed, reason=reason)))

    def shutdown(self) -> None:
        self.ctl.put(messages.encode(messages.make("shutdown")))

    def parts(self) -> list:
        return [*self.down.values(), *self.up.values(), self.ctl]
