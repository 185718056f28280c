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

from react_cosim.scenario import fields
from react_cosim.scenario.model import At, Rsu
from react_cosim.study import place, place_candidates, place_folder, place_rank, spec
from react_cosim.world import network

SCENARIO = ROOT / "scenarios" / "intersection_crash_just_past_t_junction_exit.yaml"
NET = ROOT / "sumo_networks" / "intersection" / "intersection.net.xml"


def test_candidates_along_edges_and_from_a_list():
    cands = place_candidates.candidates(SCENARIO, {"every_m": 200, "list": [{"edge": "t2e", "pos_m": 10}]},
                             {"comm_range_m": 250}, NET, ["c2t"])
    assert [c.edge for c in cands][:-1] == ["c2t"] * (len(cands) - 1) and cands[-1].pos_m == 10.0
    assert all(c.rsu["comm_range_m"] == 250 and c.rsu["sensing_radius_m"] == 150.0 for c in cands)
    # what neither the scenario's first RSU nor the study's rsu: gives is the scenario schema's default
    assert cands[0].entry()["at"] == {"edge": "c2t", "pos_m": 100.0, "offset_m": fields.default(At, "offset_m")}
    plain = place_candidates.candidates(SCENARIO, {"list": [{"edge": "c2t", "pos_m": 100}]}, None, NET, ["c2t"])[0]
    assert plain.rsu == {"sensing_radius_m": 150.0, "comm_range_m": 500.0, "height_m": 6.0, "offset_m": 6.0} == {
        k: fields.default(Rsu, k) if k != "offset_m" else fields.default(At, k) for k in plain.rsu}
    for bad, words in (({"every_m": 5}, "at least 10"), ({"colour": 1}, "expected a mapping"),
                       ({"list": [{"edge": "nope", "pos_m": 1}]}, "list[0]"), ({"edges": ["nope"], "every_m": 50}, "edges")):
        with pytest.raises(spec.StudyError, match="rsu_candidates") as exc:
            place_candidates.candidates(SCENARIO, bad, None, NET, ["c2t"])
        assert words in str(exc.value)


def test_coverage_rule_picks_the_most_new_road():
    road = np.column_stack([np.arange(0.0, 1000.0, 5.0), np.zeros(200)])
    rsu = {"comm_range_m": 100.0}
    cands = [place_candidates.Candidate("a", "e", 0, 0.0, 0.0, rsu), place_candidates.Candidate("b", "e", 0, 500.0, 0.0, rsu),
             place_candidates.Candidate("c", "e", 0, 520.0, 0.0, rsu), place_candidates.Candidate("d", "e", 0, 990.0, 0.0, rsu)]
    order = place_candidates.coverage_order(cands, road, 3)
    # b covers 400-600 m (41 samples); d 890-995 m (22, the road ends at 995 m); a 0-100 m (21);
    # c, beside b, would add only 605-620 m (4)
    assert [c.name for c, _ in order] == ["b", "d", "a"]
    assert order[0][1] == 41 * 5.0 and order[1][1] == (41 + 22) * 5.0 and order[2][1] == (41 + 22 + 21) * 5.0


def test_greedy_pick_prefers_crr_then_lead_time_then_clearance_then_order():
    names = {"x": ["c0"], "y": ["c1"], "z": ["c2"]}
    rows = [{"variant": "x", "role": "planner", "crr": 0.5, "mean_alert_lead_time_s": 3.0, "mean_min_clearance_m": 1.0},
            {"variant": "y", "role": "planner", "crr": 0.5, "mean_alert_lead_time_s": 4.0, "mean_min_clearance_m": 0.5},
            {"variant": "z", "role": "planner", "crr": None, "mean_alert_lead_time_s": 9.0, "mean_min_clearance_m": 9.0}]
    assert place_rank.pick(rows, names)[::2] == ("y", "mean alert lead time")
    rows[1]["mean_alert_lead_time_s"] = 3.0  # tied on CRR and lead time: the larger clearance
    assert place_rank.pick(rows, names)[::2] == ("x", "mean minimum clearance")
    rows[1]["mean_min_clearance_m"] = 1.0  # tied on all three: the first listed, which is no evidence
    assert place_rank.pick(rows, names)[::2] == ("x", "list order")
    assert place_rank.evidence_note("list order", 0.5).startswith("no evidence")
    rows[0]["crr"] = 0.6
    assert place_rank.pick(rows, names)[::2] == ("x", "CRR") and place_rank.evidence_note("CRR", 0.6) == ""
    assert place_rank.pick(rows[2:], names)[::2] == ("z", place_rank.ONLY_ONE)  # nothing to choose from: not a tie
    assert place_rank.evidence_note(place_rank.ONLY_ONE, 0.5) == "the only candidate left"


