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


def test_only_a_bound_is_given_the_privileged_observation(tmp_path, tiny_net, monkeypatch):
    """The sim adds ground truth to the sensor message of an ego whose planner is a bound, and
    only then: the stalled car (from its trigger at 2 s) and every other road user."""
    from react_cosim.sim.observe import Observer

    seen: list = []
    real = Observer.sensor

    def spy(self, *args, **kwargs):
        msg = real(self, *args, **kwargs)
        seen.append(msg)
        return msg

    monkeypatch.setattr(Observer, "sensor", spy)
    for planner, bound in (("rule", False), ("nominal", False), ("oracle", True), ("alert_oracle", True)):
        seen.clear()
        _, res = _episode(tmp_path, tiny_net, planner=planner)
        assert res.status == "ok" and not res.egos[0].collided, (planner, res.message)
        priv = [m.privileged for m in seen]
        if not bound:
            assert all(p is None for p in priv), planner
            continue
        assert all(p is not None for p in priv)
        before = [p for m, p in zip(seen, priv) if m.t_s < 2.0]
        after = [p for m, p in zip(seen, priv) if m.t_s > 2.5]
        assert before and all(not p["hazards"] and not p["incidents"] for p in before)
        assert after and all(p["incidents"][0]["id"] == "s" and p["incidents"][0]["trigger_t_s"] >= 2.0 for p in after)
        assert {h["id"] for h in after[0]["hazards"]} == {"inc_s_stalled"}
        assert len(after[0]["path"]) > len(seen[-1].path)  # no sensing limit on the bound's path


def test_the_oracle_passes_the_stalled_car_with_zero_latency(tmp_path, tiny_net):
    for planner in ("oracle", "alert_oracle"):
        _, res = _episode(tmp_path, tiny_net, planner=planner)
        ego = res.egos[0]
        assert ego.react["latency_s"] == 0.0 and ego.react["calls"] > 100  # queried every step
        assert not ego.collided and ego.progress_m > 300.0, planner     # it passed in the free lane


def test_the_bounds_give_the_same_rows_for_the_same_seed(tmp_path, tiny_net):
    for planner in ("oracle", "alert_oracle"):
        rows = [episode_rows(_episode(tmp_path, tiny_net, planner=planner)[1]) for _ in range(2)]
        assert rows[0] == rows[1], planner
