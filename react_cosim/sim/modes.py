"""TraCI speed-mode and lane-change-mode bit masks, by name (SUMO's TraCI vehicle documentation).

Pure: the adapter turns these into the integers SUMO expects; nothing else handles bit masks.
"""
from __future__ import annotations

from enum import IntFlag


class SpeedCheck(IntFlag):
    """Bits of TraCI's ``vehicle.setSpeedMode``: which checks SUMO applies to a speed set through TraCI."""

    SAFE_SPEED = 1                     # keep a safe gap to the leader
    MAX_ACCEL = 2                      # respect the vehicle type's maximum acceleration
    MAX_DECEL = 4                      # respect the vehicle type's maximum deceleration
    RIGHT_OF_WAY = 8                   # give way to foes approaching the junction
    BRAKE_FOR_RED = 16                 # brake hard to avoid passing a red light
    IGNORE_JUNCTION_RIGHT_OF_WAY = 32  # disregard foes already inside the junction


SPEED_ALL_CHECKS = (SpeedCheck.SAFE_SPEED | SpeedCheck.MAX_ACCEL | SpeedCheck.MAX_DECEL | SpeedCheck.RIGHT_OF_WAY
                    | SpeedCheck.BRAKE_FOR_RED)
"""SUMO's default (31)."""
SPEED_NO_CHECKS = SpeedCheck.IGNORE_JUNCTION_RIGHT_OF_WAY
"""Every check off, right of way inside junctions too (32): the speed set is driven as is."""


def lane_change_mode(*, strategic: int = 0, cooperative: int = 0, speed_gain: int = 0, keep_right: int = 0,
                     traci_safety: int = 0, sublane: int = 0) -> int:
    """The TraCI ``vehicle.setLaneChangeMode`` integer from its six two-bit fields.

    ``strategic``, ``cooperative``, ``speed_gain``, ``keep_right``: 0 off, 1 only where it does not
    conflict with a TraCI request, 2 even against one. ``traci_safety`` (how a TraCI lane-change
    request treats other vehicles): 0 ignore them, 1 avoid immediate collisions, 2 respect their
    speed and braking gaps, 3 respect them without adapting the own speed (0-2 adapt it). ``sublane``: lateral adaptations (0-2).
    """
    parts = (strategic, cooperative, speed_gain, keep_right, traci_safety, sublane)
    if any(not 0 <= p <= 3 for p in parts) or sublane > 2:
        raise ValueError(f"lane change mode fields out of range: {parts}")
    return sum(p << (2 * i) for i, p in enumerate(parts))


LC_NONE = lane_change_mode()
"""No lane changes of its own; TraCI requests ignore other vehicles (0)."""
LC_TRACI_SAFE = lane_change_mode(traci_safety=1)
"""No lane changes of its own; TraCI requests avoid immediate collisions (256)."""
LC_EGO = lane_change_mode(strategic=1, traci_safety=2, sublane=1)
"""The ego: strategic changes only (no overtaking); TraCI requests respect others' gaps (1537)."""
LC_SUMO_DEFAULT = lane_change_mode(strategic=1, cooperative=1, speed_gain=1, keep_right=1, traci_safety=2, sublane=1)
"""SUMO's default for its own drivers (1621): every lane-change motive, TraCI requests respect others' gaps."""
