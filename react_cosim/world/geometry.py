"""Planar geometry in the map frame (metres, radians counter-clockwise from +x). Pure numpy.

Shapes: ``boxes`` arrays are (N, 5) rows ``[cx_m, cy_m, yaw_rad, length_m, width_m]``; corners
are (N, 4, 2); segments are (S, 2, 2) ``[[x0, y0], [x1, y1]]``; polylines are (P, 2).
"""
from __future__ import annotations

import math
from typing import Union, overload

import numpy as np
import numpy.typing as npt

from react_cosim.world.spatial import SegmentGrid


def row_norms(v: np.ndarray, axis: int = -1) -> np.ndarray:
    """Euclidean norms over ``axis`` of a real floating array: (..., D) -> (...). The same sums and
    square roots as ``np.linalg.norm(v, axis=axis)`` (bit for bit), without its dispatch overhead
    (an integer array would be squared in its own type: convert it first)."""
    out: np.ndarray = np.sqrt(np.add.reduce(v * v, axis=axis))
    return out


def sumo_angle_to_yaw(angle_deg: float) -> float:
    """SUMO's angle (degrees, clockwise from north) to yaw (radians, counter-clockwise from +x)."""
    return math.radians(90.0 - angle_deg)


def front_to_center(x_m: float, y_m: float, yaw_rad: float, length_m: float) -> tuple[float, float]:
    """SUMO reports the front bumper; return the box centre half a length behind it."""
    return x_m - 0.5 * length_m * math.cos(yaw_rad), y_m - 0.5 * length_m * math.sin(yaw_rad)


_UNIT_CORNERS = np.array([[0.5, 0.5], [0.5, -0.5], [-0.5, -0.5], [-0.5, 0.5]])  # (forward, left) per unit


Coords = Union[float, np.ndarray]
"""A coordinate, offset, cos or sin: a float, or a numpy array (elementwise, broadcast)."""

# Local frames. A frame has an origin (map frame, m) and a heading yaw (rad, counter-clockwise
# from +x); its x axis points along the heading (forward) and its y axis to the left, unless named
# ``right``. The functions take scalars or numpy arrays of one shape (elementwise); ``c`` and ``s``
# are cos(yaw) and sin(yaw), computed once by the caller for many points. Each one is the single home
# of its expression: the order of the operations is part of the result (floating point), so callers
# get the same values bit for bit as the inline formulas these replaced.

@overload
def rotate_into(dx: float, dy: float, c: float, s: float) -> tuple[float, float]: ...
@overload
def rotate_into(dx: Coords, dy: Coords, c: Coords, s: Coords) -> tuple[Coords, Coords]: ...
def rotate_into(dx: Coords, dy: Coords, c: Coords, s: Coords) -> tuple[Coords, Coords]:
    """Map-frame offsets ``(dx, dy)`` (m) from a frame's origin -> ``(forward, left)`` (m) in the frame
    of heading ``(c, s) = (cos yaw, sin yaw)``: ``(dx c + dy s, -dx s + dy c)``."""
    return dx * c + dy * s, -dx * s + dy * c


@overload
def rotate_out(forward: float, left: float, c: float, s: float) -> tuple[float, float]: ...
@overload
def rotate_out(forward: Coords, left: Coords, c: Coords, s: Coords) -> tuple[Coords, Coords]: ...
def rotate_out(forward: Coords, left: Coords, c: Coords, s: Coords) -> tuple[Coords, Coords]:
    """Frame offsets ``(forward, left)`` (m) -> map-frame offsets ``(dx, dy)`` (m), heading ``(c, s)``:
    ``(f c - l s, f s + l c)``, the inverse rotation of ``rotate_into``."""
    return forward * c - left * s, forward * s + left * c


@overload
def place(forward: float, left: float, origin_x: float, origin_y: float, c: float, s: float) -> tuple[float, float]: ...
@overload
def place(forward: Coords, left: Coords, origin_x: Coords, origin_y: Coords, c: Coords,
          s: Coords) -> tuple[Coords, Coords]: ...
def place(forward: Coords, left: Coords, origin_x: Coords, origin_y: Coords, c: Coords, s: Coords) -> tuple[Coords, Coords]:
    """Frame point ``(forward, left)`` (m) -> map point (m) of the frame at ``(origin_x, origin_y)``
    with heading ``(c, s)``: ``(ox + f c - l s, oy + f s + l c)`` (added left to right)."""
    return origin_x + forward * c - left * s, origin_y + forward * s + left * c


