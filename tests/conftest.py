import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("HF_HUB_OFFLINE", "1")
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))


@pytest.fixture
def root() -> Path:
    return ROOT


def run_cli(*args, timeout=300, env=None):
    """Run ``python -m react_cosim.cli ARGS`` and return the CompletedProcess."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=env)


STUDY_SCENARIO = "intersection_crash_just_past_t_junction_exit"


def study_text(name: str, seeds: str = "0:2", planners: str = "rule", scenario: str = STUDY_SCENARIO) -> str:
    """A small study file's text: one scenario, ``seeds`` ("A:B"), ``planners`` (comma-separated)
    against the nominal baseline."""
    return (f"version: 1\nname: {name}\nscenarios: [{scenario}]\nseeds: \"{seeds}\"\nplanners: [{planners}]\n"
            "baseline: nominal\n")


TINY_NODES = '<nodes><node id="a" x="0" y="0"/><node id="b" x="400" y="0"/></nodes>\n'
TINY_EDGES = '<edges><edge id="e0" from="a" to="b" numLanes="2" speed="20"/></edges>\n'


@pytest.fixture(scope="session")
def tiny_net(tmp_path_factory) -> Path:
    """A straight two-lane road, 400 m, speed limit 20 m/s (edge ``e0``), built with netconvert."""
    import subprocess

    import sumolib

    d = tmp_path_factory.mktemp("tiny_net")
    (d / "t.nod.xml").write_text(TINY_NODES)
    (d / "t.edg.xml").write_text(TINY_EDGES)
    net = d / "tiny.net.xml"
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(d / "t.nod.xml"), "-e", str(d / "t.edg.xml"),
                    "-o", str(net), "--no-turnarounds", "true", "--no-warnings", "true"], check=True,
                   capture_output=True, timeout=60)
    return net
