"""Benchmark: where the wall time of VLM episodes goes, in-process, with cProfile.

Runs VLM episodes of one scenario in one process (the in-process link: no messaging, the ego
agents called directly) under cProfile and prints the share of each part of the work:

* the sim side per step (the host's own stage timer): SUMO step, snapshot, crash engine,
  observations (sensing, line of sight, RSU), metrics and driving;
* the ego side, from the profile (cumulative time of the functions that do each part): the nominal
  stack, the BEV pair (``EgoAgent._bev_pair``), the prompt (``prompt.build``), the image
  preprocessing and vision encoder (``VlmRunner.image_features``), the decoder passes
  (``FixedShapeDecoder.forward``: the prompt pass and every decode step) and the grammar
  (choosing tokens, forced tokens, automaton steps).

The profiler slows Python-heavy parts more than torch kernels, so the shares are a guide to where
time goes, not exact figures; the episodes' own results are unchanged by it.

    python benchmarks/vlm_episode_profile.py [SCENARIO] [--seeds 0:2] [--top 0]
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from react_cosim.orchestrate.compose import compose_episode, configure  # noqa: E402
from react_cosim.orchestrate.links import InProcessLink  # noqa: E402
from react_cosim.scenario import load  # noqa: E402
from react_cosim.scenario.packaged import resolve as resolve_scenario  # noqa: E402
from react_cosim.sim import setup  # noqa: E402
from react_cosim.world.seeds import parse_seed_range  # noqa: E402

# (label, file suffix, function name): cumulative time of that function in the profile
EGO_PARTS = [
    ("ego agent, whole reply (in the exchange)", "vehicle/agent.py", "reply"),
    ("  nominal stack plan", "vehicle/nominal.py", "plan"),
    ("  BEV pair (raster, overlay)", "vehicle/agent.py", "_bev_pair"),
    ("  prompt text", "vehicle/react/prompt.py", "build"),
    ("  VLM generate (all of a query)", "vehicle/vlm/model.py", "generate"),
    ("    prompt tokens", "vehicle/vlm/decode.py", "prompt_ids"),
    ("    images: preprocessing and vision encoder", "vehicle/vlm/model.py", "image_features"),
    ("    decoder passes (prompt pass and decode steps)", "vehicle/vlm/fixed_shape.py", "forward"),
    ("    next-token logits (head)", "vehicle/vlm/fixed_shape.py", "logits"),
    ("    grammar: choosing tokens (masks, argmax)", "vehicle/vlm/decode.py", "_choose"),
    ("    grammar: forced tokens", "vehicle/vlm/grammar.py", "forced"),
    ("    grammar: automaton steps", "vehicle/vlm/grammar.py", "advance"),
]


def cumulative(stats: pstats.Stats, suffix: str, func: str) -> tuple[float, int]:
    """(cumulative s, calls) of the functions named ``func`` in files ending with ``suffix``."""
    total, calls = 0.0, 0
    for (path, _, name), (_, nc, _, ct, _) in stats.stats.items():
        if name == func and path.replace("\\", "/").endswith(suffix):
            total += ct
            calls += nc
    return total, calls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="highway_truck_hides_rear_end_on_curve")
    ap.add_argument("--seeds", default="0:2", help="seed range A:B (default 0:2)")
    ap.add_argument("--top", type=int, default=0, help="also print the N most expensive functions (cumulative)")
    args = ap.parse_args()
    sc = load(resolve_scenario(args.scenario))
    config = configure(sc, "vlm")
    stages: dict = {}
    prof = cProfile.Profile()
    wall0 = time.perf_counter()
    sim_s, queries, steps = 0.0, 0, 0
    for seed in parse_seed_range(args.seeds):
        link = InProcessLink(setup.credentials(sc, "profile"))
        prof.enable()
        res = compose_episode(config, seed, link, stages=stages).run()
        prof.disable()
        sim_s += res.sim_time_s
        steps += int(round(res.sim_time_s / sc.step_length_s))
        queries += sum(len(e.wall_ms) for e in res.egos)
        print(f"seed {seed}: {res.status}, collided {[e.collided for e in res.egos]}, sim {res.sim_time_s:.1f} s, "
              f"wall {res.wall_time_s:.1f} s, {sum(len(e.wall_ms) for e in res.egos)} VLM queries")
    wall = time.perf_counter() - wall0
    stats = pstats.Stats(prof)
    print(f"\n{args.scenario}, seeds {args.seeds}: {wall:.1f} s wall (profiled) for {sim_s:.1f} s simulated, "
          f"{steps} steps, {queries} VLM queries")
    print("\nsim side, per step (host stage timer):")
    for name, s in sorted(stages.items(), key=lambda kv: -kv[1]):
        print(f"  {name:<48} {s:8.2f} s {100 * s / wall:5.1f} %  {s / max(steps, 1) * 1e3:7.3f} ms/step")
    print("\nego side (cumulative time in the profile):")
    for label, suffix, func in EGO_PARTS:
        s, n = cumulative(stats, suffix, func)
        per = f"{s / n * 1e3:8.3f} ms/call" if n else ""
        print(f"  {label:<48} {s:8.2f} s {100 * s / wall:5.1f} %  {n:8d} calls {per}")
    gen, _ = cumulative(stats, "vehicle/vlm/model.py", "generate")
    parts = sum(cumulative(stats, suffix, f)[0] for _, suffix, f in EGO_PARTS[5:10])
    print(f"    the rest of generate (padding, cache, bookkeeping) {gen - parts:8.2f} s {100 * (gen - parts) / wall:5.1f} %")
    if args.top:
        print()
        stats.sort_stats("cumulative").print_stats(args.top)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
