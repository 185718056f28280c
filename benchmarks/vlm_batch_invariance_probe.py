"""Probe: does the VLM's answer depend on the batch it is computed in? (issue 16, first step)

Runs the prompt pass of the shipped model (images included) on one query alone, in batches of
2 to 16 with other BEV pairs beside it, at a fixed batch of 8 with different companions, and
left-padded by 1, 5 and 17 tokens (with the attention mask and position ids a batched service
would use); prints whether the query's last-token logits are bit-identical to the lone run and
whether the argmax agrees. Compare only within one machine and device.

    python benchmarks/vlm_batch_invariance_probe.py [--threads 1]
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402
import torch  # noqa: E402
from vlm_latency import sample  # noqa: E402

from react_cosim.scenario.settings import VlmSettings  # noqa: E402
from react_cosim.vehicle.vlm import model as vm  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=1, help="torch threads (default 1, as the ego uses)")
    args = ap.parse_args()
    runner = vm.get_runner(VlmSettings(threads=args.threads))
    text, pair = sample(None)
    rng = np.random.default_rng(1)
    pairs = [pair] + [rng.integers(0, 255, pair.shape, dtype=np.uint8) for _ in range(15)]
    ids = runner.encode_prompt(text)

    def last_logits(batch_pairs, input_ids, **kw):
        pix = vm.pixel_inputs(runner.processor, batch_pairs, runner.model.dtype)
        with torch.inference_mode():
            return runner.model(input_ids=input_ids, **pix, use_cache=True, **kw).logits[:, -1].float()

    alone = last_logits(pairs[:1], ids)[0]

    def report(label: str, got: torch.Tensor) -> None:
        print(f"{label:<44} identical {torch.equal(got, alone)!s:<5}  max |diff| {float((got - alone).abs().max()):.3g}  "
              f"argmax same {int(got.argmax()) == int(alone.argmax())}")

    print(f"prompt tokens {ids.shape[1]}, torch threads {torch.get_num_threads()}, dtype {runner.model.dtype}")
    for b in (2, 4, 8, 16):
        report(f"batch of {b} (other BEV pairs beside it)", last_logits(pairs[:b], ids.repeat(b, 1))[0])
    report("batch of 8, other companions", last_logits([pairs[0]] + pairs[8:15], ids.repeat(8, 1))[0])
    pad_id = runner.tokenizer.pad_token_id if runner.tokenizer.pad_token_id is not None else 0
    for npad in (1, 5, 17):
        padded = torch.cat([torch.full((1, npad), pad_id), ids], dim=1)
        other = torch.cat([ids[:, :1].repeat(1, npad), ids], dim=1)
        batch = torch.cat([other, padded], dim=0)
        mask = torch.ones_like(batch)
        mask[1, :npad] = 0
        pos = (mask.cumsum(1) - 1).clamp(min=0)
        report(f"left-padded by {npad} in a batch of 2", last_logits([pairs[1], pairs[0]], batch, attention_mask=mask,
                                                                    position_ids=pos)[1])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
