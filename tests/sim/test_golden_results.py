"""Results pinned to the code before the layout redesign (commit 8e009ba): episodes.csv of five
scenario/planner pairs, seeds 0:3, in-process, recorded there and byte-identical here."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

GOLDEN = Path(__file__).resolve().parent.parent / "data" / "golden_8e009ba"
CASES = sorted(p.name.split(".")[:2] for p in GOLDEN.glob("*.episodes.csv"))


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("name, planner", CASES)
def test_episodes_equal_the_recorded_ones(tmp_path, name, planner):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", name, "--seeds", "0:3", "--planner", planner,
                        "--in-process", "--quiet", "--out", str(out)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=600, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr[-2000:]
    assert (out / "episodes.csv").read_bytes() == (GOLDEN / f"{name}.{planner}.episodes.csv").read_bytes()


def test_there_are_golden_cases():
    assert len(CASES) == 5
