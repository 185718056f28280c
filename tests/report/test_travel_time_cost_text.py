"""Issue 26: the run printed ``travel_time_cost 0.90`` without its unit or the pairs it covers.
The run table, the study report and the documentation state its definition."""
import os
import subprocess
import sys

import pytest
from conftest import ROOT

from react_cosim import cli
from react_cosim.report import metrics

WORDS = ("fraction", "neither collided", "travel time / baseline travel time - 1", "baseline progress / planner progress - 1")


def test_the_run_table_says_the_unit_and_how_many_pairs_the_cost_covers(capsys, tmp_path):
    cli._table({"scenario": "s", "planner": "rule", "travel_time_cost": 0.9, "travel_time_pairs": 9,
                "paired_episodes": 10}, tmp_path)
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("travel_time_cost")]
    assert "0.9 over 9 of 10 paired episodes" in line
    assert all(w in line for w in WORDS)


def test_a_cost_with_no_qualifying_pair_reads_none():
    assert metrics.travel_time_cost_text(None, 0, 3).startswith("none over 0 of 3 paired episodes; a fraction")


def test_the_definition_matches_the_computation():
    """The words describe what ``travel_time_costs`` computes: ratio - 1 where both arrived,
    inverse progress ratio - 1 where one did not, collided pairs and a planner that never moved left out."""
    row = {"collided": "0", "travel_time_s": "", "progress_m": "100"}
    pairs = [({**row, "travel_time_s": "110"}, {**row, "travel_time_s": "100"}),  # both arrived: 0.1
             ({**row, "progress_m": "80"}, row),                                   # neither: 100 / 80 - 1
             ({**row, "collided": "1"}, row),                                      # collided: left out
             ({**row, "progress_m": "0"}, row)]                                    # never moved: left out
    assert metrics.travel_time_costs(pairs) == pytest.approx([0.1, 0.25])
    assert all(w in metrics.TRAVEL_TIME_COST_DEFINITION for w in WORDS)


def test_the_readme_states_the_definition():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "`travel_time_cost`" in text and "`travel_time_pairs`" in text
    section = text.split("`travel_time_cost`", 1)[1][:600]
    assert "fraction" in section and "neither collided" in section


@pytest.mark.sumo
def test_the_study_report_states_the_definition(tmp_path):
    from react_cosim.study import run as study_run  # noqa: PLC0415
    from react_cosim.study import spec  # noqa: PLC0415

    study = tmp_path / "study.yaml"
    study.write_text('version: 1\nname: ttc\nscenarios: [intersection_crash_just_past_t_junction_exit]\nseeds: "0:1"\n'
                     "planners: [rule]\nbaseline: nominal\n")
    out = tmp_path / "out"
    study_run.run(spec.load(study), out, jobs=1, quiet=True)
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "report", str(out)], capture_output=True, text=True,
                       timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    assert f"Travel-time cost: {metrics.TRAVEL_TIME_COST_DEFINITION}." in md
    assert "travel-time cost (fraction)" in md and "Travel-time cost: a fraction" in page
