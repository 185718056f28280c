"""Studies: strict study files, the same rows as 'react-cosim run' whatever the job count, each
episode committed at once, --resume running only what is missing, and the paired summary."""
import csv
import os
import subprocess
import sys

import pytest
from conftest import ROOT, STUDY_SCENARIO, study_text

from react_cosim import scenario
from react_cosim.orchestrate.options import RunOptions, Topology
from react_cosim.orchestrate.run import run
from react_cosim.report.results import text_row
from react_cosim.scenario.settings import BOUND_PLANNERS, PLANNERS
from react_cosim.study import run as study_run
from react_cosim.study import spec
from react_cosim.study.db import ResultsDB

SCENARIO = STUDY_SCENARIO
BOUNDS_REGISTERED = set(BOUND_PLANNERS) <= set(PLANNERS)
STUDY = study_text("tiny")


def _study(tmp_path, text=STUDY):
    p = tmp_path / "study.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, words", [
    (STUDY.replace("version: 1", "version: 2"), "version: expected 1"),
    (STUDY.replace("planners: [rule]", "planners: [teleport]"), "planners: expected a non-empty list"),
    (STUDY.replace(SCENARIO, "no_such"), "'no_such': no such scenario"),
    (STUDY + "grid:\n  rsus.0.comm_range_m: []\n", "grid.rsus.0.comm_range_m: expected a non-empty list"),
    (STUDY + "colour: red\n", "colour: unknown key"),
    (STUDY.replace('"0:2"', '"5:2"'), "seeds:"),
])
def test_bad_study_files_are_refused_naming_the_field(tmp_path, text, words):
    with pytest.raises(spec.StudyError, match=words.replace("[", r"\[")):
        spec.load(_study(tmp_path, text))


def test_a_variant_that_does_not_apply_is_refused_before_anything_runs(tmp_path):
    st = spec.load(_study(tmp_path, STUDY + "grid:\n  rsus.7.comm_range_m: [100]\n"))
    with pytest.raises(spec.StudyError, match="variant rsus.7.comm_range_m=100 does not apply"):
        study_run.run(st, tmp_path / "out", jobs=1, quiet=True)
    assert not (tmp_path / "out").exists()


def test_grid_and_explicit_variants_expand():
    text = STUDY + "grid:\n  rsus.0.comm_range_m: [100, 300]\n  channel.loss_p: [0.0, 0.5]\nvariants:\n  - {v2x.max_age_s: 1.0}\n"
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        st = spec.load(_study(Path(d), text))
    assert len(st.variants) == 5
    assert st.variants[0].set_args() == ["rsus.0.comm_range_m=100", "channel.loss_p=0.0"]
    assert len(spec.tasks(st)) == 5 * 2 * 2  # variants x (baseline + rule) x seeds


@pytest.mark.sumo
def test_rows_equal_react_cosim_run_whatever_the_job_count(tmp_path):
    st = spec.load(_study(tmp_path))
    summary = study_run.run(st, tmp_path / "j1", jobs=1, quiet=True)
    base_row, one = summary["results"]
    assert base_row["role"] == "baseline" and base_row["planner"] == "nominal" and base_row["collision_rate"] == 1.0
    assert "crr" not in base_row
    assert one["planner"] == "rule" and one["paired_pairs"] == 2 and one["baseline_collisions"] == 2
    pooled = {r["family"]: r for r in summary["pooled"]}
    assert set(pooled) == {"intersection", "all"}
    assert pooled["all"]["pairs"] == 2 and pooled["all"]["crr"] == one["crr"]
    study_run.run(st, tmp_path / "j2", jobs=2, quiet=True)
    rows = {}
    for name in ("j1", "j2"):
        db = ResultsDB(tmp_path / name, [])
        rows[name] = [{k: v for k, v in r.items()} for r in db.rows()]
        db.close()
    assert rows["j1"] == rows["j2"] and len(rows["j1"]) == 4
    rule = [r for r in rows["j1"] if r["planner"] == "rule"]
    clear = [float(r["min_clearance_m"]) for r in rule]
    assert one["mean_min_clearance_m"] == pytest.approx(sum(clear) / 2, abs=1e-4) and one["mean_min_clearance_m_n"] == 2
    lo, hi = one["mean_min_clearance_m_ci95"]
    assert lo <= one["mean_min_clearance_m"] <= hi
    assert one["travel_time_cost_n"] == 0  # the baseline collided on both seeds: no pair for the cost
    sc = scenario.load(ROOT / "scenarios" / f"{SCENARIO}.yaml")
    for planner in ("nominal", "rule"):
        run(RunOptions(sc, range(0, 2), tmp_path / f"run_{planner}", planner=planner, quiet=True))
        with open(tmp_path / f"run_{planner}" / "episodes.csv", newline="") as f:
            want = list(csv.DictReader(f))
        got = [r for r in rows["j1"] if r["planner"] == planner]
        assert [text_row(r, want[0]) for r in got] == want
    # one study row against the Zenoh topology (sim, ego and RSU processes over loopback)
    run(RunOptions(sc, range(1, 2), tmp_path / "zenoh_rule", planner="rule", quiet=True, topology=Topology()))
    with open(tmp_path / "zenoh_rule" / "episodes.csv", newline="") as f:
        (want,) = list(csv.DictReader(f))
    (got,) = [r for r in rows["j1"] if r["planner"] == "rule" and r["seed"] == 1]
    assert text_row(got, want) == want and want["status"] == "ok"


