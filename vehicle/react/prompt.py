"""Task-alignment prompt (the paper's ``eq:tprompt_aligned_rev``) and the residual answer parser. Pure.

Everything is expressed in the ego frame at the query time: x forward, y left (metres), times
relative to now (s, negative = past), numbers rounded. Two variants: ``full`` (labelled, one item
per line) and ``compact`` (the paper's token-length reduction: terse keys, fewer digits, fewer
history samples). The answer format is fixed: an optional short reasoning line, then
``dW: (dx1,dy1) (dx2,dy2) ... (dxM,dyM)`` with M residuals in metres.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from react_cosim.wire import denm
from react_cosim.world import geometry

CAUSE_NAMES = {denm.CAUSE_ACCIDENT: "accident", denm.CAUSE_STATIONARY_VEHICLE: "stationary vehicle",
               denm.CAUSE_COLLISION_RISK: "collision risk"}
INSTRUCTION = ("You are the co-pilot of the ego vehicle. A roadside unit reports the hazards below. Using the two "
               "bird's-eye views (now and {dt:.1f} s ago; ego red, heading up, axis ticks every {tick:.0f} m), the "
               "navigation waypoints and the ego history, output corrections to the nominal plan so that the ego "
               "stops short of the hazard or passes it in a free lane.")
MAX_RESIDUAL_M = 60.0


@dataclass(frozen=True)
class Context:
    """The paper's C_t in the ego frame. Units: metres, seconds, m/s.

    hazards: rows ``(cause, x_m, y_m, t_rel_s, along_path_m)``; waypoints: N_eff rows ``(x_m, y_m)``;
    history: S_ego rows ``(t_rel_s, x_m, y_m, speed_mps)``; nominal: the nominal plan at the residual
    times, rows ``(t_rel_s, x_m, y_m)``; lanes_left / lanes_right: lanes of the ego's road beside its
    own (from the map)."""

    hazards: tuple
    waypoints: tuple
    history: tuple
    nominal: tuple
    speed_mps: float
    speed_limit_mps: float
    lanes_left: int = 0
    lanes_right: int = 0


def to_ego_frame(x: float, y: float, ego_x: float, ego_y: float, ego_yaw: float) -> tuple[float, float]:
    """Map-frame point -> ego frame (x forward, y left), metres (``geometry.to_local``)."""
    return geometry.to_local(x, y, ego_x, ego_y, ego_yaw)


def from_ego_frame(x: float, y: float, ego_x: float, ego_y: float, ego_yaw: float) -> tuple[float, float]:
    """Ego-frame point (x forward, y left) -> map frame, metres (the inverse of ``to_ego_frame``)."""
    return geometry.from_local(x, y, ego_x, ego_y, ego_yaw)


def _f(v: float, nd: int) -> str:
    r = round(v, nd)
    return f"{0.0 if r == 0 else r:.{nd}f}"


def build(ctx: Context, variant: str = "full", dt_s: float = 0.5, tick_m: float = 10.0) -> str:
    """The text prompt for one REACT query."""
    m = len(ctx.nominal)
    if variant == "full":
        lines = [INSTRUCTION.format(dt=dt_s, tick=tick_m),
                 "Frame: ego at (0,0), x forward, y left, metres; times relative to now, seconds."]
        lines.append("Hazards:")
        for cause, x, y, t, s in ctx.hazards:
            when = "occurred" if t <= 0 else "predicted"
            lines.append(f"- {CAUSE_NAMES.get(int(cause), 'hazard')} at x={_f(x, 1)} y={_f(y, 1)}, {when} t={_f(t, 1)}, "
                         f"{_f(s, 1)} m ahead along the route")
        lines.append("Navigation waypoints: " + " ".join(f"({_f(x, 1)},{_f(y, 1)})" for x, y in ctx.waypoints))
        lines.append("Ego history (t, x, y, v): " + " ".join(f"({_f(t, 1)},{_f(x, 1)},{_f(y, 1)},{_f(v, 1)})"
                                                             for t, x, y, v in ctx.history))
        lines.append(f"Ego speed {_f(ctx.speed_mps, 1)} m/s, limit {_f(ctx.speed_limit_mps, 1)} m/s; "
                     f"lanes beside the ego: {ctx.lanes_left} left, {ctx.lanes_right} right.")
        lines.append("Nominal plan (t, x, y): " + " ".join(f"({_f(t, 1)},{_f(x, 1)},{_f(y, 1)})" for t, x, y in ctx.nominal))
        lines.append(f"Answer: one short reasoning line, then 'dW:' and {m} residuals (dx,dy) in metres, one per "
                     "nominal waypoint.")
        return "\n".join(lines)
    if variant == "compact":
        hz = ";".join(f"{CAUSE_NAMES.get(int(c), 'hz')[:3]} {_f(x, 0)},{_f(y, 0)} t{_f(t, 0)} s{_f(s, 0)}"
                      for c, x, y, t, s in ctx.hazards)
        wp = " ".join(f"{_f(x, 0)},{_f(y, 0)}" for x, y in ctx.waypoints)
        hist = " ".join(f"{_f(t, 0)},{_f(x, 0)},{_f(y, 0)},{_f(v, 0)}" for t, x, y, v in ctx.history[::2])
        nom = " ".join(f"{_f(x, 0)},{_f(y, 0)}" for _, x, y in ctx.nominal)
        return (f"Ego frame x fwd y left m. H:{hz}. N:{wp}. S:{hist}. v{_f(ctx.speed_mps, 0)}/{_f(ctx.speed_limit_mps, 0)}. "
                f"L{ctx.lanes_left}R{ctx.lanes_right}. "
                f"W:{nom}. Out dW:{m}x(dx,dy)")
    raise ValueError(f"unknown prompt variant '{variant}'; expected full or compact")


_PAIR = r"\(\s*(-?\d+(?:\.\d+)?)\s*,\s*(-?\d+(?:\.\d+)?)\s*\)"
_ANSWER = re.compile(r"dW:\s*((?:" + _PAIR + r"\s*)+)\s*$")


class ResidualFormatError(ValueError):
    """The answer does not follow the fixed grammar."""


def format_residuals(dw: list[tuple[float, float]], decimals: int = 2) -> str:
    """The answer line for residuals (``--dump-bev`` writes 2 decimals, training targets 1)."""
    return "dW: " + " ".join(f"({_f(dx, decimals)},{_f(dy, decimals)})" for dx, dy in dw)


def parse_residuals(text: str, m: int) -> list[tuple[float, float]]:
    """Strictly parse the last line ``dW: (dx,dy) ...`` into exactly ``m`` finite pairs, each
    within +-``MAX_RESIDUAL_M``. Raise ResidualFormatError otherwise."""
    if not isinstance(text, str) or not text.strip():
        raise ResidualFormatError("empty answer")
    last = text.strip().splitlines()[-1].strip()
    match = _ANSWER.fullmatch(last)
    if not match:
        raise ResidualFormatError(f"last line is not 'dW: (dx,dy) ...': {last[:80]!r}")
    pairs = [(float(a), float(b)) for a, b in re.findall(_PAIR, match.group(1))]
    if len(pairs) != m:
        raise ResidualFormatError(f"expected {m} residuals, got {len(pairs)}")
    for dx, dy in pairs:
        if not (abs(dx) <= MAX_RESIDUAL_M and abs(dy) <= MAX_RESIDUAL_M):
            raise ResidualFormatError(f"residual ({dx},{dy}) outside +-{MAX_RESIDUAL_M} m")
    return pairs
