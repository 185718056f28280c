"""The planner service's promise: an answer never depends on its batch. At least 2,000 recorded
REACT queries (a data set made with ``react-cosim dataset``) are answered one at a time and again
in random batch compositions of sizes 1 to the service's maximum; every answer, and the hash of
every logit vector it was decided on, must be identical."""
import random
from collections import Counter

import pytest
from conftest import ROOT, run_cli

N_QUERIES = 2000
MAX_BATCH = 16
SCENARIOS = ["highway_truck_hides_rear_end_on_curve", "downtown_midblock_crash_hidden_by_van",
             "intersection_crash_just_past_t_junction_exit"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """N_QUERIES recorded queries (prompt, BEV pair): rule-driven episodes, every query recorded;
    one in ten with the longer ``full`` prompt (another prompt bucket, so batches mix shapes)."""
    from react_cosim.learn import dataset
    from react_cosim.learn.train import load_pairs

    out = tmp_path_factory.mktemp("queries") / "ds"
    r = run_cli("dataset", "--scenarios", *[ROOT / "scenarios" / f"{s}.yaml" for s in SCENARIOS], "--seeds", "0:6",
                "--every-steps", "1", "--val-every", "1000", "--out", out, "--quiet", timeout=900)
    assert r.returncode == 0, r.stderr
    samples = dataset.load_samples(out, "train") + dataset.load_samples(out, "val")
    assert len(samples) >= N_QUERIES, f"only {len(samples)} queries recorded"
    samples = random.Random(7).sample(samples, N_QUERIES)
    pairs = load_pairs(out, samples)
    return [(s["prompt_full" if i % 10 == 0 else "prompt_compact"], pairs[i]) for i, s in enumerate(samples)]


@pytest.mark.slow  # about 4 minutes on 2 cores: in CI's slow run, so that the default run stays under 12 minutes
def test_every_answer_is_the_same_alone_and_in_any_batch(recorded):
    from react_cosim.scenario.settings import VlmSettings
    from react_cosim.vehicle.vlm import chat, decode, fixed_shape
    from react_cosim.vehicle.vlm import model as vm

    runner = vm.get_runner(VlmSettings())
    alone = [runner.generate_many([q], digests=True)[0] for q in recorded]
    buckets = Counter(fixed_shape.bucket(len(decode.prompt_ids(runner, p))) for p, _ in recorded)
    assert len(buckets) >= 2, buckets  # batches mix prompt shapes
    rng = random.Random(20261215)
    order = list(range(len(recorded)))
    rng.shuffle(order)
    sizes: Counter = Counter()
    differ = []
    i = 0
    while i < len(order):
        idx = order[i:i + rng.randint(1, MAX_BATCH)]
        if rng.random() < 0.1:  # a query twice in one batch
            idx = idx + idx[:1]
        i += len(set(idx))
        sizes[len(idx)] += 1
        for j, a in zip(idx, runner.generate_many([recorded[j] for j in idx], digests=True)):
            b = alone[j]
            if (a.text, a.n_tokens, a.logits_sha256) != (b.text, b.n_tokens, b.logits_sha256):
                differ.append(j)
    assert not differ, f"{len(differ)} answers depend on their batch, e.g. query {differ[0]}"
    assert set(range(1, MAX_BATCH + 1)) <= set(sizes), sizes
    # the answers are real answers of the shipped model, not empty strings
    usable = sum(chat.answer_residuals(a.text, 6) is not None for a in alone)
    assert usable >= 0.99 * len(alone), usable
    assert len({a.text for a in alone}) > 20
