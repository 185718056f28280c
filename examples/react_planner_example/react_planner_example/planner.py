"""``gentle_stop``: a transparent planner that brakes gently to a stop ``STOP_MARGIN_M`` short of the
nearest valid hazard. It uses only what react-cosim hands a planner (docs/planners.md):

* ``state.hazard_ahead_m``: the hazard's distance along the route from the front bumper (m);
* ``state.speed_mps``: the ego's speed (m/s); ``state.brake_limit_mps2``: its braking limit (m/s^2);
* ``ctx.nominal``: the nominal plan's points ``(t_s, x_m, y_m)`` in the ego frame (x forward) at
  the residual times (0.5 s apart).

It answers the M residuals ``(dx_m, dy_m)`` that hold each nominal point back onto the stopping
profile (never ahead of the nominal plan, never sideways), or None (keep the nominal plan) while
the gentlest stop needed is below ``MIN_DECEL_MPS2``. It needs no BEV image and charges
``LATENCY_S`` of sim time per answer.
"""
from __future__ import annotations

STOP_MARGIN_M = 15.0    # where to stop: this far short of the hazard (m)
MIN_DECEL_MPS2 = 0.8    # below this stopping deceleration the nominal plan is kept (m/s^2)
GENTLE_MPS2 = 2.0       # the least deceleration used once braking (m/s^2), up to the braking limit
LATENCY_S = 0.1         # sim-time latency of an answer (s), unless the scenario sets planner.latency_s


def braking_distance_m(v_mps: float, a_mps2: float, t_s: float) -> float:
    """Distance (m) covered in ``t_s`` seconds braking at ``a_mps2`` from ``v_mps``, standing once stopped."""
    if t_s <= 0:
        return 0.0
    t_stop = v_mps / a_mps2 if a_mps2 > 0 else float("inf")
    t = min(t_s, t_stop)
    return v_mps * t - 0.5 * a_mps2 * t * t


class GentleStop:
    """The planner object react-cosim calls (the ``Backend`` protocol of docs/planners.md)."""

    name = "gentle_stop"
    latency_s = LATENCY_S
    needs_bev = False

    def __init__(self, stop_margin_m: float = STOP_MARGIN_M) -> None:
        self.stop_margin_m = stop_margin_m
        self.format_failures = 0
        self.reason = ""  # a short line on the last answer (shown in BEV dumps)

    def residuals(self, ctx, state):
        """M ``(dx_m, dy_m)`` residuals onto the stop profile, or None to keep the nominal plan."""
        room_m = state.hazard_ahead_m - self.stop_margin_m
        v = state.speed_mps
        need = v * v / (2.0 * room_m) if room_m > 0.5 else float("inf")
        if need < MIN_DECEL_MPS2:
            self.reason = f"far: {need:.2f} m/s^2 would stop in time, keep"
            return None
        decel = min(max(need, GENTLE_MPS2), state.brake_limit_mps2) if v > 0.1 else GENTLE_MPS2
        self.reason = f"stop {self.stop_margin_m:.0f} m short at {decel:.2f} m/s^2"
        stop_at_m = max(room_m, 0.0)
        return [(round(min(min(braking_distance_m(v, decel, t), stop_at_m) - nx, 0.0), 3), 0.0)
                for t, nx, _ny in ctx.nominal]


def make(settings) -> GentleStop:
    """The entry point's factory: react-cosim calls it with the ego's ``PlannerSettings``."""
    return GentleStop()