def test_undefined_crr_is_ranked_by_lead_time_and_clearance_and_says_no_evidence():
    # the case: a baseline that never collides gave every set CRR None, and the greedy took
    # the candidates in index order; now lead time and clearance decide, and the note says so
    names = {"a": ["c0"], "b": ["c1"], "c": ["c2"]}
    rows = [{"variant": "a", "role": "planner", "crr": None, "mean_alert_lead_time_s": None, "mean_min_clearance_m": 2.0},
            {"variant": "b", "role": "planner", "crr": None, "mean_alert_lead_time_s": 1.5, "mean_min_clearance_m": 1.0},
            {"variant": "c", "role": "planner", "crr": None, "mean_alert_lead_time_s": None, "mean_min_clearance_m": 3.0}]
    best, _, decided = place_rank.pick(rows, names)
    assert (best, decided) == ("b", "mean alert lead time")
    assert place_rank.evidence_note(decided, None).startswith("no evidence on safety: CRR undefined")
    rows[1]["mean_alert_lead_time_s"] = None
    assert place_rank.pick(rows, names)[::2] == ("c", "mean minimum clearance")


def _result(crr: float | None, cands, incidents=()) -> dict:
    """A place.json for the page tests: K = 2 on candidates (name, x m, y m), greedy and coverage
    choosing the same two (so their labels meet), with ``crr`` at every K."""
    def row(k, c, note):
        return {"k": k, "added": c.name, "edge": c.edge, "pos_m": c.pos_m, "x_m": c.x_m, "y_m": c.y_m,
                "set": [], "crr": crr, "crr_ci95": None if crr is None else [0.1, 0.9], "crr_note": None,
                "collision_rate": 0.0, "mean_lead_time_s": None, "mean_min_clearance_m": 1.0,
                "marginal_crr": None, "lead_time_gain_s": None, "covered_road_km": 0.5,
                "decided_by": "list order" if crr is None else "CRR", "evidence_note": note}
    note = place_rank.evidence_note("list order", None) if crr is None else ""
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

    cands = place_candidates.candidates(SCENARIO, {"list": [{"edge": "c2t", "pos_m": 100}, {"edge": "t2e", "pos_m": 10}]},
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

    cands = place_candidates.candidates(SCENARIO, {"every_m": 40, "edges": ["c2t", "t2e"]}, None, NET, ["c2t"])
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


def test_a_folder_is_reused_only_with_the_same_manifest(tmp_path):
    cands = place_candidates.candidates(SCENARIO, {"list": [{"edge": "c2t", "pos_m": 100}]}, None, NET, ["c2t"])
    study = spec.Study(path=tmp_path / "s.yaml", name="s", description="", scenarios=(SCENARIO,), seeds=range(0, 2),
                       planners=("rule",), baseline="nominal", variants=())
    want = place_folder.manifest(study, "rule", cands)
    out = tmp_path / "out"
    place_folder.claim_folder(out, want)
    place_folder.claim_folder(out, want)  # the same study: resumed, or extended to a larger budget
    other = place_folder.manifest(spec.Study(**{**study.__dict__, "seeds": range(0, 3)}), "vlm", cands)
    with pytest.raises(spec.StudyError, match="other planner, seeds"):
        place_folder.claim_folder(out, other)
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "coverage").mkdir()  # a folder of an earlier place, or anything else
    with pytest.raises(spec.StudyError, match="is not a folder of 'place'"):
        place_folder.claim_folder(tmp_path / "old", want)
    assert not (tmp_path / "old" / place_folder.MANIFEST).exists()


def _fake_summary(step: spec.Study, crr) -> dict:
    """What study.run would return for a step whose every candidate set got ``crr``."""
    res = [{"scenario": "s", "variant": v.name, "planner": p, "role": "planner", "episodes": 2, "collision_rate": 0.0,
            "mean_alert_lead_time_s": None, "mean_min_clearance_m": 1.0} for v in step.variants for p in step.planners]
    pooled = [{"family": "all", "variant": v.name, "planner": step.planners[0], "crr": crr, "crr_ci95": None}
              for v in step.variants]
    return {"results": res, "pooled": pooled}


