"""Seeded background demand: explicit vehicles drawn from each flow (Poisson arrivals). Pure."""
from __future__ import annotations

from dataclasses import dataclass

from react_cosim.scenario import Scenario
from react_cosim.world.seeds import rng_for

# vehicle types: (length_m, width_m, max_speed_mps, accel_mps2, decel_mps2, emergency_decel_mps2, min_gap_m, shape)
VTYPE_PARAMS = {
    "passenger": (4.6, 1.8, 50.0, 2.6, 4.5, 9.0, 2.5, "passenger"),
    "van": (6.5, 2.1, 33.0, 2.0, 4.0, 8.0, 2.5, "delivery"),
    "truck": (12.0, 2.5, 27.0, 1.3, 4.0, 7.0, 3.0, "truck"),
    "ego": (4.6, 1.9, 50.0, 2.6, 4.5, 9.0, 2.5, "passenger"),
}


@dataclass(frozen=True)
class Departure:
    """One background vehicle: its id, flow, vehicle type, departure time (s) and SUMO depart lane."""

    vehicle_id: str
    flow_id: str
    vtype: str
    depart_s: float
    depart_lane: str


def background_departures(scenario: Scenario, seed: int, step_length_s: float) -> list[Departure]:
    """Every background vehicle of one episode, sorted by departure time (s, on the step grid)."""
    out = []
    for flow in scenario.flows:
        rng = rng_for(seed, f"demand:{flow.flow_id}")
        mean_gap_s = 3600.0 / flow.vehicles_per_hour
        t = flow.begin_s + float(rng.exponential(mean_gap_s))
        k = 0
        while t < flow.end_s:
            t_grid = round(round(t / step_length_s) * step_length_s, 6)
            out.append(Departure(f"{flow.flow_id}.{k}", flow.flow_id, flow.vtype, t_grid, flow.depart_lane))
            k += 1
            t += max(float(rng.exponential(mean_gap_s)), 1.0)
    out.sort(key=lambda d: (d.depart_s, d.vehicle_id))
    return out
