"""Training only on seeds 100000 and above: ``train`` refuses a data set holding an evaluation seed
(in its manifest or in any sample), records what it trained on, and the shipped model's record
and card agree with the rule."""
import json
import re

import pytest
from conftest import ROOT, run_cli

from react_cosim.learn import dataset, lineage
from react_cosim.world.seeds import TRAINING_SEED_MIN, evaluation_seeds, parse_seed_range

SHIPPED = ROOT / "vehicle" / "vlm" / "models" / "react-tiny"


def _fake_set(root, seeds: str, sample_seeds: list[int], name: str = "sc_a",
              network: str = "/x/sumo_networks/highway/highway.net.xml", driver: dict | None = None):
    """A data set folder as ``react-cosim dataset`` leaves it, without BEV files (not read here);
    ``driver``: the driving model's training record (a set a VLM drove)."""
    root.mkdir(parents=True)
    (root / "dataset.json").write_text(json.dumps({
        **({"driving_vlm": {"model": "m", "training_data": driver}} if driver else {}),
        "format_version": dataset.FORMAT_VERSION, "reference_planner": "rule",
        "driving_planner": "vlm" if driver else "rule",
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
    rec = lineage.training_provenance(_fake_set(tmp_path / "ok", "100000:100002", [100000, 100001]))
    assert rec["seeds"] == "100000:100002" and rec["scenarios"] == ["sc_a"]
    assert rec["networks"] == {"sc_a": "highway/highway.net.xml"}


@pytest.mark.parametrize("seeds, sample_seeds, message", [
    ("0:2", [0, 1], r"dataset\.json: field 'seeds' is 0:2: seeds below 100000 are evaluation seeds"),
    ("1000:1020", [1000], r"dataset\.json: field 'seeds' is 1000:1020: seeds below 100000"),
    ("100000:100002", [100001, 7], r"train\.jsonl:2: field 'seed' is 7 \(1 samples below 100000")])
def test_evaluation_seeds_in_manifest_or_samples_are_refused(tmp_path, seeds, sample_seeds, message):
    d = _fake_set(tmp_path / "bad", seeds, sample_seeds)
    with pytest.raises(ValueError, match=message):
        lineage.training_provenance(d)


def test_malformed_sets_are_refused_naming_the_file_and_field(tmp_path):
    d = _fake_set(tmp_path / "a", "100000:100002", [100001])
    (d / "dataset.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match=r"a/dataset\.json: expected a JSON object"):
        lineage.training_provenance(d)
    (d / "dataset.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"a/dataset\.json: not valid JSON"):
        lineage.training_provenance(d)
    d = _fake_set(tmp_path / "b", "100000:100002", [100001])
    (d / "train.jsonl").write_text(json.dumps({"id": "x", "seed": None}) + "\n")
    with pytest.raises(ValueError, match=r"b/train\.jsonl:1: field 'seed' is None; expected an integer"):
        lineage.training_provenance(d)
    d = _fake_set(tmp_path / "c", "100000:100002", [100001], network=None)
    with pytest.raises(ValueError, match=r"run\.json: field 'resolved\.scenario\.network'"):
        lineage.training_provenance(d)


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
    assert lineage.training_provenance(ok)["driving_vlm"]["training_data"]["data_sets"][0]["seeds"] == "100000:100020"
    foreign = _fake_set(tmp_path / "foreign", "100020:100030", [100021], driver=lineage.FOREIGN)
    assert lineage.training_provenance(foreign)["driving_vlm"]["training_data"] == lineage.FOREIGN
    nested = {"data_sets": [{"seeds": "100000:100020", "driving_vlm": {"training_data": _record("1000:1020")}}]}
    for i, (driver, message) in enumerate([(_record("1000:1045"), "was trained on seeds 1000:1045"),
                                           (nested, "was trained on seeds 1000:1020"),
                                           (lineage.UNRECORDED, "has no training_data.json although"),
                                           ({"seeds": ["0:5"]}, "expected a training record")]):
        bad = _fake_set(tmp_path / f"bad{i}", "100020:100030", [100021], driver=driver)
        with pytest.raises(ValueError, match=r"field 'driving_vlm.training_data'.*" + message):
            lineage.training_provenance(bad)
    man = json.loads((ok / "dataset.json").read_text())
    del man["driving_vlm"]
    (ok / "dataset.json").write_text(json.dumps(man))
    with pytest.raises(ValueError, match=r"field 'driving_vlm.training_data' is missing"):
        lineage.training_provenance(ok)


def test_model_record_of_a_folder(tmp_path):
    assert lineage.model_record(tmp_path) == lineage.FOREIGN  # e.g. a Hugging Face download
    (tmp_path / "train_config.json").write_text("{}")
    assert lineage.model_record(tmp_path) == lineage.UNRECORDED
    (tmp_path / "training_data.json").write_text(json.dumps(_record("100000:100001")))
    assert lineage.model_record(tmp_path)["data_sets"][0]["seeds"] == "100000:100001"
    (tmp_path / "training_data.json").write_text(json.dumps({"data_sets": [{"seeds": 5}]}))
    with pytest.raises(ValueError, match=r"training_data\.json: field 'data_sets\[0\]\.seeds'"):
        lineage.model_record(tmp_path)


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
    (base / "training_data.json").unlink()
    (base / "train_config.json").write_text("{}")  # made by react-cosim train, but without a record
    r = run_cli("train", "--data", d, "--base", base, "--out", out, "--steps", "2", "--quiet", timeout=120)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "the base model has no training_data.json although react-cosim train made it" in r.stderr
    assert not out.exists()


def test_shipped_model_was_trained_on_training_seeds_only_and_its_card_says_so():
    rec = json.loads((SHIPPED / "training_data.json").read_text())
    card = (SHIPPED / "README.md").read_text()
    assert rec["data_sets"], "no data sets recorded"
    for ds in rec["data_sets"]:
        seeds = parse_seed_range(ds["seeds"])
        assert seeds.start >= TRAINING_SEED_MIN and len(seeds) > 0, ds["seeds"]
        assert ds["seeds"] in card, f"the card does not state the seeds {ds['seeds']}"
        assert not evaluation_seeds(ds["val_seeds"])
        if ds["driving_planner"] == "vlm":  # a model drove: its own record is kept and clean too
            assert isinstance(ds["driving_vlm"]["training_data"], dict)
    assert lineage.evaluation_lineage(rec, "shipped") == []
    for name in rec["scenarios"]:
        assert name in card, f"the card does not name the scenario {name}"
    for net in rec["networks"]:
        assert net in card, f"the card does not name the network {net}"
    # every command of "How it was made" builds its set on training seeds
    made = card.split("## How it was made", 1)[1].split("\n## ", 1)[0]
    starts = [int(m) for m in re.findall(r"--seeds (\d+):", made)]
    assert starts and min(starts) >= TRAINING_SEED_MIN, starts
