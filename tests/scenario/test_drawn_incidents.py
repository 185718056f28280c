"""Incidents drawn per seed (a ``region`` instead of a point): the draw is a pure function of the
scenario and the seed, stays inside its region, reroutes the vehicles it names, is checked when
the scenario is read, and is reported in episodes.csv (which keeps its columns otherwise)."""
import csv
import math

import pytest
import yaml
from conftest import ROOT, run_cli

from react_cosim import scenario
from react_cosim.report.results import BENCH_COLUMNS, DRAWN_COLUMNS, EPISODE_COLUMNS, ResultWriter
from react_cosim.scenario import draw
from react_cosim.sim.records import EgoRecord, EpisodeResult
from react_cosim.world import network, routing

DRAWN_HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_crash_drawn_along_the_curve.yaml"
DOWNTOWN_NET = (ROOT / "sumo_networks/downtown/downtown.net.xml").resolve()
STREETS = ["A4A3", "B4B3", "C4C3", "D4D3", "A3A2", "B3B2", "C3C2", "D3D2", "A2A1", "B2B1"]


def _downtown(tmp_path, incident: dict, name="drawn.yaml", **extra):
    data = {"version": 1, "name": "drawn_downtown", "network": str(DOWNTOWN_NET), "duration_s": 40,
            "actors": [{"id": "van0", "vtype": "van", "route": ["A4B4", "B4C4", "C4D4", "D4E4"], "depart_s": 1,
                        "depart_pos_m": 16}],
            "egos": [{"id": "ego0", "route": ["A4B4", "B4C4", "C4D4", "D4E4"], "depart_s": 1}],
            "incidents": [incident], **extra}
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def _region_incident(**region):
    return {"id": "crash", "type": {"stalled_vehicle": 1, "pileup": 1}, "trigger": {"ego": "ego0", "distance_m": [40, 60]},
            "duration_s": 20, "region": {"edges": STREETS, "pos_m": [40, 90], "lane": "any", **region}}


def test_same_seed_same_draw_and_every_draw_inside_its_region(tmp_path):
    sc = scenario.load(_downtown(tmp_path, _region_incident(reroute=["ego0", "van0"])))
    net = network.load(network.network_path(sc.network))
    seen_edges, seen_types = set(), set()
    for seed in range(40):
        a, rec_a = draw.for_seed(sc, seed)
        b, rec_b = draw.for_seed(sc, seed)
        assert a == b and rec_a == rec_b  # a pure function of scenario and seed
        (d,) = rec_a
        inc = a.incidents[0]
        assert inc.region is None and (inc.edge, inc.lane, inc.pos_m, inc.type) == (d.edge, d.lane, d.pos_m, d.type)
        assert d.edge in STREETS and d.type in ("stalled_vehicle", "pileup") and d.lane in (0, 1)
        low = max(40.0, draw.room_needed_m(d.type, [0, 1], 2))
        assert low <= d.pos_m <= 90.0
        assert 40.0 <= d.trigger_m <= 60.0 and inc.trigger.distance_m == d.trigger_m
        if d.type == "pileup":
            assert inc.lanes == (0, 1)
        for route in (a.egos[0].route, a.actors[0].route):  # both rerouted through the drawn street, connected
            assert d.edge in route and route[0] == "A4B4" and route[-1] == "D4E4"
            assert all(net.connected(x, y) for x, y in zip(route, route[1:]))
        shape = [ln.shape for ln in network.lanes(network.network_path(sc.network)) if ln.lane_id == f"{d.edge}_{d.lane}"][0]
        assert min(math.dist((d.x_m, d.y_m), p) for p in shape) < 150.0
        seen_edges.add(d.edge)
        seen_types.add(d.type)
    assert len(seen_edges) >= 7 and seen_types == {"stalled_vehicle", "pileup"}  # the draws do spread
    assert draw.for_seed(sc, 1)[1] != draw.for_seed(sc, 2)[1]


def test_start_on_edge_starts_the_rerouted_vehicles_on_the_drawn_street(tmp_path):
    sc = scenario.load(_downtown(tmp_path, _region_incident(reroute=["ego0", "van0"], start_on_edge=True)))
    for seed in range(10):
        a, (d,) = draw.for_seed(sc, seed)
        assert a.egos[0].route[0] == d.edge == a.actors[0].route[0] and a.egos[0].route[-1] == "D4E4"


