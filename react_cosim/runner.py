"""Runs a scenario over seeds: the sim role, with ego processes spawned here or joined from elsewhere."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from . import metrics, zsession
from .links import InProcessLink, ZenohLink
from .results import ResultWriter
from .scenario import Scenario
from .simhost import EgoRecord, Episode, EpisodeResult, RoleFailure


class Progress:
    """One status line per episode on stderr; a live step counter when stderr is a terminal."""

    def __init__(self, total: int, quiet: bool = False):
        self.total, self.done, self.quiet = total, 0, quiet
        self.tty = sys.stderr.isatty()
        self.t0 = time.monotonic()

    def step(self, seed: int):
        if not self.tty or self.quiet:
            return None

        def cb(k: int, n: int) -> None:
            if k % 50 == 0:
                print(f"\r[{self.done}/{self.total}] seed {seed}: step {k}/{n}", end="", file=sys.stderr, flush=True)
        return cb

    def episode(self, result: EpisodeResult) -> None:
        self.done += 1
        if self.quiet:
            return
        outcome = "; ".join(f"{e.ego_id} {'COLLIDED at %.1f s' % e.collision_time_s if e.collided else 'no collision'}"
                            for e in result.egos) if result.status == "ok" else f"FAILED: {result.message}"
        eta = (time.monotonic() - self.t0) / self.done * (self.total - self.done)
        print(f"\r[{self.done}/{self.total}] seed {result.seed}: {outcome} "
              f"({result.sim_time_s:.0f} s sim in {result.wall_time_s:.1f} s; ETA {eta:.0f} s)", file=sys.stderr, flush=True)


class RoleProcesses:
    """Ego and RSU processes spawned by ``react-cosim run`` (subprocesses: never fork a Zenoh session)."""

    def __init__(self, participants: list[tuple[str, str]], endpoint: str, run_id: str):
        self.participants, self.endpoint, self.run_id = participants, endpoint, run_id
        self.procs: dict[tuple[str, str], subprocess.Popen] = {}
        for p in participants:
            self.spawn(p)

    def spawn(self, pid: tuple[str, str]) -> None:
        role, name = pid
        cmd = [sys.executable, "-m", "react_cosim.cli", "vehicle" if role == "ego" else "rsu", "--connect",
               self.endpoint, "--run-id", self.run_id, "--ego" if role == "ego" else "--rsu", name,
               "--parent-pid", str(os.getpid())]
        self.procs[pid] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL)

    def alive(self, pid: tuple[str, str]) -> bool:
        p = self.procs.get(pid)
        return p is not None and p.poll() is None

    def respawn_dead(self) -> list[tuple[str, str]]:
        dead = [e for e in self.participants if not self.alive(e)]
        for e in dead:
            self.spawn(e)
        return dead

    def stop(self, timeout_s: float = 5.0) -> None:
        deadline = time.monotonic() + timeout_s
        for p in self.procs.values():
            while p.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
        for p in self.procs.values():
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(2.0)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


def run(scenario: Scenario, seeds: range, out_dir: Path, *, planner: str = "nominal", incidents: bool = True,
        endpoint: str | None = None, spawn_egos: bool = True, run_id: str = "react", gui: bool = False,
        in_process: bool = False, quiet: bool = False) -> dict:
    """Run every seed; write episodes.csv, timing.csv and summary.json under out_dir; return the summary."""
    writer = ResultWriter(out_dir)
    progress = Progress(len(seeds), quiet)
    ego_ids = [e.ego_id for e in scenario.egos]
    participants = [("rsu", r.rsu_id) for r in scenario.rsus] + [("ego", e) for e in ego_ids]
    session = link = procs = None
    try:
        if in_process:
            link = InProcessLink()
        else:
            endpoint = endpoint or f"tcp/127.0.0.1:{zsession.free_port()}"
            session = zsession.open_session(listen=[endpoint])
            if spawn_egos:
                procs = RoleProcesses(participants, endpoint, run_id)
            link = ZenohLink(session, run_id, participants, alive=procs.alive if procs else None)
            if not quiet and not spawn_egos:
                names = ", ".join(f"{r} {i}" for r, i in participants)
                print(f"sim listening on {endpoint} (run id '{run_id}'); waiting for {names}", file=sys.stderr)
        for seed in seeds:
            if isinstance(link, ZenohLink):
                if procs:
                    for e in procs.respawn_dead():
                        link.hello_seen.discard(e)
                try:
                    link.wait_for_participants(scenario.sim.startup_timeout_s)
                except RoleFailure as exc:
                    result = EpisodeResult(scenario.name, seed, planner, incidents, "failed", str(exc), 0.0, 0.0,
                                           egos=[EgoRecord(e) for e in ego_ids])
                    writer.add(result)
                    progress.episode(result)
                    continue
            ep = Episode(scenario, seed, link, incidents=incidents, planner=planner, gui=gui,
                         progress=progress.step(seed))
            result = ep.run()
            if result.status != "ok" and isinstance(link, ZenohLink) and result.failed_pid is not None:
                link.hello_seen.discard(result.failed_pid)
            writer.add(result)
            progress.episode(result)
    finally:
        if isinstance(link, ZenohLink):
            try:
                link.shutdown()
            except Exception:
                pass
        if procs:
            procs.stop()
        if session is not None:
            zsession.close_all(session, link.parts() if isinstance(link, ZenohLink) else [])
    summary = metrics.summarize(writer.rows, scenario=scenario.name, planner=planner, seeds=seeds,
                                incidents=incidents, sim_time_s=writer.sim_s, wall_time_s=writer.wall_s)
    writer.close(summary)
    return summary
