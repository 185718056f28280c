"""Predictions for the privileged bounds (``bound``): vehicles placed along a lane centre line,
constant-velocity boxes, and a vectorised footprint overlap test. Pure numpy.

Boxes are rows ``(cx_m, cy_m, yaw_rad, length_m, width_m)``; road-user rows add ``speed_mps``.
"""
from __future__ import annotations

import math

import numpy as np

from react_cosim.world import geometry

ALONG_LATERAL_M = 8.0        # road users this close to the ego's path are predicted along it ...
ALONG_COS = 0.7              # ... when their heading is within about 45 degrees of it (or of its reverse)


def stop_distance(v_mps: float, a_mps2: float, t_s: np.ndarray) -> np.ndarray:
    """Distance (m) covered by ``t_s`` braking at ``a_mps2`` from ``v_mps``, holding at the stop."""
    tt = np.minimum(t_s, v_mps / a_mps2 if a_mps2 > 0 else math.inf)
    out: np.ndarray = v_mps * tt - 0.5 * a_mps2 * tt * tt
    return out


def poses(path: np.ndarray, front_s_m: np.ndarray, lateral_m: np.ndarray, length_m: float) -> np.ndarray:
    """(K, 3) centre x, y (m) and yaw (rad) of a vehicle whose front bumper is at arc length
    ``front_s_m`` (K,) along ``path`` with lateral offset ``lateral_m`` (K,, left +)."""
    cum = geometry.polyline_lengths(path)
    p0 = geometry.polyline_point_at(path, front_s_m, cum)
    p1 = geometry.polyline_point_at(path, front_s_m + 0.5, cum)
    tan = (p1 - p0) / np.maximum(geometry.row_norms(p1 - p0), 1e-9)[:, None]
    nor = np.stack([-tan[:, 1], tan[:, 0]], 1)
    c = p0 - 0.5 * length_m * tan + lateral_m[:, None] * nor
    return np.concatenate([c, np.arctan2(tan[:, 1], tan[:, 0])[:, None]], 1)


def overlaps(a: np.ndarray, b: np.ndarray, margin_m: float) -> np.ndarray:
    """Boxes ``a`` (K, 5) against ``b`` (K, N, 5), each grown by half of ``margin_m`` on every
    side: (K, N) bool contact (``geometry.boxes_overlap``)."""
    return geometry.boxes_overlap(a[:, None, :], b, margin_m)


def predict(rows: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Constant-velocity boxes (K, N, 5) at ``t_s`` (K,) of ``rows`` (N, 6)."""
    t = t_s[:, None]
    x = rows[None, :, 0] + rows[None, :, 5] * np.cos(rows[None, :, 2]) * t
    y = rows[None, :, 1] + rows[None, :, 5] * np.sin(rows[None, :, 2]) * t
    k = len(t_s)
    return np.stack([x, y, np.broadcast_to(rows[None, :, 2], x.shape), np.broadcast_to(rows[None, :, 3], x.shape),
                     np.broadcast_to(rows[None, :, 4], x.shape)], 2).reshape(k, len(rows), 5)


def extended(path: np.ndarray, back_m: float) -> np.ndarray:
    """``path`` with a straight piece of ``back_m`` prepended along its first segment, so that arc
    length ``back_m`` is the front bumper (road users behind the ego project onto it)."""
    d = path[1] - path[0]
    d = d / max(float(np.linalg.norm(d)), 1e-9)
    return np.concatenate([path[:1] - back_m * d, path], 0)


def on_path(path: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length (N,) and lateral offset (N,) of ``rows`` on ``path`` and whether each heads along it (N,)."""
    s, lat = geometry.polyline_project(path, rows[:, :2])
    p0, p1 = geometry.polyline_point_at(path, s), geometry.polyline_point_at(path, s + 0.5)
    return s, lat, np.cos(rows[:, 2] - np.arctan2(p1[:, 1] - p0[:, 1], p1[:, 0] - p0[:, 0])) > ALONG_COS


def beside(path: np.ndarray, rows: np.ndarray, offset_m: float) -> np.ndarray:
    """``rows`` (N, 6) moved ``offset_m`` (left +) across the path."""
    if not len(rows):
        return rows
    s, _ = geometry.polyline_project(path, rows[:, :2])
    p0, p1 = geometry.polyline_point_at(path, s), geometry.polyline_point_at(path, s + 0.5)
    tan = (p1 - p0) / np.maximum(geometry.row_norms(p1 - p0), 1e-9)[:, None]
    out = rows.copy()
    out[:, 0] += -tan[:, 1] * offset_m
    out[:, 1] += tan[:, 0] * offset_m
    return out


def predict_along(rows: np.ndarray, path: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Constant-velocity boxes (K, N, 5) at ``t_s`` (K,) of ``rows`` (N, 6): a road user near the
    ego's path (within ``ALONG_LATERAL_M``) heading along it or against it (``ALONG_COS``) keeps
    its lateral offset and moves along the path at its speed (so a curve is followed, not cut);
    any other moves in a straight line."""
    out = predict(rows, t_s)
    if not len(rows) or len(path) < 2:
        return out
    s, lat = geometry.polyline_project(path, rows[:, :2])
    cum = geometry.polyline_lengths(path)
    p0, p1 = geometry.polyline_point_at(path, s, cum), geometry.polyline_point_at(path, s + 0.5, cum)
    cos = np.cos(rows[:, 2] - np.arctan2(p1[:, 1] - p0[:, 1], p1[:, 0] - p0[:, 0]))
    along = (np.abs(lat) < ALONG_LATERAL_M) & (np.abs(cos) > ALONG_COS) & (s >= 0.0) & (s <= cum[-1])
    for j in np.nonzero(along)[0]:
        sign = 1.0 if cos[j] > 0 else -1.0
        front = s[j] + sign * (0.5 * rows[j, 3] + rows[j, 5] * t_s)  # the end facing its motion
        out[:, j, :3] = poses(path, front, np.full(len(t_s), lat[j]), sign * rows[j, 3])
        out[:, j, 2] += 0.0 if sign > 0 else math.pi
    return out


def freeze_on_contact(boxes: np.ndarray) -> None:
    """Incident vehicles (K, H, 5) predicted to touch each other (a striker reaching its victim)
    stop where they first touch, in place."""
    k_n, h_n = boxes.shape[:2]
    for a in range(h_n):
        for b in range(a + 1, h_n):
            hit = overlaps(boxes[:, a], boxes[:, b:b + 1], 0.0)[:, 0]
            if hit.any():
                k = int(np.argmax(hit))
                boxes[k:, a] = boxes[k, a]
                boxes[k:, b] = boxes[k, b]
