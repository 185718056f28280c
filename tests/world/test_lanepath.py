"""Lane centre lines ahead (``react_cosim/world/lanepath.py``): ``lane_chain`` joins a lane, the
internal junction lanes and the next lanes of hand-built links; ``sample_ahead`` samples it at
exact arc lengths (default ~2 m spacing, or a fixed number of points)."""
import numpy as np
import pytest

from react_cosim.world.lanepath import lane_chain, sample_ahead
from react_cosim.world.network import Link

SHAPES = {
    "a_0": [(0.0, 0.0), (10.0, 0.0)],
    ":j_0": [(10.0, 0.0), (13.0, 4.0)],          # 5 m internal lane
    "b_0": [(13.0, 4.0), (13.0, 24.0)],
    "c_0": [(13.0, 24.0), (13.0, 30.0), (13.0, 44.0)],
}


def shape(lane_id):
    return SHAPES[lane_id]


def link(to_lane, via=""):
    """A link to ``to_lane`` through the internal lane ``via`` (as the adapter returns it)."""
    return Link(to_lane, True, True, True, via, "G", "s", 5.0)


def test_chain_without_links_is_the_lane():
    got = lane_chain(shape, "a_0", [])
    assert got.shape == (2, 2) and got.dtype == float
    assert np.array_equal(got, [[0.0, 0.0], [10.0, 0.0]])


def test_chain_through_internal_lane_then_plain_link():
    got = lane_chain(shape, "a_0", [link("b_0", ":j_0"), link("c_0")])
    # shared end points are not repeated
    assert np.array_equal(got, [[0, 0], [10, 0], [13, 4], [13, 24], [13, 30], [13, 44]])


def test_chain_looks_up_only_the_lanes_it_needs():
    asked = []

    def spy(lane_id):
        asked.append(lane_id)
        return SHAPES[lane_id]

    lane_chain(spy, "a_0", [link("b_0", ":j_0"), link("c_0", "")])
    assert asked == ["a_0", ":j_0", "b_0", "c_0"]


POLY = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 20.0]])  # 30 m, turns left at 10 m


def test_sample_every_two_metres_round_the_corner():
    pts = sample_ahead(POLY, 4.0, 10.0)
    assert np.allclose(pts, [[4, 0], [6, 0], [8, 0], [10, 0], [10, 2], [10, 4]])
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.allclose(steps, 2.0)


def test_sample_spacing_stretches_to_cover_the_distance():
    pts = sample_ahead(POLY, 0.0, 5.0)  # 5 m cannot be split in 2 m steps: 3 points 2.5 m apart
    assert np.allclose(pts, [[0, 0], [2.5, 0], [5, 0]])


def test_sample_stops_at_the_end_of_the_polyline():
    pts = sample_ahead(POLY, 25.0, 50.0)
    assert np.allclose(pts, [[10, 15], [10, 17.5], [10, 20]])
    assert np.allclose(pts[-1], POLY[-1])


def test_sample_fixed_number_of_points():
    pts = sample_ahead(POLY, 0.0, 30.0, n_points=4)
    assert np.allclose(pts, [[0, 0], [10, 0], [10, 10], [10, 20]])
    pts = sample_ahead(POLY, 2.0, 6.0, n_points=7)
    assert pts.shape == (7, 2) and np.allclose(pts[:, 0], np.arange(2.0, 9.0))


def test_sample_at_the_very_end_still_gives_two_points():
    pts = sample_ahead(POLY, 30.0, 10.0)
    assert pts.shape == (2, 2)
    assert np.allclose(pts[0], [10, 20])
    assert np.linalg.norm(pts[1] - pts[0]) == pytest.approx(0.1)  # a stub continuing the last segment


def test_sample_chain_end_to_end():
    poly = lane_chain(shape, "a_0", [link("b_0", ":j_0")])  # 10 + 5 + 20 = 35 m
    pts = sample_ahead(poly, 8.0, 4.0)  # 8 m .. 12 m: across the junction's start
    assert np.allclose(pts, [[8, 0], [10, 0], [10.0 + 0.6 * 2, 0.8 * 2]])
