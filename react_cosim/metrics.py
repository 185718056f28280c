"""Run-level metrics from episode rows (DESIGN.md section 5). Pure: standard library only."""
from __future__ import annotations

import math


def summarize(rows: list[dict], *, scenario: str, planner: str, seeds: range, incidents: bool,
              sim_time_s: float, wall_time_s: float) -> dict:
    """summary.json content. Collision rate = ego-episodes that collided / ego-episodes that ran.

    Failed episodes (an ego process died or stopped answering) are counted apart and excluded
    from the rates. ``mean_min_clearance_m`` averages each ego-episode's minimum gap (m) to any
    vehicle (0 for a collision).
    """
    ok = [r for r in rows if r["status"] == "ok"]
    collided = [r for r in ok if int(r["collided"]) == 1]
    clear = [float(r["min_clearance_m"]) for r in ok if r["min_clearance_m"] != ""]
    return {
        "scenario": scenario,
        "planner": planner,
        "incidents": incidents,
        "seeds": f"{seeds.start}:{seeds.stop}",
        "episodes": len({r["seed"] for r in rows}),
        "ego_episodes": len(ok),
        "failed_episodes": len({r["seed"] for r in rows if r["status"] != "ok"}),
        "ego_collisions": len(collided),
        "collision_rate": round(len(collided) / len(ok), 6) if ok else None,
        "collision_rate_ci95": [round(x, 4) for x in wilson_interval(len(collided), len(ok))] if ok else None,
        "mean_min_clearance_m": round(sum(clear) / len(clear), 4) if clear else None,
        **v2x_summary(ok),
        "sim_time_s": round(sim_time_s, 3),
        "wall_time_s": round(wall_time_s, 3),
        "real_time_factor": round(sim_time_s / wall_time_s, 2) if wall_time_s > 0 else None,
    }


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a proportion k/n (both ends in [0, 1])."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def v2x_summary(rows: list[dict]) -> dict:
    """Alert delivery and validation totals over ego-episodes, and the median alert lead time (s).

    Lead time: first valid alert at the ego to the ego's closest approach to the hazard; episodes
    without a valid alert before that approach are not in the median (``episodes_without_lead_time``).
    """
    def total(k):
        return sum(int(r[k] or 0) for r in rows)

    reasons: dict[str, int] = {}
    for r in rows:
        for part in filter(None, str(r["rejected_by_reason"]).split(";")):
            k, v = part.split("=")
            reasons[k] = reasons.get(k, 0) + int(v)
    leads = sorted(float(r["alert_lead_time_s"]) for r in rows if r["alert_lead_time_s"] != "")
    return {
        "alerts_sent": total("alerts_sent"), "alerts_delivered": total("alerts_delivered"),
        "alerts_lost": total("alerts_lost"), "alerts_out_of_range": total("alerts_out_of_range"),
        "alerts_accepted": total("alerts_accepted"), "alerts_rejected": dict(sorted(reasons.items())),
        "attack_sent": total("attack_sent"), "attack_delivered": total("attack_delivered"),
        "median_alert_lead_time_s": median(leads),
        "episodes_without_lead_time": len(rows) - len(leads),
    }


def median(values: list[float]) -> float | None:
    if not values:
        return None
    v = sorted(values)
    n = len(v)
    return round(v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]), 4)
