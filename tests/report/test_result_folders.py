"""Result folders are never destroyed: new dated folders by default, a lock, refusal of folders
with results unless --overwrite or --resume, nothing touched by a run that fails to start, and
--resume giving the files of a run that never stopped."""
import csv
import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
from conftest import ROOT

from react_cosim.report import outdir

NAME = "intersection_crash_just_past_t_junction_exit"
pytestmark = pytest.mark.sumo


def _cli(cwd, *args, timeout=300, env=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def _run(cwd, out, *extra):
    return _cli(cwd, "run", NAME, "--planner", "rule", "--in-process", "--quiet", "--out", out, *extra)


def _tree(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != ".lock"}


def test_default_folders_are_new_each_time_and_latest_points_at_the_newest(tmp_path):
    for _ in range(2):
        p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--planner", "rule", "--in-process", "--quiet")
        assert p.returncode == 0, p.stderr
    parent = tmp_path / "results" / NAME
    dated = sorted(d for d in parent.iterdir() if not d.is_symlink())
    assert len(dated) == 2 and all((d / "episodes.csv").is_file() for d in dated)
    assert (parent / "latest").resolve() == dated[-1].resolve()


def test_folder_with_results_is_refused_and_left_as_it_was(tmp_path):
    out = tmp_path / "out"
    assert _run(tmp_path, out, "--seeds", "0:1").returncode == 0
    before = _tree(out)
    p = _run(tmp_path, out, "--seeds", "0:1")
    assert p.returncode == 2 and "holds the results of an earlier run" in p.stderr and "Traceback" not in p.stderr
    assert _tree(out) == before


def test_failed_start_with_overwrite_leaves_the_results_byte_identical(tmp_path):
    out = tmp_path / "out"
    assert _run(tmp_path, out, "--seeds", "0:1").returncode == 0
    before = _tree(out)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--quiet", "--overwrite", "--out", out,
                 "--zenoh-endpoint", f"tcp/127.0.0.1:{port}")
    assert p.returncode == 2 and "cannot open a Zenoh session" in p.stderr and "Traceback" not in p.stderr
    assert _tree(out) == before
    p = _run(tmp_path, out, "--seeds", "0:1", "--seeds", "5:3", "--overwrite")  # a bad seed range: nothing touched
    assert p.returncode == 2 and _tree(out) == before


def test_a_second_run_into_a_locked_folder_is_refused(tmp_path):
    out = tmp_path / "busy"
    lock = outdir.Lock(out)
    try:
        p = _run(tmp_path, out, "--seeds", "0:1")
    finally:
        lock.release()
    assert p.returncode == 2 and "another run is writing into this folder" in p.stderr
    assert not (out / "episodes.csv").exists()


def test_resume_gives_the_files_of_a_run_that_never_stopped(tmp_path):
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    assert _run(tmp_path, straight, "--seeds", "0:3").returncode == 0
    assert _run(tmp_path, resumed, "--seeds", "0:2").returncode == 0
    p = _run(tmp_path, resumed, "--seeds", "0:3", "--resume")
    assert p.returncode == 0, p.stderr
    assert (resumed / "episodes.csv").read_bytes() == (straight / "episodes.csv").read_bytes()
    summary = json.loads((resumed / "summary.json").read_text())
    assert summary["resumed_seeds"] == 2 and summary["episodes"] == 3
    p = _run(tmp_path, resumed, "--seeds", "0:4", "--resume", "--set", "sim.stop_when_egos_done=false")
    assert p.returncode == 2 and "--resume needs the same configuration" in p.stderr


def test_overwrite_removes_a_stale_baseline(tmp_path):
    out = tmp_path / "out"
    assert _run(tmp_path, out, "--seeds", "0:1", "--baseline", "alert_brake").returncode == 0
    assert (out / "baseline_alert_brake" / "episodes.csv").is_file()
    assert _run(tmp_path, out, "--seeds", "0:1", "--overwrite").returncode == 0
    assert not (out / "baseline_alert_brake").exists()


def test_summary_records_the_resolved_configuration(tmp_path):
    out = tmp_path / "out"
    assert _run(tmp_path, out, "--seeds", "0:1", "--set", "channel.loss_p=0.25").returncode == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["overrides"] == ["channel.loss_p=0.25"] and s["resolved_scenario"]["channel"]["loss_p"] == 0.25
    assert len(s["config_hash"]) == 64 and s["version"] and "commit" in s
    assert json.loads((out / "run.json").read_text())["config_hash"] == s["config_hash"]


