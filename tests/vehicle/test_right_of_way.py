"""Right of way in the nominal stack (``vehicle/nominal.py``): a link that gives way stops the ego
at the line while visible crossing traffic is near; a stop sign needs a halt first; and, in closed
loop at the intersection network's priority T-junction, incident-free egos coming from the minor
road no longer collide with the major road's traffic."""
import csv
import dataclasses
import math

import numpy as np
from conftest import ROOT, run_cli
from test_nominal_stack import CFG, sensor, vis

from react_cosim.vehicle.nominal import NominalStack, crossing_traffic

PATH = np.array([[2.25, 0.0], [200.0, 0.0]])
JUNCTION = (40.0, 0.0)  # the middle of the ego's way through the junction, 40 m ahead (map frame, m)


def with_row(s, state="m", dist=15.0):
    return dataclasses.replace(s, right_of_way={"dist_m": dist, "state": state, "x_m": JUNCTION[0], "y_m": JUNCTION[1]})


def test_crossing_traffic_counts_only_road_users_crossing_and_near():
    north = math.pi / 2
    assert crossing_traffic(sensor([vis("in", 42.0, 3.0, yaw=north, speed=1.0)]), *JUNCTION)  # inside the junction
    # standing still: waiting at its own line (or a leader for car following), never a reason to wait
    assert not crossing_traffic(sensor([vis("waits", 42.0, -6.0, yaw=north, speed=0.0)]), *JUNCTION)
    assert crossing_traffic(sensor([vis("come", 40.0, -30.0, yaw=north, speed=10.0)]), *JUNCTION)  # 3 s away
    assert not crossing_traffic(sensor([vis("slow", 40.0, -30.0, yaw=north, speed=5.0)]), *JUNCTION)  # 6 s away
    assert not crossing_traffic(sensor([vis("gone", 40.0, 20.0, yaw=north, speed=10.0)]), *JUNCTION)  # moving away
    assert not crossing_traffic(sensor([vis("same", 45.0, 0.0, yaw=0.1, speed=10.0)]), *JUNCTION)  # our direction
    assert crossing_traffic(sensor([vis("oncoming", 60.0, 1.5, yaw=math.pi, speed=10.0)]), *JUNCTION)
    assert not crossing_traffic(sensor([vis("far", 40.0, -70.0, yaw=north, speed=30.0)]), *JUNCTION)


def test_give_way_brakes_for_crossing_traffic_and_goes_on_a_free_road():
    car = vis("car", 40.0, -25.0, yaw=math.pi / 2, speed=10.0)
    free = NominalStack(CFG).desired_accel(with_row(sensor([], speed=8.0)), PATH)
    busy = NominalStack(CFG).desired_accel(with_row(sensor([car], speed=8.0)), PATH)
    major = NominalStack(CFG).desired_accel(sensor([car], speed=8.0), PATH)  # no right_of_way row: priority
    assert free == major > 0.0 and busy < -0.5
    # too close to stop comfortably (8 m/s, 3 m to the line): it clears the junction instead of braking into it
    late = NominalStack(CFG).desired_accel(with_row(sensor([car], speed=8.0), dist=3.0), PATH)
    assert late == free


def test_stop_sign_needs_a_halt_first_then_gives_way():
    stack = NominalStack(CFG)
    assert stack.desired_accel(with_row(sensor([], speed=8.0), state="s"), PATH) < -0.5  # free road: still stops
    assert stack.desired_accel(with_row(sensor([], speed=0.0), state="s", dist=2.0), PATH) > 0.0  # halted: goes
    assert stack.desired_accel(with_row(sensor([], speed=3.0), state="s", dist=1.5), PATH) > 0.0  # and stays gone
    # an all-way stop also needs a halt: approaching it, the stack plans to stop at the line
    approach = NominalStack(CFG).desired_accel(with_row(sensor([], speed=6.0), state="w", dist=8.0), PATH)
    assert approach < -1.0 < NominalStack(CFG).desired_accel(sensor([], speed=6.0), PATH)
    # a large min gap: the IDM halts farther from the line, which still counts as the halt
    wide = NominalStack(dataclasses.replace(CFG, min_gap_m=6.0))
    assert wide.desired_accel(with_row(sensor([], speed=0.0), state="s", dist=7.5), PATH) > 0.0


def test_minor_road_egos_no_longer_hit_the_major_road(tmp_path):
    """The ego turns left out of the T-junction's stem across 500 vehicles/h each way on the major
    road, with no incident. Before the stack gave way, 7 of 20 such episodes ended in a collision."""
    sc = tmp_path / "minor_road_left_turn.yaml"
    sc.write_text(f"""version: 1
name: minor_road_left_turn
network: {(ROOT / 'sumo_networks/intersection/intersection.net.xml').resolve()}
duration_s: 140
conditions: clear_noon
demand:
  flows:
    - {{id: east, route: [c2t, t2e], vehicles_per_hour: 500, depart_lane: random}}
    - {{id: west, route: [e2t, t2c], vehicles_per_hour: 500, depart_lane: random}}
egos:
  - {{id: ego0, route: [ts2t, t2c], depart_s: 20, depart_speed_mps: 10}}
""")
    out = run_cli("run", sc, "--seeds", "0:8", "--planner", "nominal", "--out", tmp_path / "run", "--quiet", "--in-process")
    assert out.returncode == 0, out.stderr
    with open(tmp_path / "run" / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8 and all(r["collided"] == "0" and r["arrived"] == "1" for r in rows), rows
