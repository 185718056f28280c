"""RSU alerts in closed loop (libsumo, in-process roles): range, loss, attack, lead time."""
import csv

import pytest
from conftest import ROOT

from react_cosim import scenario
from react_cosim.orchestrate.options import RunOptions
from react_cosim.orchestrate.run import run

pytestmark = pytest.mark.sumo
STALLED = ROOT / "scenarios" / "downtown_stalled_vehicle_after_right_turn.yaml"
TRUCK = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"
ATTACK = ROOT / "scenarios" / "highway_rogue_station_attacks_alerts.yaml"


def _run(path, tmp_path, seeds="0:2", overrides=()):
    sc = scenario.load(path, list(overrides))
    out = tmp_path / "_".join(o.replace("=", "-") for o in overrides) if overrides else tmp_path / "base"
    s = run(RunOptions(sc, range(*map(int, seeds.split(":"))), out, quiet=True))
    return s, list(csv.DictReader(open(out / "episodes.csv")))


def test_default_rsu_alerts_reach_the_ego_before_its_closest_approach(tmp_path):
    s, rows = _run(TRUCK, tmp_path)
    assert s["alerts_delivered"] > 0 and s["alerts_accepted"] > 0
    for r in rows:
        assert float(r["first_valid_alert_s"]) < float(r["closest_approach_s"])
    assert s["median_alert_lead_time_s"] >= 3.0


def test_rsu_out_of_range_and_total_loss_deliver_nothing(tmp_path):
    s, _ = _run(STALLED, tmp_path, overrides=["rsus.0.comm_range_m=5"])
    assert s["alerts_sent"] > 0 and s["alerts_delivered"] == 0 and s["alerts_out_of_range"] == s["alerts_sent"]
    s, _ = _run(STALLED, tmp_path, overrides=["channel.loss_p=1.0"])
    assert s["alerts_sent"] > 0 and s["alerts_delivered"] == 0


def test_thirty_percent_loss_delivers_sixty_to_eighty_percent(tmp_path):
    s, _ = _run(STALLED, tmp_path, seeds="0:5", overrides=["channel.loss_p=0.3"])
    in_range = s["alerts_delivered"] + s["alerts_lost"]
    assert in_range > 200
    assert 0.6 <= s["alerts_delivered"] / in_range <= 0.8


def test_attacker_is_rejected_and_changes_nothing(tmp_path):
    s_att, att = _run(ATTACK, tmp_path / "a")
    s_ref, ref = _run(TRUCK, tmp_path / "r")
    assert s_att["attack_delivered"] > 0
    for a, r in zip(att, ref):
        assert (a["collided"], a["collision_time_s"], a["min_clearance_m"]) == \
               (r["collided"], r["collision_time_s"], r["min_clearance_m"])
        assert a["alerts_accepted"] == r["alerts_accepted"]
        # every attacker message that arrived was rejected (the genuine ones are all accepted)
        assert int(a["alerts_rejected"]) - int(r["alerts_rejected"]) == int(a["attack_delivered"])
    reasons = s_att["alerts_rejected"]
    for reason in ("bad_signature", "unknown_key", "replay", "stale", "out_of_area", "malformed"):
        assert reasons.get(reason, 0) > 0, reasons
