"""Training only on seeds 100000 and above: ``train`` refuses a data set holding an evaluation seed
(in its manifest or in any sample), records what it trained on, and the shipped model's record
and card agree with the rule."""
import json

import pytest
from conftest import ROOT, run_cli

from react_cosim.learn import dataset
from react_cosim.world.seeds import TRAINING_SEED_MIN, evaluation_seeds


def _fake_set(root, seeds: str, sample_seeds: list[int], name: str = "sc_a",
              network: str = "/x/sumo_networks/highway/highway.net.xml", driver: dict | None = None):
    """A data set folder as ``react-cosim dataset`` leaves it, without BEV files (not read here);
    ``driver``: the driving model's training record (a set a VLM drove)."""
    root.mkdir(parents=True)
    (root / "dataset.json").write_text(json.dumps({
        **({"driving_vlm": {"model": "m", "training_data": driver}} if driver else {}),
        "format_version": dataset.FORMAT_VERSION, "reference_planner": "rule", "driving_planner": "rule",
        "scenarios": [name], "seeds": seeds, "val_every": 0, "val_seeds": [], "every_steps": 2,
        "samples": {"train": len(sample_seeds), "val": 0}}))
    rows = [{"id": f"{name}_{s}_{i}", "seed": s, "prompt_compact": "p", "prompt_full": "p", "target": "t",
             "residuals": [], "bev": ["a.png", "b.png"]} for i, s in enumerate(sample_seeds)]
    (root / "train.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (root / "val.jsonl").write_text("")
    (root / "runs" / name).mkdir(parents=True)
    (root / "runs" / name / "run.json").write_text(json.dumps({"resolved": {"scenario": {"network": network}}}))
    return root


def test_evaluation_seeds_are_those_below_the_training_minimum():
    assert TRAINING_SEED_MIN == 100000
    assert evaluation_seeds([99999, 100000, 5, 5, 1000]) == [5, 1000, 99999]
    assert evaluation_seeds(range(100000, 100010)) == []


def test_provenance_of_a_training_set(tmp_path):
    rec = dataset.training_provenance(_fake_set(tmp_path / "ok", "100000:100002", [100000, 100001]))
    assert rec["seeds"] == "100000:100002" and rec["scenarios"] == ["sc_a"]
    assert rec["networks"] == {"sc_a": "highway/highway.net.xml"}


@pytest.mark.parametrize("seeds, sample_seeds", [("0:2", [0, 1]), ("1000:1020", [1000]),
                                                 ("100000:100002", [100001, 7])])
def test_evaluation_seeds_in_manifest_or_samples_are_refused(tmp_path, seeds, sample_seeds):
    d = _fake_set(tmp_path / "bad", seeds, sample_seeds)
    with pytest.raises(ValueError, match=r"dataset\.json: field 'seeds'.*below 100000 are evaluation seeds"):
        dataset.training_provenance(d)


def test_train_cli_refuses_an_evaluation_set_and_writes_nothing(tmp_path):
    d = _fake_set(tmp_path / "bad", "0:3", [1, 2])
    out = tmp_path / "model"
    r = run_cli("train", "--data", d, "--out", out, "--steps", "2", "--quiet", timeout=120)
    assert r.returncode != 0
    assert "dataset.json: field 'seeds' is 0:3" in r.stderr and "evaluation seeds" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_dataset_cli_notes_evaluation_seeds(tmp_path):
    r = run_cli("dataset", "--scenarios", ROOT / "scenarios" / "no_such.yaml", "--seeds", "0:2", "--out", tmp_path / "d",
                timeout=60)
    assert r.returncode != 0  # the scenario is missing; the note about the seeds comes first
    assert "evaluation seeds" in r.stderr and "train refuses" in r.stderr


def _record(seeds: str) -> dict:
    return {"data_sets": [{"seeds": seeds, "scenarios": ["sc_a"], "networks": {}, "val_seeds": []}]}


def test_a_set_driven_by_a_model_trained_on_evaluation_seeds_is_refused(tmp_path):
    ok = _fake_set(tmp_path / "ok", "100020:100030", [100021], driver=_record("100000:100020"))
    assert dataset.training_provenance(ok)["driving_vlm"]["training_data"]["data_sets"][0]["seeds"] == "100000:100020"
    nested = {"data_sets": [{"seeds": "100000:100020", "driving_vlm": {"training_data": _record("1000:1020")}}]}
    for i, driver in enumerate([_record("1000:1045"), nested]):
        bad = _fake_set(tmp_path / f"bad{i}", "100020:100030", [100021], driver=driver)
        with pytest.raises(ValueError, match=r"field 'driving_vlm.training_data'.*seeds 1000:10"):
            dataset.training_provenance(bad)


def test_train_cli_refuses_a_base_model_trained_on_evaluation_seeds(tmp_path):
    base = tmp_path / "base"
    base.mkdir()
    (base / "config.json").write_text("{}")
    (base / "training_data.json").write_text(json.dumps(_record("1000:1020")))
    d = _fake_set(tmp_path / "ok", "100000:100003", [100001, 100002])
    out = tmp_path / "ft"
    r = run_cli("train", "--data", d, "--base", base, "--out", out, "--steps", "2", "--quiet", timeout=120)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "base/training_data.json: the base model was trained on seeds 1000:1020" in r.stderr
    assert not out.exists()
