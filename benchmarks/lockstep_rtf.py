"""Benchmark: sim seconds per wall second through the Zenoh lockstep vs in-process stepping.

Runs the default highway scenario (one ego, ~100 background vehicles) once with the ego in its own
process over Zenoh (loopback, lockstep) and once with the planner called in-process, same seeds,
and prints both real-time factors and their ratio (the messaging overhead).

    python benchmarks/lockstep_rtf.py [--seeds 0:3] [--no-incidents]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from react_cosim import runner, scenario
from react_cosim.world.seeds import parse_seed_range


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"))
    ap.add_argument("--seeds", default="0:3")
    ap.add_argument("--no-incidents", action="store_true", help="full-length episodes (no early stop on collision)")
    args = ap.parse_args()
    sc = scenario.load(args.scenario)
    seeds = parse_seed_range(args.seeds)
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("zenoh", "in_process"):
            s = runner.run(sc, seeds, Path(tmp) / mode, incidents=not args.no_incidents, in_process=(mode == "in_process"),
                           run_id="bench", quiet=True)
            res[mode] = s
    print(f"scenario {sc.name}, seeds {args.seeds}, incidents {not args.no_incidents}")
    for mode, s in res.items():
        print(f"{mode:>10}: {s['sim_time_s']:.1f} sim s in {s['wall_time_s']:.2f} wall s = {s['real_time_factor']:.1f}x real time")
    ratio = res["in_process"]["real_time_factor"] / res["zenoh"]["real_time_factor"]
    print(f"messaging overhead: in-process is {ratio:.2f}x faster than Zenoh lockstep")
    return 0


if __name__ == "__main__":
    sys.exit(main())
