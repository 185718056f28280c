"""The status line of a run: one line per episode on stderr, with a live step counter on a terminal."""
from __future__ import annotations

import sys
import time

from react_cosim.sim.records import EpisodeResult


class Progress:
    """One status line per episode on stderr, naming the planner (``[1/10] planner rule, seed 0: ...``);
    a live step counter when stderr is a terminal. ``total``: the episodes to run."""

    def __init__(self, total: int, quiet: bool = False, planner: str = ""):
        self.total, self.done, self.quiet = total, 0, quiet
        self.who = f"planner {planner}, " if planner else ""
        self.tty = sys.stderr.isatty()
        self.t0 = time.monotonic()

    def step(self, seed: int):
        """A step callback ``cb(k, n)`` that redraws the counter every 50 steps, or None when quiet or not a terminal."""
        if not self.tty or self.quiet:
            return None

        def cb(k: int, n: int) -> None:
            if k % 50 == 0:
                print(f"\r[{self.done}/{self.total}] {self.who}seed {seed}: step {k}/{n}", end="", file=sys.stderr, flush=True)
        return cb

    def episode(self, result: EpisodeResult) -> None:
        """Count a finished episode and print its outcome, times (s) and the ETA (s) of the rest."""
        self.done += 1
        if self.quiet:
            return
        outcome = "; ".join(f"{e.ego_id} {'COLLIDED at %.1f s' % (e.collision_time_s or 0.0) if e.collided else 'no collision'}"
                            for e in result.egos) if result.status == "ok" else f"FAILED: {result.message}"
        eta = (time.monotonic() - self.t0) / self.done * (self.total - self.done)
        print(f"\r[{self.done}/{self.total}] {self.who}seed {result.seed}: {outcome} "
              f"({result.sim_time_s:.0f} s sim in {result.wall_time_s:.1f} s; ETA {eta:.0f} s)", file=sys.stderr, flush=True)
