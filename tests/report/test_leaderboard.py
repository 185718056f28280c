"""The benchmark's leaderboard, bounds and headroom tables (``report.leaderboard``) on hand-made
rows, and in a study report written from a fixture database with the bound planners' names."""
import math

import pytest
from conftest import study_text

from react_cosim.report import leaderboard, stats

SEEDS = range(10)
# collisions by scenario and planner (seeds that collide); sc_b has no headroom: nominal == alert_oracle
COLLIDE = {"sc_a": {"nominal": {0, 1, 2, 3, 4, 5}, "alert_oracle": {0, 1}, "oracle": {0}, "rule": {0, 1, 2, 3}},
           "sc_b": {"nominal": {0, 1}, "alert_oracle": {0, 1}, "oracle": set(), "rule": {0}}}


def _row(sc, planner, seed):
    hit = seed in COLLIDE[sc][planner]
    fault = "" if not hit else ("1" if planner != "rule" or seed < 2 else "0")
    return {"scenario": sc, "scenario_file": sc, "variant": "base", "role": "baseline" if planner == "nominal" else "planner",
            "seed": str(seed), "ego_id": "ego0", "planner": planner, "status": "ok", "collided": str(int(hit)),
            "at_fault": fault, "braking_induced": "0" if hit else "", "secondary_collisions": str(int(planner == "nominal" and seed == 9)),
            "low_ttc_time_s": "0.50" if hit else "0.00", "hard_brakes": "1" if planner == "rule" else "0",
            "max_decel_mps2": "3.00", "peak_jerk_mps3": "2.00", "lane_changes": "0",
            "progress_m": "100.0" if planner != "rule" else "90.0", "travel_time_s": "" if hit else "50.0",
            "arrived": "0" if hit else "1"}


def rows(planners=("nominal", "rule", "oracle", "alert_oracle")):
    return [_row(sc, p, s) for sc in COLLIDE for p in planners for s in SEEDS]


def test_headroom_and_bounds_per_scenario():
    bounds, head = leaderboard.headroom_items(rows())
    a, b = bounds
    assert (a["scenario"], a["oracle_nominal"], a["oracle_collisions"], a["oracle_avoidable"]) == ("sc_a", 6, 1, 5)
    assert a["alert_oracle_avoidable"] == 4 and a["alert_oracle_share"] == pytest.approx(4 / 6)
    assert b["alert_oracle_avoidable"] == 0 and b["oracle_avoidable"] == 2
    by = {(h["scenario"], h["planner"]): h for h in head}
    rule_a = by[("sc_a", "rule")]
    assert rule_a["headroom_crr"] == pytest.approx((6 - 4) / (6 - 2))
    lo, hi = rule_a["headroom_crr_ci95"]
    assert lo < 0.5 < hi
    assert by[("sc_a", "oracle")]["headroom_crr"] == pytest.approx(5 / 4)
    rule_b = by[("sc_b", "rule")]  # undefined, and kept
    assert "headroom_crr" not in rule_b and "collide equally often (2 of 10)" in rule_b["note"]
    cells = leaderboard.headroom_table(head)
    assert len(cells) == 4 and any("undefined" in c[-1] for c in cells if c[0] == "sc_b")


def test_paired_bootstrap_interval_of_a_headroom_ratio():
    ratio, ci, note = stats.paired_ratio_ci([1, 1, 0, 0, 1, 0], [1, 1, 1, 1, 1, 0])
    assert ratio == pytest.approx(3 / 5) and ci[0] < 0.6 < ci[1] and note == ""
    assert stats.paired_ratio_ci([1, 1, 0, 0, 1, 0], [1, 1, 1, 1, 1, 0]) == (ratio, ci, note)  # seeded
    assert stats.paired_ratio_ci([1, 0], [0, 0])[0] is None
    assert stats.paired_ratio_ci([1, 0, 0], [1, -1, 0])[:2] == (None, None)  # the denominator's sum is 0
    with pytest.raises(ValueError, match="3 x values against 2"):
        stats.paired_ratio_ci([1, 2, 3], [1, 2])


def test_resamples_without_headroom_are_counted_not_dropped():
    """One seed of five has headroom: about a third of the resamples miss it. They lie beyond both
    ends, so the interval is unbounded at both, and the note says how often."""
    ratio, ci, note = stats.paired_ratio_ci([1, 1, 0, 0, 0], [1, 0, 0, 0, 0])
    assert ratio == 2.0 and ci[0] is None and math.isinf(ci[1])
    share = float(note.split("undefined in ", 1)[1].split("%", 1)[0])
    assert 100 * (4 / 5) ** 5 - 4 < share < 100 * (4 / 5) ** 5 + 4
    assert leaderboard._ci_open(ci) == "[-inf, inf]"


