"""The Zenoh topology: spawned roles, separate commands, loopback-only config, dead ego handling."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, run_cli

from react_cosim.wire import zsession

pytestmark = pytest.mark.zenoh
SCEN = ROOT / "scenarios" / "downtown_midblock_crash_hidden_by_van.yaml"


def test_default_config_is_loopback_only_without_multicast():
    port = zsession.free_port()
    conf = zsession.config_summary(zsession.make_config(listen=[f"tcp/127.0.0.1:{port}"]))
    assert conf["mode"] == "peer"
    assert conf["scouting/multicast/enabled"] is False
    assert conf["listen/endpoints"] == [f"tcp/127.0.0.1:{port}"]
    with pytest.raises(ValueError):
        zsession.check_endpoint("udp/224.0.0.1:7447")


def test_run_over_zenoh_matches_in_process_and_repeats_byte_identically(tmp_path):
    outs = []
    for name, extra in (("z1", []), ("z2", []), ("inproc", ["--in-process"])):
        out = tmp_path / name
        p = run_cli("run", SCEN, "--seeds", "0:2", "--out", out, "--quiet", *extra)
        assert p.returncode == 0, p.stderr
        outs.append((out / "episodes.csv").read_bytes())
    assert outs[0] == outs[1] == outs[2]
    summary = json.loads((tmp_path / "z1" / "summary.json").read_text())
    for k in ("scenario", "planner", "seeds", "episodes", "ego_collisions", "collision_rate", "mean_min_clearance_m",
              "sim_time_s", "wall_time_s"):
        assert k in summary
    assert summary["episodes"] == 2 and summary["seeds"] == "0:2"


def test_separate_sim_rsu_and_vehicle_commands_give_the_same_results(tmp_path):
    ref = tmp_path / "ref"
    assert run_cli("run", SCEN, "--seeds", "1:2", "--out", ref, "--quiet").returncode == 0
    port = zsession.free_port()
    ep = f"tcp/127.0.0.1:{port}"
    keys = tmp_path / "keys"
    sim = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "sim", str(SCEN), "--seeds", "1:2", "--listen", ep,
                            "--run-id", "t3", "--out", str(tmp_path / "sep"), "--quiet", "--secrets-dir", str(keys)],
                           cwd=ROOT)
    deadline = time.monotonic() + 60
    while not (keys / "trust.json").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert oct((keys / "ego_ego0.secret").stat().st_mode & 0o777) == "0o600"
    veh = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "vehicle", "--connect", ep, "--ego", "ego0",
                            "--secret-file", str(keys / "ego_ego0.secret"), "--trust-file", str(keys / "trust.json"),
                            "--idle-exit-s", "30"], cwd=ROOT)
    rsu = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "rsu", "--connect", ep, "--rsu", "rsu0",
                            "--secret-file", str(keys / "rsu_rsu0.secret"), "--idle-exit-s", "30"], cwd=ROOT)
    try:
        assert sim.wait(120) == 0
        assert veh.wait(30) == 0 and rsu.wait(30) == 0
    finally:
        for p in (sim, veh, rsu):
            if p.poll() is None:
                p.kill()
    sep = (tmp_path / "sep" / "episodes.csv").read_bytes()
    assert sep == (ref / "episodes.csv").read_bytes()
    row = list(csv.DictReader(open(tmp_path / "sep" / "episodes.csv")))[0]
    assert int(row["alerts_accepted"]) > 0  # the RSU's alerts went through


def test_killed_ego_fails_its_episode_quickly_and_run_continues(tmp_path):
    out = tmp_path / "kill"
    long_scen = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"  # 110 s episodes
    proc = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "run", str(long_scen), "--seeds", "0:2",
                             "--no-incidents", "--out", str(out), "--quiet"], cwd=ROOT, stderr=subprocess.DEVNULL)
    try:
        vehicle_pid = None
        deadline = time.monotonic() + 60
        while vehicle_pid is None and time.monotonic() < deadline:
            ps = subprocess.run(["pgrep", "-f", f"vehicle .*parent-pid {proc.pid}"], capture_output=True,
                                text=True).stdout.split()
            vehicle_pid = int(ps[0]) if ps else None
            time.sleep(0.1)
        assert vehicle_pid, "ego process not found"
        while not (out / "timing.csv").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.8)  # mid-episode (an episode takes about 2 s of wall time here)
        os.kill(vehicle_pid, signal.SIGKILL)
        rc = proc.wait(120)
    finally:
        if proc.poll() is None:
            proc.kill()
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert rows[0]["status"] == "failed" and "ego0" in rows[0]["message"]
    assert "died" in rows[0]["message"]  # noticed as a dead process, not by waiting out a reply timeout
    assert rc == 1  # some episode failed, exit is clean
    assert len(rows) == 2 and rows[1]["status"] == "ok"  # the run respawned the ego and continued
