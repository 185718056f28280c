"""A study's paired summary (coordinating process): per scenario file, variant and planner the
collision rate, clearance, lead time and, against the baseline, CRR, McNemar and the travel-time
cost; pooled per network family. Also what a scenario file says about itself (duration, family)."""
from __future__ import annotations

import functools
from pathlib import Path
from typing import Protocol

from react_cosim.report import metrics, stats
from react_cosim.study import spec


class RowSource(Protocol):
    """Where the summary reads its episode rows: a ``ResultsDB``, or place's join of a step's rows."""

    def rows(self) -> list[dict]:
        """Every episode row (column -> typed value)."""


@functools.lru_cache(maxsize=256)
def scenario_facts(path: Path) -> tuple[float, str]:
    """(duration s, network family) of a scenario file, read once; (0, 'other') when it does not load."""
    from react_cosim.scenario import load  # noqa: PLC0415

    try:
        sc = load(path)
    except Exception:  # check_variants or the worker reports the problem
        return 0.0, "other"
    return sc.duration_s, sc.family


def summarize(db: RowSource, study: spec.Study) -> dict:
    """Per scenario file, variant and planner (the baseline's row first, ``role`` baseline): collision
    rate (Wilson), mean minimum clearance and alert lead time (seeded bootstrap intervals, which
    stay at or above 0 like the values; over the episodes that
    have one: no vehicle within range, or no valid alert, leaves the value empty, and ``_n`` counts
    those included) and, for the planners
    against the baseline on the same seeds and egos, CRR with its score interval, the McNemar test
    and the travel-time cost."""
    out = []
    rows = db.rows()
    base = {(r["scenario_file"], r["variant"], r["seed"], r["ego_id"]): r for r in rows
            if r["role"] == "baseline" and r["status"] == "ok"}
    groups: dict[tuple, list[dict]] = {}
    for r in rows:  # the baseline's rows first in each scenario and variant, then the planners'
        groups.setdefault((r["scenario_file"], r["variant"], r["role"] != "baseline", r["planner"]), []).append(r)
    pooled: dict[tuple, list[stats.PairedCounts]] = {}
    families = _families(study)
    for (sc, var, compared, planner), rs in sorted(groups.items()):
        ok = [r for r in rs if r["status"] == "ok"]
        k = sum(1 for r in ok if r["collided"])
        item = {"scenario": sc, "variant": var, "planner": planner, "role": "planner" if compared else "baseline",
                "episodes": len(ok), "failed": len(rs) - len(ok),
                "collision_rate": round(k / len(ok), 6) if ok else None,
                "collision_rate_ci95": [round(x, 4) for x in stats.wilson(k, len(ok)) or ()] if ok else None}
        item.update(_mean_item("mean_min_clearance_m", [r["min_clearance_m"] for r in ok if r["min_clearance_m"] is not None],
                               lower=0.0))
        item.update(_mean_item("mean_alert_lead_time_s",
                               [r["alert_lead_time_s"] for r in ok if r["alert_lead_time_s"] is not None], lower=0.0))
        matched = [(r, base[key]) for r in ok if compared and (key := (sc, var, r["seed"], r["ego_id"])) in base]
        pairs = [(bool(r["collided"]), bool(b["collided"])) for r, b in matched]
        if pairs:
            counts = stats.PairedCounts.from_outcomes(pairs)
            item["baseline"] = study.baseline
            item.update({f"paired_{k}" if k == "pairs" else k: v for k, v in stats.crr_summary(counts).items()})
            item.update(_mean_item("travel_time_cost", metrics.travel_time_costs(matched)))
            for group in (families.get(sc, "other"), "all"):
                pooled.setdefault((group, var, planner), []).append(counts)  # one stratum per scenario
        out.append(item)
    pooled_out = [{"family": g, "variant": v, "planner": p, "baseline": study.baseline, **stats.crr_summary(c)}
                  for (g, v, p), c in sorted(pooled.items())]
    return {"study": study.name, "seeds": f"{study.seeds.start}:{study.seeds.stop}", "baseline": study.baseline,
            "results": out, "pooled": pooled_out,
            "pooled_method": "CRR over the paired seeds of the family's (or all) scenarios: 1 - a ratio of sums of "
                             "collisions; its interval is the score interval of a ratio common to the scenarios, "
                             "stratified by scenario (Tang-Tang-Chan numerators and variances summed over "
                             "scenarios); McNemar's exact test on the summed discordant pairs"}


def _mean_item(name: str, values: list[float], lower: float | None = None) -> dict:
    """``{name: mean, name_ci95: [lo, hi], name_n: count}`` (rounded), or ``{name_n: 0}``; ``lower``:
    a bound of the values that the interval respects (``stats.mean_ci``)."""
    m = stats.mean_ci(values, lower)
    if m is None:
        return {f"{name}_n": 0}
    return {name: round(m[0], 4), f"{name}_ci95": None if m[1] is None else [round(x, 4) for x in m[1]],
            f"{name}_n": len(values)}


def _families(study: spec.Study) -> dict[str, str]:
    """Scenario file stem -> network family."""
    return {path.stem: scenario_facts(path)[1] for path in study.scenarios}
