"""Scenario entities are read by the settings' mechanism: each field's file key, default and limits
are declared once on the model dataclass (``fields.values``), and the readers add only the checks
against the network and the other entities."""
import dataclasses

import pytest

from react_cosim.scenario import fields, model, settings
from react_cosim.scenario.model import Actor, At, Attacker, Ego, Flow, Incident, Occluder, RandomTrips, Rsu, Trigger

ENTITIES = (Flow, RandomTrips, Actor, Ego, Trigger, Occluder, model.IncidentRegion, Incident, Rsu, Attacker, At,
            model.RouteSpan, model.Demand, model.ScenarioFile)
DERIVED = {"IncidentRegion": {"types", "trigger_distance_m", "span_ego", "span_m"}, "Rsu": {"x_m", "y_m"},
           "Attacker": {"x_m", "y_m"}}
"""The fields a reader derives from other keys (no spec of their own)."""


@pytest.mark.parametrize("cls", ENTITIES, ids=lambda c: c.__name__)
def test_every_entity_field_has_a_spec_but_the_derived_ones(cls):
    plain = {f.name for f in dataclasses.fields(cls) if "kind" not in f.metadata}
    assert plain == DERIVED.get(cls.__name__, set())
    assert not fields.is_wire(cls)  # entities are recorded by their field names, not read back from the wire


def test_settings_are_marked_as_wire_forms():
    wire = [c for c in vars(settings).values() if isinstance(c, type) and dataclasses.is_dataclass(c)]
    assert wire and all(fields.is_wire(c) for c in wire)


def test_values_reads_file_keys_into_fields_with_defaults_required_keys_and_limits():
    problems: list[str] = []
    got = fields.values(Actor, {"id": "a", "route": ["e"], "depart_s": 3, "depart_lane": 1.0}, "actors[0]", problems)
    assert got is not None and got["actor_id"] == "a" and got["route"] == ("e",) and got["depart_s"] == 3.0
    assert problems == ["actors[0].depart_lane: expected an integer, got a number 1.0"]  # a lane index is strict
    assert got["depart_lane"] == fields.default(Actor, "depart_lane") == 0 and got["lane_changes"] is True
    problems.clear()
    fields.values(Actor, {"id": "a", "colour": 1}, "actors[0]", problems)
    assert problems[0].startswith("actors[0].colour: unknown key; allowed keys here: action_step_s, depart_lane, depart_pos_m,")
    assert problems[1:] == ["actors[0].depart_s: required key is missing", "actors[0].route: required key is missing"]


def test_rsu_defaults_live_on_the_schema_and_convert_units():
    problems: list[str] = []
    got = fields.values(Rsu, {"id": "r", "heading_deg": 90}, "rsus[0]", problems, defaults={"station_id": 1003})
    assert not problems and got is not None
    assert got["heading_rad"] == pytest.approx(1.5707963) and got["station_id"] == 1003
    assert (got["comm_range_m"], got["sensing_radius_m"], got["height_m"]) == (500.0, 150.0, 6.0)
    assert fields.default(At, "offset_m") == 6.0
    fields.values(Rsu, {"id": "r", "heading_deg": 400}, "rsus[0]", problems)
    assert problems == ["rsus[0].heading_deg: expected a value <= 360, got 400"]  # the limit in the file's unit


def test_entity_defaults_match_the_documented_reference():
    # the defaults docs/scenario.md shows, now read from one place
    assert fields.default(Incident, "duration_s") == 60.0 and fields.default(Incident, "vehicles_per_lane") == 2
    assert fields.default(Incident, "pull_out_ahead_m") == 9.0 and fields.default(Occluder, "swerve_distance_m") == 20.0
    assert fields.default(RandomTrips, "min_distance_m") == 300.0 and fields.default(RandomTrips, "fringe_factor") == 5.0
    assert fields.default(Attacker, "rate_hz") == 5.0 and fields.default(Attacker, "kinds") == model.ATTACK_KINDS
    assert fields.default(model.ScenarioFile, "step_length_s") == 0.1
    assert fields.default(Ego, "planner") == settings.PlannerSettings()


@pytest.mark.parametrize("override, words", [
    ("incidents.0.lanes=[0, 9]", "incidents[0].lanes[1]: expected a lane index below 2 (edge 'c2t' has 2 lanes), got 9"),
    ("actors.0.depart_lane=1.0", "actors[0].depart_lane: expected an integer, got a number 1.0"),
    ("incidents.0.vehicles_per_lane=9", "incidents[0].vehicles_per_lane: expected a value <= 8, got 9"),
    ("description=5", "description: expected a string, got an integer 5"),
])
def test_messages_name_the_file_the_field_and_what_was_expected(override, words):
    from conftest import ROOT

    from react_cosim import scenario

    path = ROOT / "scenarios" / "intersection_red_light_runner_hits_van_ahead.yaml"
    with pytest.raises(scenario.ScenarioError) as exc:
        scenario.load(path, [override])
    assert exc.value.problems == [words] and str(exc.value) == f"{path}: {words}"
