"""Runs under faults and hostile peers: a frozen ego, a peer that impersonates the ego, the RSU and
the sim, poisons plan fields and floods every key, and the VLM planner on a saturated machine."""
import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import ROOT

from react_cosim.wire import keys, messages, zsession

pytestmark = [pytest.mark.zenoh, pytest.mark.sumo]
HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"
DOWNTOWN = ROOT / "scenarios" / "downtown_midblock_crash_hidden_by_van.yaml"


def _cli(*args, timeout=600, env=None):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=env)


def _hostile(endpoint: str, stop: threading.Event, sent: list) -> None:
    """Impersonate every role, poison plan fields, flood the keys: bounded in count and time."""
    session = zsession.open_session(connect=[endpoint])
    outs = {k: zsession.Outbox(session, k) for k in
            [keys.up("react", "ego", "ego0"), keys.up("react", "rsu", "rsu0"), keys.down("react", "ego", "ego0"),
             keys.down("react", "rsu", "rsu0")]}
    plan = {"type": "plan", "ego_id": "ego0", "seed": 0, "step": 0, "fused": False,
            "waypoints": [[0.0, 0.0, 0.0, 30.0], [5.0, 150.0, 0.0, 30.0]], "epoch": 1,
            "v2x": {"accepted": 777, "terminations": 0, "rejected": {"stale": 5}, "first_valid_t_s": 1.0, "active": 1},
            "react": {"wall_ms_new": 5}}

    def mac(c):
        return lambda data: c * 32
    deadline = time.monotonic() + 90
    n = 0
    try:
        while not stop.is_set() and time.monotonic() < deadline and n < 400000:
            for step in range(0, 1200, 7):
                forged = {**plan, "step": step, "seq": n}
                outs[keys.up("react", "ego", "ego0")].put(messages.raw_frame(forged))
                outs[keys.up("react", "rsu", "rsu0")].put(messages.encode(
                    messages.RsuOut(rsu_id="rsu0", seed=0, step=step, alerts=(b"{}",)), 1, n, mac(b"1")))
                outs[keys.down("react", "ego", "ego0")].put(messages.encode(messages.Shutdown(), 10**19, n, mac(b"2")))
                outs[keys.down("react", "rsu", "rsu0")].put(b"\x00" * 16)
                outs[keys.down("react", "ego", "ego0")].put(messages.raw_frame(  # the sim impersonated
                    {"type": "sensor", "ego_id": "ego0", "seed": 0, "step": step, "epoch": 10**19, "seq": n}, b"", mac(b"3")))
                outs[keys.down("react", "rsu", "rsu0")].put(messages.encode(messages.RsuObs(
                    rsu_id="rsu0", seed=0, step=step, t_s=0.0, vehicles=[], collisions=[["ego0", "car0"]]), 10**19, n,
                    mac(b"3")))
                outs[keys.down("react", "ego", "ego0")].put(json.dumps(  # a peer of the old schema
                    {"schema": 4, "type": "shutdown", "epoch": 10**19, "seq": n, "mac": "5" * 64}).encode())
                n += 7
            outs[keys.down("react", "ego", "ego0")].put(messages.raw_frame(
                {"type": "episode", "ego_id": "ego0", "seed": 0, "epoch": 10**19, "seq": n}, b"", mac(b"4")))
            time.sleep(0.01)
    finally:
        sent.append(n)
        zsession.close_all(session, list(outs.values()))


def test_a_hostile_peer_changes_no_row(tmp_path):
    ref = tmp_path / "ref"
    assert _cli("run", DOWNTOWN, "--seeds", "0:2", "--in-process", "--quiet", "--out", ref).returncode == 0
    port = zsession.free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    out = tmp_path / "attacked"
    run = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "run", str(DOWNTOWN), "--seeds", "0:2", "--quiet",
                            "--out", str(out), "--zenoh-endpoint", endpoint], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    stop, sent = threading.Event(), []
    time.sleep(1.5)
    attacker = threading.Thread(target=_hostile, args=(endpoint, stop, sent), daemon=True)
    attacker.start()
    try:
        _, err = run.communicate(timeout=300)
    finally:
        stop.set()
        attacker.join(30)
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, err[-2000:]
    assert (out / "episodes.csv").read_bytes() == (ref / "episodes.csv").read_bytes()
    assert sent and sent[0] > 1000
    dropped = json.loads((out / "summary.json").read_text())["messages_dropped"]
    assert sum(dropped.values()) > 100, dropped


@pytest.mark.slow
def test_a_frozen_ego_fails_its_episode_and_the_run_goes_on(tmp_path):
    out = tmp_path / "stop"
    proc = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "run", str(HIGHWAY), "--seeds", "0:3",
                             "--no-incidents", "--out", str(out), "--quiet"], cwd=ROOT, stderr=subprocess.DEVNULL)
    try:
        vehicle = None
        deadline = time.monotonic() + 120
        while vehicle is None and time.monotonic() < deadline:
            ps = subprocess.run(["pgrep", "-f", f"vehicle .*parent-pid {proc.pid}"], capture_output=True, text=True)
            vehicle = int(ps.stdout.split()[0]) if ps.stdout.split() else None
            time.sleep(0.1)
        while not (out / ".tmp").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        os.kill(vehicle, signal.SIGSTOP)
        time.sleep(12.0)
        try:
            os.kill(vehicle, signal.SIGCONT)
        except ProcessLookupError:
            pass  # the sim had killed it already
        rc = proc.wait(300)
    finally:
        if proc.poll() is None:
            proc.kill()
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert [r["status"] for r in rows] == ["failed", "ok", "ok"], rows
    assert "frozen" in rows[0]["message"] and rc == 1


@pytest.mark.slow
def test_vlm_through_zenoh_on_a_saturated_machine_equals_in_process(tmp_path):
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(4)]
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    try:
        outs = []
        for name, extra in (("zenoh", []), ("inproc", ["--in-process"])):
            p = _cli("run", HIGHWAY, "--seeds", "0:1", "--planner", "vlm", "--out", tmp_path / name, "--quiet", *extra,
                     env=env, timeout=900)
            assert p.returncode == 0, p.stderr[-2000:]
            outs.append((tmp_path / name / "episodes.csv").read_bytes())
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert outs[0] == outs[1]
    assert json.loads((tmp_path / "zenoh" / "summary.json").read_text())["planner_calls"] > 10
