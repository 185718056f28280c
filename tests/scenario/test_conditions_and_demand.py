"""Condition presets are realistic; demand is seeded."""
import pytest
from conftest import SCENARIOS

from react_cosim import scenario
from react_cosim.scenario import conditions
from react_cosim.sim.demand import background_departures
from react_cosim.world.seeds import parse_seed_range, rng_for


def test_presets_cover_the_paper_table_with_realistic_values():
    for w in ("clear", "cloudy", "rainy", "wet"):
        for light in ("noon", "sunset", "night"):
            c = conditions.get(f"{w}_{light}")
            assert 40.0 <= c.sensing_range_m <= 80.0
            lo, hi = c.reaction_time_range_s
            assert 0.5 <= lo <= hi <= 1.0
            if w in ("clear", "cloudy"):
                assert 6.0 <= c.ego_brake_limit_mps2 <= 8.0
            else:
                assert c.ego_brake_limit_mps2 < 6.0
    assert conditions.get("clear_night").sensing_range_m < conditions.get("clear_noon").sensing_range_m
    with pytest.raises(KeyError, match="clear_noon"):
        conditions.get("foggy")


def test_driver_sample_is_deterministic():
    c = conditions.get("clear_noon")
    assert c.sample_driver(rng_for(4, "driver:ego0")) == c.sample_driver(rng_for(4, "driver:ego0"))
    assert c.sample_driver(rng_for(4, "driver:ego0")) != c.sample_driver(rng_for(5, "driver:ego0"))


def test_seed_ranges():
    assert parse_seed_range("0:20") == range(0, 20)
    assert parse_seed_range("7") == range(7, 8)
    for bad in ("a:b", "5:5", "-1:3", ""):
        with pytest.raises(ValueError):
            parse_seed_range(bad)


def test_background_demand_seeded_and_rate_plausible():
    sc = scenario.load(SCENARIOS[0])
    a = background_departures(sc, 1, sc.step_length_s)
    assert a == background_departures(sc, 1, sc.step_length_s)
    assert a != background_departures(sc, 2, sc.step_length_s)
    for f in sc.flows:
        n = sum(1 for d in a if d.flow_id == f.flow_id)
        expected = f.vehicles_per_hour * (f.end_s - f.begin_s) / 3600.0
        assert 0.4 * expected <= n <= 1.8 * expected + 3
