"""The study's results database without SUMO: typed columns from the row schema, a database of
text columns (written before the columns were typed) migrated on --resume and read as it is by
report and export, damaged and locked files refused in one line and left untouched, and the
report's header, p-values, clearance intervals, lead times and Markdown escaping."""
import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import duckdb
import pytest
from conftest import ROOT

from react_cosim.cli import main
from react_cosim.report import stats
from react_cosim.report.results import COLUMN_TYPES, EPISODE_COLUMNS, STUDY_COLUMNS, column_type, text_row, typed_row
from react_cosim.study import report, spec
from react_cosim.study import run as study_run
from react_cosim.study.db import DB_FILE, ResultsDB

SCENARIO = "intersection_crash_just_past_t_junction_exit"
EVERY = STUDY_COLUMNS


def _row(seed: int, planner: str, collided: bool, clearance: str = "1.250", lead: str = "3.5", **extra) -> dict:
    """One episodes.csv row (strings, as a worker returns it)."""
    row = {c: "" for c in EPISODE_COLUMNS}
    row.update({"scenario": "t_junction", "seed": str(seed), "ego_id": "ego0", "planner": planner, "incidents": "1",
                "status": "ok", "collided": str(int(collided)), "collision_time_s": "20.5" if collided else "",
                "collision_with": "v3" if collided else "", "min_clearance_m": clearance, "sim_time_s": "40.0",
                "arrived": "0", "alerts_sent": "12", "alerts_accepted": "3", "alerts_rejected": "4",
                "rejected_by_reason": "replay=1;stale=3", "alert_lead_time_s": lead, "progress_m": "380.5",
                "planner_calls": "7", "accident_frames": "0", "framewise_collision_frames": "0"})
    row.update(extra)
    return row


def _study_file(tmp_path: Path, seeds: str = "0:2", planners: str = "[rule]", name: str = "tiny",
                description: str = "") -> Path:
    p = tmp_path / f"{name.replace('/', '_')}.yaml"
    p.write_text(f"version: 1\nname: {json.dumps(name)}\ndescription: {json.dumps(description)}\n"
                 f"scenarios: [{SCENARIO}]\nseeds: \"{seeds}\"\nplanners: {planners}\nbaseline: nominal\n")
    return p


def _fill(db: ResultsDB, study: spec.Study, outcomes: dict[tuple[str, int], bool], **extra) -> None:
    """Commit one episode per (planner, seed) with the given collision outcome; provenance as a study writes it."""
    db.set_provenance({"study": study_run._fingerprint(study), "study_file": str(study.path),
                       "study_as_run": spec.to_record(study)})
    variant = study.variants[0]
    for (planner, seed), hit in sorted(outcomes.items()):
        role = "baseline" if planner == study.baseline else "planner"
        db.commit(SCENARIO, variant, role, {"rows": [_row(seed, planner, hit, **extra)], "resolved": {"name": "x"},
                                            "config_hash": "h"})


def _typed_folder(tmp_path: Path, seeds: int = 2) -> tuple[Path, spec.Study]:
    st = spec.load(_study_file(tmp_path, f"0:{seeds}"))
    out = tmp_path / "study"
    out.mkdir()
    db = ResultsDB(out, [])
    _fill(db, st, {(p, s): p == "nominal" for p in ("nominal", "rule") for s in range(seeds)})
    db.close()
    return out, st


