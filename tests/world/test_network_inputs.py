"""Networks as users bring them (issue: own roads): gzip-compressed networks and polygon files,
OpenStreetMap building types, sidewalks and bike lanes that are not lanes for the ego, and the
family named by the scenario."""
import gzip
import shutil
import subprocess

import pytest
import sumolib
import yaml
from conftest import ROOT, TINY_EDGES, TINY_NODES

from react_cosim import scenario
from react_cosim.orchestrate.options import RunOptions
from react_cosim.orchestrate.run import run
from react_cosim.sim.adapter import SumoSim, sumo_options
from react_cosim.sim.fake import FakeSim
from react_cosim.world import network

BASE = ROOT / "scenarios" / "intersection_crash_just_past_t_junction_exit.yaml"


def _gz(src, dst):
    with open(src, "rb") as f, gzip.open(dst, "wb") as g:
        shutil.copyfileobj(f, g)
    return dst


@pytest.mark.parametrize(("allow", "disallow", "ok"), [
    (None, None, True), ("pedestrian", None, False), ("bicycle", None, False), ("passenger bus", None, True),
    ("all", None, True), (None, "pedestrian bicycle", True), (None, "passenger", False), (None, "all", False),
])
def test_which_lanes_admit_cars(allow, disallow, ok):
    assert network.vehicle_lane(allow, disallow) is ok


def test_osm_building_types_block_and_other_polygons_do_not(tmp_path):
    poly = tmp_path / "city.poly.xml"
    square = "0,0 10,0 10,10 0,10"
    poly.write_text(f"""<additional>
  <poly id="a" type="building.yes" shape="{square}"/>
  <poly id="b" type="building.residential" shape="{square}"/>
  <poly id="c" type="building" shape="{square}"/>
  <poly id="d" shape="{square}"/>
  <poly id="e" type="landuse.grass" shape="{square}"/>
  <poly id="f" type="buildings_nearby" shape="{square}"/>
</additional>""")
    assert len(network.building_outlines(poly)) == 4
    assert len(network.building_outlines(_gz(poly, tmp_path / "city.poly.xml.gz"))) == 4


@pytest.mark.sumo
def test_a_gzip_network_validates_and_runs(tmp_path):
    data = yaml.safe_load(BASE.read_text())
    net = (BASE.parent / data["network"]).resolve()
    data["network"] = str(_gz(net, tmp_path / "t.net.xml.gz"))
    data["family"] = "intersection"
    p = tmp_path / "gz.yaml"
    p.write_text(yaml.safe_dump(data))
    sc = scenario.load(p)
    assert sc.network.name == "t.net.xml.gz" and sc.family == "intersection"
    assert network.load(str(sc.network)).edges.keys() == network.load(str(net)).edges.keys()
    out = run(RunOptions(sc, range(0, 1), tmp_path / "run", planner="rule", quiet=True))
    plain = run(RunOptions(scenario.load(BASE), range(0, 1), tmp_path / "plain", planner="rule", quiet=True))
    assert out["episodes"] == 1 and out["failed_episodes"] == 0
    assert out["ego_collisions"] == plain["ego_collisions"]  # the same road, read from the .gz by SUMO too
    data["network"] = str(tmp_path / "t.net.xml.zip")
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(scenario.ScenarioError, match=r"network: expected a path to a \.net\.xml \(or \.net\.xml\.gz\)"):
        scenario.load(p)


def test_family_comes_from_the_file_then_a_family_folder_else_other(tmp_path):
    data = yaml.safe_load(BASE.read_text())
    net = (BASE.parent / data["network"]).resolve()
    assert scenario.load(BASE).family == "intersection"  # the packaged network's folder
    (tmp_path / "my_town").mkdir()
    shutil.copy(net, tmp_path / "my_town" / "t.net.xml")
    data["network"] = str(tmp_path / "my_town" / "t.net.xml")
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data))
    assert scenario.load(p).family == "other"
    data["family"] = "downtown"
    p.write_text(yaml.safe_dump(data))
    assert scenario.load(p).family == "downtown"
    data["family"] = "village"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(scenario.ScenarioError, match="family: expected one of intersection, highway, downtown, other"):
        scenario.load(p)


@pytest.fixture(scope="module")
def sidewalk_net(tmp_path_factory):
    """The tiny two-lane road with a sidewalk added by netconvert (lane 0 the sidewalk)."""
    d = tmp_path_factory.mktemp("sidewalk")
    (d / "t.nod.xml").write_text(TINY_NODES)
    (d / "t.edg.xml").write_text(TINY_EDGES.replace('speed="20"', 'speed="20" sidewalkWidth="2.0"'))
    net = d / "walk.net.xml"
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(d / "t.nod.xml"), "-e", str(d / "t.edg.xml"),
                    "-o", str(net), "--no-turnarounds", "true", "--no-warnings", "true"], check=True,
                   capture_output=True, timeout=60)
    return net


@pytest.mark.sumo
def test_sidewalks_are_not_lanes_beside_the_ego(sidewalk_net):
    lanes = {ln.lane_id: ln for ln in network.lanes(str(sidewalk_net)) if ln.edge_id == "e0"}
    assert len(lanes) == 3 and not lanes["e0_0"].for_cars and lanes["e0_1"].for_cars
    fake = FakeSim(sumo_options(sidewalk_net, 0.1, 0))
    real = SumoSim(sumo_options(sidewalk_net, 0.1, 0))
    try:
        assert real.edge_lane_count("e0") == 3
        assert real.edge_car_lanes("e0") == fake.edge_car_lanes("e0") == (1, 2)
    finally:
        real.close()


DOWNTOWN = ROOT / "scenarios" / "downtown_midblock_crash_hidden_by_van.yaml"


def test_traffic_light_programs_are_chosen_by_the_scenario():
    sc = scenario.load(DOWNTOWN, ["traffic_lights={B1: 'off', A1: '0'}"])
    assert sc.tls_programs == (("B1", "off"), ("A1", "0"))
    assert scenario.load(DOWNTOWN).tls_programs == ()
    with pytest.raises(scenario.ScenarioError) as exc:
        scenario.load(DOWNTOWN, ["traffic_lights={ZZ: '0', B1: night}"])
    assert "traffic_lights.ZZ: no traffic light 'ZZ' in the network" in str(exc.value)
    assert "traffic_lights.B1: expected one of the programs 0 or off, got 'night'" in str(exc.value)


@pytest.mark.sumo
def test_the_chosen_program_runs_in_sumo():
    """The episode host switches the light when the episode starts (SUMO reports the program)."""
    from react_cosim.orchestrate.compose import compose_episode, configure

    seen = {}

    class Watching(SumoSim):
        def step(self):
            super().step()
            seen.setdefault("programs", (self._api.trafficlight.getProgram("B1"), self._api.trafficlight.getProgram("A1")))

    sc = scenario.load(DOWNTOWN, ["traffic_lights={B1: 'off'}", "duration_s=2"])
    res = compose_episode(configure(sc), 0, make_sim=lambda opts, gui, dims: Watching(opts, dims=dims)).run()
    assert res.status == "ok", res.message
    assert seen["programs"] == ("off", "0")
