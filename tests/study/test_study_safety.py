"""Study process and input safety (issue 26): SIGTERM and SIGKILL of a study leave no process behind
and --resume finishes it with the rows of a study that never stopped; a resume after an edited
scenario is refused; bad --out paths, a run's folder, oversized studies, --jobs and study names are
refused in one line before anything is built or written; run and study folders never replace each
other's results."""
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest
from conftest import ROOT, STUDY_SCENARIO, study_text

from react_cosim.study import cluster, inputs, spec
from react_cosim.study import run as study_run
from react_cosim.study.db import ResultsDB

SCENARIO = STUDY_SCENARIO
STUDY = study_text("tiny")
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "HF_HUB_OFFLINE": "1"}


def _study(tmp_path, text=STUDY, name="study.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _cli(cwd, *args, timeout=300):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=ENV)


def _one_line_error(p, words):
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert "Traceback" not in p.stderr and p.stderr.startswith("error: ") and words in p.stderr, p.stderr[-2000:]
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def _tree(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).rglob("*")) if p.is_file()}


# -- names and sizes: refused before anything is built -------------------------------------------------

@pytest.mark.parametrize("name", ["..", ".", ".hidden", "-x", "a" * 101, "bad name", "x:y"])
def test_study_names_are_refused_like_scenario_names(tmp_path, name):
    with pytest.raises(spec.StudyError, match="name: expected a name usable as a folder name"):
        spec.load(_study(tmp_path, STUDY.replace("name: tiny", f"name: {json.dumps(name)}")))


def test_a_study_named_dot_dot_writes_nothing_outside_results(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    p = _cli(work, "study", _study(tmp_path, STUDY.replace("name: tiny", 'name: ".."')), "--quiet")
    _one_line_error(p, "name: expected a name usable as a folder name")
    assert list(work.iterdir()) == [] and not (tmp_path / "latest").exists()


def test_a_huge_grid_is_refused_without_building_it(tmp_path, monkeypatch):
    grid = "".join(f"  channel.axis{i}: [{', '.join(str(v) for v in range(10))}]\n" for i in range(7))

    def no_product(*args):
        raise AssertionError("the grid's product was built before its size was checked")

    monkeypatch.setattr(spec.itertools, "product", no_product)
    with pytest.raises(spec.StudyError, match="grid: 10000000 variants; at most 1000"):
        spec.load(_study(tmp_path, STUDY + "grid:\n" + grid))


def test_too_many_episodes_are_refused_before_any_task_is_built(tmp_path):
    text = STUDY.replace('"0:2"', '"0:1000000"') + "grid:\n  channel.loss_p: [" + ", ".join(
        str(i / 100) for i in range(100)) + "]\n"
    with pytest.raises(spec.StudyError, match=r"seeds: 200000000 episodes \(1 scenario\(s\) x 100 variant\(s\) x 2 "
                                              r"planner\(s\) with the baseline x 1000000 seeds\); at most 200000"):
        spec.load(_study(tmp_path, text))
    p = _cli(tmp_path, "study", _study(tmp_path), "--seeds", "0:1000000", "--quiet", "--out", tmp_path / "big")
    _one_line_error(p, "2000000 episodes")
    assert not (tmp_path / "big").exists()
    assert len(spec.tasks(spec.load(_study(tmp_path), seeds="0:100000"))) == 200000  # the bound itself is allowed


@pytest.mark.parametrize("jobs", ["0", "257", "100000"])
def test_jobs_are_bounded(tmp_path, jobs):
    p = _cli(tmp_path, "study", _study(tmp_path), "--jobs", jobs, "--quiet", "--out", tmp_path / "out")
    _one_line_error(p, f"--jobs {jobs}: expected 1 to {cluster.MAX_JOBS} worker processes")
    assert not (tmp_path / "out").exists()
    with pytest.raises(cluster.ClusterError, match="expected 1 to 256"):
        study_run.run(spec.load(_study(tmp_path)), tmp_path / "out", jobs=int(jobs), quiet=True)
    assert not (tmp_path / "out").exists()


def test_the_cli_bound_is_the_cluster_bound():
    from react_cosim.cli import study_cmd

    assert study_cmd.MAX_JOBS == cluster.MAX_JOBS


# -- --out: never a traceback, never another run's results ---------------------------------------------

def test_out_that_is_a_file_or_below_a_file_is_one_line(tmp_path):
    (tmp_path / "file").write_text("x")
    for out, words in ((tmp_path / "file", "is a file, not a folder"),
                       (tmp_path / "file" / "sub", f"{tmp_path / 'file'} is a file, not a folder")):
        p = _cli(tmp_path, "study", _study(tmp_path), "--quiet", "--out", out)
        _one_line_error(p, words)
    assert (tmp_path / "file").read_text() == "x"


def _fake_run_folder(folder):
    folder.mkdir(parents=True)
    for name, text in (("run.json", '{"config_hash": "abc"}\n'), ("summary.json", '{"episodes": 1}\n'),
                       ("episodes.csv", "scenario,seed\nx,0\n"), ("timing.csv", "seed\n0\n")):
        (folder / name).write_text(text)


def test_study_out_onto_a_run_folder_is_refused_and_the_run_is_kept(tmp_path):
    run_dir = tmp_path / "a_run"
    _fake_run_folder(run_dir)
    before = _tree(run_dir)
    for extra in ((), ("--resume",)):
        p = _cli(tmp_path, "study", _study(tmp_path), "--quiet", "--out", run_dir, *extra)
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-2000:]
        assert "holds the results of a run" in p.stderr or "no results.duckdb to resume" in p.stderr
    assert _tree(run_dir) == before


