"""REACT pipeline pieces against hand-computed values: BEV pixels, prompt, parser, RTF, metrics."""
import numpy as np
import pytest

from react_cosim.report import metrics
from react_cosim.vehicle.react import backends as react
from react_cosim.vehicle.react import bev, prompt, rtf

CFG = bev.BevConfig()  # 64 x 64, 1 m/px, ego pixel (32, 48)


def test_bev_geometry_defaults():
    assert CFG.m_per_px == 1.0 and CFG.anchor == (32, 48)


def test_bev_pair_shape_dtype_and_exact_pixels_of_a_hand_placed_box():
    ego = np.array([0.0, 0.0, 0.0, 4.0, 2.0])
    agent = np.array([[10.0, 0.0, 0.0, 4.0, 2.0]])       # 8..12 m ahead, 1 m either side
    pair = bev.render_pair((ego, agent), (ego - [5.0, 0, 0, 0, 0], agent), CFG)
    assert pair.shape == (2, 64, 64, 3) and pair.dtype == np.uint8
    now, past = pair
    # agent: rows v = 48 - x for x in [8, 12] -> 36..40, columns u = 32 - y for y in [-1, 1] -> 31..33
    for v in (36, 37, 39, 40):
        for u in (31, 33):
            assert tuple(now[v, u]) == bev.AGENT_RGB, (v, u)
    assert tuple(now[37, 30]) == (0, 0, 0) and tuple(now[35, 31]) == (0, 0, 0)
    # ego box: rows 46..50, columns 31..33 (the axis strokes run through row 48 and column 32)
    assert tuple(now[46, 31]) == bev.EGO_RGB and tuple(now[50, 33]) == bev.EGO_RGB
    # past frame, same anchor: the ego 5 m further back (rows 51..55)
    assert tuple(past[53, 31]) == bev.EGO_RGB and tuple(past[47, 31]) == (0, 0, 0)


def test_axis_overlay_strokes_and_ticks():
    img = bev.axis_overlay(np.zeros((64, 64, 3), np.uint8), CFG)
    assert all(tuple(img[48, u]) == bev.AXIS_RGB for u in range(64))
    assert all(tuple(img[v, 32]) == bev.AXIS_RGB for v in range(64))
    for u in (22, 12, 42, 52):            # ticks every 10 m = 10 px along the horizontal stroke
        assert tuple(img[47, u]) == bev.AXIS_RGB and tuple(img[49, u]) == bev.AXIS_RGB
    assert tuple(img[47, 23]) == (0, 0, 0)
    assert tuple(img[38, 31]) == bev.AXIS_RGB and tuple(img[38, 30]) == (0, 0, 0)


def test_road_raster_warps_under_the_ego():
    road = bev.RoadRaster([(np.array([[0.0, 0.0], [100.0, 0.0]]), 4.0, True)], [], CFG.m_per_px)
    img = bev.render(np.array([50.0, 0.0, 0.0, 4.0, 2.0]), np.zeros((0, 5)), CFG, road)
    assert tuple(img[20, 31]) == tuple(bev.PALETTE[bev.ROAD])
    assert tuple(img[20, 20]) == (0, 0, 0)
    assert tuple(img[20, 30]) in (tuple(bev.PALETTE[bev.MARKING]), tuple(bev.PALETTE[bev.ROAD]))
    turned = bev.render(np.array([50.0, 0.0, np.pi / 2, 4.0, 2.0]), np.zeros((0, 5)), CFG, road)
    assert tuple(turned[20, 31]) == (0, 0, 0)   # heading north, the east-west road runs across
    assert tuple(turned[47, 10]) in (tuple(bev.PALETTE[bev.ROAD]), tuple(bev.PALETTE[bev.MARKING]))
    assert tuple(turned[40, 10]) == (0, 0, 0)


CTX = prompt.Context(hazards=((2, 85.24, -1.56, -0.4, 84.0),), waypoints=((10.0, 0.0), (20.0, 0.1)),
                     history=((-2.0, -30.12, 0.0, 15.0), (-1.0, -15.0, 0.0, 15.0), (0.0, 0.0, 0.0, 15.0)),
                     nominal=((0.5, 7.5, 0.0), (1.0, 15.0, 0.0)), speed_mps=15.04, speed_limit_mps=16.67)


