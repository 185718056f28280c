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
from react_cosim.world import network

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


def test_greedy_pick_prefers_crr_then_lead_time_then_clearance_then_order():
    names = {"x": ["c0"], "y": ["c1"], "z": ["c2"]}
    rows = [{"variant": "x", "role": "planner", "crr": 0.5, "mean_alert_lead_time_s": 3.0, "mean_min_clearance_m": 1.0},
            {"variant": "y", "role": "planner", "crr": 0.5, "mean_alert_lead_time_s": 4.0, "mean_min_clearance_m": 0.5},
            {"variant": "z", "role": "planner", "crr": None, "mean_alert_lead_time_s": 9.0, "mean_min_clearance_m": 9.0}]
    assert place.pick(rows, names)[::2] == ("y", "mean alert lead time")
    rows[1]["mean_alert_lead_time_s"] = 3.0  # tied on CRR and lead time: the larger clearance
    assert place.pick(rows, names)[::2] == ("x", "mean minimum clearance")
    rows[1]["mean_min_clearance_m"] = 1.0  # tied on all three: the first listed, which is no evidence
    assert place.pick(rows, names)[::2] == ("x", "list order")
    assert place.evidence_note("list order", 0.5).startswith("no evidence")
    rows[0]["crr"] = 0.6
    assert place.pick(rows, names)[::2] == ("x", "CRR") and place.evidence_note("CRR", 0.6) == ""


def test_undefined_crr_is_ranked_by_lead_time_and_clearance_and_says_no_evidence():
    # the case: a baseline that never collides gave every set CRR None, and the greedy took
    # the candidates in index order; now lead time and clearance decide, and the note says so
    names = {"a": ["c0"], "b": ["c1"], "c": ["c2"]}
    rows = [{"variant": "a", "role": "planner", "crr": None, "mean_alert_lead_time_s": None, "mean_min_clearance_m": 2.0},
            {"variant": "b", "role": "planner", "crr": None, "mean_alert_lead_time_s": 1.5, "mean_min_clearance_m": 1.0},
            {"variant": "c", "role": "planner", "crr": None, "mean_alert_lead_time_s": None, "mean_min_clearance_m": 3.0}]
    best, _, decided = place.pick(rows, names)
    assert (best, decided) == ("b", "mean alert lead time")
    assert place.evidence_note(decided, None).startswith("no evidence on safety: CRR undefined")
    rows[1]["mean_alert_lead_time_s"] = None
    assert place.pick(rows, names)[::2] == ("c", "mean minimum clearance")


def _result(crr: float | None, cands, incidents=()) -> dict:
    """A place.json for the page tests: K = 2 on candidates (name, x m, y m), greedy and coverage
    choosing the same two (so their labels meet), with ``crr`` at every K."""
    def row(k, c, note):
        return {"k": k, "added": c.name, "edge": c.edge, "pos_m": c.pos_m, "x_m": c.x_m, "y_m": c.y_m,
                "set": [], "crr": crr, "crr_ci95": None if crr is None else [0.1, 0.9], "crr_note": None,
                "collision_rate": 0.0, "mean_lead_time_s": None, "mean_min_clearance_m": 1.0,
                "marginal_crr": None, "lead_time_gain_s": None, "covered_road_km": 0.5,
                "decided_by": "list order" if crr is None else "CRR", "evidence_note": note}
    note = place.evidence_note("list order", None) if crr is None else ""
    return {"study": "t", "planner": "rule", "baseline": "nominal", "seeds": "0:2", "budget": 2,
            "baseline_collisions": 0 if crr is None else 2, "baseline_episodes": 2,
            "candidates": [{"name": c.name, "edge": c.edge, "pos_m": c.pos_m, "x_m": c.x_m, "y_m": c.y_m,
                            "alone_crr": None if (crr is None or i % 2) else crr - 0.1 * i,
                            "alone_mean_lead_time_s": None, "alone_mean_min_clearance_m": None}
                           for i, c in enumerate(cands)],
            "greedy": [row(1, cands[1], note), row(2, cands[0], note)],
            "coverage": [row(1, cands[1], ""), row(2, cands[0], "")], "same_choice": True,
            "network": str(NET), "buildings": None, "route": ["c2t", "t2e"], "incidents": list(incidents),
            "rsu": {"comm_range_m": 300.0}}


def test_page_says_when_the_choice_carries_no_evidence_and_why_the_k_plot_is_empty(tmp_path):
    from react_cosim.study import place_report

    cands = place.candidates(SCENARIO, {"list": [{"edge": "c2t", "pos_m": 100}, {"edge": "t2e", "pos_m": 10}]},
                             None, NET, ["c2t"])
    result = _result(None, cands)
    md, page = place_report.write(tmp_path, result)
    text = md.read_text()
    assert "The greedy choice carries no evidence at K = 1, 2" in text and "differs from the coverage" not in text
    assert "chose the same RSUs" not in text and "collided in 0 of its 2 episodes" in text
    assert place_report.NO_CRR in text and place_report.NO_CRR in page.read_text()
    fig = place_report.curve_figure(result)
    assert any(place_report.NO_CRR.split(":")[0] in t.get_text() for t in fig.axes[0].texts)
    good = _result(0.5, cands)
    text = place_report.write(tmp_path, good)[0].read_text()
    assert "carries no evidence" not in text and "chose the same RSUs" in text and place_report.NO_CRR not in text
    assert not place_report.curve_figure(good).axes[0].texts


def test_map_colours_every_candidate_highlights_the_route_and_no_labels_overlap():
    import matplotlib.colors as mcolors
    from matplotlib.text import Annotation

    from react_cosim.study import place_report

    cands = place.candidates(SCENARIO, {"every_m": 40, "edges": ["c2t", "t2e"]}, None, NET, ["c2t"])
    incident = {"incident_id": "pull_out", "edge": cands[1].edge, "lane": 0, "pos_m": cands[1].pos_m}
    result = _result(0.5, cands, [incident])
    fig = place_report.map_figure(result)
    ax = fig.axes[0]
    dots = [c for c in ax.collections if c.get_zorder() == 3]
    drawn = {(round(x, 3), round(y, 3)) for c in dots for x, y in c.get_offsets()}
    assert drawn == {(round(c.x_m, 3), round(c.y_m, 3)) for c in cands}  # every candidate, not only the chosen
    coloured, hollow = dots
    assert len(coloured.get_offsets()) == sum(c["alone_crr"] is not None for c in result["candidates"]) > 0
    assert all(rgba[3] > 0 for rgba in coloured.get_facecolors())  # visible colours, not NaN's transparent
    assert len(coloured.get_array()) == len(coloured.get_offsets())
    assert all(mcolors.to_hex(e) == mcolors.to_hex(place_report.UNDEFINED_COLOUR) for e in hollow.get_edgecolors())
    route = [ln for ln in ax.lines if ln.get_color() == place_report.ROUTE_COLOUR]
    lanes = [ln for ln in network.lanes(str(NET)) if not ln.internal and ln.edge_id in ("c2t", "t2e")]
    assert len(route) == len(lanes) > 0
    labels = [t for t in ax.texts if isinstance(t, Annotation)]
    assert sorted(t.get_text() for t in labels) == sorted([f"{cands[0].name}: greedy 2, coverage 2",
                                                           f"{cands[1].name}: greedy 1, coverage 1", "pull_out"])
    fig.canvas.draw()
    boxes = [t.get_window_extent() for t in labels]
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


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