@pytest.mark.parametrize("mine, ratio", [("alert_oracle", 1.0), ("nominal", 0.0)])
def test_a_planner_like_a_bound_on_every_seed_gets_no_point_interval(mine, ratio):
    """20 seeds, 8 with headroom: a planner that matches alert_oracle (or nominal) on every seed
    gives the same ratio in every resample; that point is not an interval the seeds support."""
    nominal = [1.0] * 10 + [0.0] * 10
    alert = [0.0] * 8 + [1.0] * 2 + [0.0] * 10
    planner = alert if mine == "alert_oracle" else nominal
    x = [a - b for a, b in zip(nominal, planner)]
    y = [a - b for a, b in zip(nominal, alert)]
    r, ci, note = stats.paired_ratio_ci(x, y)
    assert r == ratio and ci is None and "run more seeds" in note


def test_leaderboard_has_one_row_per_planner_with_intervals():
    items = {it["planner"]: it for it in leaderboard.leaderboard_items(rows(), "nominal")}
    assert list(items) == ["nominal", "rule", "alert_oracle", "oracle"]
    rule = items["rule"]
    assert rule["episodes"] == 20 and rule["at_fault"] == 3 and rule["hard_brakes"] == 1.0
    assert rule["crr"] == pytest.approx(1 - 5 / 8) and rule["crr_ci95"][1] is not None
    # rule: 5 collisions (3 at fault: 0; 2 not: 1/2 x (0 + 5 x 0.9 + 2) / 12), 15 clean (5 + 5 x 0.9 + 2) / 12
    expect = (2 * 0.5 * (5 * 0.9 + 2) / 12 + 15 * (5 + 5 * 0.9 + 2) / 12) / 20
    assert rule["score"] == pytest.approx(expect) and 0.0 <= rule["score_ci95"][0] <= expect <= rule["score_ci95"][1]
    assert items["nominal"]["secondary_total"] == 2 and items["nominal"]["crr_note"] == "the baseline"
    assert items["oracle"]["score"] == pytest.approx((1 * 0 + 19 * 1.0) / 20)  # its one collision is at fault
    assert rule["travel_time_cost"] == pytest.approx(0.0) and rule["travel_time_cost_n"] == 12
    assert rule["progress_ratio"] == pytest.approx(0.9) and items["nominal"]["progress_ratio"] == 1.0
    cells = leaderboard.leaderboard_table(list(items.values()))
    assert all(len(c) == len(leaderboard.LEADERBOARD_HEAD) for c in cells)


def test_without_oracle_rows_the_score_is_undefined_and_said_so():
    items = leaderboard.leaderboard_items(rows(("nominal", "rule", "alert_oracle")), "nominal")
    assert all(it["score"] is None and "no oracle rows" in it["score_note"] for it in items)
    bounds, _ = leaderboard.headroom_items(rows(("nominal", "rule", "alert_oracle")))
    assert all(b["oracle_note"] == "no oracle rows" for b in bounds)
    cells = leaderboard.leaderboard_table(items)
    assert all(c[2] == "" and "undefined" in c[-1] for c in cells)


def test_a_study_report_shows_the_leaderboard_from_a_fixture_database(tmp_path):
    from react_cosim.study import report, spec
    from react_cosim.study.db import ResultsDB

    study_file = tmp_path / "study.yaml"
    study_file.write_text(study_text("bench", seeds="0:10", planners="rule"))
    st = spec.load(study_file)
    out = tmp_path / "out"
    out.mkdir()
    db = ResultsDB(out, [])
    try:
        for r in rows():
            db.commit(r["scenario_file"], st.variants[0], r["role"], {"rows": [r], "resolved": {"name": r["scenario"]}})
        db.set_provenance({"study_as_run": spec.to_record(st)})
    finally:
        db.close()
    md_path, html_path = report.write(out)
    md = md_path.read_text()
    for title in ("## Leaderboard", "## Privileged bounds per scenario", "## Headroom-normalised CRR"):
        assert title in md
    board = md.split("## Leaderboard\n", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in board.splitlines() if line.startswith("| ") and not line.startswith("| planner")]
    assert [line.split(" | ")[0].strip("| ") for line in lines] == ["nominal", "rule", "alert_oracle", "oracle"]
    head = md.split("## Headroom-normalised CRR\n", 1)[1].split("\n## ", 1)[0]
    assert any(line.startswith("| sc_b | base | rule |") and "undefined" in line for line in head.splitlines())
    assert "Driving score = NC x" in md and html_path.read_text().count("<table>") == 5
    assert not math.isnan(float(lines[1].split(" | ")[2]))


