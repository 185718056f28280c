"""Two-frame bird's-eye-view rasters for the REACT planner (numpy + opencv-python-headless). Pure.

Image convention (RGB, uint8, shape (H, W, 3)): the ego's heading points up; the ego anchor pixel
``(u0, v0)`` sits at column ``W/2`` and row ``lookahead_m / m_per_px``; a point at ego-frame
``(x forward, y left)`` metres lands at ``u = u0 - y / r``, ``v = v0 - x / r`` (the paper's
``eq:pix2metric_ego`` with image axes flipped to put forward at the top). Layers, in drawing order:
road (lane areas, lane borders, buildings) warped from a map raster made once per network, the
road users the ego's sensors see as oriented boxes, the ego box, and the metric axis overlay of the
paper's ``eq:axis_overlay_compact``: a horizontal and a vertical stroke through the ego pixel with a
tick every ``tick_m`` metres. Both frames of a pair are drawn in the *current* ego frame, so the
road is static between them and motion shows as displacement.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from react_cosim.world import network

ROAD, MARKING, BUILDING = 1, 2, 3
PALETTE = np.array([[0, 0, 0], [70, 70, 70], [200, 200, 200], [130, 95, 60]], dtype=np.uint8)
_LUTS = [np.pad(PALETTE[:, k], (0, 256 - len(PALETTE))).astype(np.uint8) for k in range(3)]
AGENT_RGB = (0, 210, 0)
EGO_RGB = (255, 40, 40)
AXIS_RGB = (255, 255, 0)
HAZARD_RGB = (255, 0, 255)
HAZARD_BOX_M = (5.0, 2.5)  # length, width (m) of a hazard the alert gives only a position for


@dataclass(frozen=True)
class BevConfig:
    """BEV raster settings: image size (px), view ahead of and behind the ego (m), axis tick spacing (m) and
    length (px), and the time between the two frames of a pair (s)."""

    size_px: int = 64
    lookahead_m: float = 48.0
    behind_m: float = 16.0
    tick_m: float = 10.0
    tick_len_px: int = 1
    dt_s: float = 0.5
    draw_hazard: bool = False  # paint the alerts' hazards (``render_pair(hazards=...)``) into both frames

    @property
    def m_per_px(self) -> float:
        """Resolution (m/px): the view length ahead plus behind over the image size."""
        return (self.lookahead_m + self.behind_m) / self.size_px

    @property
    def anchor(self) -> tuple[int, int]:
        """(u0, v0): the ego pixel (column, row)."""
        return self.size_px // 2, int(round(self.lookahead_m / self.m_per_px))


class RoadRaster:
    """Label map of a network (road, lane borders, buildings) at a fixed resolution (m/px)."""

    def __init__(self, lanes: list[tuple[np.ndarray, float, bool]], buildings: list[np.ndarray], m_per_px: float):
        pts = np.concatenate([lane[0] for lane in lanes] + buildings) if lanes or buildings else np.zeros((1, 2))
        lo, hi = pts.min(0) - 20.0, pts.max(0) + 20.0
        self.r = m_per_px
        self.x0, self.y1 = float(lo[0]), float(hi[1])
        w, h = int(math.ceil((hi[0] - lo[0]) / m_per_px)), int(math.ceil((hi[1] - lo[1]) / m_per_px))
        self.labels = np.zeros((h, w), dtype=np.uint8)
        for shape, width, _ in lanes:
            cv2.polylines(self.labels, [self._px(shape)], False, ROAD, max(1, int(round(width / m_per_px))))
        for shape, width, border in lanes:
            if border and len(shape) >= 2:
                for side in (-1.0, 1.0):
                    cv2.polylines(self.labels, [self._px(_offset(shape, side * width / 2.0))], False, MARKING, 1)
        for poly in buildings:
            cv2.fillPoly(self.labels, [self._px(poly)], BUILDING)

    def _px(self, xy: np.ndarray) -> np.ndarray:
        g = np.empty_like(xy)
        g[:, 0] = (xy[:, 0] - self.x0) / self.r
        g[:, 1] = (self.y1 - xy[:, 1]) / self.r
        return np.round(g).astype(np.int32).reshape(-1, 1, 2)

    def to_map(self) -> np.ndarray:
        """3x3 affine: raster pixel (gx, gy, 1) -> map (X, Y, 1)."""
        return np.array([[self.r, 0, self.x0], [0, -self.r, self.y1], [0, 0, 1.0]])


def _offset(shape: np.ndarray, d: float) -> np.ndarray:
    """Polyline shifted ``d`` metres to its left (negative: right)."""
    seg = np.diff(shape, axis=0)
    n = np.stack([-seg[:, 1], seg[:, 0]], 1)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
    nv = np.vstack([n[:1], (n[:-1] + n[1:]) / 2.0, n[-1:]])
    nv /= np.maximum(np.linalg.norm(nv, axis=1, keepdims=True), 1e-9)
    return shape + d * nv


@functools.lru_cache(maxsize=4)
def road_raster(net_path: str, buildings_path: str | None, m_per_px: float) -> RoadRaster:
    """Road raster of a ``.net.xml`` (and optional ``.poly.xml``), cached per process."""
    lanes = list(network.lane_shapes(net_path))
    polys = network.building_outlines(buildings_path) if buildings_path else []
    return RoadRaster(lanes, polys, m_per_px)


def map_to_bev(ego_xy: tuple[float, float], ego_yaw: float, cfg: BevConfig) -> np.ndarray:
    """3x3 affine: map (X, Y, 1) -> BEV pixel (u, v, 1) for an ego pose."""
    c, s = math.cos(ego_yaw), math.sin(ego_yaw)
    r = cfg.m_per_px
    u0, v0 = cfg.anchor
    to_ego = np.array([[c, s, -(c * ego_xy[0] + s * ego_xy[1])], [-s, c, s * ego_xy[0] - c * ego_xy[1]], [0, 0, 1.0]])
    to_px = np.array([[0, -1.0 / r, u0], [-1.0 / r, 0, v0], [0, 0, 1.0]])
    return to_px @ to_ego


def _road_layer(m: np.ndarray, cfg: BevConfig, road: RoadRaster | None) -> np.ndarray:
    n = cfg.size_px
    if road is None:
        return np.zeros((n, n, 3), dtype=np.uint8)
    lab = cv2.warpAffine(road.labels, (m @ road.to_map())[:2], (n, n), flags=cv2.INTER_NEAREST,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return cv2.merge([cv2.LUT(lab, _LUTS[k]) for k in range(3)])


def _paint(base: np.ndarray, agents_px: np.ndarray, ego_px: np.ndarray, cfg: BevConfig,
           hazards_px: np.ndarray | None = None) -> np.ndarray:
    """One frame (H, W, 3) uint8: the road layer, then the agents' pixel boxes, the hazards'
    outlines (only with ``cfg.draw_hazard``) and the ego's box ((N, 4, 2), (K, 4, 2) and (1, 4, 2)
    int32 corners), then the axis overlay. The one drawing path."""
    img = base.copy()
    if len(agents_px):
        cv2.fillPoly(img, agents_px, AGENT_RGB)  # type: ignore[call-overload]  # (N, 4, 2) int32: N polygons; the stubs want a list
    if cfg.draw_hazard and hazards_px is not None and len(hazards_px):
        cv2.polylines(img, hazards_px, True, HAZARD_RGB, 1)  # type: ignore[call-overload]  # as above
    cv2.fillPoly(img, ego_px, EGO_RGB)  # type: ignore[call-overload]  # as above
    img[_axis_mask(cfg)] = AXIS_RGB
    return img


def render(ego_box: np.ndarray, agents: np.ndarray, cfg: BevConfig, road: RoadRaster | None = None,
           anchor_pose: tuple[float, float, float] | None = None) -> np.ndarray:
    """One BEV (H, W, 3) uint8. ``ego_box`` (5,) and ``agents`` (N, 5) are map-frame boxes
    ``[cx, cy, yaw, length, width]``; the image is anchored at ``anchor_pose`` (x, y, yaw), by
    default the ego box's own pose."""
    ax, ay, ayaw = anchor_pose if anchor_pose is not None else (ego_box[0], ego_box[1], ego_box[2])
    m = map_to_bev((ax, ay), ayaw, cfg)
    agents = np.asarray(agents, dtype=float).reshape(-1, 5)
    return _paint(_road_layer(m, cfg, road), _pixels(agents, m), _pixels(np.asarray(ego_box, dtype=float).reshape(1, 5), m), cfg)


