"""Pinned results: episodes.csv of five scenario/planner pairs, seeds 0:3, in-process.

``golden_8e009ba`` holds them as recorded before the layout redesign (commit 8e009ba);
``golden_issue26`` re-pins them after issue 26 (an ego drops a stationary-vehicle alert about
itself, ``own_vehicle``; a stop that no crash follows is terminated once the vehicle drives again).
Two files changed, only in alert counts: in highway_truck_hides_rear_end_on_curve (rule) and
highway_rogue_station_attacks_alerts (rule), seeds 0 and 1, the alerts about the ego standing
behind the wreck moved from ``alerts_accepted`` to ``alerts_rejected`` (``own_vehicle=31`` and
``=41``); collisions, clearances and every other column are unchanged. The other three files
are byte-identical in both sets.

``results_issue27`` holds every packaged scenario before the second redesign (issue 27): nominal
and rule on seeds 0:3, the VLM on seeds 0:2, recorded by ``benchmarks/pin_results.py`` at commit
8a6d54e. Its nominal and rule files are compared here; the VLM's (same machine kind only) by
``python benchmarks/pin_results.py --compare tests/data/results_issue27 --only vlm``. The five
files of ``golden_issue26`` are byte-identical with their namesakes there.

Since issue 28 a run writes new columns after the old ones (``report.results.BENCH_COLUMNS``): a
fresh file is compared with its pinned one in the columns both have, cell for cell as text
(``report.results.shared_column_differences``), and must keep every pinned column."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from react_cosim.report.results import shared_column_differences

DATA = Path(__file__).resolve().parent.parent / "data"
GOLDEN = DATA / "golden_issue26"
UNCHANGED_SINCE_8E009BA = ("downtown_red_light_runner_behind_building_corner.rule",
                           "highway_truck_hides_rear_end_on_curve.nominal", "intersection_left_turner_cuts_across_ego_lane.rule")
CASES = sorted(p.name.split(".")[:2] for p in GOLDEN.glob("*.episodes.csv"))
PINNED = DATA / "results_issue27"
PINNED_CASES = sorted(p.name.split(".")[:2] for p in PINNED.glob("*.episodes.csv") if ".vlm." not in p.name)


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("name, planner", PINNED_CASES)
def test_episodes_equal_the_recorded_ones(tmp_path, name, planner):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", name, "--seeds", "0:3", "--planner", planner,
                        "--in-process", "--quiet", "--out", str(out)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=600, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr[-2000:]
    fresh = (out / "episodes.csv").read_text(encoding="utf-8")
    assert shared_column_differences((PINNED / f"{name}.{planner}.episodes.csv").read_text(encoding="utf-8"), fresh) == []


def test_shared_columns_are_compared_cell_by_cell():
    old = "a,b\n1,2\n3,4\n"
    assert shared_column_differences(old, "a,b,new\n1,2,x\n3,4,y\n") == []
    assert shared_column_differences(old, "b,a\n2,1\n4,3\n") == []
    assert shared_column_differences(old, "a,b\n1,2\n3,5\n") == ["row 2 column b: '4' -> '5'"]
    assert shared_column_differences(old, "a\n1\n3\n") == ["column b is gone"]
    assert shared_column_differences(old, "a,b\n1,2\n") == ["2 rows before, 1 now"]


def test_there_are_golden_cases():
    assert len(CASES) == 5 and len(PINNED_CASES) == 24
    assert len(list(PINNED.glob("*.vlm.episodes.csv"))) == 12
    for p in GOLDEN.glob("*.episodes.csv"):
        assert p.read_bytes() == (PINNED / p.name).read_bytes(), p.name
    assert sorted(p.name for p in (DATA / "golden_8e009ba").glob("*.episodes.csv")) == sorted(
        p.name for p in GOLDEN.glob("*.episodes.csv"))


def test_the_re_pinned_set_differs_from_the_old_one_only_where_listed():
    """Issue 26 changed two files, in the alert columns only (see the module docstring)."""
    import csv

    changed_cols = {"alerts_accepted", "alerts_rejected", "rejected_by_reason"}
    for p in sorted(GOLDEN.glob("*.episodes.csv")):
        old = (DATA / "golden_8e009ba" / p.name).read_bytes()
        if p.name.removesuffix(".episodes.csv") in UNCHANGED_SINCE_8E009BA:
            assert p.read_bytes() == old, p.name
            continue
        new_rows = list(csv.DictReader(p.read_text().splitlines()))
        old_rows = list(csv.DictReader(old.decode().splitlines()))
        assert len(new_rows) == len(old_rows) == 3
        for a, b in zip(old_rows, new_rows):
            assert {k for k in a if a[k] != b[k]} <= changed_cols, p.name
