"""Results files (``react_cosim/report/results.py``): ``episode_rows`` and ``ResultWriter`` on
synthetic ``EpisodeResult``s: episodes.csv and timing.csv columns and formatted values (collision,
clearance, travel time, V2X counts, failed episodes and their message) and summary.json."""
import csv
import json
import math

from react_cosim.report.results import BENCH_COLUMNS, EPISODE_COLUMNS, TIMING_COLUMNS, ResultWriter, column_type, episode_rows
from react_cosim.sim.records import BenchRecord, EgoRecord, EpisodeResult


def crashed():
    return EgoRecord(ego_id="ego0", departed_s=1.0, collided=True, collision_time_s=12.345, collision_with="veh3",
                     min_clearance_m=0.0, tracking_err_sum_m=3.0, tracking_n=4, progress_m=123.456,
                     v2x={"accepted": 2, "rejected": {"stale": 1, "replay": 2, "malformed": 0}, "first_valid_t_s": 5.04},
                     closest_hazard_s=9.0, react={"calls": 4, "active_steps": 7, "deadline_misses": 1},
                     wall_ms=[10.0, 20.0, 30.0, 40.0])


def arrived():
    return EgoRecord(ego_id="ego1", departed_s=1.0, arrived=True, arrival_time_s=31.26, min_clearance_m=4.56789)


def result(egos, status="ok", message="", seed=3, wall=2.0):
    return EpisodeResult(scenario="occluded", seed=seed, planner="rule", incidents=True, status=status,
                         message=message, sim_time_s=60.0, wall_time_s=wall, egos=egos,
                         v2x_links={"ego0": {"rsu": {"sent": 9, "delivered": 7, "lost": 1, "out_of_range": 1},
                                             "attack": {"sent": 5, "delivered": 4}}})


def read(path):
    with open(path, newline="", encoding="utf-8") as f:
        r = csv.DictReader(f)
        return r.fieldnames, list(r)


def test_episode_rows_values():
    a, b = episode_rows(result([crashed(), arrived()]))
    assert list(a) == EPISODE_COLUMNS + BENCH_COLUMNS and list(b) == EPISODE_COLUMNS + BENCH_COLUMNS
    assert (a["collided"], a["collision_time_s"], a["collision_with"]) == (1, "12.3", "veh3")
    assert a["min_clearance_m"] == "0.000" and a["mean_tracking_error_m"] == "0.750"
    assert a["alerts_accepted"] == 2 and a["alerts_rejected"] == 3
    assert a["rejected_by_reason"] == "replay=2;stale=1"  # sorted, zero counts left out
    assert (a["alerts_sent"], a["alerts_delivered"], a["alerts_lost"], a["alerts_out_of_range"]) == (9, 7, 1, 1)
    assert (a["attack_sent"], a["attack_delivered"]) == (5, 4)
    assert a["first_valid_alert_s"] == "5.0" and a["closest_approach_s"] == "9.0" and a["alert_lead_time_s"] == "4.0"
    assert a["progress_m"] == "123.5" and a["planner_calls"] == 4 and a["planner_active_steps"] == 7
    assert a["arrived"] == 0 and a["travel_time_s"] == "" and a["message"] == ""
    assert (b["collided"], b["collision_time_s"], b["collision_with"]) == (0, "", "")
    assert b["min_clearance_m"] == "4.568" and b["travel_time_s"] == "30.3" and b["arrived"] == 1
    assert b["alerts_sent"] == 0 and b["rejected_by_reason"] == "" and b["mean_tracking_error_m"] == ""


