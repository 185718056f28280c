"""The privileged ``oracle`` is never worse than the nominal stack: on every packaged scenario and
seed checked it collides no more often (per seed). (Its determinism is checked on the fake
adapter, ``test_host_on_fake``.) The nominal rows are
the pinned ones of ``tests/data/results_issue27`` (seeds 0:3; the golden test keeps them equal to
what the nominal stack gives today) or, for a scenario added since, run here. The benchmark study
(``studies/benchmark.yaml``) checks the same over seeds 0:20."""
import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from react_cosim.scenario.packaged import scenario_paths

PINNED = Path(__file__).resolve().parent.parent / "data" / "results_issue27"
SEEDS = "0:3"
NAMES = sorted(p.stem for p in scenario_paths())


def _run(tmp_path: Path, name: str, planner: str) -> dict[str, str]:
    out = tmp_path / planner
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", name, "--seeds", SEEDS, "--planner", planner,
                        "--in-process", "--quiet", "--out", str(out)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=900, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr[-2000:]
    return _collided(out / "episodes.csv")


def _collided(path: Path) -> dict[str, str]:
    with open(path, newline="") as f:
        return {f"{r['seed']}/{r['ego_id']}": r["collided"] for r in csv.DictReader(f)}


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("name", NAMES)
def test_the_oracle_never_collides_more_often_than_nominal(tmp_path, name):
    pinned = PINNED / f"{name}.nominal.episodes.csv"
    nominal = _collided(pinned) if pinned.exists() else _run(tmp_path, name, "nominal")
    oracle = _run(tmp_path, name, "oracle")
    assert oracle.keys() == nominal.keys()
    worse = [k for k in oracle if int(oracle[k]) > int(nominal[k])]
    assert not worse, f"{name}: the oracle collided where nominal did not: {worse}"


def test_every_packaged_scenario_is_checked():
    assert len(NAMES) >= 12 and "highway_truck_hides_rear_end_on_curve" in NAMES