def _pixels(boxes: np.ndarray, m: np.ndarray) -> np.ndarray:
    """(N, 5) map-frame boxes -> (N, 4, 2) int32 pixel corners under the affine ``m``."""
    # box centres to pixels, then corners in pixel space (the map -> pixel map is a scaled rotation)
    cu = m[0, 0] * boxes[:, 0] + m[0, 1] * boxes[:, 1] + m[0, 2]
    cv = m[1, 0] * boxes[:, 0] + m[1, 1] * boxes[:, 1] + m[1, 2]
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    fu, fv = 0.5 * boxes[:, 3] * (m[0, 0] * c + m[0, 1] * s), 0.5 * boxes[:, 3] * (m[1, 0] * c + m[1, 1] * s)
    lu, lv = 0.5 * boxes[:, 4] * (-m[0, 0] * s + m[0, 1] * c), 0.5 * boxes[:, 4] * (-m[1, 0] * s + m[1, 1] * c)
    px = np.empty((len(boxes), 4, 2), dtype=np.float64)
    px[:, 0, 0], px[:, 0, 1] = cu + fu + lu, cv + fv + lv
    px[:, 1, 0], px[:, 1, 1] = cu + fu - lu, cv + fv - lv
    px[:, 2, 0], px[:, 2, 1] = cu - fu - lu, cv - fv - lv
    px[:, 3, 0], px[:, 3, 1] = cu - fu + lu, cv - fv + lv
    return np.rint(px).astype(np.int32)


