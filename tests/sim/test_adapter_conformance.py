"""The fake adapter answers like the real one: the same calls on a tiny road, side by side."""
import pytest

from react_cosim.sim.adapter import SumoSim, sumo_options
from react_cosim.sim.fake import FakeSim
from react_cosim.sim.modes import LC_NONE, SPEED_NO_CHECKS

pytestmark = pytest.mark.sumo
DIMS = {"DEFAULT_VEHTYPE": (5.0, 1.8)}


def _script(sim) -> list:
    """Drive a short scene and return what the host would read after each step."""
    seen = []
    sim.add_vehicle("lead", ["e0"], vtype="DEFAULT_VEHTYPE", lane=0, pos_m=120.0, speed_mps=0.0)
    sim.add_vehicle("car", ["e0"], vtype="DEFAULT_VEHTYPE", lane=0, pos_m=20.0, speed_mps=10.0)
    for vid in ("lead", "car"):
        sim.set_speed_mode(vid, SPEED_NO_CHECKS)
        sim.set_lane_change_mode(vid, LC_NONE)
    sim.set_speed("lead", 0.0)
    sim.set_speed("car", 12.0)
    for k in range(84):  # the collision starts at 8.1 s; the car is not driven past the front of the other
        if k == 5:
            sim.change_lane("car", 1, 2.0)
        if k == 12:
            sim.change_lane("car", 0, 2.0)
        sim.step()
        snap = sim.snapshot()
        row = {"t": round(sim.time_s(), 6), "ids": sorted(snap.ids),
               "boxes": {v: [round(float(x), 4) for x in snap.boxes[i]] for i, v in enumerate(snap.ids)},
               "speeds": {v: round(float(snap.speeds_mps[i]), 4) for i, v in enumerate(snap.ids)},
               "lanes": {v: (sim.lane_id(v), sim.lane_index(v), round(sim.lane_pos_m(v), 4), sim.road_id(v))
                         for v in snap.ids},
               "routes": {v: (sim.route(v), sim.route_index(v), round(sim.accel_mps2(v), 4), sim.length_m(v))
                          for v in snap.ids},
               "ahead": {v: (sim.next_links(v, sim.lane_id(v)), sim.next_links_raw(v), sim.next_tls(v)) for v in snap.ids},
               "collisions": sorted(sim.collisions())}
        if "car" in snap.ids:
            lead = sim.leader("car", 400.0)
            row["leader"] = (lead[0], round(lead[1], 3)) if lead else None
            row["to_lead_m"] = round(sim.driving_distance_m("car", "e0", 115.0, 0), 3)
        seen.append(row)
    sim.remove("lead")
    seen.append(sorted(sim.vehicle_ids()))
    return seen


def test_fake_and_sumo_agree_on_a_tiny_road(tiny_net):
    opts = sumo_options(tiny_net, 0.1, 0)
    real = SumoSim(opts, dims=DIMS)
    try:
        got_real = _script(real)
        statics = (real.lane_length("e0_0"), real.lane_max_speed("e0_1"), real.lane_width_m("e0_0"),
                   real.edge_lane_count("e0"), real.lane_shape("e0_1"))
    finally:
        real.close()
    fake = FakeSim(opts, dims=DIMS)
    got_fake = _script(fake)
    assert statics == (fake.lane_length("e0_0"), fake.lane_max_speed("e0_1"), fake.lane_width_m("e0_0"),
                       fake.edge_lane_count("e0"), fake.lane_shape("e0_1"))
    for k, (a, b) in enumerate(zip(got_real, got_fake)):
        assert a == b, f"after step {k + 1}"
    assert any(r["collisions"] for r in got_real[:-1])  # the car ran into the standing one
    assert ("car", "lead") in got_fake[-2]["collisions"] and got_fake[-1] == ["car"]
    assert any(r["routes"].get("car", (0, 0, 0))[2] != 0.0 for r in got_real[:-1])  # the car accelerated


def test_snapshot_from_getters_equals_snapshot_from_subscriptions(tiny_net):
    """libsumo's snapshot reads the getters (cheaper there), the TraCI one subscriptions: the same
    script gives the same boxes and speeds, bit for bit, either way."""
    runs = {}
    for subscribe in (False, True):
        sim = SumoSim(sumo_options(tiny_net, 0.1, 0), dims=DIMS)
        sim.subscribe_snapshot = subscribe
        try:
            snaps = []
            sim.add_vehicle("lead", ["e0"], vtype="DEFAULT_VEHTYPE", lane=0, pos_m=120.0, speed_mps=0.0)
            sim.add_vehicle("car", ["e0"], vtype="DEFAULT_VEHTYPE", lane=1, pos_m=20.0, speed_mps=10.0)
            for k in range(60):
                if k == 20:
                    sim.add_vehicle("late", ["e0"], vtype="DEFAULT_VEHTYPE", lane=0, pos_m=5.0, speed_mps=8.0)
                if k == 40:  # the host's order: a removal, then the snapshot, then the step
                    sim.remove("lead")
                    s = sim.snapshot()
                    snaps.append((list(s.ids), s.boxes.tobytes(), s.speeds_mps.tobytes()))
                sim.step()
                s = sim.snapshot()
                snaps.append((list(s.ids), s.boxes.tobytes(), s.speeds_mps.tobytes()))
        finally:
            sim.close()
        runs[subscribe] = snaps
    assert runs[False] == runs[True]
    assert {"lead", "car", "late"} <= {v for ids, _, _ in runs[True] for v in ids}
    assert any(len(ids) == 3 for ids, _, _ in runs[True]) and runs[True][-1][0] == ["car", "late"]
