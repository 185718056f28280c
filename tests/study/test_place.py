"""``react-cosim place``: candidates from a placement study, the coverage-only rule on a road
sampled every 5 m, the greedy pick (CRR, then lead time, then order), and a small closed-loop
placement on the T-junction scene with its report."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

from react_cosim.study import place, spec

SCENARIO = ROOT / "scenarios" / "intersection_crash_just_past_t_junction_exit.yaml"
NET = ROOT / "sumo_networks" / "intersection" / "intersection.net.xml"


def test_candidates_along_edges_and_from_a_list():
    cands = place.candidates(SCENARIO, {"every_m": 200, "list": [{"edge": "t2e", "pos_m": 10}]},
                             {"comm_range_m": 250}, NET, ["c2t"])
    assert [c.edge for c in cands][:-1] == ["c2t"] * (len(cands) - 1) and cands[-1].pos_m == 10.0
    assert all(c.rsu["comm_range_m"] == 250 and c.rsu["sensing_radius_m"] == 150.0 for c in cands)
    assert cands[0].entry()["at"] == {"edge": "c2t", "pos_m": 100.0, "offset_m": 8.0}
    for bad, words in (({"every_m": 5}, "at least 10"), ({"colour": 1}, "expected a mapping"),
                       ({"list": [{"edge": "nope", "pos_m": 1}]}, "list[0]"), ({"edges": ["nope"], "every_m": 50}, "edges")):
        with pytest.raises(spec.StudyError, match="rsu_candidates") as exc:
            place.candidates(SCENARIO, bad, None, NET, ["c2t"])
        assert words in str(exc.value)


def test_coverage_rule_picks_the_most_new_road():
    road = np.column_stack([np.arange(0.0, 1000.0, 5.0), np.zeros(200)])
    rsu = {"comm_range_m": 100.0}
    cands = [place.Candidate("a", "e", 0, 0.0, 0.0, rsu), place.Candidate("b", "e", 0, 500.0, 0.0, rsu),
             place.Candidate("c", "e", 0, 520.0, 0.0, rsu), place.Candidate("d", "e", 0, 990.0, 0.0, rsu)]
    order = place.coverage_order(cands, road, 3)
    # b covers 400-600 m (41 samples); d 890-995 m (22, the road ends at 995 m); a 0-100 m (21);
    # c, beside b, would add only 605-620 m (4)
    assert [c.name for c, _ in order] == ["b", "d", "a"]
    assert order[0][1] == 41 * 5.0 and order[1][1] == (41 + 22) * 5.0 and order[2][1] == (41 + 22 + 21) * 5.0


def test_greedy_pick_prefers_crr_then_lead_time_then_order():
    names = {"x": ["c0"], "y": ["c1"], "z": ["c2"]}
    rows = [{"variant": "x", "role": "planner", "crr": 0.5, "mean_alert_lead_time_s": 3.0},
            {"variant": "y", "role": "planner", "crr": 0.5, "mean_alert_lead_time_s": 4.0},
            {"variant": "z", "role": "planner", "crr": None, "mean_alert_lead_time_s": 9.0}]
    assert place.pick(rows, names)[0] == "y"
    rows[1]["mean_alert_lead_time_s"] = 3.0
    assert place.pick(rows, names)[0] == "x"


@pytest.mark.sumo
def test_place_runs_greedy_and_coverage_on_the_same_seeds(tmp_path):
    study = tmp_path / "p.yaml"
    study.write_text(f"""version: 1
name: tiny_place
scenarios: [{SCENARIO}]
seeds: "0:2"
planners: [rule]
baseline: nominal
rsu_candidates:
  list: [{{edge: c2t, pos_m: 100}}, {{edge: t2e, pos_m: 10}}, {{edge: c2t, pos_m: 400}}]
rsu: {{sensing_radius_m: 150, comm_range_m: 600}}
""")
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "place", str(study), "--budget", "2", "--jobs", "2",
                        "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=600,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    result = json.loads((out / "place.json").read_text())
    assert [r["k"] for r in result["greedy"]] == [1, 2] and [r["k"] for r in result["coverage"]] == [1, 2]
    assert result["greedy"][0]["added"] == "c01"  # the RSU at the junction exit sees the crash
    assert result["greedy"][0]["crr"] == 1.0 and result["greedy"][1]["marginal_crr"] == 0.0
    assert len(result["greedy"][1]["set"]) == 2 and result["greedy"][1]["set"][0] == "c01"
    assert (out / "step1" / "results.duckdb").is_file() and (out / "coverage" / "results.duckdb").is_file()
    page = (out / "place.html").read_text()
    assert page.count("<table>") == 2 and page.count("data:image/png;base64,") == 2
    again = subprocess.run([sys.executable, "-m", "react_cosim.cli", "place", str(study), "--budget", "2", "--out",
                            str(out)], capture_output=True, text=True, timeout=600,
                           env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert again.returncode == 0 and "running 0 with" in again.stderr  # resumed: nothing ran again
    assert json.loads((out / "place.json").read_text()) == result
