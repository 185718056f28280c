"""``--set`` list items appended (``KEY+=VALUE``) and removed (``KEY-=INDEX``), in scenario files
through the CLI and in study files (the same syntax)."""
from __future__ import annotations

import copy

import pytest

from react_cosim import scenario
from react_cosim.scenario import packaged
from react_cosim.scenario.overrides import apply_overrides

BASE = {"rsus": [{"id": "a", "r": 1}, {"id": "b", "r": 2}], "channel": {"loss_p": 0.0}}


def _apply(items):
    data = copy.deepcopy(BASE)
    return data, apply_overrides(data, items)


def test_append_adds_an_item_at_the_end():
    data, problems = _apply(["rsus+={id: c, r: 3}"])
    assert problems == [] and [r["id"] for r in data["rsus"]] == ["a", "b", "c"]
    assert data["rsus"][2] == {"id": "c", "r": 3}


def test_append_to_a_missing_key_starts_a_list():
    data, problems = _apply(["attackers+={id: x}"])
    assert problems == [] and data["attackers"] == [{"id": "x"}]


def test_remove_by_index_and_order_matters():
    data, problems = _apply(["rsus-=0", "rsus.0.r=9"])
    assert problems == [] and data["rsus"] == [{"id": "b", "r": 9}]
    data, problems = _apply(["rsus+={id: c}", "rsus-=1"])
    assert problems == [] and [r["id"] for r in data["rsus"]] == ["a", "c"]


def test_replace_still_works_beside_the_new_forms():
    data, problems = _apply(["rsus.1.r=5", "channel.loss_p=0.5"])
    assert problems == [] and data["rsus"][1]["r"] == 5 and data["channel"]["loss_p"] == 0.5


@pytest.mark.parametrize(("item", "message"), [
    ("rsus-=2", "-= expects the index of an item of 'rsus' (0 to 1), got 2"),
    ("rsus-=x", "-= expects the index"),
    ("rsus-=true", "-= expects the index"),
    ("channel+=1", "'channel' is not a list"),
    ("channel.loss_p-=0", "'channel.loss_p' is not a list"),
    ("nothing-=0", "'nothing' does not exist"),
    ("rsus.5+={id: z}", "'5' is not an index of rsus (it has 2 items)"),
    ("+=1", "empty key"),
])
def test_bad_list_overrides_are_named(item, message):
    data, problems = _apply([item])
    assert len(problems) == 1 and message in problems[0] and problems[0].startswith(f"--set {item}:")
    assert data == BASE  # nothing applied


def test_a_second_rsu_appended_to_a_packaged_scenario_validates():
    path = packaged.resolve("highway_truck_hides_rear_end_on_curve")
    sc = scenario.load(path, ["rsus+={id: rsu1, at: {edge: hw_e_curve, pos_m: 900, offset_m: 8}, "
                        "sensing_radius_m: 150, comm_range_m: 300}"])
    assert [r.rsu_id for r in sc.rsus] == ["rsu0", "rsu1"] and sc.rsus[1].comm_range_m == 300.0
    none = scenario.load(path, ["rsus-=0"])
    assert none.rsus == ()


def test_remove_from_an_empty_list_and_append_to_null():
    data = {"rsus": [], "attackers": None}
    assert apply_overrides(data, ["rsus-=0"]) == ["--set rsus-=0: -= 0: 'rsus' is an empty list"]
    assert apply_overrides(data, ["attackers+={id: x}"]) == [] and data["attackers"] == [{"id": "x"}]
