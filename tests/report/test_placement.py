"""The placement table and map's pure parts: which studies are placement studies, each variant's
RSUs read from its resolved scenario, incidents located on the network's lanes."""
import numpy as np
import pytest
from conftest import ROOT

from react_cosim.report import placement
from react_cosim.world import geometry, network

NET = ROOT / "sumo_networks" / "highway" / "highway.net.xml"


def test_placement_studies_are_those_that_change_rsus():
    assert placement.is_placement_study({"rsus.0.at.pos_m", "channel.loss_p"})
    assert placement.is_placement_study({"rsus+"}) and placement.is_placement_study({"rsus-"})
    assert not placement.is_placement_study({"channel.loss_p", "rsus_note"})


def test_candidates_and_table_come_from_the_resolved_scenarios():
    rsu = {"rsu_id": "rsu0", "x_m": 10.0, "y_m": 20.0, "comm_range_m": 150.0, "sensing_radius_m": 80.0}
    results = [{"scenario": "s", "variant": "v1", "planner": "rule", "collision_rate": 0.25, "crr": 0.5,
                "crr_ci95": [0.1, 0.8]},
               {"scenario": "s", "variant": "gone", "planner": "rule", "collision_rate": 0.0}]
    (c,) = placement.candidates(results, {("s", "v1"): {"rsus": [rsu]}})
    assert c.rsus == (("rsu0", 10.0, 20.0, 150.0, 80.0),) and c.crr == 0.5
    head, rows = placement.table([c])
    assert rows == [["s", "v1", "rule", "10, 20", "150", "80", "0.250", "0.50", "[0.10, 0.80]"]]
    assert len(head) == len(rows[0])


def test_incident_lies_on_its_lane_at_its_position():
    lane = next(ln for ln in network.lanes(str(NET)) if not ln.internal)
    pos = 0.5 * float(geometry.polyline_lengths(lane.shape)[-1])
    (name, x, y), = placement.incident_points(NET, [{"incident_id": "crash", "edge": lane.edge_id,
                                                     "lane": lane.index, "pos_m": pos},
                                                    {"incident_id": "elsewhere", "edge": "no_such", "pos_m": 1}])
    s, lateral = geometry.polyline_project(lane.shape, np.array([[x, y]]))
    assert name == "crash" and s[0] == pytest.approx(pos, abs=1e-6) and abs(lateral[0]) < 1e-6
