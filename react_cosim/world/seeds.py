"""Seed ranges and deterministic per-purpose random generators: the one home of every random stream.

New streams use ``rng_for(seed, purpose)``: a numpy Generator per episode seed and purpose string,
independent across purposes. The streams that predate it keep their own derivation, named here
(``nominal_stack_rng``, ``detector_rng``, ``route_rng``, ``training_order_rng``,
``seed_global_streams``, ``bootstrap_rng``, ``attacker_key_label``) so that every draw stays bit
for bit what it was; ``tests/world/test_seeds.py`` ties each to its old formula. No other module
builds a generator (``tests/world/test_seeds.py`` scans the sources).
"""
from __future__ import annotations

import random
import zlib
from typing import Iterable

import numpy as np

MAX_SEED = 2**31 - 1  # SUMO's --seed is a 32-bit signed integer
MAX_SEEDS = 1_000_000
TRAINING_SEED_MIN = 100_000  # seeds below this are evaluation seeds: never train on them


def parse_seed_range(text: str) -> range:
    """Parse ``A:B`` (half-open: A included, B excluded) or a single ``N`` into a range.

    Raises ValueError with the expected form when the text is malformed or empty.
    """
    text = str(text).strip()
    if len(text) > 40:
        raise ValueError(f"seed range '{text[:40]}...' is not of the form A:B with integers (A included, B excluded)")
    try:
        if ":" in text:
            a, b = text.split(":", 1)
            lo, hi = int(a), int(b)
        else:
            lo = int(text)
            hi = lo + 1
    except ValueError:
        raise ValueError(f"seed range '{text}' is not of the form A:B with integers (A included, B excluded)") from None
    if lo < 0 or hi <= lo:
        raise ValueError(f"seed range '{text}' is empty or negative; expected 0 <= A < B")
    if hi > MAX_SEED + 1 or hi - lo > MAX_SEEDS:
        raise ValueError(f"seed range '{text}' is too large: seeds go up to {MAX_SEED} (SUMO's) and a range holds "
                         f"at most {MAX_SEEDS} seeds")
    return range(lo, hi)


def rng_for(seed: int, purpose: str) -> np.random.Generator:
    """A numpy Generator for one purpose of one episode; independent streams per purpose."""
    return np.random.default_rng([int(seed), zlib.crc32(purpose.encode("utf-8"))])


# Named streams older than rng_for: each reproduces its former inline derivation exactly.

NOMINAL_STACK_KEY = 7919  # the nominal stack's second entropy word (a prime, chosen long ago)


def nominal_stack_rng(seed: int) -> np.random.Generator:
    """The nominal AD stack's stream of one ego in one episode (``react_cosim.vehicle.nominal``):
    ``default_rng([seed, 7919])``."""
    return np.random.default_rng([int(seed), NOMINAL_STACK_KEY])


def detector_rng(seed: int, station_id: int) -> np.random.Generator:
    """An RSU detector's stream (missed and late detections) in one episode (``react_cosim.rsu.station``):
    ``default_rng([seed, station_id])``, one per RSU station id."""
    return np.random.default_rng([int(seed), int(station_id)])


def route_rng(seed: int) -> random.Random:
    """The stream that draws a route through an imported network (``netimport.generate``, passed to
    ``world.routing.random_route``): ``random.Random(seed)``."""
    return random.Random(seed)


def training_order_rng(seed: int) -> np.random.Generator:
    """The stream of a training run's sample order (``learn.train``): ``default_rng(seed)``; its
    state is saved in the checkpoint so ``--resume`` continues it."""
    return np.random.default_rng(seed)


def seed_global_streams(seed: int) -> None:
    """Seed Python's and numpy's global generators for a training run (``learn.train``; torch's is
    seeded beside it): ``random.seed(seed)``, ``np.random.seed(seed)``."""
    random.seed(seed)
    np.random.seed(seed)


def bootstrap_rng(seed: int) -> random.Random:
    """The stream of a bootstrap interval's resamples (``report.stats``): ``random.Random(seed)``."""
    return random.Random(seed)


def attacker_key_label(seed: int, attacker_id: str) -> str:
    """The label a rogue transmitter's signing key is derived from (``sim.attackers``, through
    ``wire.signing.derive_private_seed``): ``attacker:<id>:<seed>``, one key per attacker and seed."""
    return f"attacker:{attacker_id}:{seed}"


def evaluation_seeds(seeds: Iterable[int]) -> list[int]:
    """The seeds of ``seeds`` (any iterable of ints) that are evaluation seeds (below
    ``TRAINING_SEED_MIN``), sorted and without repeats; training must not use any of them."""
    return sorted({int(s) for s in seeds if int(s) < TRAINING_SEED_MIN})
