"""The benchmark's kernels (``sim.bench_metrics``) on hand-placed boxes: collision type and fault,
braking-induced and secondary collisions, TTC, hard brakes, jerk and lane changes."""
import math

import numpy as np
import pytest

from react_cosim.sim import bench_metrics as bm
from react_cosim.sim.records import BenchRecord, EgoRecord

L, W = 4.6, 1.8


def box(x, y, yaw=0.0, length=L, width=W):
    return np.array([x, y, yaw, length, width], dtype=float)


def test_front_strike_is_at_fault():
    kind = bm.collision_kind(box(0, 0), 10.0, box(4.5, 0.2), 5.0)
    assert kind == "front" and bm.at_fault(kind, changing_lane=False)


def test_struck_from_behind_is_not_at_fault():
    kind = bm.collision_kind(box(0, 0), 10.0, box(-4.5, -0.3), 15.0)
    assert kind == "rear" and not bm.at_fault(kind, changing_lane=False)


def test_side_strike_while_keeping_the_lane_is_not_at_fault():
    kind = bm.collision_kind(box(0, 0), 10.0, box(0.5, 1.7), 11.0)
    assert kind == "lateral" and not bm.at_fault(kind, changing_lane=False)


def test_lane_change_strike_is_at_fault():
    b = BenchRecord()
    bm.lane_step(b, 10.0, "e1_0", 0)
    bm.lane_step(b, 10.1, "e1_1", 1)  # moved one lane left on the same edge
    bm.on_collision(b, 11.0, box(0, 0), 10.0, box(0.5, 1.7), 11.0)
    assert (b.collision_type, b.at_fault, b.braking_induced) == ("lateral", True, False)
    later = BenchRecord(last_lane_change_s=10.1)
    bm.on_collision(later, 10.1 + bm.LANE_CHANGE_FAULT_S + 0.5, box(0, 0), 10.0, box(0.5, 1.7), 11.0)
    assert (later.collision_type, later.at_fault) == ("lateral", False)


def test_a_box_deep_inside_the_other_touches_it_with_its_front():
    """The ego's front side lies wholly inside a long truck ahead (no edge crosses)."""
    kind = bm.collision_kind(box(0, 0), 8.0, box(8.0, 0.0, length=12.0, width=2.5), 3.0)
    assert kind == "front"


def test_standing_road_users():
    assert bm.collision_kind(box(0, 0), 0.0, box(-4.5, 0), 8.0) == "stopped_ego"
    assert bm.collision_kind(box(0, 0), 9.0, box(4.5, 0), 0.0) == "stopped_other"
    assert bm.at_fault("stopped_other", False) and not bm.at_fault("stopped_ego", True)
    with pytest.raises(ValueError, match="collision kind 'sideways'"):
        bm.at_fault("sideways", False)


def _drive(b, speeds, dt=0.1, t0=0.0, behind=frozenset):
    for k, v in enumerate(speeds):
        bm.motion_step(b, round(t0 + k * dt, 6), v, dt, behind)


def test_struck_from_behind_soon_after_a_hard_brake_is_braking_induced():
    b = BenchRecord()
    _drive(b, [20.0, 19.0, 18.0, 17.5])  # 10 m/s^2, then 5 m/s^2: one hard brake ending at 0.3 s
    assert b.hard_brakes == 1 and b.last_hard_decel_s == pytest.approx(0.3)
    bm.on_collision(b, 3.2, box(0, 0), 17.5, box(-4.5, 0), 20.0)
    assert (b.collision_type, b.at_fault, b.braking_induced) == ("rear", False, True)
    b2 = BenchRecord(last_hard_decel_s=0.3)
    bm.on_collision(b2, 3.5, box(0, 0), 17.5, box(-4.5, 0), 20.0)
    assert b2.braking_induced is False
    b3 = BenchRecord(last_hard_decel_s=0.3)
    bm.on_collision(b3, 1.0, box(0, 0), 17.5, box(4.5, 0), 10.0)  # it struck the other: not induced
    assert (b3.at_fault, b3.braking_induced) == (True, False)


def test_hard_brakes_are_contiguous_runs():
    b = BenchRecord()
    _drive(b, [20, 19.8, 19.6, 18.6, 17.6, 17.5, 17.4, 15.6, 15.5])  # runs at 0.3-0.4 s and 0.7 s
    assert b.hard_brakes == 2
    assert b.max_decel_mps2 == pytest.approx(18.0)
    assert [w[:2] for w in b.brake_windows] == [pytest.approx([0.3, 0.4]), pytest.approx([0.7, 0.7])]


def test_jerk_is_the_second_difference_over_the_window():
    steady = BenchRecord()
    _drive(steady, [20.0 - 3.0 * 0.1 * k for k in range(30)])  # constant 3 m/s^2
    assert steady.peak_jerk_mps3 == pytest.approx(0.0, abs=1e-6) and steady.hard_brakes == 0
    step = BenchRecord()
    _drive(step, [20.0] * 10 + [20.0 - 5.0 * 0.1 * k for k in range(1, 20)])  # 0 -> 5 m/s^2 at once
    assert step.peak_jerk_mps3 == pytest.approx(5.0 / bm.JERK_WINDOW_S, rel=1e-6)