def test_a_baseline_beside_every_set_that_never_collides_stops_after_step_1(tmp_path):
    # a baseline that reads alerts (here alert_brake) runs beside every set; when it collided beside
    # none, the placement stops after step 1 rather than rank noise through the other steps
    ran = []

    def run_study(step, folder):
        ran.append((folder.name, step.baseline, len(spec.tasks(step))))
        return _fake_summary(step, None)

    study = spec.Study(path=tmp_path / "s.yaml", name="s", description="", scenarios=(SCENARIO,), seeds=range(0, 2),
                       planners=("rule",), baseline="alert_brake", variants=(),
                       placement={"rsu_candidates": {"list": [{"edge": "c2t", "pos_m": 100}, {"edge": "t2e", "pos_m": 10}]}})
    with pytest.raises(spec.StudyError, match="collided beside no candidate set of step 1"):
        place.run(study, tmp_path / "out", budget=2, planner="rule", jobs=1, quiet=True, run_study=run_study)
    assert ran == [("step1", "alert_brake", 2 * (2 + 2))]  # the baseline beside each set; nothing after step 1


STUDY = """version: 1
name: tiny_place
scenarios: [{scenario}]
seeds: "0:2"
planners: [rule]
baseline: nominal
rsu_candidates:
  list: [{{edge: c2t, pos_m: 100}}, {{edge: t2e, pos_m: 10}}, {{edge: c2t, pos_m: 400}}]
rsu: {{sensing_radius_m: 150, comm_range_m: 600}}
"""


def _place(study, out, *args):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", "place", str(study), "--jobs", "2", "--out", str(out),
                           *args], capture_output=True, text=True, timeout=600, env={**os.environ, "PYTHONPATH": str(ROOT)})


def _row_counts(out) -> dict[str, int]:
    return {d.name: len(place.read_rows(d)) for d in sorted(out.iterdir()) if (d / "results.duckdb").is_file()}


@pytest.fixture(scope="module")
def placed(tmp_path_factory):
    """A budget-1 placement, then budget 2 on the same folder: (study file, folder, both runs)."""
    d = tmp_path_factory.mktemp("place")
    study = d / "p.yaml"
    study.write_text(STUDY.format(scenario=SCENARIO))
    one = _place(study, d / "out", "--budget", "1", "--quiet")
    counts_one = _row_counts(d / "out") if one.returncode == 0 else {}
    two = _place(study, d / "out", "--budget", "2")
    return study, d / "out", one, counts_one, two


