"""The centre line a vehicle will drive along: its lane, then the next junction and lanes. Pure.

``links`` are rows as TraCI's ``vehicle.getNextLinks`` returns them (approached lane at index 0,
internal junction lane at index 4); ``lane_shape`` maps a lane id to its (x, y) points.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from react_cosim.world import geometry
from react_cosim.world.network import Link


def lane_chain(lane_shape: Callable[[str], Sequence[Sequence[float]]], lane_id: str, links: Sequence[Link]) -> np.ndarray:
    """(P, 2) polyline: the lane's shape followed by each link's internal lane and next lane."""
    pts = list(lane_shape(lane_id))
    for link in links:
        if link.via_lane_id:
            pts.extend(lane_shape(link.via_lane_id)[1:])
        pts.extend(lane_shape(link.lane_id)[1:])
    return np.asarray(pts, dtype=float)


def sample_ahead(poly: np.ndarray, lane_pos_m: float, ahead_m: float, n_points: int | None = None,
                 cum_m: np.ndarray | None = None) -> np.ndarray:
    """Points (K, 2) along ``poly`` from arc length ``lane_pos_m`` for up to ``ahead_m`` metres.

    Every ~2 m by default, or exactly ``n_points`` points. ``cum_m``: the polyline's cumulative
    lengths (``geometry.polyline_lengths``) when the caller keeps them.
    """
    cum = geometry.polyline_lengths(poly) if cum_m is None else cum_m
    end = min(cum[-1], lane_pos_m + ahead_m)
    if n_points is not None:
        s = np.linspace(lane_pos_m, end, n_points)
    else:
        n = max(2, int((end - lane_pos_m) / 2.0) + 1)
        s = np.linspace(lane_pos_m, max(end, lane_pos_m + 0.1), n)
    return geometry.polyline_point_at(poly, s, cum)
