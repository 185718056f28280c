"""Benchmark: per-query latency of the VLM planner on this CPU, side by side:

* the shipped task model react-tiny (trained weights), and
* a random-weight model with the real SmolVLM2-500M architecture (SigLIP-B/16 at 512 px with
  scale factor 4 = 64 image tokens per BEV, SmolLM2-360M text decoder), built from code because
  checkpoints cannot be downloaded here,

on the same BEV pair and prompt (a sample of a data set, or a synthetic one), with the same
grammar-constrained greedy decoding. Prints p50 / p95 (ms), prompt and generated token counts.
Target for the shipped model: p50 under 50 ms.

    python benchmarks/vlm_latency.py [--data DIR] [--repeats 30] [--repeats-500m 3] [--threads 2]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np
import torch

from react_cosim.report.results import percentile
from react_cosim.scenario.settings import VlmSettings
from react_cosim.vehicle.react import prompt
from react_cosim.vehicle.vlm import model as vm


def sample(data: str | None):
    if data:
        from react_cosim.learn import dataset  # noqa: PLC0415
        from react_cosim.learn.train import load_pairs  # noqa: PLC0415
        recs = dataset.load_samples(Path(data), "val")[:1]
        return recs[0]["prompt_compact"], load_pairs(Path(data), recs)[0]
    ctx = prompt.Context(hazards=((2, 71.7, 6.2, -0.4, 65.4),), waypoints=tuple((10.0 * k, 0.1 * k) for k in range(1, 9)),
                         history=tuple((-0.5 * k, -10.0 * k, 0.0, 20.0) for k in range(4, -1, -1)),
                         nominal=tuple((0.5 * k, 10.0 * k, 0.0) for k in range(1, 7)), speed_mps=20.0,
                         speed_limit_mps=33.3, lanes_left=1, lanes_right=1)
    rng = np.random.default_rng(0)
    return prompt.build(ctx, "compact"), rng.integers(0, 255, (2, 64, 64, 3), dtype=np.uint8)


def bench(runner: vm.VlmRunner, text: str, pair: np.ndarray, repeats: int) -> dict:
    runner.generate(text, pair)  # warm-up
    walls, n_gen = [], 0
    for _ in range(repeats):
        _, n_gen, ms = runner.generate(text, pair)
        walls.append(ms)
    n_prompt = int(runner.encode_prompt(text).shape[1])
    return {"p50_ms": percentile(walls, 50), "p95_ms": percentile(walls, 95), "prompt_tokens": n_prompt,
            "generated_tokens": n_gen}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None, help="data set folder: take the prompt and BEV pair of its first val sample")
    ap.add_argument("--model", default="", help="model directory (default: the shipped react-tiny)")
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--repeats-500m", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--skip-500m", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    text, pair = sample(args.data)
    opts = VlmSettings(model=args.model, threads=args.threads)
    tiny = vm.VlmRunner.load(vm.resolve_model_dir(args.model), opts)
    rows = [("react-tiny (shipped)", sum(p.numel() for p in tiny.model.parameters()), bench(tiny, text, pair, args.repeats))]
    if not args.skip_500m:
        t0 = time.perf_counter()
        cfg = vm.smolvlm2_500m_config(tiny.tokenizer)
        big = vm.new_model(cfg, 0).eval()
        runner = vm.VlmRunner(big, tiny.tokenizer, opts)
        print(f"built the random-weight SmolVLM2-500M architecture in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        rows.append(("SmolVLM2-500M arch (random)", sum(p.numel() for p in runner.model.parameters()),
                     bench(runner, text, pair, args.repeats_500m)))
    print(f"CPU threads {args.threads}; prompt: {len(text)} chars; BEV pair {pair.shape}")
    print(f"{'model':<30} {'params':>10} {'p50 ms':>9} {'p95 ms':>9} {'prompt tok':>10} {'gen tok':>8}")
    for name, n, r in rows:
        print(f"{name:<30} {n / 1e6:>9.1f}M {r['p50_ms']:>9.1f} {r['p95_ms']:>9.1f} {r['prompt_tokens']:>10} "
              f"{r['generated_tokens']:>8}")
    if len(rows) == 2:
        print(f"ratio p50 500M / tiny: {rows[1][2]['p50_ms'] / rows[0][2]['p50_ms']:.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
