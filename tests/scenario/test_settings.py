"""One home for every setting: defaults, limits, and the same reader for files and the wire."""
import dataclasses
import json
import math

import pytest

from react_cosim.scenario import fields, settings
from react_cosim.scenario.settings import (
    ChannelSettings,
    DetectionSettings,
    PlannerSettings,
    RecordSettings,
    SimSettings,
    V2xSettings,
    VlmSettings,
    with_overrides,
)
from react_cosim.wire import messages

ALL = (SimSettings, DetectionSettings, V2xSettings, ChannelSettings, VlmSettings, PlannerSettings, RecordSettings)


@pytest.mark.parametrize("cls", ALL)
def test_every_field_has_a_spec_and_round_trips_through_json(cls):
    obj = cls()
    assert all("kind" in f.metadata for f in dataclasses.fields(cls))
    wire = messages.raw_frame({"type": "shutdown", "x": fields.to_wire(obj)})  # the JSON of a frame's header
    back = fields.from_wire(cls, json.loads(wire[8:-messages.MAC_BYTES])["x"], "x")
    assert back == obj
    with pytest.raises(dataclasses.FrozenInstanceError):
        obj.__setattr__(dataclasses.fields(cls)[0].name, None)


@pytest.mark.parametrize("cls, key, value, words", [
    (ChannelSettings, "loss_p", math.nan, "channel.loss_p: expected a finite number"),
    (ChannelSettings, "loss_p", 1.5, "channel.loss_p: expected a value <= 1"),
    (ChannelSettings, "loss_model", "fade", "channel.loss_model: expected one of bernoulli, gilbert_elliott"),
    (SimSettings, "step_budget_s", "5", "channel.step_budget_s: expected a number, got a string"),
    (V2xSettings, "max_age_s", 0, "channel.max_age_s: expected a value > 0"),
    (VlmSettings, "max_new_tokens", 4, "channel.max_new_tokens: expected a value >= 8"),
    (PlannerSettings, "name", "magic", "channel.name: expected one of nominal, alert_brake, rule, vlm"),
    (DetectionSettings, "colour", 1, "channel.colour: unknown key"),
])
def test_bad_values_name_the_field_and_keep_the_default(cls, key, value, words):
    problems = []
    obj = fields.read(cls, {key: value}, "channel", problems)
    assert obj == cls() and len(problems) == 1 and problems[0].startswith(words)
    with pytest.raises(fields.SettingsError, match=key):
        fields.from_wire(cls, {key: value}, "channel")


def test_cross_field_check_is_a_problem_not_a_crash():
    problems = []
    fields.read(VlmSettings, {"dtype": "int8", "device": "cuda"}, "planner.vlm", problems)
    assert problems == ["planner.vlm: dtype int8 (dynamic quantization) runs on the CPU only: expected device cpu"]


def test_overrides_replace_only_what_is_given_and_are_validated():
    base = PlannerSettings(name="nominal", time_headway_s=2.0, vlm=VlmSettings(prompt="full"))
    p = with_overrides(base, name="vlm", latency_s=0.3, vlm={"dtype": "bf16"})
    assert (p.name, p.latency_s, p.time_headway_s, p.vlm.prompt, p.vlm.dtype) == ("vlm", 0.3, 2.0, "full", "bf16")
    assert with_overrides(base) == base
    with pytest.raises(fields.SettingsError, match="planner.vlm.attn"):
        with_overrides(base, vlm={"attn": "flash"})


def test_planner_names_are_listed_once_and_all_registered():
    from react_cosim.vehicle import planners

    assert planners.registered() == settings.PLANNERS
    with pytest.raises(ValueError, match="registered already"):
        planners.register("rule", lambda s: None)
    with pytest.raises(ValueError, match="not one of"):
        planners.register("telepathy", lambda s: None)
