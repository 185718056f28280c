"""The example plug-in package (examples/react_planner_example) installed offline into a temporary
folder, found through its entry point, run in a study by the study's own workers (which import it
themselves), and its rows in the results database and the report like any planner's (issue 28)."""
import json
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT, STUDY_SCENARIO, study_text

from react_cosim.study.db import ResultsDB

EXAMPLE = ROOT / "examples" / "react_planner_example"
pytestmark = pytest.mark.sumo


def _install(tmp_path):
    """pip-install the example (no network, no build isolation) into ``tmp_path/site``; the source is
    copied first so that the build's files stay out of the checkout."""
    src = tmp_path / "src"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    site = tmp_path / "site"
    out = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                          "--no-index", "--no-cache-dir", "--disable-pip-version-check", "--target", str(site), str(src)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert list(site.glob("react_planner_example-0.1.0.dist-info"))
    return site


def _cli(*args, env):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=600, env=env)


@pytest.mark.parametrize("executor", ["local", pytest.param("dask", marks=pytest.mark.slow)])
def test_the_example_plugin_runs_in_a_study_and_appears_in_its_report(tmp_path, executor):
    site = _install(tmp_path)
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin", "HF_HUB_OFFLINE": "1", "HOME": str(tmp_path)}
    helped = _cli("--help", env=env)
    assert "gentle_stop (react-planner-example 0.1.0)" in helped.stdout
    study = tmp_path / "plugin_study.yaml"
    study.write_text(study_text("plugin_study", seeds="0:2", planners="gentle_stop", scenario=STUDY_SCENARIO))
    out = tmp_path / "out"
    ran = _cli("study", study, "--out", out, "--jobs", 2, "--executor", executor, "--quiet", env=env)
    assert ran.returncode == 0, ran.stderr[-3000:]
    db = ResultsDB(out, [], read_only=True)
    try:
        rows = db.rows()
        inputs = json.loads(db.provenance()["inputs"])
    finally:
        db.close()
    mine = [r for r in rows if r["planner"] == "gentle_stop"]
    base = [r for r in rows if r["planner"] == "nominal"]
    assert len(mine) == 2 and len(base) == 2 and all(r["status"] == "ok" for r in rows)
    assert all(r["role"] == "planner" and r["planner_calls"] > 0 and r["format_failures"] == 0 for r in mine)
    assert all(r["role"] == "baseline" and r["collided"] for r in base)  # the nominal stack drives into the wreck
    assert not any(r["collided"] for r in mine)  # the example stops short of it
    assert all(v["plugins"] and not v["models"] for v in inputs.values())  # the plug-in's version is an input
    summary = json.loads((out / "summary.json").read_text())
    (res,) = [r for r in summary["results"] if r["planner"] == "gentle_stop"]
    assert res["paired_pairs"] == 2 and res["crr"] == 1.0
    reported = _cli("report", out, env=env)
    assert reported.returncode == 0, reported.stderr[-2000:]
    md = (out / "report.md").read_text()
    lines = [ln for ln in md.splitlines() if ln.startswith("|") and "gentle_stop" in ln]
    assert lines, md[:3000]
    assert any(STUDY_SCENARIO in ln or "intersection" in ln for ln in lines)
    board = md.split("## Leaderboard", 1)[1].split("\n## ", 1)[0]  # issue 28: the plug-in has its leaderboard row
    assert any(ln.startswith("| gentle_stop |") for ln in board.splitlines()), board