def test_run_overwrite_onto_a_study_folder_is_refused(tmp_path):
    study_dir = tmp_path / "a_study"
    study_dir.mkdir()
    (study_dir / "results.duckdb").write_bytes(b"not opened by the refusal")
    (study_dir / "summary.json").write_text('{"study": "tiny"}\n')
    before = _tree(study_dir)
    for mode in ("--overwrite", "--resume"):
        p = _cli(tmp_path, "run", SCENARIO, "--seeds", "0:1", "--in-process", "--quiet", "--out", study_dir, mode)
        assert p.returncode == 2 and "holds a study's results" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert _tree(study_dir) == before


# -- SIGTERM and SIGKILL: no process left, the database consistent, --resume identical -------------------

SHORT = STUDY.replace('"0:2"', '"0:6"') + "variants:\n  - {duration_s: 25}\n"


def _rows(folder):
    db = ResultsDB(folder, [])
    try:
        rows = db.rows()
        dupes = db.con.execute("SELECT count(*) FROM (SELECT scenario_file, variant, planner, seed, ego_id "
                               "FROM episodes GROUP BY ALL HAVING count(*) > 1)").fetchone()[0]
    finally:
        db.close()
    assert dupes == 0
    return rows


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    d = tmp_path_factory.mktemp("straight")
    st = spec.load(_study(d, SHORT))
    study_run.run(st, d / "out", jobs=2, quiet=True)
    rows = _rows(d / "out")
    assert len(rows) == 12 and all(r["status"] == "ok" for r in rows)
    return rows


def _progress_reader(proc, seen: list[str]):
    def read():
        for chunk in iter(lambda: proc.stderr.read(1), ""):
            seen.append(chunk)
    t = threading.Thread(target=read, daemon=True)
    t.start()
    return t


def _family(proc_pid: int) -> list[psutil.Process]:
    """The study process's descendants and the members of its process group."""
    out = {p.pid: p for p in psutil.Process(proc_pid).children(recursive=True)}
    for p in psutil.process_iter():
        try:
            if p.pid != proc_pid and os.getpgid(p.pid) == proc_pid:
                out[p.pid] = p
        except (ProcessLookupError, psutil.Error):
            continue
    return list(out.values())


def _alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    left = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                left.append(p)
        except psutil.NoSuchProcess:
            continue
    return left


