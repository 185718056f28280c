"""The benchmark's TTC (``sim.bench_metrics.ttc_s``) agrees with SUMO's SSM device on a scene where
both apply: an ego closing on a slower car ahead in its lane until it strikes it.

SSM writes each value with the time stamp of the step that computes it, one step before the state
it reads (its positions at ``t`` are those a snapshot shows at ``t + step``); aligned so, the TTCs
agree within 0.02 s (SSM's two decimals and the kernel's bisection), and the time under 1.5 s
within one step (0.1 s).

The scene runs in a child process: libsumo keeps SSM state between simulations of one process (a
later in-process run with SSM output would not write its file)."""
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from react_cosim.sim import bench_metrics as bm
from react_cosim.sim.adapter import SumoSim, sumo_options
from react_cosim.sim.modes import LC_NONE, SPEED_NO_CHECKS
from react_cosim.sim.records import BenchRecord

ROOT = Path(__file__).resolve().parents[2]
NET = ROOT / "sumo_networks" / "highway" / "highway.net.xml"
STEP_S = 0.1
ROUTES = """<routes>
<vType id="car" length="4.6" width="1.8" minGap="2.5" accel="2.6" decel="4.5"/>
<route id="r" edges="hw_e_a"/>
<vehicle id="lead" type="car" route="r" depart="0" departPos="150" departSpeed="5" departLane="0"/>
<vehicle id="ego" type="car" route="r" depart="0" departPos="20" departSpeed="20" departLane="0"/>
</routes>
"""


def _run(tmp_path: Path) -> tuple[dict[float, float], BenchRecord, dict[float, float]]:
    """(the kernel's TTC by time stamp, the ego's record, SSM's TTC by the time of the state it reads)."""
    (tmp_path / "r.rou.xml").write_text(ROUTES)
    ssm = tmp_path / "ssm.xml"
    opts = sumo_options(NET, STEP_S, 0, routes=tmp_path / "r.rou.xml") + [
        "--device.ssm.explicit", "ego", "--device.ssm.measures", "TTC", "--device.ssm.thresholds", "3.0",
        "--device.ssm.trajectories", "true", "--device.ssm.range", "100", "--device.ssm.file", str(ssm)]
    sim = SumoSim(opts)
    rec, mine = BenchRecord(), {}
    try:
        sim.step()
        for vid, v_mps in (("lead", 5.0), ("ego", 20.0)):
            sim.set_speed_mode(vid, SPEED_NO_CHECKS)
            sim.set_lane_change_mode(vid, LC_NONE)
            sim.set_speed(vid, v_mps)
        for _ in range(200):
            sim.step()
            snap = sim.snapshot()
            i = snap.ids.index("ego")
            mine[round(sim.time_s(), 3)] = bm.ttc_s(i, snap.boxes, snap.speeds_mps, horizon_s=3.0)
            bm.ttc_step(rec, i, snap.boxes, snap.speeds_mps, STEP_S)
            if sim.collisions():
                break
    finally:
        sim.close()
    conflict = next(c for c in ET.parse(ssm).getroot().iter("conflict") if c.get("ego") == "ego")
    times = [float(t) for t in conflict.find("timeSpan").get("values").split()]
    ttcs = [float(t) for t in conflict.find("TTCSpan").get("values").split()]
    theirs = {round(t + STEP_S, 3): v for t, v in zip(times, ttcs) if v >= 0}  # SSM writes -1 for no conflict
    return mine, rec, theirs


@pytest.mark.sumo
def test_ttc_agrees_with_sumo_ssm_on_an_approach(tmp_path):
    p = subprocess.run([sys.executable, __file__, str(tmp_path)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads((tmp_path / "ttc.json").read_text())
    mine, theirs = {float(t): v for t, v in got["mine"].items()}, {float(t): v for t, v in got["theirs"].items()}
    rec = BenchRecord(low_ttc_time_s=got["low_ttc_time_s"])
    both = [t for t in theirs if t in mine and theirs[t] < 3.0]
    assert len(both) >= 20, "the scene should hold a conflict of a few seconds"
    assert max(abs(mine[t] - theirs[t]) for t in both) <= 0.02
    ssm_low_s = STEP_S * sum(1 for v in theirs.values() if v < bm.TTC_THRESHOLD_S)
    assert ssm_low_s > 1.0
    assert abs(rec.low_ttc_time_s - ssm_low_s) <= STEP_S + 1e-9


if __name__ == "__main__":
    out = Path(sys.argv[1])
    mine, rec, theirs = _run(out)
    (out / "ttc.json").write_text(json.dumps({"mine": {str(t): v for t, v in mine.items() if v != float("inf")},
                                              "theirs": {str(t): v for t, v in theirs.items()},
                                              "low_ttc_time_s": rec.low_ttc_time_s}))
