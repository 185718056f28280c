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

NUM = (int, float)
OPT_NUM = (int, float, type(None))
OPT_STR = (str, type(None))

VISIBLE_FIELDS: dict[str, tuple] = {
    "id": (str,), "x_m": NUM, "y_m": NUM, "yaw_rad": NUM, "length_m": NUM, "width_m": NUM, "speed_mps": NUM,
}
"""``sensor.visible[i]``: a road user the ego's onboard sensors see."""

RSU_VEHICLE_FIELDS: dict[str, tuple] = {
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


TLS_FIELDS: dict[str, tuple] = {"dist_m": NUM, "state": (str,)}
"""``sensor.tls``: the next traffic light within 150 m (or null): distance (m) and signal state."""

LIMIT_FIELDS: dict[str, tuple] = {"dist_m": NUM, "speed_mps": NUM}
"""``sensor.limits[i]``: a speed limit that starts ``dist_m`` ahead of the front bumper."""


class RowError(ValueError):
    """A row does not match its schema."""


def make_row(fields: dict[str, tuple], values: tuple) -> dict:
    """A row dict from values given in the schema's key order."""
    if len(values) != len(fields):
        raise RowError(f"expected {len(fields)} values, got {len(values)}")
    return dict(zip(fields, values))


def check_rows(rows: Any, fields: dict[str, tuple], where: str) -> None:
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
            if isinstance(v, bool) or not isinstance(v, types):
                raise RowError(f"{where}[{i}].{key} has type {type(v).__name__}")
            if isinstance(v, float) and not math.isfinite(v):
                raise RowError(f"{where}[{i}].{key} is not finite")


BOX_SPEED_KEYS = ("x_m", "y_m", "yaw_rad", "length_m", "width_m", "speed_mps")
"""Columns of ``columns(rows)``'s default: the box (centre, yaw, size) and the speed."""


def columns(rows: list[dict], keys: tuple[str, ...] = BOX_SPEED_KEYS) -> list[list]:
    """The values of ``keys`` of each row, as a table (N rows, len(keys) columns)."""
    return [[row[k] for k in keys] for row in rows]