def _write_csv(path, rs):
    import csv

    path.parent.mkdir(parents=True, exist_ok=True)
    cols = [c for c in rs[0] if c not in ("scenario_file", "variant", "role")]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rs)


def test_report_of_a_single_run_folder_shows_the_leaderboard(tmp_path, capsys):
    import argparse

    from react_cosim.cli import study_cmd

    _write_csv(tmp_path / "run" / "episodes.csv", [_row("sc_a", "rule", s) for s in SEEDS])
    _write_csv(tmp_path / "run" / "baseline_nominal" / "episodes.csv", [_row("sc_a", "nominal", s) for s in SEEDS])
    assert study_cmd.cmd_report(argparse.Namespace(study_dir=str(tmp_path / "run"))) == 0
    md = (tmp_path / "run" / "report.md").read_text()
    board = md.split("## Leaderboard\n", 1)[1].split("\n## ", 1)[0]
    assert "| nominal | 10 |" in board and "| rule | 10 |" in board and "no oracle rows" in board
    assert "| sc_a |  | rule |" in md and "no alert_oracle rows" in md  # the headroom row is kept, undefined
    capsys.readouterr()
    bad = [_row("sc_a", "rule", s) for s in SEEDS]
    bad[0]["seed"] = "zero"
    _write_csv(tmp_path / "bad" / "episodes.csv", bad)
    assert study_cmd.cmd_report(argparse.Namespace(study_dir=str(tmp_path / "bad"))) == 2
    assert "bad/episodes.csv: cannot be read" in capsys.readouterr().err


@pytest.mark.parametrize("column", ["ego_id", "collided", "travel_time_s"])
def test_a_run_folder_without_a_needed_column_is_one_clear_error(tmp_path, capsys, column):
    import argparse

    from react_cosim.cli import study_cmd

    _write_csv(tmp_path / "run" / "episodes.csv", [{k: v for k, v in _row("sc_a", "rule", s).items() if k != column}
                                                    for s in SEEDS])
    assert study_cmd.cmd_report(argparse.Namespace(study_dir=str(tmp_path / "run"))) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "run/episodes.csv: missing column(s) " + column in err


def test_secondary_collisions_count_each_pair_once_per_episode():
    """Two egos of one episode braked in front of the same follower: its collision is one."""
    two = [{**_row("sc_a", "nominal", 9), "ego_id": e, "secondary_collisions": "1", "secondary_pairs": "f1|f2"}
           for e in ("ego0", "ego1")]
    other = {**_row("sc_a", "nominal", 8), "secondary_collisions": "2", "secondary_pairs": "f3|f4;f5|f6"}
    assert sorted(leaderboard.secondary_per_episode(two + [other])) == [1.0, 2.0]
    (item,) = leaderboard.leaderboard_items(two + [other], "nominal")
    assert item["secondary_total"] == 3 and item["secondary_n"] == 2 and item["secondary"] == 1.5
    typed = [{**r, "secondary_pairs": ["f1|f2"]} for r in two]  # the study database's list column
    assert leaderboard.secondary_per_episode(typed) == [1.0]
    old = [{k: v for k, v in r.items() if k != "secondary_pairs"} for r in two]  # rows written before the ids
    assert leaderboard.secondary_per_episode(old) == [1.0]


def test_an_unclassified_collision_counts_in_the_mean_score_and_the_note():
    rs = [r for r in rows() if r["scenario"] == "sc_a" and r["planner"] in ("rule", "oracle")]
    rule = [r for r in rs if r["planner"] == "rule"]
    rule[0]["at_fault"], rule[0]["braking_induced"] = "", ""  # seed 0 collided, fault not classified
    items = {it["planner"]: it for it in leaderboard.leaderboard_items(rs, None)}
    # 4 collisions: seed 0 unclassified and seed 1 at fault (NC 0 at fault; 1/2 otherwise): 3 x 1/2 x 6.5/12 + 6 clean
    assert items["rule"]["score_n"] == 10
    assert items["rule"]["score"] == pytest.approx((3 * 0.5 * (5 * 0.9 + 2) / 12 + 6 * (5 + 5 * 0.9 + 2) / 12) / 10)
    assert "1 collision(s) without a classified fault counted as NC = 0.5" in items["rule"]["score_note"]
