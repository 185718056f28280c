"""The benchmark's columns of real episodes (libsumo, in-process): filled where they apply, empty
where they do not, and consistent with the columns beside them."""
import pytest
from conftest import ROOT

from react_cosim import scenario
from react_cosim.orchestrate.compose import compose_episode, configure
from react_cosim.report import score
from react_cosim.report.results import BENCH_COLUMNS, episode_rows
from react_cosim.sim import bench_metrics

pytestmark = pytest.mark.sumo
HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"


def _row(seed, incidents=True):
    (row,) = episode_rows(compose_episode(configure(scenario.load(HIGHWAY), incidents=incidents), seed).run())
    return row


def test_a_collision_is_classified_and_measured():
    row = _row(1)
    assert row["collided"] == 1 and set(BENCH_COLUMNS) <= set(row)
    assert row["collision_type"] in bench_metrics.KINDS and row["at_fault"] in (0, 1)
    if row["collision_type"] != "lateral":  # the lateral case depends on when the lane last changed
        assert row["at_fault"] == int(bench_metrics.at_fault(row["collision_type"], changing_lane=False))
    assert float(row["low_ttc_time_s"]) > 0.0  # the last steps before a collision have a TTC under 1.5 s
    # the ego brakes hard for the wreck it then strikes: a hard brake, well over the comfort bounds
    assert row["hard_brakes"] >= 1 and float(row["max_decel_mps2"]) > bench_metrics.HARD_BRAKE_MPS2
    assert float(row["peak_jerk_mps3"]) > score.COMFORT_JERK_MPS3


def test_without_incidents_no_fault_and_no_low_ttc():
    row = _row(0, incidents=False)
    assert row["collided"] == 0
    assert (row["at_fault"], row["braking_induced"], row["collision_type"]) == ("", "", "")
    assert row["secondary_collisions"] == 0 and row["hard_brakes"] == 0 and float(row["low_ttc_time_s"]) == 0.0
    # free driving: some speed adjustment (not a kernel that reads nothing), within nuPlan's comfort bounds
    assert 0.0 < float(row["max_decel_mps2"]) <= score.COMFORT_DECEL_MPS2
    assert 0.0 < float(row["peak_jerk_mps3"]) <= score.COMFORT_JERK_MPS3