@pytest.mark.sumo
def test_place_runs_greedy_and_coverage_on_the_same_seeds(placed):
    study, out, one, _, two = placed
    assert one.returncode == 0 and two.returncode == 0, one.stderr + two.stderr
    result = json.loads((out / "place.json").read_text())
    assert [r["k"] for r in result["greedy"]] == [1, 2] and [r["k"] for r in result["coverage"]] == [1, 2]
    assert result["greedy"][0]["added"] == "c01"  # the RSU at the junction exit sees the crash
    assert result["greedy"][0]["crr"] == 1.0 and result["greedy"][1]["marginal_crr"] == 0.0
    assert result["greedy"][0]["decided_by"] == "CRR" and result["greedy"][0]["evidence_note"] == ""
    assert len(result["greedy"][1]["set"]) == 2 and result["greedy"][1]["set"][0] == "c01"
    assert (out / "step1" / "results.duckdb").is_file() and (out / "coverage2" / "results.duckdb").is_file()
    # the baseline collided in both seeds: fewer than 5, so a warning at the start, and the page says so
    assert "warning: the baseline nominal collided in 2 of 2 episodes" in one.stderr
    page = (out / "place.html").read_text()
    assert page.count("<table>") == 3 and page.count("data:image/png;base64,") == 2
    assert "collided in 2 of its 2 episodes" in page
    for folder in ("baseline", "step2", "coverage2"):  # each folder is a study that 'report' reads
        rep = subprocess.run([sys.executable, "-m", "react_cosim.cli", "report", str(out / folder)], capture_output=True,
                             text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert rep.returncode == 0 and (out / folder / "report.html").is_file(), rep.stderr
        md = (out / folder / "report.md").read_text()
        assert "A step of 'react-cosim place'" in md and "overrode" not in md and "baseline None" not in md
    again = _place(study, out, "--budget", "2")
    assert again.returncode == 0 and again.stderr.count("running 0 with") == 5  # resumed: nothing ran again
    assert json.loads((out / "place.json").read_text()) == result


@pytest.mark.sumo
def test_the_nominal_baseline_runs_once_per_seed_and_a_larger_budget_reuses_every_episode(placed):
    _, out, one, counts_one, two = placed
    assert one.returncode == 0 and two.returncode == 0, one.stderr + two.stderr
    # 3 candidates, 2 seeds: the baseline once per seed (2), not beside each of the 3 + 1 sets (8)
    assert counts_one == {"baseline": 2, "coverage1": 2, "step1": 3 * 2}
    assert _row_counts(out) == {"baseline": 2, "coverage1": 2, "coverage2": 2, "step1": 3 * 2, "step2": 2 * 2}
    for folder in ("baseline", "step1", "coverage1"):  # budget 2 ran nothing again of budget 1's
        assert f"study tiny_place_{folder}: " in two.stderr
    assert two.stderr.count("running 0 with") == 3 and "step2: 4 episodes, 0 committed before; running 4" in two.stderr
    assert {r["role"] for r in place.read_rows(out / "step1")} == {"planner"}


RSU_FREE = ("alerts_sent", "alerts_delivered", "alerts_lost", "alerts_out_of_range", "alerts_accepted",
            "alerts_rejected", "rejected_by_reason", "first_valid_alert_s", "alert_lead_time_s", "message")


@pytest.mark.sumo
def test_shared_baseline_gives_the_figures_of_a_baseline_beside_every_set(placed, tmp_path):
    # the old path: step 1 as one study with the nominal baseline beside every candidate set
    from react_cosim.study import run as study_run

    study_file, out, one, _, _ = placed
    assert one.returncode == 0, one.stderr
    st = spec.load(str(study_file))
    result = json.loads((out / "place.json").read_text())
    cands = place_candidates.candidates(st.path, st.placement["rsu_candidates"], st.placement["rsu"], NET, ["c2t"],
                             place_candidates.rsu_template(st.scenarios[0]))
    variants = [place_candidates.variant_for([c]) for c in cands]
    old = spec.Study(path=st.path, name="old", description="", scenarios=st.scenarios, seeds=st.seeds,
                     planners=("rule",), baseline="nominal", variants=tuple(variants))
    figures = place_rank.outcomes(study_run.run(old, tmp_path / "old", jobs=2, quiet=True))
    for c in result["candidates"]:
        o = figures[c["name"]]
        assert (c["alone_crr"], c["alone_mean_lead_time_s"], c["alone_mean_min_clearance_m"]) == \
            (o["crr"], o["mean_lead_time_s"], o["mean_min_clearance_m"])
    g = result["greedy"][0]
    assert (g["crr_ci95"], g["collision_rate"]) == (figures[g["added"]]["crr_ci95"], figures[g["added"]]["collision_rate"])
    # the baseline's rows beside every set equal the shared ones, but for what the RSUs sent
    shared = [{k: v for k, v in r.items() if k not in RSU_FREE + ("variant",) and not k.startswith("set:")}
              for r in place.read_rows(out / "baseline")]
    beside = [r for r in place.read_rows(tmp_path / "old") if r["role"] == "baseline"]
    assert len(beside) == 3 * len(shared) == 6
    for v in variants:
        rows = [{k: val for k, val in r.items() if k not in RSU_FREE + ("variant",) and not k.startswith("set:")}
                for r in beside if r["variant"] == v.name]
        assert rows == shared
    assert any(r["collided"] not in ("", "0", 0, False) for r in beside)


@pytest.mark.sumo
def test_place_refuses_other_seeds_on_the_same_folder_before_running_anything(placed):
    study, out, one, _, two = placed
    assert one.returncode == 0 and two.returncode == 0
    before = _row_counts(out)
    p = _place(study, out, "--budget", "2", "--seeds", "0:3")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.startswith("error: ") and len(p.stderr.strip().splitlines()) == 1
    assert "other seeds" in p.stderr and "use another --out" in p.stderr and "study tiny_place" not in p.stderr
    assert _row_counts(out) == before


@pytest.mark.sumo
def test_place_refuses_a_baseline_that_never_collides(tmp_path):
    # the case: a baseline that never collides made every CRR undefined, and greedy ranked noise
    text = SCENARIO.read_text().replace("duration_s: 70", "duration_s: 8").replace(
        "../sumo_networks/", str(ROOT / "sumo_networks") + "/")
    scenario = tmp_path / "short_scene.yaml"
    scenario.write_text(text)
    study = tmp_path / "p.yaml"
    study.write_text(STUDY.format(scenario=scenario))
    p = _place(study, tmp_path / "out", "--budget", "1", "--quiet")
    assert p.returncode == 2 and "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "the baseline nominal collided in none of its 2 episodes" in p.stderr and "rank noise" in p.stderr
    assert _row_counts(tmp_path / "out") == {"baseline": 2}  # nothing but the baseline ran
    assert not (tmp_path / "out" / "place.json").exists()
    more = _place(study, tmp_path / "out", "--budget", "1", "--seeds", "0:3")  # as the error says: more seeds
    assert more.returncode == 2 and "collided in none of its 3 episodes" in more.stderr, more.stderr
    assert "2 committed before; running 1 " in more.stderr and _row_counts(tmp_path / "out") == {"baseline": 3}