def to_local(x: float, y: float, origin_x: float, origin_y: float, yaw_rad: float) -> tuple[float, float]:
    """Map point ``(x, y)`` (m) -> ``(forward, left)`` (m) in the frame at ``(origin_x, origin_y)``
    with heading ``yaw_rad``."""
    return rotate_into(x - origin_x, y - origin_y, math.cos(yaw_rad), math.sin(yaw_rad))


def from_local(forward: float, left: float, origin_x: float, origin_y: float, yaw_rad: float) -> tuple[float, float]:
    """Frame point ``(forward, left)`` (m) -> map point (m): the inverse of ``to_local``."""
    return place(forward, left, origin_x, origin_y, math.cos(yaw_rad), math.sin(yaw_rad))


def to_local_right(x: float, y: float, origin_x: float, origin_y: float, yaw_rad: float) -> tuple[float, float]:
    """Map point (m) -> ``(forward, right)`` (m): a frame whose y axis points to the *right* of the
    heading (the DENM's RSU frame): ``(dx c + dy s, dx s - dy c)``. Written out rather than as the
    negated ``left`` of ``to_local``, which would give -0.0 where this gives 0.0."""
    dx, dy = x - origin_x, y - origin_y
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return dx * c + dy * s, dx * s - dy * c


def box_corners(boxes: np.ndarray) -> np.ndarray:
    """(N, 5) boxes -> (N, 4, 2) corners in order front-left, front-right, rear-right, rear-left."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 5)
    c, s = np.cos(boxes[:, 2:3]), np.sin(boxes[:, 2:3])           # (N, 1)
    f = _UNIT_CORNERS[None, :, 0] * boxes[:, 3:4]                   # (N, 4) forward offsets
    left = _UNIT_CORNERS[None, :, 1] * boxes[:, 4:5]                # (N, 4) left offsets
    out = np.empty((len(boxes), 4, 2))
    out[:, :, 0], out[:, :, 1] = place(f, left, boxes[:, 0:1], boxes[:, 1:2], c, s)
    return out


_NEXT_CORNER = (1, 2, 3, 0)


def box_edges(corners: np.ndarray) -> np.ndarray:
    """(N, 4, 2) corners -> (N*4, 2, 2) edge segments (box i owns rows 4i..4i+3)."""
    nxt = corners[:, _NEXT_CORNER]  # np.roll(corners, -1, axis=1), without its overhead
    return np.stack([corners, nxt], axis=2).reshape(-1, 2, 2)


def polygon_edges(poly: np.ndarray) -> np.ndarray:
    """(P, 2) closed or open polygon -> (P', 2, 2) edges of the closed ring."""
    poly = np.asarray(poly, dtype=float)
    if len(poly) > 1 and np.allclose(poly[0], poly[-1]):
        poly = poly[:-1]
    return np.stack([poly, np.roll(poly, -1, axis=0)], axis=1)


def segments_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Proper crossing test for every pair: (R, 2, 2) x (S, 2, 2) -> (R, S) bool.

    Segments that only touch at an end point, or are collinear, do not count as crossing.
    """
    p, r = a[:, None, 0, :], (a[:, 1, :] - a[:, 0, :])[:, None, :]
    q, s = b[None, :, 0, :], (b[:, 1, :] - b[:, 0, :])[None, :, :]
    rxs = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    qp = q - p
    t_num = qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]
    u_num = qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = t_num / rxs
        u = u_num / rxs
    eps = 1e-9
    crossed: np.ndarray = (np.abs(rxs) > eps) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)
    return crossed


def visible_targets(eye_xy: np.ndarray, targets: np.ndarray, range_m: float,
                    static_edges: np.ndarray | SegmentGrid | None = None) -> np.ndarray:
    """Which target boxes an observer at ``eye_xy`` sees (range limit + line of sight).

    targets: (N, 5) boxes of every other road user near the observer. A target is visible when it
    lies within ``range_m`` (nearest corner) and at least one ray from the eye to its centre or to
    one of its corners (pulled 10% inwards) crosses no other target's outline and no static edge
    (buildings: (E, 2, 2) edges, or a ``SegmentGrid`` of them, which is asked only for the edges
    near the rays and gives the same answer). Returns (N,) bool.
    """
    n = len(targets)
    if n == 0:
        return np.zeros(0, dtype=bool)
    eye = np.asarray(eye_xy, dtype=float)
    corners = box_corners(targets)
    centres = targets[:, :2]
    dist = np.minimum(row_norms(corners - eye).min(axis=1), row_norms(centres - eye))
    in_range = dist <= range_m
    idx = np.nonzero(in_range)[0]
    out = np.zeros(n, dtype=bool)
    if len(idx) == 0:
        return out
    pts = np.concatenate([centres[idx, None, :], centres[idx, None, :] + 0.9 * (corners[idx] - centres[idx, None, :])], 1)
    k = pts.shape[1]
    rays = np.empty((len(idx) * k, 2, 2))
    rays[:, 0] = eye
    rays[:, 1] = pts.reshape(-1, 2)
    ray_owner = np.repeat(idx, k)
    # blockers: outlines of in-range targets plus anything within range of the eye
    near = np.nonzero(dist <= range_m + 15.0)[0]
    blocked = np.zeros(len(rays), dtype=bool)
    if len(near):
        segs = box_edges(corners[near])
        seg_owner = np.repeat(near, 4)
        hit = segments_cross(rays, segs)
        hit &= ray_owner[:, None] != seg_owner[None, :]
        blocked |= hit.any(axis=1)
    if isinstance(static_edges, SegmentGrid):
        ends = rays.reshape(-1, 2)
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        static_edges = static_edges.near(lo[0], lo[1], hi[0], hi[1])
    if static_edges is not None and len(static_edges):
        blocked |= segments_cross(rays, static_edges).any(axis=1)
    seen = ~blocked.reshape(len(idx), k)
    out[idx] = seen.any(axis=1)
    return out


def _point_segment_dist(pts: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(P, 2) points x (S, 2, 2) segments -> (P, S) distances."""
    a, b = segs[None, :, 0, :], segs[None, :, 1, :]
    ab = b - a
    ap = pts[:, None, :] - a
    denom = np.maximum((ab ** 2).sum(-1), 1e-12)
    t = np.minimum(np.maximum((ap * ab).sum(-1) / denom, 0.0), 1.0)
    proj = a + t[..., None] * ab
    return row_norms(pts[:, None, :] - proj)


def _overlap(ca: np.ndarray, cbs: np.ndarray) -> np.ndarray:
    """Separating-axis test of one box (4, 2) against many (M, 4, 2) -> (M,) bool overlap."""
    m = len(cbs)
    over = np.ones(m, dtype=bool)
    axes = []
    for poly in (np.broadcast_to(ca, cbs.shape), cbs):
        e1 = poly[:, 1] - poly[:, 0]
        e2 = poly[:, 2] - poly[:, 1]
        axes.extend([np.stack([-e1[:, 1], e1[:, 0]], 1), np.stack([-e2[:, 1], e2[:, 0]], 1)])
    for ax in axes:
        pa = np.einsum("mj,kj->mk", ax, ca)
        pb = np.einsum("mj,mkj->mk", ax, cbs)
        sep = (pa.max(1) < pb.min(1)) | (pb.max(1) < pa.min(1))
        over &= ~sep
    return over


def boxes_overlap(a: np.ndarray, b: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
    """Separating-axis test of boxes ``a`` against ``b``, shapes (..., 5) broadcast against each
    other, each box grown by half of ``margin_m`` (m) on every side: (...) bool contact."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ca, sa = np.cos(a[..., 2]), np.sin(a[..., 2])
    cb, sb = np.cos(b[..., 2]), np.sin(b[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    hla, hwa = 0.5 * (a[..., 3] + margin_m), 0.5 * (a[..., 4] + margin_m)
    hlb, hwb = 0.5 * (b[..., 3] + margin_m), 0.5 * (b[..., 4] + margin_m)
    hit = np.ones(np.broadcast_shapes(dx.shape, hla.shape, hlb.shape), dtype=bool)
    for ux, uy in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = hla * np.abs(ux * ca + uy * sa) + hwa * np.abs(-ux * sa + uy * ca)
        rb = hlb * np.abs(ux * cb + uy * sb) + hwb * np.abs(-ux * sb + uy * cb)
        hit &= np.abs(ux * dx + uy * dy) <= ra + rb
    return hit


def box_clearance(box: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Gap (m) between one box (5,) and each of (M, 5) boxes: 0 when they overlap."""
    others = np.asarray(others, dtype=float).reshape(-1, 5)
    if len(others) == 0:
        return np.zeros(0)
    ca = box_corners(box)[0]
    cbs = box_corners(others)
    ea = box_edges(ca[None])
    eb = box_edges(cbs).reshape(len(others), 4, 2, 2)
    d1 = _point_segment_dist(ca, eb.reshape(-1, 2, 2)).reshape(4, len(others), 4).min(axis=(0, 2))
    d2 = _point_segment_dist(cbs.reshape(-1, 2), ea).reshape(len(others), 4, 4).min(axis=(1, 2))
    d: np.ndarray = np.minimum(d1, d2)
    d[_overlap(ca, cbs)] = 0.0
    return d


# --------------------------------------------------------------------------------------------
# polylines (lane centre lines, planned paths)


def polyline_lengths(poly: np.ndarray) -> np.ndarray:
    """(P, 2) -> (P,) cumulative arc length from the first point (m)."""
    poly = np.asarray(poly, dtype=float)
    if len(poly) < 2:
        return np.zeros(len(poly))
    seg = row_norms(poly[1:] - poly[:-1], axis=1)  # a 1-D poly is refused (AxisError), as before
    return np.concatenate([[0.0], np.cumsum(seg)])


def polyline_point_at(poly: npt.ArrayLike, s_m: npt.ArrayLike, cum_m: np.ndarray | None = None) -> np.ndarray:
    """Points (K, 2) at arc lengths ``s_m`` (K,) along ``poly``; extrapolated past both ends.
    ``cum_m``: ``polyline_lengths(poly)`` when the caller has it already."""
    pl = np.asarray(poly, dtype=float)
    s = np.atleast_1d(np.asarray(s_m, dtype=float))
    cum = polyline_lengths(pl) if cum_m is None else cum_m
    if len(pl) < 2 or cum[-1] <= 0:
        return np.repeat(pl[:1], len(s), axis=0)
    i = np.minimum(np.maximum(np.searchsorted(cum, s, side="right") - 1, 0), len(pl) - 2)
    seg_len = np.maximum(cum[i + 1] - cum[i], 1e-9)
    t = (s - cum[i]) / seg_len
    pts: np.ndarray = pl[i] + t[:, None] * (pl[i + 1] - pl[i])
    return pts


def polyline_project(poly: np.ndarray, pts: np.ndarray,
                     cum_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Project points (K, 2) onto ``poly``: arc length s (K,) and signed lateral offset (K,), left +.
    ``cum_m``: ``polyline_lengths(poly)`` when the caller has it already."""
    poly = np.asarray(poly, dtype=float)
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(poly) < 2:
        return np.zeros(len(pts)), row_norms(pts - poly[:1])
    cum = polyline_lengths(poly) if cum_m is None else cum_m
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.maximum((ab ** 2).sum(1), 1e-12)
    ap = pts[:, None, :] - a[None]
    t_raw = (ap * ab[None]).sum(-1) / L2[None]
    t = np.minimum(np.maximum(t_raw, 0.0), 1.0)
    # allow extrapolation on the first and last segment
    t[:, 0] = np.minimum(t_raw[:, 0], np.maximum(t[:, 0], 0.0)) if len(a) > 1 else t_raw[:, 0]
    t[:, -1] = np.maximum(t_raw[:, -1], t[:, -1])
    proj = a[None] + t[..., None] * ab[None]
    d = row_norms(pts[:, None, :] - proj)
    j = np.argmin(d, axis=1)
    k = np.arange(len(pts))
    s = cum[j] + t[k, j] * np.sqrt(L2[j])
    cross = ab[j, 0] * ap[k, j, 1] - ab[j, 1] * ap[k, j, 0]
    lat = np.sign(cross) * d[k, j]
    return s, lat


def first_crossing(a: np.ndarray, b: np.ndarray) -> tuple[float, float] | None:
    """First point where polyline ``a`` (P, 2) crosses polyline ``b`` (Q, 2).

    Returns arc lengths ``(s_a_m, s_b_m)`` of the crossing along each polyline, the crossing with
    the smallest ``s_a``; None when they do not cross.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if len(a) < 2 or len(b) < 2:
        return None
    sa_cum, sb_cum = polyline_lengths(a), polyline_lengths(b)
    segs_a = np.stack([a[:-1], a[1:]], 1)
    segs_b = np.stack([b[:-1], b[1:]], 1)
    best = None
    for i in range(len(segs_a)):
        p, r = segs_a[i, 0], segs_a[i, 1] - segs_a[i, 0]
        q, s = segs_b[:, 0], segs_b[:, 1] - segs_b[:, 0]
        rxs = r[0] * s[:, 1] - r[1] * s[:, 0]
        qp = q - p
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / rxs
            u = (qp[:, 0] * r[1] - qp[:, 1] * r[0]) / rxs
        ok = (np.abs(rxs) > 1e-9) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        if ok.any():
            j = int(np.argmin(np.where(ok, t, np.inf)))
            best = (float(sa_cum[i] + t[j] * np.linalg.norm(r)), float(sb_cum[j] + u[j] * np.linalg.norm(s[j])))
            break
    return best
