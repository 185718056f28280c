"""The sim host's whole loop on the SUMO-free fake adapter: an ego, a stalled car, an RSU."""
from react_cosim import scenario
from react_cosim.orchestrate.compose import compose_episode, configure
from react_cosim.report.results import episode_rows
from react_cosim.sim.fake import FakeSim

TINY_SCENARIO = """
version: 1
name: tiny_stalled
network: {net}
duration_s: 20
egos:
  - {{id: ego0, route: [e0], depart_s: 0, depart_lane: 1, depart_speed_mps: 15, planner: {{name: {planner}}}}}
incidents:
  - {{id: s, type: stalled_vehicle, trigger: {{time_s: 2.0}}, edge: e0, lane: 1, pos_m: 300, duration_s: 60}}
rsus:
  - {{id: rsu0, position: [300, 10], sensing_radius_m: 200}}
"""


def _episode(tmp_path, tiny_net, planner="rule", seed=0):
    path = tmp_path / f"tiny_{planner}.yaml"
    path.write_text(TINY_SCENARIO.format(net=tiny_net, planner=planner))
    sc = scenario.load(path)
    ep = compose_episode(configure(sc), seed, make_sim=FakeSim)
    return ep, ep.run()


def test_episode_runs_on_the_fake_adapter(tmp_path, tiny_net):
    ep, res = _episode(tmp_path, tiny_net)
    assert res.status == "ok", res.message
    ego = res.egos[0]
    assert ego.departed_s == 0.1 and not ego.collided  # inserted in the first step, as SUMO does
    assert 0.0 < ego.min_clearance_m < 60.0             # it came close to the stalled car without touching it
    assert ego.progress_m > 300.0                        # the rule planner passed it in the free lane
    assert ego.v2x["accepted"] > 0 and ego.react["calls"] > 0   # the RSU's alert reached it; REACT ran
    assert ego.tracking_n > 100
    assert ep.sim.closed
    stalled = [c for c in ep.sim.commands if c[:2] == ("add_vehicle", "inc_s_stalled")]
    assert len(stalled) == 1
    assert any(c[0] == "set_speed" and c[1] == "ego0" for c in ep.sim.commands)


def test_same_seed_same_rows_on_the_fake(tmp_path, tiny_net):
    rows = [episode_rows(_episode(tmp_path, tiny_net)[1]) for _ in range(2)]
    assert rows[0] == rows[1]


def test_nominal_planner_never_calls_react(tmp_path, tiny_net):
    _, res = _episode(tmp_path, tiny_net, planner="nominal")
    assert res.status == "ok"
    assert res.egos[0].react["calls"] == 0 and res.egos[0].v2x["accepted"] > 0
    assert res.egos[0].progress_m < 300.0  # the nominal stack stops behind the stalled car
