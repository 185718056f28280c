"""Generated networks must match their sources; families have the required features."""
import subprocess
import sys

import pytest
from conftest import ROOT

from react_cosim.world import network as netinfo

pytestmark = pytest.mark.sumo  # runs netconvert


def test_generated_networks_do_not_drift():
    out = subprocess.run([sys.executable, str(ROOT / "sumo_networks" / "build.py"), "--check"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


def test_highway_has_three_lanes_each_way_two_km_and_a_ramp():
    net = netinfo.load(str(ROOT / "sumo_networks/highway/highway.net.xml"))
    east = [e for e in net.edges.values() if e.edge_id.startswith("hw_e_")]
    west = [e for e in net.edges.values() if e.edge_id.startswith("hw_w_")]
    assert min(e.num_lanes for e in east) >= 3 and min(e.num_lanes for e in west) >= 3
    assert sum(e.length_m for e in east) >= 2000
    assert net.connected("ramp_in", "hw_e_merge")


def test_intersection_approaches_at_least_300_m():
    net = netinfo.load(str(ROOT / "sumo_networks/intersection/intersection.net.xml"))
    for eid in ("w2c", "n2c", "s2c", "t2c", "c2t", "e2t", "ts2t"):
        assert net.edges[eid].length_m >= 300, eid


def test_downtown_grid_and_buildings():
    text = (ROOT / "sumo_networks/downtown/downtown.net.xml").read_text()
    assert text.count('type="traffic_light"') >= 25
    net = netinfo.load(str(ROOT / "sumo_networks/downtown/downtown.net.xml"))
    assert net.edges["A1B1"].num_lanes == 2
    assert (ROOT / "sumo_networks/downtown/downtown.poly.xml").read_text().count('type="building"') == 16
