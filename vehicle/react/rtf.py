"""Residual Trajectory Fusion (the paper's ``eq:waypoint_update``): W_hat = W_nom + dW, made
drivable. Pure numpy.

Residuals ``dW`` are M ego-frame offsets ``(dx forward, dy left)`` (m) for the nominal plan's
positions at ``t0 + j * RESIDUAL_DT_S`` (j = 1..M). The fused points are projected on the ego's path
(arc length ``s``, lateral offset ``l``), then clipped to what the vehicle can do: no reversing,
longitudinal acceleration within ``[-brake_limit, max_accel]`` per interval, lateral offset within
``max_lateral_m`` (the lanes that exist beside the ego) and lateral speed within
``MAX_LATERAL_SPEED_MPS``. Output rows ``[t_s, x_m, y_m, speed_mps]`` (box centre, map frame) like
the nominal stack's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from react_cosim.world import geometry

M_RESIDUALS = 6
RESIDUAL_DT_S = 0.5
MAX_LATERAL_SPEED_MPS = 1.2
OUT_DT_S = 0.25


@dataclass(frozen=True)
class Limits:
    """Bounds on a fused plan: max acceleration and braking (m/s^2) and the lateral room (m) right and left of the path."""

    max_accel_mps2: float
    brake_limit_mps2: float
    max_lateral_m: tuple[float, float] = (0.0, 0.0)  # (right, left) room, m (>= 0)


def residual_times(t0_s: float, m: int = M_RESIDUALS) -> np.ndarray:
    """Times (m,) in s of the residual points: every ``RESIDUAL_DT_S`` after ``t0_s``."""
    return t0_s + RESIDUAL_DT_S * np.arange(1, m + 1)


def nominal_points(nominal: list, t0_s: float, ego_xy: tuple[float, float], times: np.ndarray) -> np.ndarray:
    """Nominal plan positions (K, 2) at ``times`` (the current centre at ``t0_s`` prepended)."""
    wp = np.asarray(nominal, dtype=float)
    t = np.concatenate([[t0_s], wp[:, 0]])
    x = np.concatenate([[ego_xy[0]], wp[:, 1]])
    y = np.concatenate([[ego_xy[1]], wp[:, 2]])
    return np.stack([np.interp(times, t, x), np.interp(times, t, y)], 1)


def fuse(nominal: list, dw_ego: list, t0_s: float, ego_xy: tuple[float, float], ego_yaw: float, v0_mps: float,
         path: np.ndarray, half_length_m: float, lim: Limits, step_s: float) -> tuple[list, bool]:
    """Fused, clipped plan rows and whether clipping changed anything beyond 0.1 m."""
    times = residual_times(t0_s, len(dw_ego))
    g = nominal_points(nominal, t0_s, ego_xy, times)
    c, s_ = math.cos(ego_yaw), math.sin(ego_yaw)
    d = np.asarray(dw_ego, dtype=float).reshape(-1, 2)
    target = g + np.stack(geometry.rotate_out(d[:, 0], d[:, 1], c, s_), 1)
    s_t, l_t = geometry.polyline_project(path, target)          # centre arc length along the path
    s_prev = -half_length_m
    v = max(0.0, v0_mps)
    l_prev = 0.0
    seg_a, seg_s0, seg_v0, lat = [], [], [], []
    clipped = False
    T = RESIDUAL_DT_S
    for j in range(len(times)):
        want = max(float(s_t[j]), s_prev)
        a = 2.0 * (want - s_prev - v * T) / (T * T)
        a_c = min(max(a, -lim.brake_limit_mps2), lim.max_accel_mps2)
        if v + a_c * T < 0.0:  # stops within the interval
            a_c = -v / T if v > 0 else 0.0
        ds = v * T + 0.5 * a_c * T * T
        clipped |= abs(s_prev + ds - want) > 0.1
        seg_a.append(a_c)
        seg_s0.append(s_prev)
        seg_v0.append(v)
        s_prev, v = s_prev + ds, max(0.0, v + a_c * T)
        lo, hi = -lim.max_lateral_m[0], lim.max_lateral_m[1]
        l_c = min(max(float(l_t[j]), lo), hi)
        l_c = min(max(l_c, l_prev - MAX_LATERAL_SPEED_MPS * T), l_prev + MAX_LATERAL_SPEED_MPS * T)
        clipped |= abs(l_c - float(l_t[j])) > 0.1
        lat.append(l_c)
        l_prev = l_c
    out_t = [t0_s + step_s] + list(t0_s + np.arange(OUT_DT_S, times[-1] - t0_s + 1e-9, OUT_DT_S))
    out_t = sorted(set(round(t, 6) for t in out_t))
    rows = []
    lat_t = np.concatenate([[t0_s], times])
    lat_v = np.concatenate([[0.0], lat])
    for t in out_t:
        j = min(int((t - t0_s - 1e-9) // T), len(times) - 1)
        tau = t - (t0_s + j * T)
        s_c = seg_s0[j] + seg_v0[j] * tau + 0.5 * seg_a[j] * tau * tau
        v_c = max(0.0, seg_v0[j] + seg_a[j] * tau)
        if seg_v0[j] + seg_a[j] * tau < 0:  # already stopped inside the segment
            s_c = seg_s0[j] + seg_v0[j] ** 2 / (2.0 * max(-seg_a[j], 1e-9))
        p0, p1 = geometry.polyline_point_at(path, [s_c, s_c + 0.5])
        tangent = (p1 - p0) / max(float(np.linalg.norm(p1 - p0)), 1e-9)
        normal = np.array([-tangent[1], tangent[0]])
        p = p0 + float(np.interp(t, lat_t, lat_v)) * normal
        rows.append([round(t, 6), float(p[0]), float(p[1]), float(v_c)])
    return rows, clipped
