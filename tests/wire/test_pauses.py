"""Lockstep liveness under pauses: the sim suspended (SIGSTOP, a debugger, a laptop lid) past
Zenoh's lease picks up where it was and gives the rows of an unpaused run; no process is left."""
import csv
import os
import signal
import subprocess
import sys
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


def _wait_for_episode(out, proc, timeout_s: float = 120.0) -> None:
    """Until the run's first episode is under way (its temporary folder exists)."""
    deadline = time.monotonic() + timeout_s
    while not (out / ".tmp").exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    assert (out / ".tmp").exists(), "the run never started an episode"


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
    ref = tmp_path / "ref"
    args = ["--seeds", "0:2", "--no-incidents", "--set", "sim.step_budget_s=120", "--quiet"]
    r = _cli("run", HIGHWAY, *args, "--in-process", "--out", ref)
    assert r.returncode == 0, r.stderr[-2000:]
    out = tmp_path / "paused"
    proc = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "run", str(HIGHWAY), *args, "--out", str(out)],
                            cwd=ROOT, stderr=subprocess.PIPE, text=True)
    children = []
    try:
        _wait_for_episode(out, proc)
        time.sleep(0.5)
        children = _descendants(proc.pid)
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(PAUSE_S)
        os.kill(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=300)  # the old lockstep waited out the 120 s budget of a lost reply
    finally:
        left = _end(proc, children)
    assert proc.returncode == 0, err[-3000:]
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert [r["status"] for r in rows] == ["ok", "ok"], rows
    assert (out / "episodes.csv").read_bytes() == (ref / "episodes.csv").read_bytes()
    assert children and not left, left
