"""Crash engine staging through the adapter's named commands, on the SUMO-free fake adapter."""
from dataclasses import replace

import numpy as np
import pytest

from react_cosim.scenario import Incident, Trigger
from react_cosim.sim.adapter import sumo_options
from react_cosim.sim.crash_engine import PILEUP_SPEED_MPS, STRIKER_SPEED_MPS, CrashEngine
from react_cosim.sim.fake import FakeSim
from react_cosim.sim.modes import LC_NONE, SPEED_NO_CHECKS


class _Scenario:
    """The two fields of a scenario the crash engine reads."""

    def __init__(self, incidents, egos=()):
        self.incidents, self.egos = tuple(incidents), tuple(egos)


def _engine(tiny_net, incident, enabled=True):
    sim = FakeSim(sumo_options(tiny_net, 0.1, 0))
    return sim, CrashEngine(sim, _Scenario([incident]), np.random.default_rng(0), enabled=enabled)


STALLED = Incident(incident_id="s", type="stalled_vehicle", trigger=Trigger(time_s=1.0), edge="e0", lane=1,
                   pos_m=150.0, duration_s=2.0)


def _run(sim, crash, steps):
    """Step the engine and the world as the host does, from the world's current time."""
    for _ in range(steps):
        crash.before_step(round(sim.time_s(), 6), set(sim.vehicle_ids()))
        sim.step()
        crash.after_step(round(sim.time_s(), 6), sim.collisions())


def test_stalled_vehicle_appears_at_its_time_blocks_and_clears(tiny_net):
    sim, crash = _engine(tiny_net, STALLED)
    _run(sim, crash, 10)
    assert sim.vehicle_ids() == [] and crash.active_hazards() == []
    _run(sim, crash, 1)  # t = 1.0: the trigger time
    assert ("add_vehicle", "inc_s_stalled", ("e0",), "passenger", 1, 150.0, 0.0) in sim.commands
    assert ("set_speed_mode", "inc_s_stalled", int(SPEED_NO_CHECKS)) in sim.commands
    assert ("set_lane_change_mode", "inc_s_stalled", LC_NONE) in sim.commands
    assert crash.active_hazards() == ["s"] and "inc_s_stalled" in crash.wreck_release_s
    crash.before_step(1.5, set(sim.vehicle_ids()))  # held at 0 m/s every step
    assert sim.commands[-1] == ("set_speed", "inc_s_stalled", 0.0)
    crash.before_step(3.0, set(sim.vehicle_ids()))  # triggered at 1.0 + duration 2.0: cleared
    assert ("remove", "inc_s_stalled") in sim.commands and crash.active_hazards() == []
    assert [m for _, m in crash.log] == ["incident s (stalled_vehicle) triggered", "incident s cleared"]


def test_disabled_engine_stages_nothing(tiny_net):
    sim, crash = _engine(tiny_net, STALLED, enabled=False)
    _run(sim, crash, 30)
    assert sim.commands == [] and crash.log == []


def test_rear_end_striker_runs_into_the_victim_and_both_become_wrecks(tiny_net):
    inc = replace(STALLED, incident_id="r", type="rear_end", trigger=Trigger(time_s=0.0), duration_s=60.0)
    sim, crash = _engine(tiny_net, inc)
    _run(sim, crash, 1)
    adds = [c for c in sim.commands if c[0] == "add_vehicle"]
    assert adds == [("add_vehicle", "inc_r_victim", ("e0",), "passenger", 1, 150.0, 0.0),
                    ("add_vehicle", "inc_r_striker", ("e0",), "passenger", 1, 128.0, STRIKER_SPEED_MPS)]
    _run(sim, crash, 40)
    assert {"inc_r_victim", "inc_r_striker"} <= set(crash.wreck_release_s)
    assert sim.speed_mps("inc_r_striker") == pytest.approx(0.0)  # held once it hit


def test_pileup_places_heads_and_followers_on_every_lane(tiny_net):
    inc = replace(STALLED, incident_id="p", type="pileup", trigger=Trigger(time_s=0.0), lanes=(0, 1),
                  vehicles_per_lane=2)
    sim, crash = _engine(tiny_net, inc)
    _run(sim, crash, 1)
    adds = {c[1]: (c[4], c[5], c[6]) for c in sim.commands if c[0] == "add_vehicle"}
    assert adds == {"inc_p_l0_0": (0, 150.0, 0.0), "inc_p_l0_1": (0, 136.0, PILEUP_SPEED_MPS),
                    "inc_p_l0_2": (0, 122.0, PILEUP_SPEED_MPS), "inc_p_l1_0": (1, 148.0, 0.0),
                    "inc_p_l1_1": (1, 134.0, PILEUP_SPEED_MPS), "inc_p_l1_2": (1, 120.0, PILEUP_SPEED_MPS)}


def test_distance_trigger_waits_for_the_ego(tiny_net):
    inc = replace(STALLED, trigger=Trigger(ego="ego0", distance_m=100.0))
    sim, crash = _engine(tiny_net, inc)
    sim.add_vehicle("ego0", ["e0"], vtype="passenger", lane=1, pos_m=0.0, speed_mps=0.0)
    sim.set_speed("ego0", 20.0)
    _run(sim, crash, 20)  # at 20 m/s the ego is 150 - 100 = 50 m in after ~2.5 s
    assert crash.active_hazards() == []
    _run(sim, crash, 10)
    assert crash.active_hazards() == ["s"]
