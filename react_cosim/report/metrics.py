"""Run-level metrics from episode rows (definitions in docs/architecture.md, 'Metrics'). Pure: standard library only."""
from __future__ import annotations

import math

import numpy as np

from react_cosim.report import stats
from react_cosim.report.results import percentile
from react_cosim.world import geometry


def summarize(rows: list[dict], *, scenario: str, planner: str, seeds: range, incidents: bool,
              sim_time_s: float, wall_time_s: float, planner_wall_ms: list[float] | None = None,
              deadline_misses: int = 0) -> dict:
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
        **planner_summary(ok),
        **latency_summary(planner_wall_ms or []),
        "deadline_misses": deadline_misses,  # wall-clock dependent, like the latencies
        "sim_time_s": round(sim_time_s, 3),
        "wall_time_s": round(wall_time_s, 3),
        "real_time_factor": round(sim_time_s / wall_time_s, 2) if wall_time_s > 0 else None,
    }


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a proportion k/n (both ends in [0, 1]; NaN for n = 0)."""
    return stats.wilson(k, n, z) or (math.nan, math.nan)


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
    """Median of ``values`` rounded to 4 decimals (None when empty)."""
    if not values:
        return None
    v = sorted(values)
    n = len(v)
    return round(v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]), 4)


def latency_summary(walls_ms: list[float]) -> dict:
    """Wall time per REACT query (ms): mean, p50, p95 (None without queries)."""
    def r(v):
        return round(v, 4) if v is not None else None
    return {"planner_wall_ms_mean": r(sum(walls_ms) / len(walls_ms)) if walls_ms else None,
            "planner_latency_ms_p50": r(percentile(walls_ms, 50)), "planner_latency_ms_p95": r(percentile(walls_ms, 95))}


def planner_summary(rows: list[dict]) -> dict:
    """REACT query counts, frame-wise collision rate (paper ``eq:collision3`` over accident-related
    frames) and mean MCD (m) over ego-episodes."""
    frames = sum(int(r["accident_frames"]) for r in rows)
    hits = sum(int(r["framewise_collision_frames"]) for r in rows)
    mcd = [float(r["mean_mcd_m"]) for r in rows if r["mean_mcd_m"] != ""]
    calls = sum(int(r["planner_calls"]) for r in rows)
    return {
        "planner_calls": calls,
        "format_failures": sum(int(r.get("format_failures") or 0) for r in rows),
        **({"answers_without_reasoning": sum(int(r.get("answers_without_reasoning") or 0) for r in rows)}
           if any("answers_without_reasoning" in r for r in rows) else {}),  # VLM runs only
        "framewise_collision_rate": round(hits / frames, 6) if frames else None,
        "mean_mcd_m": round(sum(mcd) / len(mcd), 4) if mcd else None,
        "mean_progress_m": round(sum(float(r["progress_m"]) for r in rows) / len(rows), 2) if rows else None,
    }


def crr(c_base: float, c_react: float) -> float | None:
    """Collision-rate reduction (paper ``eq:crr``); None when the baseline has no collisions."""
    return None if c_base == 0 else (c_base - c_react) / c_base


TRAVEL_TIME_COST_DEFINITION = (
    "a fraction (0.10 = 10% longer than the baseline), the mean over the paired episodes (same seed and ego) "
    "where neither collided and the planner moved: planner travel time / baseline travel time - 1 where both "
    "arrived, else baseline progress / planner progress - 1 over the same episode length")
"""What ``travel_time_cost`` means, in words: printed beside it in the run table and the study report."""


def travel_time_cost_text(cost: float | None, pairs: int | None, paired: int | None) -> str:
    """One line stating the travel-time cost with its unit and the pairs it covers, e.g. ``0.9 over
    9 of 10 paired episodes; a fraction (...)``; ``cost`` None (no pair qualified) reads ``none``."""
    value = "none" if cost is None else f"{cost:g}"
    return f"{value} over {pairs or 0} of {paired or 0} paired episodes; {TRAVEL_TIME_COST_DEFINITION}"


def travel_time_costs(pairs: list[tuple[dict, dict]]) -> list[float]:
    """Per ``(planner row, baseline row)`` pair where neither collided: the travel-time ratio - 1
    when both arrived, else baseline progress / planner progress - 1 (same episode length). A
    pair whose planner made no progress at all has no finite cost and is left out (the count of
    costs says how many pairs remain)."""
    costs = []
    for a, b in pairs:
        if int(a["collided"]) or int(b["collided"]):
            continue
        if a["travel_time_s"] and b["travel_time_s"]:
            costs.append(float(a["travel_time_s"]) / float(b["travel_time_s"]) - 1.0)
        elif a["progress_m"] and float(a["progress_m"]) > 0:
            costs.append(float(b["progress_m"]) / float(a["progress_m"]) - 1.0)
    return costs


def paired(react_rows: list[dict], base_rows: list[dict]) -> dict:
    """Paired comparison on the same seeds and egos: collision rates, CRR with its 95% score
    interval, the exact McNemar p-value and a note when baseline collisions are too few
    (``report.stats``), and the travel-time cost of REACT against the baseline: mean over pairs
    where neither collided of travel-time ratio - 1 (both arrived) or baseline progress / REACT
    progress - 1 (same episode length)."""
    key = lambda r: (int(r["seed"]), r["ego_id"])  # noqa: E731
    base = {key(r): r for r in base_rows if r["status"] == "ok"}
    pairs = [(r, base[key(r)]) for r in react_rows if r["status"] == "ok" and key(r) in base]
    if not pairs:
        return {"paired_episodes": 0}
    counts = stats.PairedCounts.from_outcomes([(bool(int(a["collided"])), bool(int(b["collided"]))) for a, b in pairs])
    costs = travel_time_costs(pairs)
    summary = stats.crr_summary(counts)
    out = {
        "paired_episodes": len(pairs),
        "baseline_collision_rate": round((counts.both + counts.baseline_only) / counts.n, 6),
        "collision_rate": round((counts.both + counts.planner_only) / counts.n, 6),
        "crr": summary["crr"], "crr_ci95": summary["crr_ci95"], "mcnemar_p": summary["mcnemar_p"],
        "discordant_pairs": summary["discordant"],
        "travel_time_cost": round(float(np.mean(costs)), 5) if costs else None,
        "travel_time_pairs": len(costs),
    }
    if "crr_note" in summary:
        out["crr_note"] = summary["crr_note"]
    return out


# ---------------------------------------------------------------- offline trajectory metrics

def ade(pred: list, ref: list, n: int | None = None) -> float:
    """Average displacement error (m) over the first ``n`` points (all when None) of two (M, 2)
    trajectories (or residual lists: residuals on the same nominal plan differ as positions do)."""
    p, r = np.asarray(pred, dtype=float)[:n], np.asarray(ref, dtype=float)[:n]
    return float(np.linalg.norm(p - r, axis=1).mean())


def fde(pred: list, ref: list) -> float:
    """Final displacement error (m) at the last point."""
    p, r = np.asarray(pred, dtype=float), np.asarray(ref, dtype=float)
    return float(np.linalg.norm(p[-1] - r[-1]))


def footprint_masks(points_xy: np.ndarray, length_m: float, width_m: float, yaw_rad: np.ndarray, grid_m: float = 0.25,
                    extent_m: float = 80.0) -> np.ndarray:
    """Occupancy of the ego's footprint at each of K positions (K, 2) (box centres, ego frame,
    heading ``yaw_rad`` (K,)) on a ``grid_m`` grid covering x in [-extent/4, extent], y in
    [-extent/2, extent/2]: bool (K, H, W)."""
    xs = np.arange(-extent_m / 4, extent_m, grid_m) + grid_m / 2
    ys = np.arange(-extent_m / 2, extent_m / 2, grid_m) + grid_m / 2
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    out = np.zeros((len(points_xy), len(ys), len(xs)), dtype=bool)
    for k, ((cx, cy), yaw) in enumerate(zip(points_xy, yaw_rad)):
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = gx - cx, gy - cy
        lon, lat = geometry.rotate_into(dx, dy, c, s)
        out[k] = (np.abs(lon) <= length_m / 2) & (np.abs(lat) <= width_m / 2)
    return out


def footprint_iou(pred_xy: np.ndarray, ref_xy: np.ndarray, length_m: float = 4.6, width_m: float = 1.8) -> tuple[list, float]:
    """Per-time-step IoU of predicted vs reference ego footprints and the tube IoU over the whole
    horizon (sum of intersections / sum of unions). Headings follow each trajectory's direction."""
    pred_xy, ref_xy = np.asarray(pred_xy, dtype=float), np.asarray(ref_xy, dtype=float)
    mp = footprint_masks(pred_xy, length_m, width_m, _headings(pred_xy))
    mr = footprint_masks(ref_xy, length_m, width_m, _headings(ref_xy))
    inter = (mp & mr).reshape(len(mp), -1).sum(1)
    union = (mp | mr).reshape(len(mp), -1).sum(1)
    per = [float(i / u) if u else 1.0 for i, u in zip(inter, union)]
    return per, float(inter.sum() / union.sum()) if union.sum() else 1.0


def _headings(xy: np.ndarray) -> np.ndarray:
    prev = np.vstack([[0.0, 0.0], xy[:-1]])
    d = xy - prev
    yaw = np.arctan2(d[:, 1], d[:, 0])
    yaw[np.hypot(d[:, 0], d[:, 1]) < 0.05] = 0.0  # standing still: keep the ego's heading
    return yaw


def vpq(tube_ious: list[float], threshold: float = 0.5) -> float:
    """Video panoptic quality (x100) of one ego instance per sample: a sample whose tube IoU
    exceeds ``threshold`` is a true positive contributing its IoU; otherwise it is a false
    positive and a false negative. VPQ = sum(TP IoU) / (TP + FP/2 + FN/2)."""
    tp = [u for u in tube_ious if u > threshold]
    miss = len(tube_ious) - len(tp)
    denom = len(tp) + 0.5 * miss + 0.5 * miss
    return 100.0 * sum(tp) / denom if denom else 0.0