def _cli(*args) -> tuple[int, str, str]:
    """``react-cosim ARGS`` in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


# --- types from the row schema ---------------------------------------------------------------

def test_every_episodes_column_has_a_type_and_text_round_trips():
    assert set(EVERY) == set(COLUMN_TYPES)
    with pytest.raises(KeyError, match="no type"):
        column_type("a_column_nobody_typed")
    row = _row(3, "rule", True, incident_type="rear_end;stalled_vehicle", incident_lane="0;1",
               incident_pos_m="12.50;80.00", incident_trigger_m=";40.00", stuck_vehicles="2")
    row = {c: row.get(c, "") for c in EVERY}
    typed = typed_row(row)
    assert typed["seed"] == 3 and typed["collided"] is True and typed["arrived"] is False
    assert typed["min_clearance_m"] == 1.25 and typed["travel_time_s"] is None
    assert typed["rejected_by_reason"] == {"replay": 1, "stale": 3}
    assert typed["incident_lane"] == [0, 1] and typed["incident_trigger_m"] == [None, 40.0]
    assert typed["incident_type"] == ["rear_end", "stalled_vehicle"]
    assert text_row(typed) == row


def test_sum_and_avg_work_on_a_study_database_without_casts(tmp_path):
    out, _ = _typed_folder(tmp_path, seeds=3)
    con = duckdb.connect(str(out / DB_FILE), read_only=True)
    try:
        assert con.execute("SELECT sum(collided), avg(min_clearance_m) FROM episodes").fetchall() == [(3, 1.25)]
        assert con.execute("SELECT sum(alerts_sent), max(rejected_by_reason['stale']) FROM episodes "
                           "WHERE NOT collided AND alert_lead_time_s > 3").fetchall() == [(36, 3)]
        types = dict(con.execute("SELECT column_name, data_type FROM information_schema.columns "
                                 "WHERE table_name = 'episodes'").fetchall())
    finally:
        con.close()
    assert {c: types[c] for c in EVERY} == {c: column_type(c).sql for c in EVERY}
    assert types["collided"] == "BOOLEAN" and types["seed"] == "BIGINT" and types["min_clearance_m"] == "DOUBLE"
    assert types["incident_pos_m"] == "DOUBLE[]"
    code, _, err = _cli("export", out)
    assert code == 0, err
    parquet = dict((r[0], r[1]) for r in duckdb.sql(f"DESCRIBE SELECT * FROM '{out / 'episodes.parquet'}'").fetchall())
    assert parquet["collided"] == "BOOLEAN" and parquet["min_clearance_m"] == "DOUBLE" and parquet["seed"] == "BIGINT"
    assert duckdb.sql(f"SELECT sum(collided) FROM '{out / 'episodes.parquet'}'").fetchall() == [(3,)]


# --- a database written before the columns were typed --------------------------------------

def _legacy_folder(tmp_path: Path) -> tuple[Path, spec.Study, list[dict]]:
    """A study folder as the code before typed columns wrote it: every column VARCHAR but seed."""
    st = spec.load(_study_file(tmp_path, "0:2"))
    out = tmp_path / "legacy"
    out.mkdir()
    con = duckdb.connect(str(out / DB_FILE))
    cols = ["scenario_file VARCHAR", "variant VARCHAR", "role VARCHAR"]
    cols += [f'"{c}" {"INTEGER" if c == "seed" else "VARCHAR"}' for c in EVERY]
    con.execute(f"CREATE TABLE episodes ({', '.join(cols)})")
    con.execute("CREATE TABLE variants (scenario_file VARCHAR, variant VARCHAR, overrides VARCHAR, resolved VARCHAR, "
                "config_hash VARCHAR)")
    con.execute("CREATE TABLE provenance (key VARCHAR, value VARCHAR)")
    rows = []
    for planner in ("nominal", "rule"):
        for seed in (0, 1):
            row = _row(seed, planner, planner == "nominal", clearance="0.000" if planner == "nominal" else "2.125")
            rec = [SCENARIO, "base", "baseline" if planner == "nominal" else "planner"]
            rec += [int(row[c]) if c == "seed" else row.get(c, "") for c in EVERY]
            con.execute(f"INSERT INTO episodes VALUES ({', '.join('?' * len(rec))})", rec)
            rows.append({c: row.get(c, "") for c in EVERY})
    from react_cosim.scenario import load  # noqa: PLC0415
    from react_cosim.study import inputs  # noqa: PLC0415

    resolved = inputs._resolved_json(load(st.scenarios[0]))  # as that code recorded it: resume compares it
    con.execute("INSERT INTO variants VALUES (?, 'base', '{}', ?, 'h')", [SCENARIO, resolved])
    con.executemany("INSERT INTO provenance VALUES (?, ?)",
                    [("study", study_run._fingerprint(st)), ("study_file", str(st.path)),
                     ("study_as_run", spec.to_record(st))])
    con.close()
    with pytest.raises(duckdb.BinderException):  # what the issue saw
        duckdb.connect(str(out / DB_FILE), read_only=True).execute("SELECT sum(collided) FROM episodes")
    return out, st, rows


def test_a_text_database_is_read_as_it_is_by_report_and_export_and_typed_on_resume(tmp_path):
    out, st, rows = _legacy_folder(tmp_path)
    before = (out / DB_FILE).read_bytes()
    db = ResultsDB(out, [], read_only=True)
    typed = db.rows()
    db.close()
    assert [text_row(r, EVERY) for r in typed] == rows and typed[0]["collided"] is True
    assert _cli("report", out)[0] == 0 and _cli("export", out)[0] == 0
    assert (out / DB_FILE).read_bytes() == before  # read through a typed copy in memory
    assert duckdb.sql(f"SELECT sum(collided) FROM '{out / 'episodes.parquet'}'").fetchall() == [(2,)]
    summary = study_run.run(st, out, jobs=1, resume=True, quiet=True)  # every task is committed: nothing runs
    assert summary["not_run"] == 0 and [r["collision_rate"] for r in summary["results"]] == [1.0, 0.0]
    con = duckdb.connect(str(out / DB_FILE), read_only=True)
    try:
        assert con.execute("SELECT sum(collided), avg(min_clearance_m) FROM episodes").fetchall() == [(2, 1.0625)]
    finally:
        con.close()
    db = ResultsDB(out, [], read_only=True)
    assert db.rows() == typed
    db.close()


B38AB24_ACTOR_KEYS = {"actor_id", "vtype", "route", "depart_s", "depart_lane", "depart_pos_m", "depart_speed_mps",
                      "lane_changes"}  # an actor in the resolved record before speed_factor existed


def test_the_resolved_record_of_actors_without_speed_factor_is_the_one_older_databases_hold():
    from react_cosim.report import provenance  # noqa: PLC0415
    from react_cosim.scenario import load  # noqa: PLC0415

    name = ROOT / "scenarios" / "downtown_midblock_crash_hidden_by_van.yaml"
    actors = provenance.identity(load(name), {}, True, {})["resolved"]["scenario"]["actors"]
    assert actors and all(set(a) == B38AB24_ACTOR_KEYS for a in actors)  # so --resume of such a study is not refused
    set_one = provenance.identity(load(name, ["actors.0.speed_factor=0.8"]), {}, True, {})["resolved"]["scenario"]
    assert set_one["actors"][0]["speed_factor"] == 0.8 and all("speed_factor" not in a for a in set_one["actors"][1:])


def test_a_refused_resume_of_a_text_database_leaves_the_file_as_it_was(tmp_path):
    out, st, _ = _legacy_folder(tmp_path)
    con = duckdb.connect(str(out / DB_FILE))
    con.execute("UPDATE variants SET resolved = '{\"duration_s\": 70}'")  # the study ran another scenario then
    con.close()
    before = (out / DB_FILE).read_bytes()
    with pytest.raises(study_run.StudyRunError, match="changed since the study's episodes ran"):
        study_run.run(st, out, jobs=1, resume=True, quiet=True)
    assert (out / DB_FILE).read_bytes() == before  # refused before the typing: an earlier version can still read it


# --- damaged and locked files ----------------------------------------------------------------

def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    if how == "truncated":
        data = data[: len(data) // 2]
    elif how == "flipped_bytes":  # every byte of each 4 KiB page after the three file headers, inverted at one offset
        b = bytearray(data)
        for off in range(3 * 4096 + 100, len(b), 4096):
            b[off] ^= 0xFF
        data = bytes(b)
    elif how == "zeroed_header":
        data = b"\0" * (3 * 4096) + data[3 * 4096:]
    elif how == "not_duckdb":
        data = b"SQLite format 3\0" + bytes(range(256)) * 40
    elif how == "empty":
        data = b""
    path.write_bytes(data)


DAMAGES = ("truncated", "flipped_bytes", "zeroed_header", "not_duckdb", "empty")


@pytest.mark.parametrize("how", DAMAGES)
def test_a_damaged_database_is_refused_in_one_line_and_left_as_it_is(tmp_path, how):
    out, st = _typed_folder(tmp_path)
    _damage(out / DB_FILE, how)
    before = (out / DB_FILE).read_bytes()
    for args in (("report", out), ("export", out), ("study", st.path, "--out", out, "--resume", "--jobs", "1", "--quiet")):
        code, _, err = _cli(*args)
        assert code == 2, (args[0], err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        assert str(out / DB_FILE) in err and ("damaged" in err or "not a study database" in err), err
        assert (out / DB_FILE).read_bytes() == before, args[0]
    assert not (out / "report.md").exists() and not (out / "episodes.parquet").exists()


def test_a_duckdb_file_that_is_not_a_study_is_refused(tmp_path):
    out = tmp_path / "other"
    out.mkdir()
    duckdb.connect(str(out / DB_FILE)).execute("CREATE TABLE t (x INTEGER)").close()
    code, _, err = _cli("report", out)
    assert code == 2 and "not a study database (no table episodes, variants, provenance)" in err


def test_report_on_a_damaged_database_in_its_own_process_prints_no_traceback(tmp_path):
    out, _ = _typed_folder(tmp_path)
    _damage(out / DB_FILE, "truncated")
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "report", str(out)], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr


def test_report_export_and_resume_while_a_study_holds_the_database_say_so_in_one_line(tmp_path):
    out, st = _typed_folder(tmp_path)
    holder = subprocess.Popen([sys.executable, "-c", "import duckdb, sys; c = duckdb.connect(sys.argv[1]); "
                               "print('holding', flush=True); sys.stdin.read()", str(out / DB_FILE)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "holding"
        before = (out / DB_FILE).read_bytes()
        for args in (("report", out), ("export", out), ("study", st.path, "--out", out, "--resume", "--quiet")):
            code, _, err = _cli(*args)
            assert code == 2 and len(err.strip().splitlines()) == 1, err
            assert f"in use by another process (PID {holder.pid})" in err and "still running" in err, err
        assert (out / DB_FILE).read_bytes() == before
    finally:
        holder.stdin.close()
        holder.wait(timeout=60)
    assert _cli("report", out)[0] == 0  # released: it reads


# --- the report ----------------------------------------------------------------------------------

def _report_folder(tmp_path: Path, name: str, description: str, clearances: list[str]) -> Path:
    """A study that ran with --seeds 0:N --planners rule from a file naming seeds 0:50 and two planners:
    the baseline collides on every seed, rule on none."""
    path = _study_file(tmp_path, "0:50", "[rule, alert_brake]", name=name, description=description)
    st = spec.load(path, seeds=f"0:{len(clearances)}", planners=["rule"])
    out = tmp_path / "study"
    out.mkdir()
    db = ResultsDB(out, [])
    db.set_provenance({"study": study_run._fingerprint(st), "study_file": str(st.path), "study_as_run": spec.to_record(st)})
    for seed, clear in enumerate(clearances):
        for planner in ("nominal", "rule"):
            hit = planner == "nominal"
            db.commit(SCENARIO, st.variants[0], "baseline" if hit else "planner",
                      {"rows": [_row(seed, planner, hit, clearance="0.000" if hit else clear)], "resolved": {}})
    db.close()
    return out


def test_the_report_says_what_ran_formats_p_bounds_clearance_and_escapes_markdown(tmp_path):
    clear = ["0.000"] * 18 + ["9.000", "12.000"]  # a t interval of this mean goes below 0 m
    # study names are folder names (no '*' or '<'), but '_' can still start emphasis in markdown
    out = _report_folder(tmp_path, "__evil__", "**50 evaluation seeds**, both planners <script>alert(1) <b>x"
                                               "</script> [link](http://example.org) | cell", clear)
    code, _, err = _cli("report", out)
    assert code == 0, err
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    assert "seeds 0:20 (20 seed(s))" in md and "planner(s) rule against the baseline nominal" in md
    assert "names seeds 0:50; planners rule, alert_brake; this run overrode them" in md
    assert "The study file's description: \\*\\*50 evaluation seeds\\*\\*" in md
    assert "<script>" not in md and "&lt;script&gt;" in md and "[link\\](http" in md and "<b>" not in md
    assert "\\| cell" in md and "<script>" not in page and "# Study \\_\\_evil\\_\\_" in md
    assert "e-0" not in md and "| < 0.001 |" in md.replace("&lt;", "<")  # McNemar p of 20 discordant pairs
    db = ResultsDB(out, [], read_only=True)
    summary = study_run.summarize(db, spec.from_record(db.provenance()["study_as_run"]))
    db.close()
    rule = next(r for r in summary["results"] if r["planner"] == "rule")
    values = [float(c) for c in clear]
    mean = sum(values) / len(values)
    assert rule["mean_min_clearance_m"] == pytest.approx(mean, abs=1e-4)
    lo, hi = rule["mean_min_clearance_m_ci95"]
    assert 0.0 <= lo <= mean <= hi <= max(values)
    assert stats.mean_ci(values)[1][0] < 0  # the Student-t interval would have crossed the bound
    assert stats.mean_ci(values, lower=0.0) == stats.mean_ci(values, lower=0.0)  # seeded: the same each time


def test_p_values_are_formatted_for_tables():
    assert [stats.format_p(p) for p in (9.53674e-07, 0.0412, 1.0, None)] == ["< 0.001", "0.041", "1.000", ""]


def test_plot_labels_keep_whole_names_and_lead_times_are_per_scenario():
    long = "downtown_midblock_crash_hidden_by_van_at_night_with_rain"
    tick = report._tick(long, "rsus.0.comm_range_m=150", "rule")
    assert tick.replace("\n", "").replace(" ", "") == (long + "rsus.0.comm_range_m=150rule")
    assert max(len(line) for line in tick.splitlines()) <= 44
    rows = [{"scenario_file": sc, "variant": "base", "planner": "rule", "status": "ok", "alert_lead_time_s": t}
            for sc, t in (("a", 1.0), ("a", 2.0), ("b", 9.0), ("b", None))]
    assert report.lead_times(rows) == {("a", "base", "rule"): [1.0, 2.0], ("b", "base", "rule"): [9.0]}


def test_md_text_escapes_markup():
    assert report.md_text("pos_m=5 _a_ *c* <i>|[x](y) ![i][r] `c` [0.1, 0.2]") == (
        "pos_m=5 \\_a\\_ \\*c\\* &lt;i&gt;\\|[x\\](y) ![i\\][r] \\`c\\` [0.1, 0.2]")


def test_report_of_a_study_folder_without_a_database_is_one_line(tmp_path):
    code, _, err = _cli("report", tmp_path)
    assert code == 2 and "no results.duckdb" in err
