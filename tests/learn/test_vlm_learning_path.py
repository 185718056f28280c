"""The whole learning path on a micro model: dataset from the closed loop, a few training steps,
save, reload through the Auto classes, constrained generation, strict parsing; and the VLM planner
in the closed loop with the shipped model."""
import json
import os

import pytest
from conftest import ROOT, run_cli

pytest.importorskip("torch")
pytest.importorskip("transformers")

SCEN = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"


@pytest.mark.slow
def test_micro_model_learning_path(tmp_path):
    from transformers import AutoModelForImageTextToText

    from react_cosim.learn import dataset
    from react_cosim.learn.train import TrainConfig, load_pairs, train
    from react_cosim.scenario import load
    from react_cosim.scenario.settings import VlmSettings
    from react_cosim.vehicle.react import prompt
    from react_cosim.vehicle.vlm import chat
    from react_cosim.vehicle.vlm import model as vm

    data = tmp_path / "data"
    man = dataset.build([load(SCEN)], range(100000, 100002), data, every_steps=4, val_every=2, quiet=True)
    assert man["samples"]["train"] > 5 and man["samples"]["val"] > 5
    assert json.loads((data / "dataset.json").read_text())["val_seeds"] == [100000]
    train_ids = {json.loads(ln)["seed"] for ln in (data / "train.jsonl").read_text().splitlines()}
    assert train_ids == {100001}  # split by seed

    out = tmp_path / "model"
    res = train([data], out, TrainConfig(preset="micro", steps=6, batch_size=4, eval_every=3, eval_samples=4, save_every=3,
                                       warmup_steps=2, threads=1), quiet=True)
    assert res["steps"] == 6 and (out / "model.safetensors").is_file() and (out / "checkpoint" / "state.pt").is_file()
    log = [json.loads(ln) for ln in (out / "train_log.jsonl").read_text().splitlines()]
    assert [e["step"] for e in log] == [3, 6] and all(e["val_minADE_1s_m"] is not None for e in log)
    rec = json.loads((out / "training_data.json").read_text())
    assert rec["seeds"] == ["100000:100002"] and rec["scenarios"] == [SCEN.stem]
    assert rec["networks"] == ["highway/highway.net.xml"]

    model = AutoModelForImageTextToText.from_pretrained(str(out))
    assert model.config.model_type == "smolvlm"
    runner = vm.VlmRunner.load(out, VlmSettings(model=str(out)))
    samples = dataset.load_samples(data, "val")[:3]
    for rec, pair in zip(samples, load_pairs(data, samples)):
        text, n_tokens, ms = runner.generate(rec["prompt_compact"], pair)
        pairs = prompt.parse_residuals(text.replace(chat.EOU, ""), 6)
        assert len(pairs) == 6 and n_tokens > 6 and ms > 0
    # resuming continues from the checkpoint to the new step count
    res2 = train(data, out, TrainConfig(preset="micro", steps=8, batch_size=4, eval_every=100, eval_samples=4,
                                        save_every=100, warmup_steps=2, threads=1), resume=True, quiet=True)
    assert res2["steps"] == 8
    with pytest.raises(ValueError, match="--resume with other data sets than the run began with"):
        train([data, data], out, TrainConfig(preset="micro", steps=9, batch_size=4, warmup_steps=2, threads=1),
              resume=True, quiet=True)
    # fine-tuning an existing model directory (--base) keeps its tokenizer and architecture
    res3 = train(data, tmp_path / "ft", TrainConfig(steps=2, batch_size=4, eval_every=100, eval_samples=4, save_every=100,
                                                    warmup_steps=1, threads=1, base=str(out)), quiet=True)
    assert res3["parameters"] == res["parameters"]
    ft = json.loads((tmp_path / "ft" / "training_data.json").read_text())
    assert ft["base"]["training_data"]["seeds"] == ["100000:100002"]


