"""Nominal AD stack (``vehicle/nominal.py``): leader selection on the path (``find_leader``), the
IDM acceleration against hand-computed values (``idm_accel``) and ``NominalStack.plan`` on a
hand-built ``sensor`` message (free road, stopped leader ahead)."""
import math

import numpy as np
import pytest

from react_cosim.vehicle.nominal import NominalStack, StackConfig, find_leader, idm_accel
from react_cosim.wire.messages import Sensor
from react_cosim.wire.rows import VISIBLE_FIELDS, make_row

CFG = StackConfig(step_length_s=0.1, desired_speed_mps=None, time_headway_s=1.5, min_gap_m=2.5,
                  max_accel_mps2=2.0, comfort_decel_mps2=3.0, horizon_s=3.0, reaction_time_s=0.0,
                  brake_limit_mps2=6.0, accel_noise_std_mps2=0.0, seed=0)
EGO_LEN = 4.5


def vis(vid, x, y, yaw=0.0, length=4.0, width=2.0, speed=0.0):
    return make_row(VISIBLE_FIELDS, (vid, x, y, yaw, length, width, speed))


def sensor(visible=(), speed=10.0, limit=15.0, path=None):
    """Ego centre at the origin heading +x; the path starts at its front bumper."""
    ego = {"x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0, "speed_mps": speed, "accel_mps2": 0.0, "length_m": EGO_LEN,
           "width_m": 2.0, "lane_id": "e0_0", "lane_index": 0, "lane_pos_m": 50.0, "speed_limit_mps": limit}
    if path is None:
        path = [[EGO_LEN / 2, 0.0], [200.0, 0.0]]
    return Sensor(ego_id="ego0", seed=0, step=100, t_s=10.0, ego=ego, path=path, visible=list(visible), tls=None, limits=[],
                  alerts=(), route_index=0, route_pos_m=50.0)


def test_find_leader_nearest_on_path_ignores_beside_and_behind():
    s = sensor([vis("far", 60.0, 0.0), vis("beside", 20.0, 4.0), vis("behind", -10.0, 0.0),
                vis("near", 30.0, 0.5, yaw=0.5, speed=10.0)])
    path = np.asarray(s.path)
    gap, v_along, vid = find_leader(s, path)
    assert vid == "near"
    # rear bumper at 30 - 2 = 28 m from the origin, 28 - 2.25 m along the path from the front bumper
    assert gap == pytest.approx(28.0 - EGO_LEN / 2)
    assert v_along == pytest.approx(10.0 * math.cos(0.5))


def test_find_leader_lateral_threshold_and_empty():
    path = np.array([[0.0, 0.0], [100.0, 0.0]])
    # half the two widths (1 + 1) + 0.3 m: 2.2 m off the path counts, 2.4 m does not
    assert find_leader(sensor([vis("a", 20.0, 2.2)]), path)[2] == "a"
    assert find_leader(sensor([vis("a", 20.0, 2.4)]), path) is None
    assert find_leader(sensor([]), path) is None
    assert find_leader(sensor([vis("past_end", 103.0, 0.0)]), path) is None  # rear beyond the path's end


def test_find_leader_overlapping_front_bumper_has_zero_gap():
    path = np.array([[0.0, 0.0], [100.0, 0.0]])
    gap, _, vid = find_leader(sensor([vis("cut_in", 1.0, 0.0)]), path)  # rear at -1 m, front at +3 m
    assert vid == "cut_in" and gap == 0.0


def test_find_leader_projects_speed_on_curved_path():
    path = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 40.0]])  # turns left by 90 degrees
    north = vis("n", 20.0, 10.0, yaw=math.pi / 2, speed=8.0)
    gap, v_along, _ = find_leader(sensor([north]), path)
    assert gap == pytest.approx(28.0)        # s = 30 at the centre, minus half its length
    assert v_along == pytest.approx(8.0)     # heading along the path's second leg
    crossing = vis("x", 20.0, 10.0, yaw=0.0, speed=8.0)
    assert find_leader(sensor([crossing]), path)[1] == pytest.approx(0.0, abs=1e-9)


def test_idm_free_road():
    assert idm_accel(10.0, 20.0, None, 0.0, CFG) == pytest.approx(2.0 * (1 - 0.5 ** 4))
    assert idm_accel(0.0, 20.0, None, 0.0, CFG) == pytest.approx(2.0)
    assert idm_accel(20.0, 20.0, None, 0.0, CFG) == pytest.approx(0.0)
    assert idm_accel(24.0, 20.0, None, 0.0, CFG) < 0.0  # above the desired speed it slows down


