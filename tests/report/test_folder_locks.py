"""The result-folder lock holds for --overwrite as for --resume (issue 26): a run's baseline_*
folder is written under its parent's lock, so a second run into that folder, or an --overwrite of
the parent that would remove a baseline another run writes, is refused with one line and nothing
is touched. Another process's lock is simulated by holding ``outdir.Lock`` in this test process."""
import errno
import hashlib
import os
import subprocess
import sys

import pytest
from conftest import ROOT

from react_cosim.report import outdir

NAME = "intersection_crash_just_past_t_junction_exit"


def _cli(cwd, *args):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})


def _tree(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != ".lock"}


def _results(folder):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "run.json").write_text('{"config_hash": "x"}\n')
    (folder / "episodes.csv").write_text("scenario,seed,status\nx,0,ok\n")
    (folder / "summary.json").write_text("{}\n")


@pytest.mark.parametrize("mode", ["--overwrite", "--resume"])
def test_a_run_into_the_baseline_folder_of_a_writing_run_is_refused(tmp_path, mode):
    parent = tmp_path / "out"
    _results(parent / "baseline_nominal")
    before = _tree(parent)
    held = outdir.Lock(parent)  # the paired run that writes out/ and out/baseline_nominal/
    try:
        p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--in-process", "--quiet", mode,
                 "--out", parent / "baseline_nominal")
    finally:
        held.release()
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert f"lies inside {parent.resolve()}, which another run is writing into" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert _tree(parent) == before


def test_overwrite_does_not_remove_a_baseline_folder_another_run_writes(tmp_path):
    parent = tmp_path / "out"
    _results(parent)
    _results(parent / "baseline_nominal")
    before = _tree(parent)
    held = outdir.Lock(parent / "baseline_nominal")  # a run started with --out out/baseline_nominal
    try:
        for extra in ((), ("--planner", "rule", "--baseline", "nominal")):
            p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--in-process", "--quiet", "--overwrite",
                     "--out", parent, *extra)
            assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-2000:]
            assert "baseline_nominal: another run is writing into this folder" in p.stderr
            assert _tree(parent) == before
    finally:
        held.release()


def test_the_folders_this_process_holds_are_not_busy_for_it(tmp_path):
    lock = outdir.Lock(tmp_path / "a")
    try:
        assert not outdir.busy(tmp_path / "a")
        inner = outdir.Lock(tmp_path / "a" / "baseline_rule")  # a paired run's baseline, same process
        inner.release()
    finally:
        lock.release()
    assert not outdir.busy(tmp_path / "a")


def test_a_lock_held_for_an_instant_is_tried_again(tmp_path, monkeypatch):
    """Another process's busy() probe holds a folder's lock for an instant; a run locking that
    folder in the same instant used to be refused ("another run is writing"). Lock now tries
    again: held three times, then free, the folder is locked; held every time, it is refused."""
    real_flock, held = outdir.fcntl.flock, []

    def flock(fd, op):
        if len(held) < held_for:
            held.append(op)
            raise BlockingIOError(errno.EWOULDBLOCK, "held")
        return real_flock(fd, op)

    monkeypatch.setattr(outdir.fcntl, "flock", flock)
    monkeypatch.setattr(outdir, "LOCK_RETRY_S", 0.0)
    held_for = 3
    lock = outdir.Lock(tmp_path / "a")
    assert len(held) == 3
    lock.release()
    held.clear()
    held_for = outdir.LOCK_TRIES
    with pytest.raises(outdir.OutputError, match="another run is writing"):
        outdir.Lock(tmp_path / "b")
    assert len(held) == outdir.LOCK_TRIES


def test_busy_tells_a_free_folder_from_one_another_process_holds(tmp_path):
    free = tmp_path / "free"
    free.mkdir()
    (free / ".lock").write_text("")
    assert not outdir.busy(free)
    held = tmp_path / "held"
    held.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDWR | "
                               "os.O_CREAT); fcntl.flock(fd, fcntl.LOCK_EX); print('held', flush=True); time.sleep(60)",
                               str(held / ".lock")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        assert outdir.busy(held)
    finally:
        holder.kill()
        holder.wait(30)
