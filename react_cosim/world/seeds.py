"""Seed ranges and deterministic per-purpose random generators."""
from __future__ import annotations

import zlib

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


def evaluation_seeds(seeds) -> list[int]:
    """The seeds of ``seeds`` (any iterable of ints) that are evaluation seeds (below
    ``TRAINING_SEED_MIN``), sorted and without repeats; training must not use any of them."""
    return sorted({int(s) for s in seeds if int(s) < TRAINING_SEED_MIN})