def test_prompt_full_and_compact():
    full = prompt.build(CTX, "full")
    assert "accident at x=85.2 y=-1.6, occurred t=-0.4, 84.0 m ahead" in full
    assert "(10.0,0.0) (20.0,0.1)" in full and "(-2.0,-30.1,0.0,15.0)" in full
    assert "2 residuals (dx,dy)" in full
    compact = prompt.build(CTX, "compact")
    assert "acc 85,-2 t0 s84" in compact and "Out dW:2x(dx,dy)" in compact
    assert len(compact) < len(full) / 3
    with pytest.raises(ValueError):
        prompt.build(CTX, "long")


def test_ego_frame_round_trip():
    x, y = prompt.to_ego_frame(10.0, 20.0, 5.0, 5.0, np.pi / 2)
    assert (x, y) == pytest.approx((15.0, -5.0))
    assert prompt.from_ego_frame(x, y, 5.0, 5.0, np.pi / 2) == pytest.approx((10.0, 20.0))


def test_residual_parser_strict():
    dw = [(-1.5, 0.0), (-3.25, 0.1)]
    assert prompt.parse_residuals("slow down\n" + prompt.format_residuals(dw), 2) == dw
    for bad in ("", "dW: (1,2)", "dW: (1,2) (3,4) (5,6)", "dW: (1,two) (3,4)", "dW: (1,2) (3,4) extra",
                "dW: (100,2) (3,4)", "(1,2) (3,4)"):
        with pytest.raises(prompt.ResidualFormatError):
            prompt.parse_residuals(bad, 2)


PATH = np.column_stack([np.arange(0, 200.0, 2.0), np.zeros(100)])  # straight east from the front bumper
NOMINAL = [[round(0.1 * k, 6), -2.0 + 15.0 * 0.1 * k, 0.0, 15.0] for k in range(1, 31)]  # 15 m/s cruise
LIM = rtf.Limits(max_accel_mps2=2.0, brake_limit_mps2=7.0)


def _fuse(dw):
    return rtf.fuse(NOMINAL, dw, 0.0, (-2.0, 0.0), 0.0, 15.0, PATH, 2.0, LIM, 0.1)


def test_rtf_zero_residuals_keep_the_nominal_plan():
    rows, clipped = _fuse([(0.0, 0.0)] * 6)
    assert not clipped
    assert [r[3] for r in rows] == pytest.approx([15.0] * len(rows), abs=1e-6)
    assert rows[-1][1] == pytest.approx(-2.0 + 15.0 * 3.0, abs=1e-6)


def test_rtf_clips_deceleration_reversing_and_lateral():
    rows, clipped = _fuse([(-7.5 * j, 3.0) for j in range(1, 7)])  # asks to stand still at once, 3 m left
    assert clipped
    speeds = [15.0] + [r[3] for r in rows]
    times = [0.0] + [r[0] for r in rows]
    decel = [(a - b) / (tb - ta) for a, b, ta, tb in zip(speeds, speeds[1:], times, times[1:])]
    assert max(decel) <= 7.0 + 1e-6 and min(speeds) >= 0.0
    xs = [r[1] for r in rows]
    assert all(b >= a - 1e-9 for a, b in zip(xs, xs[1:]))       # never reverses
    assert all(abs(r[2]) < 1e-6 for r in rows)                  # no lane beside: stays in lane


def test_rtf_lateral_shift_is_rate_limited():
    lim = rtf.Limits(max_accel_mps2=2.0, brake_limit_mps2=7.0, max_lateral_m=(0.0, 3.2))
    rows, _ = rtf.fuse(NOMINAL, [(0.0, 3.2)] * 6, 0.0, (-2.0, 0.0), 0.0, 15.0, PATH, 2.0, lim, 0.1)
    ys = [r[2] for r in rows]
    assert ys[-1] == pytest.approx(3.2, abs=1e-6) and ys[0] < 0.5


def test_rule_and_alert_brake_backends():
    st = react.QueryState(speed_mps=15.0, hazard_ahead_m=200.0, brake_limit_mps2=7.0, t_h_s=0.0)
    assert react.RulePlanner().residuals(CTX, st) is None          # far: a gentle stop is still possible
    near = react.QueryState(speed_mps=15.0, hazard_ahead_m=40.0, brake_limit_mps2=7.0, t_h_s=0.0)
    dw = react.RulePlanner().residuals(CTX, near)
    # stop within 40 - 8 = 32 m: decel 15^2 / 64 = 3.52 m/s^2; at 1 s: 15 - 1.76 = 13.24 m travelled
    assert dw[1][0] == pytest.approx(15.0 - 0.5 * 3.515625 - 15.0, abs=0.01)
    ab = react.AlertBrake().residuals(CTX, st)
    assert ab[1][0] == pytest.approx(-0.5 * react.BRAKE_MPS2 * 1.0, abs=1e-6)   # 15 - 1.75 - 15
    assert all(dx <= 0 for dx, _ in dw + ab)


