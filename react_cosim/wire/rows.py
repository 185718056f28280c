"""Named rows inside observation messages (schema 2): what a sensor or an RSU sees of one road user,
the next traffic light and the speed limits ahead.

Rows travel as JSON objects with these keys, in this order, and are checked on decode (every key
present, no other key, the right type, finite numbers), so a receiver reads ``row["speed_mps"]``
and never a column index. Positions are box centres in the map frame (m), yaw from +x,
counter-clockwise (rad). Pure.
"""
from __future__ import annotations

import math
from typing import Any

from react_cosim.wire.denm import REJECTION_REASONS

NUM = (int, float)
OPT_NUM = (int, float, type(None))
OPT_STR = (str, type(None))

VISIBLE_FIELDS: dict[str, tuple[type, ...]] = {
    "id": (str,), "x_m": NUM, "y_m": NUM, "yaw_rad": NUM, "length_m": NUM, "width_m": NUM, "speed_mps": NUM,
}
"""``sensor.visible[i]``: a road user the ego's onboard sensors see."""

RSU_VEHICLE_FIELDS: dict[str, tuple[type, ...]] = {
    **VISIBLE_FIELDS,
    "edge": (str,),               # the edge it is on, or the next edge of its route inside a junction
    "lane_index": (int,),
    "lane_pos_m": NUM,            # front bumper from the start of that edge's lane (0 inside a junction)
    "tls_dist_m": OPT_NUM,        # distance to the next traffic light (None: none ahead)
    "tls_state": OPT_STR,         # its signal state character (r, y, g, G, ...)
    "lane_id": (str,),            # SUMO lane id (':'-prefixed inside a junction)
    "turn": OPT_STR,              # direction at the next junction (s, l, r, t, L, R)
    "link_state": OPT_STR,        # right of way there (G major, g, m minor, s stop, = all-way, ...)
    "to_lane_end_m": NUM,         # distance to the end of the current lane (0 inside a junction)
}
"""``rsu_obs.vehicles[i]``: a road user inside the RSU's sensing radius."""


TLS_FIELDS: dict[str, tuple[type, ...]] = {"dist_m": NUM, "state": (str,)}
"""``sensor.tls``: the next traffic light within 150 m (or null): distance (m) and signal state."""

LIMIT_FIELDS: dict[str, tuple[type, ...]] = {"dist_m": NUM, "speed_mps": NUM}
"""``sensor.limits[i]``: a speed limit that starts ``dist_m`` ahead of the front bumper."""

RIGHT_OF_WAY_FIELDS: dict[str, tuple[type, ...]] = {"dist_m": NUM, "state": (str,), "x_m": NUM, "y_m": NUM}
"""``sensor.right_of_way``: the ego's next junction when its link there must give way (or null):
distance to the stop line (m), SUMO's link state (``m`` minor, ``=`` right before left, ``s`` stop,
``w`` all-way stop, ``o`` dark traffic light) and the middle of the link's way through the
junction (map frame, m)."""


class RowError(ValueError):
    """A row does not match its schema."""


def make_row(fields: dict[str, tuple[type, ...]], values: tuple[Any, ...]) -> dict[str, Any]:
    """A row dict from values given in the schema's key order."""
    if len(values) != len(fields):
        raise RowError(f"expected {len(fields)} values, got {len(values)}")
    return dict(zip(fields, values))


def check_rows(rows: Any, fields: dict[str, tuple[type, ...]], where: str) -> None:
    """Raise RowError naming the first row, key and problem that breaks the schema."""
    if not isinstance(rows, list):
        raise RowError(f"{where} must be a list")
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise RowError(f"{where}[{i}] must be an object")
        if row.keys() != fields.keys():
            missing = [k for k in fields if k not in row]
            extra = [k for k in row if k not in fields]
            raise RowError(f"{where}[{i}]: missing {missing}, unknown {extra}")
        for key, types in fields.items():
            v = row[key]
            t = type(v)
            if t in types and (t is not float or math.isfinite(v)):
                continue  # the common case, decided by the exact type (bool and subclasses go on below)
            if isinstance(v, bool) or not isinstance(v, types):
                raise RowError(f"{where}[{i}].{key} has type {type(v).__name__}")
            if isinstance(v, float) and not math.isfinite(v):
                raise RowError(f"{where}[{i}].{key} is not finite")


