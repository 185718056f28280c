"""Weather x time-of-day presets (the REACT paper's weather table) and per-episode driver noise.

A preset fixes the ego's onboard sensing range (m), the road friction expressed as the ego's
braking limit (m/s^2), the background drivers' deceleration, and the range from which the ego's
reaction time (s) is drawn. Numbers are chosen to be realistic: camera/lidar perception range
40-80 m depending on light and weather; 0.5-1.0 s reaction; 6-8 m/s^2 braking on dry asphalt
and about 5 m/s^2 on a wet road.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WEATHERS = ("clear", "cloudy", "rainy", "wet")
LIGHTS = ("noon", "sunset", "night")

# weather -> (base sensing range m at noon, braking limit m/s^2, background decel m/s^2)
_WEATHER = {
    "clear": (80.0, 7.5, 4.5),
    "cloudy": (75.0, 7.5, 4.5),
    "rainy": (62.0, 5.0, 3.5),
    "wet": (72.0, 5.5, 3.8),
}
# light -> (sensing range factor, reaction time range s)
_LIGHT = {
    "noon": (1.0, (0.5, 0.8)),
    "sunset": (0.85, (0.6, 0.9)),
    "night": (0.6, (0.7, 1.0)),
}
SENSING_MIN_M, SENSING_MAX_M = 40.0, 80.0


@dataclass(frozen=True)
class Conditions:
    """One weather x light preset. Units in the field names."""

    name: str
    sensing_range_m: float
    ego_brake_limit_mps2: float
    background_decel_mps2: float
    reaction_time_range_s: tuple[float, float]
    accel_noise_std_mps2: float

    def sample_driver(self, rng: np.random.Generator) -> "DriverSample":
        """Draw the per-episode ego driver noise from this preset (deterministic for a seeded rng)."""
        lo, hi = self.reaction_time_range_s
        reaction = float(rng.uniform(lo, hi))
        brake = float(self.ego_brake_limit_mps2 * rng.uniform(0.93, 1.0))
        return DriverSample(reaction_time_s=round(reaction, 3), brake_limit_mps2=round(brake, 3),
                            accel_noise_std_mps2=self.accel_noise_std_mps2)


@dataclass(frozen=True)
class DriverSample:
    """Per-episode ego driver/AD-stack noise: reaction (actuation delay) and braking limit."""

    reaction_time_s: float
    brake_limit_mps2: float
    accel_noise_std_mps2: float


def _build() -> dict[str, Conditions]:
    out = {}
    for w in WEATHERS:
        rng_m, brake, bg_decel = _WEATHER[w]
        for light in LIGHTS:
            factor, rt = _LIGHT[light]
            sensing = min(SENSING_MAX_M, max(SENSING_MIN_M, rng_m * factor))
            name = f"{w}_{light}"
            out[name] = Conditions(name=name, sensing_range_m=round(sensing, 1),
                                   ego_brake_limit_mps2=brake, background_decel_mps2=bg_decel,
                                   reaction_time_range_s=rt,
                                   accel_noise_std_mps2=0.1 if w in ("clear", "cloudy") else 0.2)
    return out


PRESETS: dict[str, Conditions] = _build()


def get(name: str) -> Conditions:
    """The preset called ``name`` (for example ``clear_noon``); KeyError lists the valid names."""
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown conditions preset '{name}'; expected one of {sorted(PRESETS)}") from None