@pytest.mark.sumo
def test_dask_local_cluster_gives_the_same_rows(tmp_path):
    st = spec.load(_study(tmp_path))
    study_run.run(st, tmp_path / "local", jobs=1, quiet=True)
    study_run.run(st, tmp_path / "dask", jobs=2, quiet=True, executor="dask")
    a, b = ResultsDB(tmp_path / "local", []), ResultsDB(tmp_path / "dask", [])
    assert a.rows() == b.rows() and len(a.rows()) == 4
    a.close()
    b.close()


@pytest.mark.sumo
def test_resume_runs_only_what_is_missing(tmp_path):
    st = spec.load(_study(tmp_path))
    full = tmp_path / "full"
    study_run.run(st, full, jobs=1, quiet=True)
    cut = tmp_path / "cut"
    study_run.run(st, cut, jobs=1, quiet=True)
    db = ResultsDB(cut, [])
    db.con.execute("DELETE FROM episodes WHERE planner = 'rule' AND seed = 1")  # as if killed before it committed
    db.con.execute("UPDATE episodes SET status = 'failed' WHERE planner = 'nominal' AND seed = 1")
    kept = db.rows("WHERE status = 'ok'")
    db.close()
    with pytest.raises(study_run.StudyRunError, match="--resume"):
        study_run.run(st, cut, jobs=1, quiet=True)
    study_run.run(st, cut, jobs=1, resume=True, quiet=True)
    db_cut, db_full = ResultsDB(cut, []), ResultsDB(full, [])
    assert db_cut.rows() == db_full.rows()
    assert all(r in db_cut.rows() for r in kept)
    n = len(db_full.rows())
    db_cut.close()
    db_full.close()
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "export", str(full)], capture_output=True, text=True,
                       timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    import duckdb

    assert duckdb.sql(f"SELECT count(*) FROM '{full / 'episodes.parquet'}'").fetchall()[0][0] == n
    with open(full / "episodes.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == n


@pytest.mark.sumo
def test_study_writes_per_episode_outputs_that_change_no_row(tmp_path):
    from react_cosim.study import worker

    st = spec.load(_study(tmp_path, STUDY.replace('"0:2"', '"0:1"')))
    study_run.run(st, tmp_path / "plain", jobs=1, quiet=True)
    study_run.run(st, tmp_path / "out", jobs=1, quiet=True,
                  outputs={"sumo": ("fcd", "collisions"), "trace": True, "video": None, "keep_replay": True})
    a, b = ResultsDB(tmp_path / "plain", []), ResultsDB(tmp_path / "out", [])
    try:
        assert a.rows() == b.rows() and len(a.rows()) == 2
    finally:
        a.close()
        b.close()
    assert not (tmp_path / "plain" / worker.EPISODES_DIR).exists()
    for planner in ("nominal", "rule"):
        folder = worker.episode_dir(tmp_path / "out", SCENARIO, "base", planner, 0)
        names = {p.name for p in folder.iterdir()}
        assert {"trace.csv.gz", "commands.csv", "episode.rou.xml"} <= names, names
        assert any(n.startswith("fcd.") for n in names) and any(n.startswith("collisions.") for n in names), names
    assert (worker.episode_dir(tmp_path / "out", SCENARIO, "base", "rule", 0) / "speed.png").stat().st_size > 1000
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "study", str(_study(tmp_path)), "--sumo-output", "fcd,gps",
                        "--out", str(tmp_path / "bad"), "--quiet"], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 2 and "--sumo-output 'fcd,gps': expected" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "bad").exists()
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "study", str(_study(tmp_path)), "--video-format", "gif",
                        "--out", str(tmp_path / "bad"), "--quiet"], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 2 and "--video-format gif: only with --video" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "bad").exists()  # as run refuses it, not silently ignored


