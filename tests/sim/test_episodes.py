"""Closed-loop episodes in libsumo (in-process planners): determinism and incident-free safety."""
import pytest
from conftest import ROOT

from react_cosim import scenario
from react_cosim.orchestrate.compose import compose_episode, configure
from react_cosim.report.results import episode_rows

pytestmark = pytest.mark.sumo
HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"
DOWNTOWN = ROOT / "scenarios" / "downtown_midblock_crash_hidden_by_van.yaml"


def _run(path, seed, incidents=True):
    return compose_episode(configure(scenario.load(path), incidents=incidents), seed).run()


def test_same_seed_same_rows():
    a, b = _run(HIGHWAY, 3), _run(HIGHWAY, 3)
    assert a.status == "ok"
    assert episode_rows(a) == episode_rows(b)
    assert a.collisions == b.collisions


def test_incident_is_triggered_and_wreck_registered():
    r = _run(HIGHWAY, 1)
    assert any("triggered" in msg for _, msg in r.log)
    assert any("inc_crash" in c[1] or "inc_crash" in c[2] for c in r.collisions)


def test_no_incidents_no_ego_collision_and_plan_tracked():
    for path in (HIGHWAY, DOWNTOWN):
        r = _run(path, 0, incidents=False)
        assert r.status == "ok"
        e = r.egos[0]
        assert not e.collided and e.min_clearance_m > 0.5
        assert e.tracking_n > 100 and e.tracking_err_sum_m / e.tracking_n < 0.5
