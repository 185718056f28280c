"""A study's configuration covers the VLM weights (issue 27): the config_hash of its episodes is the
one ``react-cosim run`` gives (both compose through ``orchestrate.compose``), it changes when new
weights are written at the same model path, and ``--resume`` after the weights changed (or with
another ``--vlm-model``) is refused in one line, the database untouched."""
import os
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT, STUDY_SCENARIO, study_text

from react_cosim import scenario
from react_cosim.orchestrate import compose
from react_cosim.study import spec, worker
from react_cosim.study.db import ResultsDB
from react_cosim.vehicle.vlm.paths import shipped_model_dir

SCENARIO = STUDY_SCENARIO
STUDY = study_text("weights", "0:1", planners="vlm")
ENV_KEYS = {"HF_HUB_OFFLINE": "1", "PYTHONPATH": str(ROOT)}


def _model_copy(folder):
    shutil.copytree(shipped_model_dir(), folder)
    return folder


def _new_weights(model_dir):
    """New bytes at the same path: the same tensors, one metadata byte more (still loadable)."""
    w = model_dir / "model.safetensors"
    w.write_bytes(w.read_bytes() + b" ")


def test_the_config_hash_changes_with_the_weights_at_the_same_path(tmp_path):
    model = _model_copy(tmp_path / "model")
    sc = scenario.load(ROOT / "scenarios" / f"{SCENARIO}.yaml")
    first = compose.configure(sc, "vlm", vlm={"model": str(model)})
    assert str(model) in first.identity["resolved"]["models"]
    _new_weights(model)
    again = compose.configure(sc, "vlm", vlm={"model": str(model)})
    assert again.config_hash != first.config_hash  # same path, same process: hashed afresh
    assert compose.configure(sc, "rule", vlm=None).identity["resolved"]["models"] == {}


def test_the_study_worker_reports_the_config_hash_of_run(tmp_path, monkeypatch):
    """The worker composes like ``react-cosim run``: the same identity, VLM weights included."""
    model = _model_copy(tmp_path / "model")

    class NoEpisode:
        def run(self):
            return None

    monkeypatch.setattr(compose, "compose_episode", lambda *args, **kw: NoEpisode())
    monkeypatch.setattr("react_cosim.report.results.episode_rows", lambda result: [])
    path = ROOT / "scenarios" / f"{SCENARIO}.yaml"
    vlm = worker.task_vlm(str(model), "vlm")
    got = worker.run_task(str(path), [], "vlm", 0, vlm=vlm)
    want = compose.configure(scenario.load(path), "vlm", vlm={"model": str(model)})
    assert got["config_hash"] == want.config_hash
    assert got["config_hash"] != compose.Configuration.of(want.scenario, want.planners, True, models={}).config_hash
    assert worker.task_vlm(str(model), "rule") is None  # only the vlm planner's model is overridden


def _cli(cwd, *args):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=900, env={**os.environ, **ENV_KEYS})


def _one_line_error(p, words):
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert "Traceback" not in p.stderr and p.stderr.startswith("error: ") and words in p.stderr, p.stderr[-2000:]
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def _read(out):
    """(rows as (planner, seed, status) and the variants' config hashes, the study as run) of a study folder."""
    db = ResultsDB(out, [], read_only=True)
    try:
        rows = sorted((r["planner"], r["seed"], r["status"]) for r in db.rows())
        hashes = db.con.execute("SELECT config_hash FROM variants").fetchall()
        return (rows, hashes), spec.from_record(db.provenance()["study_as_run"])
    finally:
        db.close()


@pytest.mark.sumo
def test_a_resume_after_the_weights_changed_is_refused(tmp_path):
    model = _model_copy(tmp_path / "model")
    study = tmp_path / "study.yaml"
    study.write_text(STUDY)
    out = tmp_path / "out"
    p = _cli(tmp_path, "study", study, "--out", out, "--jobs", "1", "--quiet", "--no-planner-server",
             "--vlm-model", model)
    assert p.returncode == 0, p.stderr[-3000:]
    before, as_run = _read(out)
    assert before[0] == [("nominal", 0, "ok"), ("vlm", 0, "ok")] and as_run.vlm_model == str(model.resolve())
    _new_weights(model)
    p = _cli(tmp_path, "study", study, "--out", out, "--seeds", "0:2", "--resume", "--quiet", "--no-planner-server",
             "--vlm-model", model)
    _one_line_error(p, "its VLM model weights changed since the study's episodes ran")
    other = _model_copy(tmp_path / "other")  # the original weights, at another path: another model
    p = _cli(tmp_path, "study", study, "--out", out, "--seeds", "0:2", "--resume", "--quiet", "--no-planner-server",
             "--vlm-model", other)
    _one_line_error(p, "its VLM model weights changed since the study's episodes ran")
    assert _read(out)[0] == before
    p = _cli(tmp_path, "study", study, "--out", tmp_path / "none", "--quiet", "--vlm-model", tmp_path / "missing")
    _one_line_error(p, "--vlm-model: model directory")