def test_episode_folders_of_odd_variant_names_stay_inside_and_apart(tmp_path):
    from react_cosim.study import worker

    a = worker.episode_dir(tmp_path, SCENARIO, "rsus.0.at={edge: e/1, pos_m: 5}", "rule", 3)
    b = worker.episode_dir(tmp_path, SCENARIO, "rsus.0.at={edge: e_1, pos_m: 5}", "rule", 3)
    assert a != b and a.parent.parent.parent.parent == tmp_path / worker.EPISODES_DIR
    assert worker.episode_dir(tmp_path, SCENARIO, "..", "rule", 0).resolve().is_relative_to(tmp_path / "episodes")
    assert worker.episode_dir(tmp_path, SCENARIO, "base", "rule", 0) == tmp_path / "episodes" / SCENARIO / "base" / "rule" / "0"


def test_workers_do_not_load_pyarrow_or_duckdb():
    code = ("import sys; sys.path.insert(0, %r); from react_cosim.study import worker; "
            "r = worker.run_task(%r, [], 'nominal', 0); "
            "print('pyarrow' in sys.modules, 'duckdb' in sys.modules, 'libsumo' in sys.modules, len(r['rows']))"
            % (str(ROOT), str(ROOT / "scenarios" / f"{SCENARIO}.yaml")))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.stdout.split() == ["False", "False", "True", "1"], p.stderr[-2000:]


def test_study_cli_bad_input_is_one_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "study", str(_study(tmp_path, "version: 1\n")), "--quiet"],
                       capture_output=True, text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 2 and p.stderr.startswith("error: ") and "Traceback" not in p.stderr


def test_every_packaged_study_validates_and_its_variants_apply_to_its_scenarios():
    from react_cosim.scenario import packaged

    names = sorted(p.stem for p in packaged.studies_dir().glob("*.yaml"))
    assert {"crr_all_scenarios", "rsu_placement_highway", "rsu_placement_downtown", "channel_loss",
            "planner_latency"} <= set(names)
    for name in names:
        if name == "benchmark" and not BOUNDS_REGISTERED:
            continue  # names the bound planners; tests/sim/test_benchmark_scenes.py loads it once they exist
        st = spec.load(name)  # by name, from any folder
        assert st.description and st.baseline == "nominal"
        for sc_file in st.scenarios:
            for v in st.variants:
                scenario.load(sc_file, v.set_args())  # raises ScenarioError naming the override otherwise
    assert len(spec.load("crr_all_scenarios").scenarios) == len(list(packaged.scenarios_dir().glob("*.yaml"))) == 20


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    """A small placement study (two RSU positions x two ranges, one seed) run and reported."""
    tmp = tmp_path_factory.mktemp("report")
    text = STUDY.replace('"0:2"', '"0:1"') + "grid:\n  rsus.0.at.pos_m: [20, 60]\n  rsus.0.comm_range_m: [50, 600]\n"
    out = tmp / "out"
    study_run.run(spec.load(_study(tmp, text)), out, jobs=2, quiet=True)
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "report", str(out)], capture_output=True, text=True,
                       timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    return out