def test_lane_changes_count_index_changes_on_one_edge_only():
    b = BenchRecord()
    for t, lane, idx in [(0, "a_0", 0), (1, "a_1", 1), (2, ":j_0", 0), (3, "b_2", 2), (4, "b_1", 1), (5, "b_1", 1)]:
        bm.lane_step(b, t, lane, idx)
    assert b.lane_changes == 2 and b.last_lane_change_s == 4


def test_ttc_of_an_approach():
    boxes = np.stack([box(0, 0), box(20.0, 0.0)])  # gap 15.4 m, closing at 10 m/s: TTC 1.54 s
    speeds = np.array([10.0, 0.0])
    assert bm.ttc_s(0, boxes, speeds, horizon_s=3.0) == pytest.approx(1.54, abs=1e-4)
    assert bm.ttc_s(0, boxes, speeds) == math.inf  # not within 1.5 s
    assert bm.ttc_s(0, np.stack([box(0, 0), box(18.0, 0.0)]), speeds) == pytest.approx(1.34, abs=1e-4)
    assert bm.ttc_s(0, boxes, np.array([10.0, 10.0]), horizon_s=3.0) == math.inf  # same speed: no conflict
    assert bm.ttc_s(0, np.stack([box(0, 0), box(4.0, 0.0)]), speeds) == 0.0  # overlapping now
    assert bm.ttc_s(1, boxes, speeds, horizon_s=3.0) == pytest.approx(1.54, abs=1e-4)  # symmetric: the leader's TTC too


def test_ttc_of_a_lateral_cut_in():
    """A car in the next lane, level with the ego, turns into its lane: a conflict that a
    longitudinal (same-lane) TTC does not see."""
    yaw = -math.radians(20)
    boxes = np.stack([box(0, 0), box(2.0, 3.5, yaw)])
    speeds = np.array([15.0, 16.0])
    t = bm.ttc_s(0, boxes, speeds)
    assert 0.0 < t < bm.TTC_THRESHOLD_S
    assert bm.ttc_s(0, np.stack([box(0, 0), box(2.0, 3.5)]), speeds) == math.inf  # staying in its lane


def test_low_ttc_time_adds_a_step_per_step_under_the_threshold():
    b = BenchRecord()
    speeds = np.array([10.0, 0.0])
    for gap_centre in (30.0, 18.0, 17.0, 12.0):
        bm.ttc_step(b, 0, np.stack([box(0, 0), box(gap_centre, 0.0)]), speeds, 0.1)
    assert b.low_ttc_time_s == pytest.approx(0.3)


def test_behind_is_in_the_ego_lane_and_heading():
    ids = ["ego", "follower", "beside", "ahead", "oncoming", "far"]
    boxes = np.stack([box(0, 0), box(-10, 0.3), box(-10, 3.5), box(10, 0), box(-10, -0.2, math.pi), box(-200, 0)])
    assert bm.behind(0, ids, boxes, 3.2) == frozenset({"follower"})


def test_secondary_collisions_behind_the_ego_after_its_hard_brake():
    b = BenchRecord()
    _drive(b, [20.0, 19.0, 18.9], behind=lambda: frozenset({"f1"}))  # hard brake at 0.1 s, f1 behind
    bm.secondary_step(b, "ego", 5.0, [("f2", "f1")])
    bm.secondary_step(b, "ego", 6.0, [("f1", "f2"), ("f1", "ego"), ("x", "y")])  # same pair; the ego's; unrelated
    bm.secondary_step(b, "ego", 10.3, [("f3", "f1")])  # more than 10 s after the brake's end
    assert b.secondary_pairs == {frozenset({"f1", "f2"})}


def test_collision_step_names_each_new_ego_collision_once():
    recs = {"ego": EgoRecord("ego"), "ego2": EgoRecord("ego2", collided=True)}
    assert bm.collision_step(recs, 1.0, [("ego", "a"), ("b", "ego"), ("ego2", "c")]) == {"ego": "a"}


def test_the_last_steps_braking_counts_before_a_collision():
    """The host feeds the collision step's speed (the command of the step before shows only then)
    to the motion kernel before it classifies the collision: a hard brake in the last 0.1 s is a
    hard brake, a peak deceleration and makes a rear strike braking-induced."""
    from types import SimpleNamespace

    from react_cosim.sim.adapter import Snapshot
    from react_cosim.sim.host import Episode

    rec = EgoRecord("ego", departed_s=0.0)
    _drive(rec.bench, [20.0, 20.0, 20.0])  # steady until 0.2 s
    snap = Snapshot(["ego", "f"], np.stack([box(0, 0), box(-4.5, 0)]), np.array([19.0, 20.0]))  # 10 m/s^2 at 0.3 s
    sim = SimpleNamespace(snapshot=lambda: snap, lane_id=lambda v: "e_0", lane_index=lambda v: 0,
                          lane_width_m=lambda lane: 3.2)
    ep = Episode.__new__(Episode)
    ep.records, ep.sim, ep.sc = {"ego": rec}, sim, SimpleNamespace(step_length_s=0.1)
    ep._pre_step = Snapshot(["ego", "f"], np.stack([box(0, 0), box(-6.5, 0)]), np.array([20.0, 20.0]))  # the step began so
    ep._bench_collisions(0.3, [("f", "ego")])
    b = rec.bench
    assert (b.hard_brakes, b.max_decel_mps2) == (1, pytest.approx(10.0))
    assert (b.collision_type, b.at_fault, b.braking_induced) == ("rear", False, True)
