"""The privileged bound planners (``react_cosim.vehicle.react.bound``) on hand-placed roads: a
straight path along +x from the ego's front bumper at the origin, lanes 3.2 m wide."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from react_cosim.vehicle import planners
from react_cosim.vehicle.react import bound
from react_cosim.vehicle.react import bound_predict as bp
from react_cosim.vehicle.react.backends import LaneView, QueryState
from react_cosim.vehicle.react.prompt import Context
from react_cosim.world import geometry

LANE_M = 3.2
EGO_L, EGO_W = 4.6, 1.8


def _path(length_m=400.0, y_m=0.0):
    return [[float(x), y_m] for x in np.arange(0.0, length_m + 1e-9, 2.0)]


def _ctx(v_mps):
    """The nominal plan at constant speed (the residual times 0.5 .. 3 s)."""
    return Context(hazards=(), waypoints=(), history=(), nominal=tuple((0.5 * j, v_mps * 0.5 * j, 0.0) for j in range(1, 7)),
                   speed_mps=v_mps, speed_limit_mps=30.0)


def _row(x, y, speed=0.0, yaw=0.0, vid="v"):
    return {"id": vid, "x_m": x, "y_m": y, "yaw_rad": yaw, "length_m": 4.6, "width_m": 1.8, "speed_mps": speed}


def _state(v_mps, hazards, others=(), left=0, right=0, courses=None):
    priv = {"path": _path(), "hazards": list(hazards), "road_users": list(others), "incidents": [],
            "hazard_paths": courses if courses is not None else [[] for _ in hazards]}
    lv = LaneView(LANE_M, left, right, 80.0, None, np.zeros((0, 4)))
    return QueryState(speed_mps=v_mps, hazard_ahead_m=math.inf, brake_limit_mps2=7.5, t_h_s=0.0, lanes=lv,
                      privileged=priv, ego_box=(-0.5 * EGO_L, 0.0, 0.0, EGO_L, EGO_W))


def _answer(planner_name, v, *args, **kw):
    p = bound.BoundPlanner(planner_name)
    return p, p.residuals(_ctx(v), _state(v, *args, **kw))


def test_both_bounds_are_registered_planners_with_zero_latency():
    for name in ("oracle", "alert_oracle"):
        from react_cosim.scenario.settings import PlannerSettings

        b = planners.make_backend(PlannerSettings(name=name))
        assert b.name == name and b.latency_s == 0.0 and b.privileged


def test_without_a_hazard_the_nominal_plan_is_kept():
    p, dw = _answer("oracle", 20.0, [], [_row(60.0, 0.0, 20.0)])
    assert dw is None and p.reason == "no hazard keep"


def test_a_far_wreck_keeps_the_nominal_plan_until_it_is_in_reach():
    _, far = _answer("oracle", 20.0, [_row(350.0, 0.0)])          # 17 s away
    assert far is None
    p, near = _answer("oracle", 20.0, [_row(120.0, 0.0)])         # 6 s away: stop short of it
    assert near is not None and all(dy == 0.0 for _, dy in near) and near[-1][0] < -1.0
    assert p.reason.startswith("stay in lane brake")


def test_the_stop_ends_short_of_the_wreck():
    c, _ = bound.plan(bound.World.from_privileged(_state(20.0, [_row(120.0, 0.0)]).privileged),
                      bound.Ego(np.array([-2.3, 0.0, 0.0, EGO_L, EGO_W]), 20.0, LANE_M, 0, 0, 7.5), _ctx(20.0))
    assert c is not None and c.side == 0
    stop_m = 20.0 ** 2 / (2.0 * c.decel_mps2)
    assert stop_m <= 120.0 - 2.3 - 0.3  # the front bumper stops before the wreck's rear
    assert c.decel_mps2 < 2.5            # ... gently, since the bound knew it early


def test_a_free_lane_beside_is_taken_when_a_stop_is_no_longer_gentle():
    p, dw = _answer("oracle", 25.0, [_row(70.0, 0.0)], left=1)    # 2.8 s away: a stop needs ~4.9 m/s^2
    assert dw is not None and all(dy == pytest.approx(LANE_M) for _, dy in dw)
    assert p.reason.startswith("shift left")


def test_a_busy_lane_beside_is_not_taken():
    busy = [_row(x, LANE_M, 25.0, vid=f"b{x}") for x in (-20.0, 5.0, 30.0)]
    p, dw = _answer("oracle", 25.0, [_row(70.0, 0.0)], busy, left=1)
    assert dw is not None and all(dy == 0.0 for _, dy in dw) and p.reason.startswith("stay in lane brake")


def test_a_close_follower_makes_the_lane_change_the_answer():
    """Braking hard in the lane would get the ego struck by a car 6 m behind; the free lane avoids both."""
    follower = [_row(-4.6 - 6.0 - 2.3, 0.0, 25.0, vid="f")]
    p, dw = _answer("oracle", 25.0, [_row(45.0, 0.0)], follower, left=1)
    assert dw is not None and dw[0][1] == pytest.approx(LANE_M), p.reason


def test_a_wreck_in_the_lane_beside_needs_no_brake():
    p, dw = _answer("oracle", 25.0, [_row(60.0, LANE_M)], left=1)
    assert dw is None and p.reason == "hazard clear keep"


def test_alert_oracle_knows_an_incident_only_once_an_accepted_alert_tells_of_it():
    """Two incidents; an alert about the first tells nothing of the second, nor of a wreck far
    from it; a wreck of a later collision beside a known incident is known with it."""
    priv = {"path": _path(), "road_users": [_row(30.0, 0.0, 20.0, vid="car")],
            "incidents": [{"id": "a", "type": "stalled_vehicle", "trigger_t_s": 1.0, "vehicles": ["wa"]},
                          {"id": "b", "type": "rear_end", "trigger_t_s": 2.0, "vehicles": ["wb1", "wb2"]}],
            "hazards": [_row(100.0, 0.0, vid="wa"), _row(500.0, 0.0, vid="wb1"), _row(505.0, 0.0, vid="wb2"),
                        _row(110.0, 3.2, vid="later"), _row(300.0, 0.0, vid="far")],
            "hazard_paths": [[], [], [], [], []]}
    known: set = set()
    nothing = bound.known_part(priv, [], known)
    assert not known and nothing["hazards"] == [] and nothing["incidents"] == [] and nothing["road_users"] == priv["road_users"]
    first = bound.known_part(priv, [(98.0, 1.0)], known)
    assert known == {"a"} and [h["id"] for h in first["hazards"]] == ["wa", "later"]
    again = bound.known_part(priv, [], known)  # the alert expired: what it told is still known
    assert [h["id"] for h in again["hazards"]] == ["wa", "later"] and len(again["hazard_paths"]) == 2
    both = bound.known_part(priv, [(520.0, 0.0)], known)
    assert known == {"a", "b"} and [h["id"] for h in both["hazards"]] == ["wa", "wb1", "wb2", "later"]


def test_alert_oracle_keeps_the_nominal_plan_while_it_knows_nothing():
    p = bound.BoundPlanner("alert_oracle")
    st = _state(20.0, [_row(100.0, 0.0)])
    told = p.residuals(_ctx(20.0), st)
    st.privileged = bound.known_part(st.privileged, [], set())
    assert p.residuals(_ctx(20.0), st) is None and told is not None


def test_a_striker_on_its_course_across_the_path_is_stopped_for():
    """A car 40 m to the left drives across the ego's path (its course from the sim): at 15 m/s
    both reach x = 40 m in about 2.7 s, so the bound brakes although nothing stands on the path."""
    course = [[40.0, y] for y in np.arange(40.0, -60.0, -2.0)]
    striker = _row(40.0, 40.0 - 2.3, 15.0, yaw=-math.pi / 2, vid="s")
    p, dw = _answer("oracle", 15.0, [striker], courses=[course])
    assert dw is not None and dw[-1][0] < 0.0, p.reason


def test_vehicles_that_meet_stop_there():
    boxes = bp.predict(np.array([[0.0, 0.0, 0.0, 4.6, 1.8, 10.0], [20.0, 0.0, math.pi, 4.6, 1.8, 10.0]]),
                          np.array([0.5, 1.0, 1.5, 2.0, 2.5]))
    bp.freeze_on_contact(boxes)
    assert boxes[0, 0, 0] == 5.0 and boxes[0, 1, 0] == 15.0     # at 0.5 s still apart
    assert (boxes[1:, 0, 0] == 10.0).all() and (boxes[1:, 1, 0] == 10.0).all()  # they meet at 1 s and stay


_box = st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-math.pi, math.pi), st.floats(1, 6), st.floats(1, 3))


@settings(max_examples=200, deadline=None)
@given(_box, _box)
def test_the_overlap_test_agrees_with_the_exact_gap(a, b):
    gap = float(geometry.box_clearance(np.array(a), np.array([b]))[0])
    hit = bool(bp.overlaps(np.array([a]), np.array([[b]]), 0.0)[0, 0])
    if gap > 1e-6:
        assert not hit
    elif gap == 0.0:
        assert hit