@pytest.mark.sumo
def test_report_renders_tables_and_every_plot(reported, tmp_path):
    import base64
    import re

    out = reported
    page = (out / "report.html").read_text()
    assert page.count("<table>") == 6 and "rsus.0.comm_range_m=600" in page  # per scenario, pooled, placement, benchmark
    assert "RSU placement map, " + SCENARIO + " rule" in page
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', page)
    assert len(images) >= 5  # collision rates, pooled CRR, CRR against each axis, heat map, placement map
    assert all(base64.b64decode(b)[:8] == b"\x89PNG\r\n\x1a\n" for b in images)
    assert "http" not in page.replace("http-equiv", "")  # self-contained: nothing to fetch
    md = (out / "report.md").read_text()
    for name in re.findall(r"\(report_files/([^)]+)\)", md):
        assert (out / "report_files" / name).read_bytes()[:4] == b"\x89PNG"
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "report", str(tmp_path)], capture_output=True,
                       text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 2 and "no results.duckdb" in p.stderr


@pytest.mark.sumo
def test_placement_table_lists_each_position_and_range(reported):
    md = (reported / "report.md").read_text()
    section = md.split("## RSU placement\n", 1)[1].split("\n## ", 1)[0]
    rows = [line.split(" | ") for line in section.splitlines() if line.startswith(f"| {SCENARIO} | ")]
    assert len(rows) == 4 and {r[2] for r in rows} == {"rule"}  # 2 positions x 2 ranges
    assert {r[1] for r in rows} == {f"pos_m={p},comm_range_m={r}" for p in (20, 60) for r in (50, 600)}
    assert len({r[3] for r in rows}) == 2 and {r[4] for r in rows} == {"50", "600"}


@pytest.mark.sumo
def test_report_renders_in_headless_chromium(reported):
    """The report opened from a file:// URL in headless Chromium, with background networking off and
    every host name resolving to nothing: every table has rows, every image decoded, no console error."""
    from browser import open_page  # noqa: PLC0415  (tests/study/browser.py: skips without Chromium)

    with open_page((reported / "report.html").resolve().as_uri()) as driver:
        tables = driver.execute_script(
            "return Array.from(document.querySelectorAll('table')).map(t => "
            "[t.rows.length, t.getBoundingClientRect().height])")
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth, i.naturalHeight])")
        errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    assert len(tables) == 6 and all(n > 1 and h > 0 for n, h in tables), tables  # 3 + the benchmark's 3
    assert len(images) >= 5 and all(ok and w > 0 and h > 0 for _, ok, w, h in images), images
    assert errors == []


def test_planner_answers_dropped_by_the_episodes_are_summed_and_reported(tmp_path, capsys):
    """What each episode's clients dropped (forged, malformed, replayed answers) reaches the study:
    summed by reason, and a line per episode that dropped any (a pool whose tasks return canned results)."""
    from collections import Counter
    from concurrent.futures import Future

    st = spec.load(_study(tmp_path, STUDY.replace("planners: [rule]\nbaseline: nominal\n", "planners: [vlm]\n")))
    todo = spec.tasks(st)
    canned = iter([{"malformed": 2}, {}, {"malformed": 1, "unauthenticated": 4}])

    class Pool:
        def submit(self, fn, *args):
            f = Future()
            f.set_result({"rows": [{"status": "ok"}], "planner_answers_dropped": next(canned)})
            return f

        def wait(self, pending):
            return set(pending), set()

        def shutdown(self, wait=True, cancel_futures=False):
            pass

    class DB:
        committed = []

        def commit(self, scenario_file, variant, role, result):
            self.committed.append(result)

    drops = Counter()
    assert len(todo) == 2
    lost = study_run._execute(DB(), todo, Pool(), quiet=True, drops=drops)
    assert lost == [] and len(DB.committed) == 2
    assert drops == Counter(malformed=2)  # the two tasks' canned results, in submission order
    said = capsys.readouterr()
    lines = [ln for ln in (said.out + said.err).splitlines() if "planner service answers dropped" in ln]
    assert len(lines) == 1 and lines[0].endswith("seed 0: malformed 2"), lines  # none for the task without drops