def test_scripted_scenarios_are_not_touched():
    sc = scenario.load(ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml")
    assert not draw.has_drawn(sc)
    assert draw.for_seed(sc, 3) == (sc, [])


def test_route_span_draws_along_the_route():
    sc = scenario.load(DRAWN_HIGHWAY)
    net = network.load(network.network_path(sc.network))
    route = sc.egos[0].route
    offsets = dict(zip(route, routing.edge_offsets_m(net, route)))
    types = set()
    for seed in range(30):
        drawn_sc, (d,) = draw.for_seed(sc, seed)
        at = offsets[d.edge] + d.pos_m
        assert 1800.0 - 1e-6 <= at <= 2600.0 + 1e-6 and d.lane == 1
        assert drawn_sc.egos == sc.egos  # a route span reroutes nobody
        types.add(d.type)
    assert types == {"rear_end", "stalled_vehicle"}


@pytest.mark.parametrize("change, expected", [
    (lambda i: i.update(type="side_impact"), "incidents[0].type.side_impact: a region draws one of"),
    (lambda i: i.update(type={"rear_end": 0}), "incidents[0].type.rear_end: expected a weight > 0"),
    (lambda i: i["region"].update(pos_m=[90, 40]), "incidents[0].region.pos_m: expected [low, high]"),
    (lambda i: i["region"].update(edges=["A4A3", "nowhere"]), "incidents[0].region.edges[1]: edge 'nowhere' is not in the network"),
    (lambda i: i["region"].update(reroute=["ghost"]), "incidents[0].region.reroute: expected an id or a list of ids"),
    (lambda i: i["region"].update(route_span={"ego": "ego0", "from_m": 0, "to_m": 100}),
     "incidents[0].region: expected exactly one of edges"),
    (lambda i: i["region"].update(pos_m=[1, 20]), "leaves no room for a pileup"),
    (lambda i: i["region"].update(start_on_edge=True), "incidents[0].region.start_on_edge: start_on_edge needs reroute"),
    (lambda i: i["trigger"].update(distance_m=[60, "far"]), "incidents[0].trigger.distance_m: expected [low, high]"),
    (lambda i: i.update(edge="A4A3"), "incidents[0].edge: unknown key"),
    (lambda i: i.update(region={}), "incidents[0].region: expected exactly one of edges"),
    (lambda i: i["region"].update(reroute=[]), "edge 'A4A3' is not on the route of ego0, whose distance triggers"),
    (lambda i: i["region"].update(reroute=["ego0"], start_on_edge=True, pos_m=[0, 90]),
     "ego0 departs at 0 m, not before the incident's first position on edge 'A4A3' (0 m)"),
])
def test_bad_regions_are_refused_naming_the_field(tmp_path, change, expected):
    inc = _region_incident()
    change(inc)
    out = run_cli("validate", _downtown(tmp_path, inc))
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert expected in out.stderr + out.stdout, out.stderr + out.stdout


def test_two_drawn_incidents_draw_independently_and_a_span_needs_a_route_that_stays(tmp_path):
    first = _region_incident(reroute=["ego0", "van0"])
    second = {"id": "second", "type": "stalled_vehicle", "trigger": {"time_s": 5}, "duration_s": 10,
              "region": {"edges": ["B4C4", "C4D4"], "pos_m": [10, 50]}}
    alone = scenario.load(_downtown(tmp_path, first, name="one.yaml"))
    both = scenario.load(_downtown(tmp_path, first, name="two.yaml", incidents=[first, second]))
    for seed in range(8):
        (a,) = draw.for_seed(alone, seed)[1]
        drawn_both = draw.for_seed(both, seed)
        assert drawn_both[1][0] == a  # a second incident does not change the first one's draw
        assert drawn_both[1][1].edge in ("B4C4", "C4D4") and drawn_both[0].egos[0].route == draw.for_seed(alone, seed)[0].egos[0].route
    span = {"id": "span", "type": "stalled_vehicle", "trigger": {"ego": "ego0", "distance_m": 50}, "duration_s": 10,
            "region": {"route_span": {"ego": "ego0", "from_m": 20, "to_m": 60}}}
    out = run_cli("validate", _downtown(tmp_path, first, name="span.yaml", incidents=[first, span]))
    assert out.returncode != 0 and "incidents[1].region.route_span.ego: ego0's route is redrawn by incident 'crash'" in out.stderr


def test_a_pileup_needs_room_for_every_car_lane_index():
    """A pile-up's head on lane i stands 2 i m further back: an edge whose car lanes are 1 and 2
    (a sidewalk at 0, as on many OpenStreetMap imports) needs 2 m more than one with 0 and 1."""
    assert draw.room_needed_m("pileup", [1, 2], 2) == draw.room_needed_m("pileup", [0, 1], 2) + 2.0 == 33.0
    assert draw.room_needed_m("rear_end", [0], 2) == 23.0 and draw.room_needed_m("rear_end", [0], 2, victim=True) == 0.0


def test_a_street_the_vehicle_cannot_reach_is_refused(tmp_path):
    # the grid's exits lead nowhere: nothing gets from an exit street back to the route's end
    out = run_cli("validate", _downtown(tmp_path, _region_incident(edges=["A4B4", "A4left4"], reroute="ego0")))
    assert out.returncode != 0 and "ego0 cannot be routed from 'A4B4' through 'A4left4' to 'D4E4'" in out.stderr


def _result(seed, drawn):
    e = EgoRecord("ego0", departed_s=1.0)
    return EpisodeResult("s", seed, "nominal", True, "ok", "", 10.0, 1.0, egos=[e], drawn=drawn)


def test_episodes_csv_gains_the_drawn_columns_only_for_drawn_scenarios(tmp_path):
    plain = ResultWriter(tmp_path / "plain")
    plain.add(_result(0, []))
    plain.close({})
    with open(tmp_path / "plain" / "episodes.csv", newline="") as f:
        assert next(csv.reader(f)) == EPISODE_COLUMNS + BENCH_COLUMNS  # scripted scenarios: as before, then the benchmark's
    d = draw.Drawn("crash", "rear_end", "hw_e_curve", 1, 312.5, 1900.25, 230.0, 150.0)
    w = ResultWriter(tmp_path / "drawn", drawn=True)
    w.add(_result(0, [d]))
    w.add(_result(1, [d, d._replace(incident_id="b", trigger_m=None)]))
    w.close({})
    with open(tmp_path / "drawn" / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == EPISODE_COLUMNS + DRAWN_COLUMNS + BENCH_COLUMNS
    assert [rows[0][c] for c in DRAWN_COLUMNS] == ["rear_end", "hw_e_curve", "1", "312.50", "1900.25", "230.00", "150.00"]
    assert rows[1]["incident_type"] == "rear_end;rear_end" and rows[1]["incident_trigger_m"] == "150.00;"


def test_straight_on_follows_the_street(tmp_path):
    inc = _region_incident(reroute=["ego0", "van0"], start_on_edge=True, straight_on=True)
    sc = scenario.load(_downtown(tmp_path, inc))
    for seed in range(10):
        a, (d,) = draw.for_seed(sc, seed)
        col, (r0, r1) = d.edge[0], (int(d.edge[1]), int(d.edge[3]))
        route = a.egos[0].route
        assert route == a.actors[0].route and route[0] == d.edge and len(route) >= 2
        # a north-south street of the grid: straight on stays in its column, one row further each edge, to the exit
        assert all(e[0] == col for e in route[:-1]) and ("bottom" in route[-1] or "top" in route[-1])
        rows = [int(e[1]) for e in route[:-1]] + [int(route[-2][3])]
        assert all(b - a_ == r1 - r0 for a_, b in zip(rows, rows[1:]))
    out = run_cli("validate", _downtown(tmp_path, _region_incident(reroute=["ego0"], straight_on=True), name="s.yaml"))
    assert out.returncode != 0 and "incidents[0].region.straight_on: straight_on goes with start_on_edge" in out.stderr


def test_closed_loop_on_the_packaged_drawn_downtown_scenario(tmp_path):
    """The nominal ego hits the van wherever the crash is drawn; the rule planner avoids it where
    the RSU at junction C3 sees it; episodes.csv reports the places drawn for each seed."""
    out = run_cli("run", "downtown_van_hides_crash_on_a_drawn_street", "--seeds", "0:6", "--planner", "rule",
                  "--baseline", "nominal", "--out", tmp_path / "run", "--quiet")
    assert out.returncode == 0, out.stderr
    sc = scenario.load(ROOT / "scenarios" / "downtown_van_hides_crash_on_a_drawn_street.yaml")
    rsu = sc.rsus[0]
    saved = 0
    for sub in ("run/baseline_nominal", "run"):
        with open(tmp_path / sub / "episodes.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == 6
        for r in rows:
            (d,) = draw.for_seed(sc, int(r["seed"]))[1]
            assert (r["incident_edge"], r["incident_pos_m"], r["incident_x_m"]) == (d.edge, f"{d.pos_m:.2f}", f"{d.x_m:.2f}")
            seen = math.dist((d.x_m, d.y_m), (rsu.x_m, rsu.y_m)) < rsu.sensing_radius_m - 20.0
            if sub.endswith("nominal"):
                assert r["collided"] == "1"
            elif seen:
                assert r["collided"] == "0" and float(r["alert_lead_time_s"]) > 1.0
                saved += 1
    assert saved >= 1  # seed 2 (C4C3, next to the RSU) at least
    assert {r["incident_edge"] for r in rows} >= {"C1C2", "D2D3", "C4C3"}


def test_random_trips_demand_is_read_and_checked(tmp_path):
    ok = _downtown(tmp_path, _region_incident(reroute="ego0"), name="rt.yaml",
                   demand={"random_trips": {"vehicles_per_hour": 600, "end_s": 30}})
    rt = scenario.load(ok).random_trips
    assert (rt.vehicles_per_hour, rt.begin_s, rt.end_s, rt.min_distance_m, rt.fringe_factor) == (600, 0.0, 30, 300.0, 5.0)
    bad = _downtown(tmp_path, _region_incident(), name="bad.yaml",
                    demand={"random_trips": {"vehicles_per_hour": 0, "end_s": 30, "begin_s": 40, "seed": 3}})
    out = run_cli("validate", bad)
    assert out.returncode != 0 and "Traceback" not in out.stderr
    for expected in ("demand.random_trips.vehicles_per_hour", "demand.random_trips.end_s: expected end_s > begin_s",
                     "demand.random_trips.seed: unknown key"):
        assert expected in out.stderr, out.stderr


def test_each_rsu_may_have_its_own_channel(tmp_path):
    """``rsus[i].channel`` replaces the keys it gives of the scenario's ``channel``; the channel
    model then loses that RSU's messages by its own settings and no one else's."""
    from react_cosim.sim.channel import Channel

    rsus = [{"id": "lossy", "position": [300, 700], "channel": {"loss_p": 1.0}},
            {"id": "plain", "position": [400, 700]}]
    p = _downtown(tmp_path, _region_incident(reroute="ego0"), name="ch.yaml", rsus=rsus,
                  channel={"latency_s": 0.05, "loss_p": 0.0})
    sc = scenario.load(p)
    lossy, plain = sc.rsus
    assert plain.channel is None and sc.channel.latency_s == 0.05
    assert (lossy.channel.loss_p, lossy.channel.latency_s) == (1.0, 0.05)  # the scenario's latency kept
    ch = Channel(sc.channel, 0, {r.rsu_id: r.channel for r in sc.rsus if r.channel is not None})
    sent = [(ch.transmit(0.0, "lossy", "ego0", 50.0, 300.0, b"a"), ch.transmit(0.0, "plain", "ego0", 50.0, 300.0, b"b"))
            for _ in range(20)]
    assert all(a is False and b is True for a, b in sent)
    assert ch.totals({"lossy"})["lost"] == 20 and ch.totals({"plain"})["lost"] == 0
    bad = _downtown(tmp_path, _region_incident(reroute="ego0"), name="chbad.yaml",
                    rsus=[{"id": "r", "position": [300, 700], "channel": {"loss_p": 2}}])
    out = run_cli("validate", bad)
    assert out.returncode != 0 and "rsus[0].channel.loss_p" in out.stderr, out.stderr