def _lanes(users, lat_h=0.0, left=1, right=1, rng=60.0):
    return react.LaneView(lane_width_m=3.2, lanes_left=left, lanes_right=right, sensing_range_m=rng,
                          hazard_lateral_m=lat_h, road_users=np.asarray(users, dtype=float).reshape(-1, 4))


def test_rule_shifts_into_a_free_adjacent_lane_then_passes():
    planner = react.RulePlanner()
    near = dict(speed_mps=15.0, hazard_ahead_m=40.0, brake_limit_mps2=7.0, t_h_s=0.0)
    # hazard in the ego's lane; a car beside on the left (s = 10 m, lateral 3.2 m): shift right
    lv = _lanes([(10.0, 3.2, 15.0, 4.6), (40.0, 0.0, 0.0, 4.6)])
    dw = planner.residuals(CTX, react.QueryState(**near, lanes=lv))
    assert all(dy == pytest.approx(-3.2) for _, dy in dw) and dw[1][0] < 0  # right, still ready to stop
    assert planner.reason == "right free shift stop"
    # both adjacent lanes taken: no shift, stop short
    lv = _lanes([(10.0, 3.2, 15.0, 4.6), (-20.0, -3.2, 15.0, 4.6)])
    dw = planner.residuals(CTX, react.QueryState(**near, lanes=lv))
    assert all(dy == 0.0 for _, dy in dw) and planner.reason == "in reach stop"
    # no lane on either side: stop short
    dw = planner.residuals(CTX, react.QueryState(**near, lanes=_lanes([], left=0, right=0)))
    assert all(dy == 0.0 for _, dy in dw)
    # after the shift the hazard is beside (left), in sensor range, and the ego's lane is clear: pass
    assert planner.residuals(CTX, react.QueryState(**near, lanes=_lanes([(40.0, 3.2, 0.0, 4.6)], lat_h=3.2, left=1, right=0))) is None
    assert planner.reason == "beside lane clear keep"
    # ... but not with a stopped car in the ego's lane, nor beyond sensor range, nor two lanes off
    for lv in (_lanes([(30.0, 0.1, 0.0, 4.6)], lat_h=3.2), _lanes([], lat_h=3.2, rng=50.0), _lanes([], lat_h=9.6)):
        assert planner.residuals(CTX, react.QueryState(**near, lanes=lv)) is not None
    # a predicted crossing conflict (t_h > 0) beside the lane still means stopping short, never passing
    predicted = dict(near, t_h_s=1.5)
    dw = planner.residuals(CTX, react.QueryState(**predicted, lanes=_lanes([], lat_h=3.2, left=1, right=0)))
    assert dw is not None and all(dy == 0.0 for _, dy in dw) and planner.reason == "in reach stop"


def test_crr_and_paired_comparison():
    assert metrics.crr(0.5, 0.1) == pytest.approx(0.8)
    assert metrics.crr(0.0, 0.0) is None
    def row(seed, collided, progress=100.0):
        return {"seed": str(seed), "ego_id": "ego0", "status": "ok", "collided": str(collided),
                "travel_time_s": "", "progress_m": str(progress)}
    base = [row(s, 1 if s < 5 else 0) for s in range(10)]
    react_rows = [row(s, 1 if s == 0 else 0, 90.0) for s in range(10)]
    p = metrics.paired(react_rows, base)
    assert p["baseline_collision_rate"] == 0.5 and p["collision_rate"] == 0.1
    assert p["crr"] == pytest.approx(0.8)
    lo, hi = p["crr_ci95"]
    assert 0.0 <= lo <= 0.8 <= hi <= 1.0
    assert p["discordant_pairs"] == [0, 4] and p["mcnemar_p"] == pytest.approx(0.125)  # 2 * (1/2)^4
    assert p["travel_time_cost"] == pytest.approx(100.0 / 90.0 - 1.0, abs=1e-4)   # 5 pairs without collisions


def test_history_sampling():
    h = react.History()
    for k in range(40):
        h.add(0.1 * k, k * 1.0, 0.0, 0.0, 10.0)
    rows = h.sampled(3.9)
    assert [round(r[0], 1) for r in rows] == [1.9, 2.4, 2.9, 3.4, 3.9]
