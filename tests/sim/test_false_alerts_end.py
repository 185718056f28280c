"""Issue 26: on a generated city scene (a netgenerate grid with 40 km/h streets and the
``new-scenario`` incident), the rule ego stopped short of the wreck and then stood for good: the
RSU reported the stopped ego itself as a stationary vehicle, the ego braked for that alert, and
the event never ended while it stood. After the wreck clears the rule ego must drive on like the
nominal stack."""
import csv
import os
import subprocess
import sys

import pytest
import sumolib
from conftest import ROOT

from react_cosim import scenario
from react_cosim.orchestrate.options import RunOptions
from react_cosim.orchestrate.run import run

DURATION_S = 90  # the wreck clears about 56 s in; the nominal ego then has 30 s to drive on


def _row(out) -> dict:
    with open(out / "episodes.csv", newline="", encoding="utf-8") as f:
        (row,) = list(csv.DictReader(f))
    assert row["status"] == "ok", row["message"]
    return row


@pytest.fixture(scope="module")
def grid_scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("grid_scene")
    net = d / "grid.net.xml"
    done = subprocess.run([sumolib.checkBinary("netgenerate"), "--grid", "--grid.number", "5", "--grid.length", "200",
                           "--default.speed", "11.11", "-o", str(net), "--no-warnings"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    out = d / "grid.yaml"
    # --check-incident 0: the scene as generated, where the nominal ego stops short of the wreck
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "new-scenario", str(net), "--seed", "0", "--check-incident", "0",
                        "--out", str(out)],
                       capture_output=True, text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    return scenario.load(out, [f"duration_s={DURATION_S}"])


@pytest.mark.sumo
def test_the_rule_ego_drives_on_after_the_wreck_clears(grid_scene, tmp_path):
    run(RunOptions(grid_scene, range(0, 1), tmp_path / "nominal", planner="nominal", quiet=True))
    run(RunOptions(grid_scene, range(0, 1), tmp_path / "rule", planner="rule", quiet=True))
    nominal, rule = _row(tmp_path / "nominal"), _row(tmp_path / "rule")
    assert nominal["collided"] == rule["collided"] == "0"
    assert float(nominal["progress_m"]) > 250.0  # the scene: the nominal ego gets well past the wreck
    # before the fix the rule ego stood 8 m short of the cleared wreck for good (72 m of 330 m)
    assert float(rule["progress_m"]) >= float(nominal["progress_m"]) - 30.0
    assert "own_vehicle=" in rule["rejected_by_reason"]  # the RSU did report the stopped ego; it was dropped