def test_an_output_path_that_cannot_be_a_folder_is_a_clean_error(tmp_path):
    (tmp_path / "file").write_text("x")
    p = _run(tmp_path, tmp_path / "file" / "sub", "--seeds", "0:1")
    assert p.returncode == 2 and "cannot use it as the output folder" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.zenoh
def test_ctrl_c_ends_with_one_line_and_kill_leaves_no_temporary_files(tmp_path):
    scen = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"  # long episodes
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(tmpdir)}
    outs = {}
    for sig in (signal.SIGINT, signal.SIGKILL):
        out = tmp_path / f"out_{sig.name}"
        # SIGINT as in a terminal: a test runner started in the background by a shell without job
        # control inherits SIGINT ignored, and so would the run (it then finished its seeds)
        proc = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "run", str(scen), "--seeds", "0:30",
                                 "--no-incidents", "--out", str(out), "--quiet"], cwd=tmp_path, env=env,
                                stderr=subprocess.PIPE, text=True, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        deadline = time.monotonic() + 120
        while not (out / ".tmp").exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        time.sleep(1.0)
        os.killpg(proc.pid, sig)  # as a terminal's Ctrl-C (or kill -9) reaches the foreground group
        _, err = proc.communicate(timeout=60)
        outs[sig] = (proc.returncode, err, out, proc.pid)
    rc, err, out, _ = outs[signal.SIGINT]
    assert rc == 130 and "Traceback" not in err and "KeyboardInterrupt" not in err
    assert [ln for ln in err.splitlines() if ln.strip()] == [
        f"interrupted; the episodes finished so far are in {out}/episodes.csv (finish them with --resume)"]
    assert list(csv.DictReader(open(out / "episodes.csv"))) is not None and not (out / ".tmp").exists()
    assert list(tmpdir.iterdir()) == []  # the route files live in the output folder, not in TMPDIR
    for _, _, _, pid in outs.values():  # the ego and RSU processes end with their sim, even a killed one
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and subprocess.run(["pgrep", "-f", f"parent-pid {pid}"]).returncode == 0:
            time.sleep(0.2)
        assert subprocess.run(["pgrep", "-f", f"parent-pid {pid}"], capture_output=True).returncode == 1


def _fake_run(folder, seeds_status, egos=1):
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({"config_hash": "h"}))
    with open(folder / "episodes.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["seed", "ego_id", "status"])
        for seed, statuses in seeds_status.items():
            for k, st in enumerate(statuses):
                w.writerow([seed, f"ego{k}", st])
    (folder / "timing.csv").write_text("seed,ego_id\n" + "".join(f"{s},ego0\n" for s in seeds_status))


def test_resume_keeps_only_complete_seeds_of_the_range_asked_for(tmp_path):
    _fake_run(tmp_path / "r", {0: ["ok", "ok"], 1: ["ok"], 2: ["ok", "failed"], 3: ["ok", "ok"]})
    kept = outdir.prepare(tmp_path / "r", "resume", {"config_hash": "h"}, seeds=range(0, 3), egos=2)
    assert kept.seeds == {0}  # 1 lacks an ego's row, 2 failed, 3 is outside the range


def test_resume_of_a_damaged_file_is_a_clean_error(tmp_path):
    _fake_run(tmp_path / "d", {0: ["ok"]})
    (tmp_path / "d" / "episodes.csv").write_text("seed,ego_id,status\nnot-a-seed,ego0,ok\n")
    with pytest.raises(outdir.OutputError, match="damaged"):
        outdir.prepare(tmp_path / "d", "resume", {"config_hash": "h"})


def test_overwrite_keeps_a_baseline_folder_that_no_run_wrote(tmp_path):
    _fake_run(tmp_path / "o", {0: ["ok"]})
    mine = tmp_path / "o" / "baseline_my_notes"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    outdir.prepare(tmp_path / "o", "overwrite", {"config_hash": "x"})
    assert (mine / "notes.txt").read_text() == "mine" and not (tmp_path / "o" / "episodes.csv").exists()
