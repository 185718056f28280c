"""REACT data structuring (``vehicle/react/backends.py``): ``build_context`` (hazards, waypoints,
history and nominal plan in the ego frame, checked against hand-computed values), ``History``
(rows every HISTORY_DT_S over HISTORY_S) and ``lane_view`` (hazard and road users projected on
the ego's path)."""
import math

import numpy as np
import pytest

from react_cosim.vehicle.react.backends import HISTORY_DT_S, HISTORY_S, N_WAYPOINTS, WAYPOINT_SPACING_M, History, build_context, lane_view
from react_cosim.wire.messages import Sensor
from react_cosim.wire.rows import VISIBLE_FIELDS, make_row

T0 = 10.0
EGO = {"x_m": 10.0, "y_m": 5.0, "yaw_rad": math.pi / 2, "speed_mps": 8.0, "accel_mps2": 0.0, "length_m": 4.5,
       "width_m": 1.8, "lane_id": "e0_0", "lane_index": 0, "lane_pos_m": 5.0, "speed_limit_mps": 13.9,
       "lanes_left": 1}


def sensor(path_len=100.0):
    """Ego at (10, 5) heading north (+y); path straight north from it."""
    return Sensor(ego_id="ego0", seed=0, step=100, t_s=T0, ego=dict(EGO), path=[[10.0, 5.0], [10.0, 5.0 + path_len]],
                  visible=[], tls=None, limits=[], alerts=(), route_index=0, route_pos_m=5.0)


def driven_history(t_from=7.0, t_to=T0, v=8.0):
    h = History()
    for k in range(int(round(t_from / 0.1)), int(round(t_to / 0.1)) + 1):
        t = round(k * 0.1, 6)
        h.add(t, 10.0, 5.0 + v * (t - T0), math.pi / 2, v)
    return h


def hazard(x, y, ref=9.5, t_h=1.0, cause=2):
    return {"event_x_m": x, "event_y_m": y, "reference_time_s": ref, "t_h_s": t_h, "cause": cause}


def test_hazard_in_ego_frame():
    ctx = build_context(sensor(), [(hazard(8.0, 25.0), 18.0)], History(), np.zeros((0, 2)), np.zeros(0))
    (cause, x, y, t_rel, ahead), = ctx.hazards
    # 20 m north and 2 m west of an ego heading north: 20 m ahead, 2 m to its left
    assert (x, y) == pytest.approx((20.0, 2.0))
    assert cause == 2 and ahead == 18.0
    assert t_rel == pytest.approx(9.5 + 1.0 - T0)
    right = build_context(sensor(), [(hazard(13.0, 0.0), 0.0)], History(), np.zeros((0, 2)), np.zeros(0))
    assert right.hazards[0][1:3] == pytest.approx((-5.0, -3.0))  # behind and to the right


def test_ego_state_and_waypoints():
    ctx = build_context(sensor(), [], History(), np.zeros((0, 2)), np.zeros(0))
    assert ctx.speed_mps == 8.0 and ctx.speed_limit_mps == pytest.approx(13.9)
    assert (ctx.lanes_left, ctx.lanes_right) == (1, 0)
    assert len(ctx.waypoints) == N_WAYPOINTS
    want = [(WAYPOINT_SPACING_M * (i + 1), 0.0) for i in range(N_WAYPOINTS)]
    assert np.allclose(ctx.waypoints, want, atol=1e-9)
    short = build_context(sensor(path_len=35.0), [], History(), np.zeros((0, 2)), np.zeros(0))
    assert np.allclose(short.waypoints, [(10, 0), (20, 0), (30, 0)], atol=1e-9)


def test_nominal_plan_in_ego_frame():
    pts = np.array([[10.0, 9.0], [9.0, 13.0]])
    ctx = build_context(sensor(), [], History(), pts, np.array([10.5, 11.0]))
    assert np.allclose(ctx.nominal, [(0.5, 4.0, 0.0), (1.0, 8.0, 1.0)], atol=1e-9)


def test_history_rows_every_dt_over_history_span():
    h = driven_history()
    assert len(h.rows) == int(round(HISTORY_S / 0.1)) + 1  # older rows dropped
    rows = h.sampled(T0)
    n = int(HISTORY_S / HISTORY_DT_S) + 1
    assert len(rows) == n
    assert np.allclose([r[0] for r in rows], [T0 - HISTORY_S + k * HISTORY_DT_S for k in range(n)])
    ctx = build_context(sensor(), [], h, np.zeros((0, 2)), np.zeros(0))
    t_rel, x, y, v = np.asarray(ctx.history).T
    assert np.allclose(t_rel, np.arange(-HISTORY_S, 1e-9, HISTORY_DT_S))
    assert np.allclose(x, 8.0 * t_rel) and np.allclose(y, 0.0, atol=1e-9) and np.allclose(v, 8.0)


def test_history_gaps_are_skipped_not_filled():
    h = History()
    for t in (8.0, 9.0, 10.0):  # one row a second
        h.add(t, 0.0, 0.0, 0.0, 1.0)
    assert [r[0] for r in h.sampled(10.0)] == [8.0, 9.0, 10.0]
    assert History().sampled(10.0) == []


def test_lane_view_projects_road_user_beside_path():
    path = np.array([[0.0, 0.0], [100.0, 0.0]])
    car = make_row(VISIBLE_FIELDS, ("v1", 30.0, -3.5, 0.0, 4.5, 1.8, 7.0))
    lv = lane_view(path, (40.0, 3.2), 40.0, [car], 3.2, 1, 1, 120.0)
    assert lv.hazard_lateral_m == pytest.approx(3.2)
    assert lv.road_users.shape == (1, 4)
    assert lv.road_users[0] == pytest.approx([30.0, -3.5, 7.0, 4.5])  # (s, lateral right -, speed, length)
    assert (lv.lane_width_m, lv.lanes_left, lv.lanes_right, lv.sensing_range_m) == (3.2, 1, 1, 120.0)


def test_lane_view_on_curved_path_and_hazard_beyond_path():
    path = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 40.0]])  # left turn
    car = make_row(VISIBLE_FIELDS, ("v1", 23.0, 10.0, math.pi / 2, 4.0, 1.8, 5.0))
    lv = lane_view(path, (17.0, 30.0), 50.0, [car], 3.0, 0, 1, 100.0)
    assert lv.hazard_lateral_m is not None and lv.hazard_lateral_m == pytest.approx(3.0)  # west of a north leg: left
    assert lv.road_users[0] == pytest.approx([30.0, -3.0, 5.0, 4.0])
    far = lane_view(path, (17.0, 30.0), 61.0, [], 3.0, 0, 1, 100.0)  # 61 m ahead > 60 m path
    assert far.hazard_lateral_m is None
    assert far.road_users.shape == (0, 4)
