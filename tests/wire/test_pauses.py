"""Lockstep liveness under pauses: the sim suspended (SIGSTOP, a debugger, a laptop lid) past
Zenoh's lease picks up where it was and gives the rows of an unpaused run; no process is left."""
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

pytestmark = [pytest.mark.zenoh, pytest.mark.sumo]
HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"  # 110 s episodes
PAUSE_S = 20.0  # past Zenoh's lease (10 s), which drops the link and what was in flight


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