@functools.lru_cache(maxsize=8)
def _axis_mask(cfg: BevConfig) -> np.ndarray:
    """The stroked pixel set Omega of ``eq:axis_overlay_compact`` as an (H, W) bool mask."""
    u0, v0 = cfg.anchor
    n = cfg.size_px
    mask = np.zeros((n, n), dtype=bool)
    mask[v0, :] = True
    mask[:, u0] = True
    k = cfg.tick_m / cfg.m_per_px
    t = cfg.tick_len_px
    for i in range(1, int(n / k) + 1):
        d = int(round(i * k))
        for u in (u0 - d, u0 + d):
            if 0 <= u < n:
                mask[max(0, v0 - t):v0 + t + 1, u] = True
        for v in (v0 - d, v0 + d):
            if 0 <= v < n:
                mask[v, max(0, u0 - t):u0 + t + 1] = True
    mask.setflags(write=False)
    return mask


def axis_overlay(img: np.ndarray, cfg: BevConfig) -> np.ndarray:
    """The paper's ``eq:axis_overlay_compact``: strokes through the ego pixel along both image
    axes (full width and height) and ticks every ``tick_m`` metres; other pixels unchanged."""
    out = img.copy()
    out[_axis_mask(cfg)] = AXIS_RGB
    return out


def render_pair(now: tuple[np.ndarray, np.ndarray], past: tuple[np.ndarray, np.ndarray], cfg: BevConfig,
                road: RoadRaster | None = None, hazards: np.ndarray | None = None) -> np.ndarray:
    """BEV pair (2, H, W, 3) uint8: frame at t and at t - dt, both anchored at the ego pose at t.
    ``now`` and ``past`` are ``(ego_box (5,), agents (N, 5))``; ``hazards`` (K, 5) map-frame boxes
    of the alerts' hazards, drawn in both frames only with ``cfg.draw_hazard``."""
    m = map_to_bev((float(now[0][0]), float(now[0][1])), float(now[0][2]), cfg)
    base = _road_layer(m, cfg, road)  # same anchor for both frames: the road layer is shared
    a_now, a_past = (np.asarray(a, dtype=float).reshape(-1, 5) for a in (now[1], past[1]))
    boxes = np.concatenate([a_now, a_past, np.asarray(now[0], dtype=float).reshape(1, 5),
                            np.asarray(past[0], dtype=float).reshape(1, 5)])
    px = _pixels(boxes, m)                                       # both frames in one pass
    k = len(a_now)
    hz = _pixels(np.asarray(hazards, dtype=float).reshape(-1, 5), m) if cfg.draw_hazard and hazards is not None else None
    return np.stack([_paint(base, px[:k], px[-2:-1], cfg, hz), _paint(base, px[k:-2], px[-1:], cfg, hz)])


def save_png(path: str | Path, img: np.ndarray) -> None:
    """Write an RGB image as PNG."""
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