@pytest.mark.sumo
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, "worker", "ctrl-c"])
def test_a_killed_study_leaves_no_process_and_resumes_to_the_same_rows(tmp_path, uninterrupted, sig):
    """SIGTERM or SIGKILL of the study process, SIGKILL of one of its workers (the study then ends
    by itself, the episodes it could not run reported), or Ctrl-C in a terminal (SIGINT to the whole
    process group)."""
    study_file = _study(tmp_path, SHORT)
    out = tmp_path / "out"
    log = open(tmp_path / "stdout", "w")  # noqa: SIM115 - closed below, once the study has ended
    proc = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "study", str(study_file), "--jobs", "2",
                             "--out", str(out)], cwd=tmp_path, env=ENV, stdout=log,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            # SIGINT as in a terminal (a test runner without job control may inherit it ignored)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen: list[str] = []
    reader = _progress_reader(proc, seen)
    family: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 300
        while not re.search(r"\b([1-9]|1[01])/12\b", "".join(seen)) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "".join(seen)[-2000:]  # killed while episodes were still to run
        family = _family(proc.pid)
        assert len(family) >= 2, family  # the pool's workers (and multiprocessing's resource tracker)
        if sig == "worker":
            worker = next(p for p in family if "spawn_main" in " ".join(p.cmdline()))
            worker.kill()
        elif sig == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, sig)
        proc.wait(timeout=120)
        deadline = time.monotonic() + 20
        while _alive(family) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _alive(family) == [], [p.cmdline() for p in _alive(family)]
    finally:  # whatever happened, nothing of this test is left running
        if proc.poll() is None:
            family += _family(proc.pid)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for p in _alive(family):
            p.kill()
        log.close()
    reader.join(timeout=10)
    err = "".join(seen)
    if sig == signal.SIGTERM:
        assert proc.returncode == 143 and "terminated (SIGTERM)" in err and "Traceback" not in err, err[-3000:]
    if sig == "ctrl-c":
        assert proc.returncode == 130 and "interrupted; the workers are stopped" in err and "Traceback" not in err, \
            err[-3000:]
    if sig == "worker":
        lines = (tmp_path / "stdout").read_text()  # tqdm.write's messages go to stdout
        assert proc.returncode == 1 and "not run: " in lines and "Traceback" not in err + lines, err[-3000:] + lines
    committed = _rows(out)  # the database opens, and holds only whole episodes
    assert 1 <= len(committed) < 12 and all(r in uninterrupted for r in committed)
    p = _cli(tmp_path, "study", study_file, "--jobs", "2", "--out", out, "--resume", "--quiet")
    assert p.returncode == 0, p.stderr[-3000:]
    assert _rows(out) == uninterrupted


# -- --resume after an edit: refused, naming what changed ------------------------------------------------

@pytest.mark.sumo
def test_resume_after_the_scenario_was_edited_is_refused(tmp_path):
    scen_src = ROOT / "scenarios" / f"{SCENARIO}.yaml"
    scen = tmp_path / f"{SCENARIO}.yaml"
    text = scen_src.read_text()
    net = re.search(r"^network:\s*(\S+)", text, re.M).group(1)
    text = text.replace(f"network: {net}", f"network: {(scen_src.parent / net).resolve()}")
    scen.write_text(text + "\nduration_s: 30\n" if "\nduration_s:" not in text else
                    re.sub(r"^duration_s:.*$", "duration_s: 30", text, flags=re.M))
    st_file = _study(tmp_path, STUDY.replace(f"[{SCENARIO}]", f"[{scen.name}]").replace('"0:2"', '"0:1"'))
    out = tmp_path / "out"
    study_run.run(spec.load(st_file), out, jobs=1, quiet=True)
    before = _rows(out)
    assert len(before) == 2
    scen.write_text(re.sub(r"^duration_s:.*$", "duration_s: 12", scen.read_text(), flags=re.M))
    with pytest.raises(study_run.StudyRunError, match=r"--resume: .* \[base\]: its scenario \(after the variant's "
                                                      r"overrides\) changed since the study's episodes ran"):
        study_run.run(spec.load(st_file, seeds="0:2"), out, jobs=1, quiet=True, resume=True)
    assert _rows(out) == before
    # a database written before the inputs were recorded: compared on the resolved scenarios it holds
    db = ResultsDB(out, [])
    db.con.execute("DELETE FROM provenance WHERE key = 'inputs'")
    db.close()
    p = _cli(tmp_path, "study", st_file, "--seeds", "0:2", "--out", out, "--resume", "--quiet")
    _one_line_error(p, "its scenario (after the variant's overrides) changed")
    assert _rows(out) == before
    scen.write_text(re.sub(r"^duration_s:.*$", "duration_s: 30", scen.read_text(), flags=re.M))  # restored
    study_run.run(spec.load(st_file, seeds="0:2"), out, jobs=1, quiet=True, resume=True)
    assert len(_rows(out)) == 4