@pytest.mark.slow
def test_vlm_planner_closed_loop_with_the_shipped_model(tmp_path):
    from react_cosim.vehicle.vlm.paths import shipped_model_dir

    if not (shipped_model_dir() / "model.safetensors").is_file():
        pytest.fail("the shipped react-tiny model is missing from the package")
    env = dict(os.environ, HF_HUB_OFFLINE="1")
    proc = run_cli("run", SCEN, "--seeds", "0:1", "--planner", "vlm", "--out", tmp_path, "--quiet", env=env, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["planner"] == "vlm" and summary["planner_calls"] > 10
    assert summary["format_failures"] == 0 and summary["planner_latency_ms_p50"] > 0


def test_vlm_planner_clear_error_for_a_missing_or_hub_model(tmp_path):
    for name, expect in (("HuggingFaceTB/SmolVLM2-500M-Video-Instruct", "offline"), (str(tmp_path / "x"), "does not exist")):
        proc = run_cli("run", SCEN, "--seeds", "0:1", "--planner", "vlm", "--vlm-model", name, "--out", tmp_path / "o",
                       "--quiet", timeout=60)
        assert proc.returncode == 2 and expect in proc.stderr and "Traceback" not in proc.stderr


def test_tokenizer_numbers_are_single_tokens_and_answers_need_few_decisions():
    from react_cosim.vehicle.vlm import chat
    from react_cosim.vehicle.vlm import model as vm

    target = chat.target_text("left free shift stop", [(-0.36, 3.2), (-1.43, 3.2), (-3.21, 3.2), (-5.7, 3.2),
                                                       (-8.9, 3.2), (-12.8, -3.2)])
    prompt_text = "Ego frame x fwd y left m. H:sta 43,0 t0 s39. W:7,0 13,0 20,0 26,0 33,0 40,0. Out dW:6x(dx,dy)"
    tok = vm.train_tokenizer([chat.user_text(prompt_text, 4), target])
    for text in (target, prompt_text, "left stop\ndW: (-59.9,0.0) (59.9,-0.0) (7.0,1.5)"):
        ids = tok(text, add_special_tokens=False)["input_ids"]
        assert tok.unk_token_id not in ids and tok.decode(ids, clean_up_tokenization_spaces=False) == text
    pieces = [tok.decode([i]) for i in tok(target, add_special_tokens=False)["input_ids"]]
    assert pieces[:5] == ["left", " free", " shift", " stop", "\n"] and "-12.8" in pieces and "-3.2" in pieces
    # walk the answer as the decoder does: only tokens the grammar does not force need a forward pass
    table = vm.token_table(tok, 6)
    answer_ids = tok(target.split("\n", 1)[1], add_special_tokens=False)["input_ids"]
    state, decisions, k = table.automaton.start, 0, 0
    while k < len(answer_ids):
        forced = table.forced(state)
        if forced is None:
            decisions += 1
            assert answer_ids[k] in table.allowed(state)
        else:
            assert forced == answer_ids[k]
        state = table.advance(state, answer_ids[k])
        k += 1
    assert table.automaton.is_final(state) and decisions == 12  # one per number, nothing else


def test_hard_stop_sampling_weights():
    import numpy as np

    from react_cosim.learn.train import sampling_weights

    samples = [{"residuals": [[0.0, 0.0], [dx, 0.0]]} for dx in (0.0, -3.0, -10.0, -25.0)]
    assert sampling_weights(samples, 1.0) is None
    w = sampling_weights(samples, 3.0)
    assert np.allclose(w, np.array([1, 1, 3, 3]) / 8)
    with pytest.raises(ValueError):
        sampling_weights(samples, 0.0)


def test_dataset_from_one_planner_driving_and_another_labelling(tmp_path):
    from react_cosim.learn import dataset
    from react_cosim.scenario import load

    man = dataset.build([load(SCEN)], range(3, 4), tmp_path / "d", every_steps=5, val_every=0, planner="alert_brake",
                        label="rule", quiet=True)
    assert man["driving_planner"] == "alert_brake" and man["reference_planner"] == "rule"
    recs = [json.loads(ln) for ln in (tmp_path / "d" / "train.jsonl").read_text().splitlines()]
    assert len(recs) > 3
    assert {r["driving_planner"] for r in recs} == {"alert_brake"} and {r["reference_planner"] for r in recs} == {"rule"}
    assert {r["reasoning"] for r in recs} - {""}  # the rule's chain-of-thought lines, not alert_brake's
