"""Per-step measurements of an ego in the sim process, accumulated into its ``EgoRecord``:
clearance to other vehicles, closest approach to the hazard, the paper's frame-wise collision
(``eq:collision2``) and MCD (``eq:mcd_overall``), and plan tracking error. Pure numpy.

Boxes are (N, 5) rows of centre x, y (m), yaw (rad), length, width (m); speeds (N,) in m/s.
"""
from __future__ import annotations

import math

import numpy as np

from react_cosim.sim.records import EgoRecord
from react_cosim.world import geometry

CLEARANCE_RADIUS_M = 60.0
FRAMEWISE_M = 5.0
MCD_RADIUS_M = 120.0
BOUND_SLACK_M = 1e-6  # a culling bound is widened by this much against rounding


def frame_metrics(rec: EgoRecord, i: int, plan: list, t_s: float, boxes: np.ndarray, speeds: np.ndarray) -> None:
    """In an accident-related frame (call only while an incident is active): frame-wise collision
    (ego centre within FRAMEWISE_M of another vehicle's centre) and MCD (minimum over the plan's
    horizon of the distance from the planned ego centre to every other vehicle, extrapolated at
    constant velocity). ``plan`` rows are ``[t_s, x_m, y_m, speed_mps]``."""
    others = np.arange(len(boxes)) != i
    if not others.any():
        return
    rec.accident_frames += 1
    d_now = np.hypot(boxes[others, 0] - boxes[i, 0], boxes[others, 1] - boxes[i, 1])
    rec.framewise_collision_frames += int(d_now.min() < FRAMEWISE_M)
    near = np.nonzero(others & (np.hypot(boxes[:, 0] - boxes[i, 0], boxes[:, 1] - boxes[i, 1]) < MCD_RADIUS_M))[0]
    if len(near):
        wp = np.asarray(plan, dtype=float)
        dtt = (wp[:, 0] - t_s)[:, None]
        ox = boxes[near, 0][None, :] + speeds[near][None, :] * np.cos(boxes[near, 2])[None, :] * dtt
        oy = boxes[near, 1][None, :] + speeds[near][None, :] * np.sin(boxes[near, 2])[None, :] * dtt
        rec.mcd_sum_m += float(np.hypot(ox - wp[:, 1:2], oy - wp[:, 2:3]).min())
        rec.mcd_n += 1


def hazard_distance(rec: EgoRecord, t_s: float, i: int, hazard_rows: list[int], boxes: np.ndarray) -> None:
    """Track the ego's closest approach (m, s) to the vehicles of triggered incidents (their rows)."""
    if not hazard_rows:
        return
    d = float(geometry.box_clearance(boxes[i], boxes[hazard_rows]).min())
    if d < rec.closest_hazard_m - 1e-9:
        rec.closest_hazard_m, rec.closest_hazard_s = d, t_s


def clearance(rec: EgoRecord, i: int, boxes: np.ndarray) -> None:
    """Smallest footprint gap (m) between the ego and any vehicle within CLEARANCE_RADIUS_M.

    The running minimum only falls, so the exact gap is computed only for vehicles whose lower
    bound (centre distance less both half diagonals) could lower it; the result is the same as
    computing every gap."""
    d = geometry.row_norms(boxes[:, :2] - boxes[i, :2])
    half_diag = 0.5 * np.hypot(boxes[:, 3], boxes[:, 4])
    lower = d - half_diag - half_diag[i]
    near = (d <= CLEARANCE_RADIUS_M) & (lower <= rec.min_clearance_m + BOUND_SLACK_M)
    near[i] = False
    near = np.nonzero(near)[0]
    if len(near):
        rec.min_clearance_m = min(rec.min_clearance_m, float(geometry.box_clearance(boxes[i], boxes[near]).min()))


def track_plan(rec: EgoRecord, wp: np.ndarray, t_s: float, box: np.ndarray) -> None:
    """Distance (m) between the ego now and where its previous plan put it now; then keep ``wp``."""
    prev = rec.plan
    if prev is not None and prev[0, 0] - 1e-9 <= t_s <= prev[-1, 0]:
        px, py = np.interp(t_s, prev[:, 0], prev[:, 1]), np.interp(t_s, prev[:, 0], prev[:, 2])
        rec.tracking_err_sum_m += float(math.hypot(px - box[0], py - box[1]))
        rec.tracking_n += 1
    rec.plan = wp
