"""Benchmark: the sim step against SUMO's own speed, in-process and through the Zenoh lockstep.

For each scenario (default: the highway scene and the downtown scene with its buildings) and the
same seeds, it runs, back to back on this machine:

* **plain libsumo**: the same network, the episode's route file and step length, stepped for the
  same simulated time with no TraCI call at all and no incidents (the reference: its steps alone;
  "plain + start" also counts loading the network, as the episode rates do);
* **in-process**: the co-simulation with the planners called in this process;
* **Zenoh**: the lockstep with one process per ego and RSU (spawned, loopback).

It also prices the two ways of reading every vehicle's position, angle and speed after each plain
step: libsumo's getters and variable subscriptions (the snapshot uses the getters with libsumo).

It prints every rate as sim seconds per wall second and as a ratio of plain libsumo's, the wall
time of each stage of one in-process step (ms), and the cost of encoding, signing, decoding and
verifying one sensor message.

    python benchmarks/lockstep_rtf.py [--scenarios A.yaml B.yaml] [--seeds 0:2] [--incidents]
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from react_cosim import scenario
from react_cosim.orchestrate.compose import compose_episode, configure
from react_cosim.orchestrate.links import InProcessLink
from react_cosim.orchestrate.options import RunOptions, Topology
from react_cosim.orchestrate.run import run
from react_cosim.scenario import conditions
from react_cosim.sim import observe, setup
from react_cosim.sim.adapter import sumo_options
from react_cosim.wire import auth, messages
from react_cosim.world.seeds import parse_seed_range

DEFAULTS = [ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml",
            ROOT / "scenarios" / "downtown_midblock_crash_hidden_by_van.yaml"]


def plain_libsumo(sc, seed: int, steps: int, tmp: Path, read: str = "") -> tuple[float, float]:
    """Wall seconds of ``steps`` plain SUMO steps on the episode's network and route file:
    (the steps alone, the whole run with loading the network and closing).

    ``read``: "" (no TraCI call), "getters" (position, angle and speed of every vehicle through the
    getters after each step) or "subscriptions" (the same through variable subscriptions), to
    price the two ways of reading what the snapshot needs."""
    import libsumo

    t_start = time.perf_counter()
    routes = tmp / f"plain_{seed}.rou.xml"
    routes.write_text(setup.routes_xml(sc, seed, conditions.get(sc.conditions)), encoding="utf-8")
    libsumo.start(["sumo", *sumo_options(sc.network, sc.step_length_s, seed, None, routes)])
    veh, c = libsumo.vehicle, libsumo.constants
    wanted = (c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED)
    subscribed: set = set()
    t0 = time.perf_counter()
    for _ in range(steps):
        libsumo.simulationStep()
        if read == "getters":
            for v in veh.getIDList():
                veh.getPosition(v), veh.getAngle(v), veh.getSpeed(v)
        elif read == "subscriptions":
            results = veh.getAllSubscriptionResults()
            for v in veh.getIDList():
                if v not in subscribed:
                    subscribed.add(v)
                    veh.subscribe(v, wanted)
                results.get(v)
    wall = time.perf_counter() - t0
    libsumo.close()
    return wall, time.perf_counter() - t_start


def in_process(sc, seeds, incidents: bool, stages: dict, captured: list) -> tuple[float, float, int]:
    """(sim s, wall s, steps) of in-process episodes; ``stages`` accumulates the step breakdown."""
    original = observe.Observer.sensor

    def sensor(self, *a, **kw):
        msg = original(self, *a, **kw)
        if len(captured) < 50:
            captured.append(msg)
        return msg

    observe.Observer.sensor = sensor
    sim_s = wall_s = 0.0
    steps = 0
    try:
        for seed in seeds:
            ep = compose_episode(configure(sc, incidents=incidents), seed, InProcessLink(setup.credentials(sc, "bench")),
                                 stages=stages)
            r = ep.run()
            sim_s, wall_s = sim_s + r.sim_time_s, wall_s + r.wall_time_s
            steps += int(round(r.sim_time_s / sc.step_length_s))
    finally:
        observe.Observer.sensor = original
    return sim_s, wall_s, steps


def wire_cost_ms(msgs: list) -> float:
    """Mean ms to encode, sign, decode and verify one sensor message."""
    c = auth.Credentials("bench", "ego", "ego0", auth.new_secret_hex())
    guard = auth.Sequence()
    t0 = time.perf_counter()
    n = 0
    for _ in range(20):
        for m in msgs:
            n += 1
            messages.unseal(messages.seal(m, c, 1, n, "down"), c, "down", guard)
    return (time.perf_counter() - t0) / max(n, 1) * 1e3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=[str(p) for p in DEFAULTS])
    ap.add_argument("--seeds", default="0:2")
    ap.add_argument("--incidents", action="store_true", help="keep the scripted incidents (default: none, full-length episodes)")
    args = ap.parse_args()
    seeds = parse_seed_range(args.seeds)
    with tempfile.TemporaryDirectory() as tmp:
        for path in args.scenarios:
            sc = scenario.load(path)
            stages: dict = {}
            captured: list = []
            sim_s, wall_ip, steps = in_process(sc, seeds, args.incidents, stages, captured)
            per_seed_steps = steps // len(seeds)
            plain = [plain_libsumo(sc, s, per_seed_steps, Path(tmp)) for s in seeds]
            wall_plain, wall_plain_run = sum(p[0] for p in plain), sum(p[1] for p in plain)
            # each way twice, alternating, the faster of the two kept; the subscriptions' first reading
            # of a new vehicle through the getters (as the snapshot does) is left out, which favours them
            reads = {"getters": math.inf, "subscriptions": math.inf}
            for how in ("getters", "subscriptions", "getters", "subscriptions"):
                reads[how] = min(reads[how], sum(plain_libsumo(sc, s, per_seed_steps, Path(tmp), how)[0] for s in seeds))
            z = run(RunOptions(sc, seeds, Path(tmp) / f"z_{sc.name}", incidents=args.incidents, quiet=True,
                               topology=Topology(run_id="bench")))
            rates = {"plain libsumo": sim_s / wall_plain, "plain + start": sim_s / wall_plain_run,
                     "in-process": sim_s / wall_ip, "Zenoh lockstep": z["sim_time_s"] / z["wall_time_s"]}
            print(f"\n{sc.name}: seeds {args.seeds}, incidents {args.incidents}, {sim_s:.0f} sim s, {steps} steps")
            for name, rate in rates.items():
                print(f"  {name:>15}: {rate:7.1f}x real time = {rate / rates['plain libsumo']:.3f} of plain libsumo")
            print("  plain steps and reading every vehicle's position, angle and speed (ms per step):")
            print(f"    {'no reading':<45} {wall_plain / steps * 1e3:7.3f}")
            for how, wall in reads.items():
                print(f"    {'with ' + how:<45} {wall / steps * 1e3:7.3f}")
            print("  in-process step breakdown (ms per step):")
            for name, s in sorted(stages.items(), key=lambda kv: -kv[1]):
                print(f"    {name:<45} {s / steps * 1e3:7.3f}")
            print(f"    {'(sum)':<45} {sum(stages.values()) / steps * 1e3:7.3f}")
            if captured:
                size = sum(len(messages.encode(m)) for m in captured) / len(captured)
                print(f"  one sensor message: {size:.0f} bytes; encode + MAC + decode + verify {wire_cost_ms(captured):.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
