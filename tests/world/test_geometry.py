"""Geometry kernels against hand-placed boxes."""
import math

import numpy as np
import pytest

from react_cosim.world import geometry as g


def test_box_corners_axis_aligned():
    c = g.box_corners(np.array([[10.0, 5.0, 0.0, 4.0, 2.0]]))[0]
    assert np.allclose(c, [[12, 6], [12, 4], [8, 4], [8, 6]])


def test_sumo_angle_and_front_to_centre():
    yaw = g.sumo_angle_to_yaw(90.0)  # SUMO 90 deg = heading east
    assert yaw == pytest.approx(0.0)
    assert g.front_to_center(10.0, 0.0, yaw, 4.0) == pytest.approx((8.0, 0.0))
    assert g.sumo_angle_to_yaw(0.0) == pytest.approx(math.pi / 2)


def test_truck_hides_car_behind_it_but_not_beside_it():
    eye = np.array([-20.0, 0.0])  # 29 m behind the truck's rear
    truck = [15.0, 0.0, 0.0, 12.0, 2.5]
    hidden = [40.0, 0.0, 0.0, 4.6, 1.8]
    beside = [40.0, 3.5, 0.0, 4.6, 1.8]
    far = [120.0, 3.5, 0.0, 4.6, 1.8]
    vis = g.visible_targets(eye, np.array([truck, hidden, beside, far]), range_m=80.0)
    assert vis.tolist() == [True, False, True, False]


def test_building_blocks_line_of_sight():
    eye = np.array([0.0, 0.0])
    car = np.array([[20.0, 20.0, 0.0, 4.6, 1.8]])
    building = g.polygon_edges(np.array([[3.0, 8.0], [15.0, 8.0], [15.0, 18.0], [3.0, 18.0]]))
    assert g.visible_targets(eye, car, 80.0).tolist() == [True]
    assert g.visible_targets(eye, car, 80.0, building).tolist() == [False]


def test_box_clearance_hand_values():
    a = np.array([0.0, 0.0, 0.0, 4.0, 2.0])
    others = np.array([[10.0, 0.0, 0.0, 4.0, 2.0],    # 10 - 2 - 2 = 6 m ahead
                       [0.0, 5.0, 0.0, 4.0, 2.0],     # 5 - 1 - 1 = 3 m beside
                       [3.0, 0.0, 0.0, 4.0, 2.0],     # overlapping
                       [4.0, 4.0, 0.0, 2.0, 2.0]])    # corner (2,1) to corner (3,3): sqrt(5)
    d = g.box_clearance(a, others)
    assert d == pytest.approx([6.0, 3.0, 0.0, math.sqrt(5.0)])


def test_polyline_projection_and_points():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    s, lat = g.polyline_project(path, np.array([[5.0, 1.0], [11.0, 5.0], [-2.0, 0.0]]))
    assert s == pytest.approx([5.0, 15.0, -2.0])
    assert lat == pytest.approx([1.0, -1.0, 0.0])
    assert g.polyline_point_at(path, [15.0]) == pytest.approx(np.array([[10.0, 5.0]]))


def test_first_crossing():
    a = np.array([[0.0, 0.0], [20.0, 0.0]])
    b = np.array([[10.0, -10.0], [10.0, 10.0]])
    assert g.first_crossing(a, b) == pytest.approx((10.0, 10.0))
    assert g.first_crossing(a, b + [0, 50]) is None


def test_row_norms_are_numpys_norms_bit_for_bit():
    rng = np.random.default_rng(5)
    for shape in [(0, 2), (1, 2), (7, 2), (3, 4, 2), (5, 3)]:
        for scale in (1e-6, 1.0, 1e6):
            v = rng.normal(0.0, scale, shape)
            assert g.row_norms(v).tobytes() == np.linalg.norm(v, axis=-1).tobytes()
    assert g.row_norms(np.array([[np.inf, 0.0], [np.nan, 1.0]])).tolist()[0] == math.inf
    assert math.isnan(g.row_norms(np.array([[np.nan, 1.0]]))[0])
    with pytest.raises(np.exceptions.AxisError):  # a 1-D "polyline" is refused, as by np.linalg.norm(axis=1)
        g.polyline_lengths(np.array([0.0, 3.0, 7.0]))


# Local frames: the one home of the rotations written out before in the prompt, the RSU detector,
# the offline metrics, the DENM codec, the V2X footprint check and RTF; bit for bit the old formulas.

def _cases(n=400):
    rng = np.random.default_rng(3)
    pts = rng.uniform(-500, 500, (n, 4)).tolist()
    yaws = rng.uniform(-2 * math.pi, 2 * math.pi, n).tolist()
    # exact cases: origin on the point (zero offsets), axis-aligned headings
    pts += [[1.0, 2.0, 1.0, 2.0], [0.0, 0.0, 0.0, 0.0], [3.0, -4.0, 0.0, 0.0]] * 3
    yaws += [0.0] * 3 + [math.pi / 2] * 3 + [math.pi] * 3
    return list(zip(pts, yaws))


def test_to_local_and_back_are_the_old_ego_frame_formulas_bit_for_bit():
    for (x, y, ox, oy), yaw in _cases():
        dx, dy = x - ox, y - oy
        c, s = math.cos(yaw), math.sin(yaw)
        assert g.to_local(x, y, ox, oy, yaw) == (dx * c + dy * s, -dx * s + dy * c)
        assert g.from_local(x, y, ox, oy, yaw) == (ox + x * c - y * s, oy + x * s + y * c)


def test_to_local_right_is_the_old_rsu_frame_bit_for_bit():
    for (x, y, ox, oy), yaw in _cases():
        dx, dy = x - ox, y - oy
        c, s = math.cos(yaw), math.sin(yaw)
        got = g.to_local_right(x, y, ox, oy, yaw)
        want = (dx * c + dy * s, dx * s - dy * c)
        assert got == want and [math.copysign(1, v) for v in got] == [math.copysign(1, v) for v in want]


def test_array_rotations_are_the_old_formulas_bit_for_bit():
    rng = np.random.default_rng(4)
    dx, dy = rng.uniform(-80, 80, (2, 50, 60))
    c, s = math.cos(0.7), math.sin(0.7)
    lon, lat = g.rotate_into(dx, dy, c, s)
    assert np.array_equal(lon, dx * c + dy * s) and np.array_equal(lat, -dx * s + dy * c)
    d = rng.uniform(-5, 5, (6, 2))
    out = np.stack(g.rotate_out(d[:, 0], d[:, 1], c, s), 1)
    assert np.array_equal(out, np.stack([d[:, 0] * c - d[:, 1] * s, d[:, 0] * s + d[:, 1] * c], 1))


def test_box_corners_are_the_old_formula_bit_for_bit():
    rng = np.random.default_rng(5)
    boxes = np.column_stack([rng.uniform(-300, 300, (40, 2)), rng.uniform(-4, 4, 40), rng.uniform(3, 12, 40),
                             rng.uniform(1.5, 2.6, 40)])
    c, s = np.cos(boxes[:, 2:3]), np.sin(boxes[:, 2:3])
    f = np.array([[0.5, 0.5, -0.5, -0.5]]) * boxes[:, 3:4]
    left = np.array([[0.5, -0.5, -0.5, 0.5]]) * boxes[:, 4:5]
    got = g.box_corners(boxes)
    assert np.array_equal(got[:, :, 0], boxes[:, 0:1] + f * c - left * s)
    assert np.array_equal(got[:, :, 1], boxes[:, 1:2] + f * s + left * c)