def test_bench_columns():
    hit = crashed()
    hit.bench = BenchRecord(collision_type="rear", at_fault=False, braking_induced=True,
                            secondary_pairs={frozenset("ab"), frozenset(("veh9", "veh10"))},
                            low_ttc_time_s=0.30000000000000004, hard_brakes=2, max_decel_mps2=6.0, peak_jerk_mps3=12.345,
                            lane_changes=1)
    unclassified = crashed()
    a, b, c = episode_rows(result([hit, arrived(), unclassified]))
    assert {k: a[k] for k in BENCH_COLUMNS} == {
        "at_fault": 0, "braking_induced": 1, "secondary_collisions": 2, "low_ttc_time_s": "0.30", "hard_brakes": 2,
        "max_decel_mps2": "6.00", "peak_jerk_mps3": "12.35", "lane_changes": 1, "collision_type": "rear",
        "secondary_pairs": "a|b;veh10|veh9"}
    assert column_type("secondary_pairs").parse(a["secondary_pairs"]) == ["a|b", "veh10|veh9"]
    assert (b["at_fault"], b["braking_induced"], b["collision_type"], b["low_ttc_time_s"]) == ("", "", "", "0.00")
    assert (c["at_fault"], c["collision_type"]) == ("", "")  # collided, but not classified
    (never,) = episode_rows(result([EgoRecord(ego_id="ego0")]))
    assert (never["max_decel_mps2"], never["low_ttc_time_s"], never["hard_brakes"]) == ("", "", 0)


def test_never_departed_and_infinite_clearance():
    (row,) = episode_rows(result([EgoRecord(ego_id="ego0")]))
    assert row["message"] == "ego never departed"
    assert row["min_clearance_m"] == "" and math.isinf(EgoRecord("x").min_clearance_m)


def test_writer_files_round_trip(tmp_path):
    out = tmp_path / "run"
    w = ResultWriter(out)
    w.add(result([crashed(), arrived()]))
    w.add(result([EgoRecord(ego_id="ego0", departed_s=1.0)], status="failed", message="ego0 died", seed=4, wall=0.0))
    cols, rows = read(out / "episodes.csv")
    assert cols == EPISODE_COLUMNS + BENCH_COLUMNS and len(rows) == 3
    assert [(r["seed"], r["ego_id"], r["status"]) for r in rows] == [("3", "ego0", "ok"), ("3", "ego1", "ok"),
                                                                   ("4", "ego0", "failed")]
    assert (rows[0]["collided"], rows[0]["collision_time_s"], rows[0]["min_clearance_m"]) == ("1", "12.3", "0.000")
    assert rows[1]["collided"] == "0" and rows[1]["sim_time_s"] == "60.0"
    assert rows[2]["collided"] == "" and rows[2]["message"] == "ego0 died"  # no outcome for a failed episode
    assert rows[0]["incidents"] == "1" and rows[0]["planner"] == "rule" and rows[0]["scenario"] == "occluded"

    tcols, timing = read(out / "timing.csv")
    assert tcols == TIMING_COLUMNS and len(timing) == 3
    t0 = timing[0]
    assert (t0["wall_time_s"], t0["sim_time_s"], t0["real_time_factor"]) == ("2.000", "60.0", "30.0")
    assert t0["planner_calls"] == "4" and t0["planner_wall_ms_mean"] == "25.000"
    assert t0["planner_wall_ms_p50"] == "25.000" and t0["planner_wall_ms_p95"] == "38.500"
    assert t0["deadline_misses"] == "1"
    assert timing[1]["planner_calls"] == "0" and timing[1]["planner_wall_ms_p95"] == ""
    assert timing[2]["real_time_factor"] == "0.0"  # zero wall time: no division by zero
    assert w.planner_wall_ms == [10.0, 20.0, 30.0, 40.0] and w.deadline_misses == 1
    assert w.sim_s == 120.0 and w.wall_s == 2.0

    summary = {"episodes": 2, "collision_rate": 0.5, "nested": {"a": [1, 2]}}
    path = w.close(summary)
    assert path == out / "summary.json"
    assert json.loads(path.read_text(encoding="utf-8")) == summary
    assert not (out / "summary.json.tmp").exists()


def test_episodes_csv_is_deterministic_timing_is_not(tmp_path):
    texts = []
    for name, wall in (("a", 2.0), ("b", 5.0)):
        w = ResultWriter(tmp_path / name)
        w.add(result([crashed(), arrived()], wall=wall))
        w.close({})
        texts.append(((tmp_path / name / "episodes.csv").read_bytes(), (tmp_path / name / "timing.csv").read_bytes()))
    assert texts[0][0] == texts[1][0]
    assert texts[0][1] != texts[1][1]
