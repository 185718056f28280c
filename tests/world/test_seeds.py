"""Every random stream comes from react_cosim.world.seeds, and each named stream draws exactly what
its former inline derivation drew (results stay bit-identical)."""
import random
import re
import zlib
from pathlib import Path

import numpy as np
import pytest

from react_cosim.wire import signing
from react_cosim.world import seeds

ROOT = Path(__file__).resolve().parents[2]


def _same(a: np.random.Generator, b: np.random.Generator) -> None:
    assert a.bit_generator.state == b.bit_generator.state
    assert np.array_equal(a.random(64), b.random(64))
    assert np.array_equal(a.integers(0, 2**31 - 1, 64), b.integers(0, 2**31 - 1, 64))
    assert np.array_equal(a.normal(size=16), b.normal(size=16))


@pytest.mark.parametrize("seed", [0, 1, 7, 123_456, 2**31 - 1])
def test_rng_for_is_the_crc32_of_the_purpose(seed):
    _same(seeds.rng_for(seed, "v2x:rsu0->ego"), np.random.default_rng([seed, zlib.crc32(b"v2x:rsu0->ego")]))


@pytest.mark.parametrize("seed", [0, 1, 7, 123_456, 2**31 - 1])
def test_nominal_stack_stream_is_the_old_one(seed):
    _same(seeds.nominal_stack_rng(seed), np.random.default_rng([seed, 7919]))


@pytest.mark.parametrize("seed,station", [(0, 0), (0, 1), (3, 1001), (2**31 - 1, 65535)])
def test_detector_stream_is_the_old_one(seed, station):
    _same(seeds.detector_rng(seed, station), np.random.default_rng([int(seed), station]))


@pytest.mark.parametrize("seed", [0, 1, 42, 2**31 - 1])
def test_route_stream_is_the_old_one(seed):
    a, b = seeds.route_rng(seed), random.Random(seed)
    assert a.getstate() == b.getstate()
    items = [f"e{i}" for i in range(50)]
    assert [a.choice(items) for _ in range(50)] == [b.choice(items) for _ in range(50)]
    assert [a.random() for _ in range(20)] == [b.random() for _ in range(20)]


@pytest.mark.parametrize("seed", [0, 1, 42])
def test_training_order_stream_is_the_old_one(seed):
    a, b = seeds.training_order_rng(seed), np.random.default_rng(seed)
    assert np.array_equal(a.permutation(100), b.permutation(100))
    p = np.linspace(1, 2, 30) / np.linspace(1, 2, 30).sum()
    assert np.array_equal(a.choice(30, size=30, replace=True, p=p), b.choice(30, size=30, replace=True, p=p))


def test_global_streams_are_seeded_as_before():
    state_r, state_n = random.getstate(), np.random.get_state()
    try:
        seeds.seed_global_streams(5)
        got = (random.random(), float(np.random.random()))
        random.seed(5)
        np.random.seed(5)
        assert got == (random.random(), float(np.random.random()))
    finally:
        random.setstate(state_r)
        np.random.set_state(state_n)


def test_bootstrap_stream_is_the_old_one():
    a, b = seeds.bootstrap_rng(0), random.Random(0)
    values = [0.1, 0.5, 0.25, 0.75]
    assert [a.choices(values, k=4) for _ in range(100)] == [b.choices(values, k=4) for _ in range(100)]


@pytest.mark.parametrize("seed,attacker", [(0, "mallory"), (17, "a1")])
def test_attacker_key_is_the_old_one(seed, attacker):
    assert seeds.attacker_key_label(seed, attacker) == f"attacker:{attacker}:{seed}"
    assert signing.derive_private_seed(seeds.attacker_key_label(seed, attacker)) == \
        signing.derive_private_seed(f"attacker:{attacker}:{seed}")


# Building a generator anywhere else bypasses the one home. torch's generator is seeded where torch
# lives (the world layer imports no torch): the model factory and the training loop.
_GENERATOR = re.compile(r"default_rng\(|random\.Random\(|np\.random\.seed\(|\brandom\.seed\(|RandomState\(|SeedSequence\(")
_TORCH_SEED_OK = {"vehicle/vlm/model.py", "react_cosim/learn/train.py"}


def test_no_generator_is_built_outside_the_seeding_module():
    offenders = []
    for top in ("react_cosim", "vehicle", "rsu"):
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel == "react_cosim/world/seeds.py":
                continue
            text = path.read_text(encoding="utf-8")
            offenders += [f"{rel}:{n}" for n, line in enumerate(text.splitlines(), 1) if _GENERATOR.search(line)]
            if "manual_seed(" in text and rel not in _TORCH_SEED_OK:
                offenders.append(f"{rel}: torch.manual_seed")
    assert not offenders, "random generators built outside react_cosim/world/seeds.py: " + ", ".join(offenders)
