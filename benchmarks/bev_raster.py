"""Benchmark: BEV pair rasterization time with 300 road users in view, 64x64 and 256x256.

Uses the downtown network (lanes, borders, buildings) and 300 random boxes within the view;
prints p50 / p95 per pair in milliseconds. Target: p50 < 0.5 ms for 64x64.

    python benchmarks/bev_raster.py [--agents 300] [--repeats 500]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from react_cosim.vehicle.react import bev

NET = ROOT / "sumo_networks" / "downtown" / "downtown.net.xml"
POLY = ROOT / "sumo_networks" / "downtown" / "downtown.poly.xml"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agents", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=500)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    ego = np.array([300.0, 345.2, 0.0, 4.6, 1.9])
    agents = np.column_stack([ego[0] + rng.uniform(-15, 45, args.agents), ego[1] + rng.uniform(-30, 30, args.agents),
                              rng.uniform(0, 2 * np.pi, args.agents), np.full(args.agents, 4.6), np.full(args.agents, 1.8)])
    past = agents + np.column_stack([rng.normal(0, 1, (args.agents, 2)), np.zeros((args.agents, 3))])
    for size in (64, 256):
        cfg = bev.BevConfig(size_px=size)
        t0 = time.perf_counter()
        road = bev.road_raster(str(NET), str(POLY), cfg.m_per_px)
        build_ms = (time.perf_counter() - t0) * 1e3
        for _ in range(20):
            bev.render_pair((ego, agents), (ego, past), cfg, road)
        ts = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            bev.render_pair((ego, agents), (ego, past), cfg, road)
            ts.append((time.perf_counter() - t) * 1e3)
        ts.sort()
        print(f"{size}x{size} ({cfg.m_per_px:.2f} m/px): BEV pair with {args.agents} agents p50 {ts[len(ts) // 2]:.3f} ms, "
              f"p95 {ts[int(0.95 * len(ts))]:.3f} ms (road raster built once in {build_ms:.0f} ms)")
    print("target: p50 < 0.5 ms for 64x64")
    return 0


if __name__ == "__main__":
    sys.exit(main())