def test_idm_hand_computed_with_leader():
    # v = 10, v0 = 20, s = 30, leader at 5 m/s: s* = 2.5 + 15 + 10 * 5 / (2 sqrt(6)) = 27.7062
    s_star = 2.5 + 15.0 + 50.0 / (2.0 * math.sqrt(6.0))
    assert s_star == pytest.approx(27.7062, abs=1e-4)
    expected = 2.0 * (0.9375 - (s_star / 30.0) ** 2)
    assert idm_accel(10.0, 20.0, 30.0, 5.0, CFG) == pytest.approx(expected)
    assert expected == pytest.approx(0.16912, abs=1e-4)
    # a faster leader far ahead: the interaction term only has the minimum gap, s* = 2.5
    assert idm_accel(0.0, 20.0, 50.0, 10.0, CFG) == pytest.approx(2.0 * (1.0 - (2.5 / 50.0) ** 2))


def test_idm_stopped_leader_close_ahead_brakes_hard():
    a = idm_accel(15.0, 20.0, 10.0, 0.0, CFG)
    s_star = 2.5 + 22.5 + 225.0 / (2.0 * math.sqrt(6.0))
    assert a == pytest.approx(2.0 * (1 - 0.75 ** 4 - (s_star / 10.0) ** 2))
    assert a < -30.0
    assert idm_accel(15.0, 20.0, 60.0, 0.0, CFG) > a  # farther away: milder


def test_plan_free_road_waypoints():
    wps = NominalStack(CFG).plan(sensor())
    arr = np.asarray(wps)
    assert arr.shape[1] == 4 and len(arr) >= 2
    assert np.all(np.diff(arr[:, 0]) > 0)
    assert arr[0, 0] == pytest.approx(10.1) and arr[-1, 0] == pytest.approx(10.0 + CFG.horizon_s)
    a = 2.0 * (1.0 - (10.0 / (1.15 * 15.0)) ** 4)  # IDM free road towards v0 = 1.15 x the limit
    assert arr[0, 3] == pytest.approx(10.0 + a * CFG.step_length_s)
    dv = np.diff(arr[:, 3]) / np.diff(arr[:, 0])
    assert np.all(dv <= CFG.max_accel_mps2 + 1e-9) and np.all(dv >= -CFG.brake_limit_mps2 - 1e-9)
    assert np.all(arr[:, 3] >= 0.0)
    assert np.all(np.diff(arr[:, 1]) > 0) and np.allclose(arr[:, 2], 0.0)  # box centres along the path
    assert arr[0, 1] == pytest.approx(arr[0, 3] * CFG.step_length_s)


def test_plan_stopped_leader_ahead_slows_down():
    leader = vis("stopped", EGO_LEN / 2 + 15.0 + 2.0, 0.0)  # rear bumper 15 m ahead of the front bumper
    arr = np.asarray(NominalStack(CFG).plan(sensor([leader])))
    free = np.asarray(NominalStack(CFG).plan(sensor()))
    assert np.all(np.diff(arr[:, 3]) <= 1e-9)
    assert arr[0, 3] == pytest.approx(10.0 - CFG.brake_limit_mps2 * CFG.step_length_s)  # clipped to the limit
    assert arr[-1, 3] < 1.0 and np.all(arr[:, 3] < free[:, 3])
    assert arr[-1, 1] + EGO_LEN / 2 < EGO_LEN / 2 + 15.0  # the planned front bumper stays short of the leader


def test_scalar_clip_is_numpys_clip():
    from react_cosim.vehicle.nominal import _clip

    for x in (-9.0, -3.0, -0.0, 0.0, 0.4, 2.0, 5.5, math.inf, -math.inf, np.float64(1.25), 3):
        assert repr(_clip(x, -3.0, 2.0)) == repr(float(np.clip(x, -3.0, 2.0)))
    assert math.isnan(_clip(math.nan, -3.0, 2.0)) and math.isnan(float(np.clip(math.nan, -3.0, 2.0)))
    for x in (-1.0, -0.0, 0.0, 1.0):  # a brake limit of 0 gives the bound -0.0
        assert repr(_clip(x, -0.0, 0.0)) == repr(float(np.clip(x, -0.0, 0.0)))