BOX_SPEED_KEYS = ("x_m", "y_m", "yaw_rad", "length_m", "width_m", "speed_mps")
"""Columns of ``columns(rows)``'s default: the box (centre, yaw, size) and the speed."""


def columns(rows: list[dict[str, Any]], keys: tuple[str, ...] = BOX_SPEED_KEYS) -> list[list[Any]]:
    """The values of ``keys`` of each row, as a table (N rows, len(keys) columns)."""
    return [[row[k] for k in keys] for row in rows]


ALERT_REASONS = REJECTION_REASONS
"""Why an ego drops an alert (``wire.denm.REJECTION_REASONS``); the only keys of ``plan.v2x.rejected``."""
MAX_COUNT = 10**9


def _count(v: Any, where: str) -> None:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= MAX_COUNT:
        raise RowError(f"{where} must be a count (an integer 0..{MAX_COUNT})")


def _time(v: Any, where: str, optional: bool = True) -> None:
    if v is None and optional:
        return
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 <= v <= 1e7:
        raise RowError(f"{where} must be a finite non-negative number")


def check_v2x_stats(v: Any) -> None:
    """``plan.v2x``: ``{accepted, terminations, rejected{reason: count}, first_valid_t_s | null, active}``."""
    if not isinstance(v, dict) or set(v) != {"accepted", "terminations", "rejected", "first_valid_t_s", "active"}:
        raise RowError("'plan'.v2x must hold exactly accepted, terminations, rejected, first_valid_t_s, active")
    for k in ("accepted", "terminations", "active"):
        _count(v[k], f"'plan'.v2x.{k}")
    _time(v["first_valid_t_s"], "'plan'.v2x.first_valid_t_s")
    if not isinstance(v["rejected"], dict) or not set(v["rejected"]) <= set(ALERT_REASONS):
        raise RowError(f"'plan'.v2x.rejected must map reasons among {', '.join(ALERT_REASONS)} to counts")
    for k, n in v["rejected"].items():
        _count(n, f"'plan'.v2x.rejected.{k}")


REACT_COUNTS = ("calls", "active_steps", "deadline_misses", "clipped", "format_failures", "answers_without_reasoning")
MAX_RESIDUALS = 64


def _finite(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x) and abs(x) <= 1e6


def check_react_stats(v: Any) -> None:
    """``plan.react``: REACT counters, wall-time sums (ms), this step's query wall times (0 or 1),
    the query latency in sim time (s) and the residuals ``[[dx_m, dy_m], ...]`` applied this step
    (ego frame; empty when the nominal plan is kept)."""
    keys = {*REACT_COUNTS, "wall_ms_sum", "wall_ms_max", "wall_ms_new", "latency_s", "applied_dxy"}
    if not isinstance(v, dict) or set(v) != keys:
        raise RowError(f"'plan'.react must hold exactly {', '.join(sorted(keys))}")
    for k in REACT_COUNTS:
        _count(v[k], f"'plan'.react.{k}")
    for k in ("wall_ms_sum", "wall_ms_max"):
        _time(v[k], f"'plan'.react.{k}", optional=False)
    if not isinstance(v["wall_ms_new"], list) or len(v["wall_ms_new"]) > 1:
        raise RowError("'plan'.react.wall_ms_new must be a list of at most one wall time")
    for w in v["wall_ms_new"]:
        _time(w, "'plan'.react.wall_ms_new[0]", optional=False)
    _time(v["latency_s"], "'plan'.react.latency_s", optional=False)
    dxy = v["applied_dxy"]
    if not isinstance(dxy, list) or len(dxy) > MAX_RESIDUALS or not all(
            isinstance(r, list) and len(r) == 2 and all(_finite(x) for x in r) for r in dxy):
        raise RowError(f"'plan'.react.applied_dxy must be a list of at most {MAX_RESIDUALS} [dx_m, dy_m] pairs of finite numbers")
