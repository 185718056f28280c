"""The scenario keys added for issue 28's benchmark scenes (an actor's own driver, an incident's
clearance, the channel's termination loss): read by the one field-spec mechanism, refused with the
file and field named, and left out of the resolved record while at their defaults (so the earlier
scenarios keep their configuration hash)."""
import pytest
from conftest import ROOT

from react_cosim import scenario
from react_cosim.report import provenance

SCENE = ROOT / "scenarios" / "highway_breakdown_cleared_termination_lost.yaml"
TAILGATER = ROOT / "scenarios" / "highway_wreck_ahead_with_tailgater.yaml"
OLD = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"


def test_the_new_keys_are_read():
    sc = scenario.load(SCENE)
    assert sc.incidents[0].clearance == "drive_away" and sc.channel.termination_loss_p == 1.0
    tail = {a.actor_id: a for a in scenario.load(TAILGATER).actors}["tail0"]
    assert (tail.tau_s, tail.action_step_s, tail.max_decel_mps2) == (0.4, None, 4.0)


@pytest.mark.parametrize("path, override, words", [
    (SCENE, "incidents.0.clearance=vanish", "incidents[0].clearance: expected one of remove, drive_away, got 'vanish'"),
    (SCENE, "channel.termination_loss_p=1.5", "channel.termination_loss_p: expected a value <= 1, got 1.5"),
    (TAILGATER, "actors.1.tau_s=0", "actors[1].tau_s: expected a value >= 0.1, got 0"),
    (TAILGATER, "actors.1.action_step_s=5", "actors[1].action_step_s: expected a value <= 2, got 5"),
    (TAILGATER, "actors.1.max_decel_mps2=-1", "actors[1].max_decel_mps2: expected a value >= 1, got -1"),
])
def test_bad_values_name_the_file_and_the_field(path, override, words):
    with pytest.raises(scenario.ScenarioError) as exc:
        scenario.load(path, [override])
    assert exc.value.problems == [words] and str(exc.value) == f"{path}: {words}"


def test_defaults_stay_out_of_the_resolved_record():
    text = str(provenance.identity(scenario.load(OLD), {}, True, {})["resolved"])
    assert "clearance" not in text and "termination_loss_p" not in text and "tau_s" not in text
    assert "max_decel_mps2" not in text and "action_step_s" not in text
    text = str(provenance.identity(scenario.load(SCENE), {}, True, {})["resolved"])
    assert "'clearance': 'drive_away'" in text and "'termination_loss_p': 1.0" in text


def test_a_subnormal_step_length_is_refused_in_one_line():
    """Found by the loader's property test once the new scenes joined its trees: a step length of
    1e-308 s made duration / step infinite, and rounding it raised OverflowError."""
    with pytest.raises(scenario.ScenarioError) as exc:
        scenario.load(SCENE, ["step_length_s=1.1125369292536007e-308"])
    assert exc.value.problems == ["duration_s: expected at most 200000 steps (duration_s / step_length_s)"]