def test_inputs_cover_the_network_bytes_and_the_vlm_weights(tmp_path, monkeypatch):
    st = spec.load(_study(tmp_path, STUDY.replace("planners: [rule]", "planners: [rule, vlm]")))
    key = f"{SCENARIO} [base]"
    first = inputs.study_inputs(st)[key]
    assert first["network"] and first["models"] and set(first) == set(inputs.NAMES)
    from react_cosim.orchestrate import compose

    monkeypatch.setattr(compose, "model_hashes", lambda planners: {"m": "other weights"})
    assert inputs.study_inputs(st)[key]["models"] != first["models"]
    monkeypatch.setattr(inputs.provenance, "file_sha256", lambda path: "other bytes")
    assert inputs.study_inputs(st)[key]["network"] != first["network"]
    no_vlm = spec.load(_study(tmp_path, STUDY))
    assert inputs.study_inputs(no_vlm)[key]["models"] == ""


def test_the_worker_puts_the_model_hashes_into_its_config_hash(monkeypatch):
    """As react-cosim run does: a study's config_hash changes with the VLM weights (issue 27; with
    real weights in tests/study/test_vlm_weights.py)."""
    from react_cosim import scenario
    from react_cosim.orchestrate import compose
    from react_cosim.report import provenance, results
    from react_cosim.study import worker

    class NoEpisode:
        def run(self):
            return None

    monkeypatch.setattr(compose, "compose_episode", lambda *args, **kw: NoEpisode())
    monkeypatch.setattr(results, "episode_rows", lambda result: [])
    monkeypatch.setattr(compose, "model_hashes", lambda planners: {"model_dir": "weights-sha"})
    path = ROOT / "scenarios" / f"{SCENARIO}.yaml"
    got = worker.run_task(str(path), [], "rule", 0)
    sc = scenario.load(path)
    planners = compose.resolve_planners(sc, "rule")
    assert got["config_hash"] == provenance.identity(sc, planners, True, {"model_dir": "weights-sha"})["config_hash"]
    assert got["config_hash"] != provenance.identity(sc, planners, True, {})["config_hash"]


def test_a_sigterm_during_a_commit_waits_for_the_commit_to_end():
    done, before = [], signal.getsignal(signal.SIGTERM)
    with pytest.raises(study_run.Terminated):
        with study_run.sigterm_as_interrupt():
            with study_run._signals_held():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # Python runs a pending handler within a few bytecodes; it is held here
                done.append("committed")
            done.append("not reached")
    assert done == ["committed"]
    assert signal.getsignal(signal.SIGTERM) == before  # the study's handler is gone with it


def test_tasks_the_broken_pool_cannot_take_are_reported_not_run(tmp_path):
    """With tasks submitted a window at a time, a pool broken by a dying worker refuses the next ones:
    they come back as not run (``--resume`` runs them), not as a traceback."""
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool

    class BrokenAfterOne:
        calls = 0

        def submit(self, fn, *args):
            self.calls += 1
            if self.calls > 1:
                raise BrokenProcessPool("a child process terminated abruptly")
            fut = Future()
            fut.set_exception(BrokenProcessPool("a child process terminated abruptly"))
            return fut

        def wait(self, pending):
            return set(pending), set()

        def stop(self):
            raise AssertionError("nothing was raised: the study goes on to its summary")

    todo = spec.tasks(spec.load(_study(tmp_path)))
    lost = study_run._execute(None, todo, BrokenAfterOne(), quiet=True, window=1)
    assert lost == todo
