"""How a greedy placement step picks its candidate set (``study.place``): the per-variant figures of
a step's summary, the ranking (CRR, then mean alert lead time, then mean minimum clearance, then
the list order) and the note on what evidence the choice carries. Pure.
"""
from __future__ import annotations

import math
from typing import Any

TIE_BREAKS = ("CRR", "mean alert lead time", "mean minimum clearance", "list order")
"""What decides a greedy step, in order; a step decided by the list order alone carries no evidence."""
ONLY_ONE = "only candidate left"


def _rank_key(row: dict) -> tuple[float, float, float]:
    """A summary row's ranking key, smaller first: CRR, mean alert lead time (s) and mean minimum
    clearance (m), each higher first; a value that is missing ranks last."""
    def desc(v):
        return -v if v is not None else math.inf
    return (desc(row.get("crr")), desc(row.get("mean_alert_lead_time_s")), desc(row.get("mean_min_clearance_m")))


def pick(results: list[dict], names: dict[str, list[str]]) -> tuple[str, dict, str] | None:
    """The best variant of one greedy step from its summary rows: highest CRR, then the longest mean
    alert lead time, then the largest mean minimum clearance, then the first listed;
    ``(variant name, row, what decided it)``, what decided it being one of ``TIE_BREAKS``: the first key on
    which the best row beats every other (``list order`` when they tie on all of them;
    ``ONLY_ONE`` when there was nothing to choose from)."""
    rows = [r for r in results if r.get("role") == "planner" and r["variant"] in names]
    if not rows:
        return None
    order = {n: i for i, n in enumerate(names)}
    ranked = sorted(rows, key=lambda r: (_rank_key(r), order[r["variant"]]))
    best = ranked[0]
    decided = ONLY_ONE if len(ranked) == 1 else TIE_BREAKS[-1]
    if len(ranked) > 1:
        a, b = _rank_key(best), _rank_key(ranked[1])
        decided = next((TIE_BREAKS[i] for i in range(3) if a[i] != b[i] and a[i] != math.inf), TIE_BREAKS[-1])
    return best["variant"], best, decided


def evidence_note(decided_by: str, crr) -> str:
    """Why a greedy step's choice does or does not carry evidence (for the page and ``place.json``);
    empty when its CRR decided it."""
    how = {TIE_BREAKS[-1]: "the first listed was kept", ONLY_ONE: "the only candidate left"}.get(
        decided_by, f"decided by the {decided_by}")
    if crr is None:
        return f"no evidence on safety: CRR undefined (no baseline collision on these seeds); {how}"
    if decided_by == TIE_BREAKS[-1]:
        return f"no evidence: the candidates tied on CRR, lead time and clearance; {how}"
    if decided_by == ONLY_ONE:
        return how
    if decided_by != TIE_BREAKS[0]:
        return f"the candidates tied on CRR; {how}"
    return ""


def outcomes(summary: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Per variant: CRR and its interval pooled over the study's scenarios ('all'), collision rate,
    the mean alert lead time (s) and mean minimum clearance (m) over the scenarios."""
    pooled = {r["variant"]: r for r in summary["pooled"] if r["family"] == "all"}
    out: dict[str, dict] = {}
    for r in summary["results"]:
        if r.get("role") != "planner":
            continue
        o = out.setdefault(r["variant"], {"leads": [], "clearances": [], "collisions": 0, "episodes": 0})
        o["collisions"] += round((r["collision_rate"] or 0.0) * r["episodes"])
        o["episodes"] += r["episodes"]
        if r.get("mean_alert_lead_time_s") is not None:
            o["leads"].append(r["mean_alert_lead_time_s"])
        if r.get("mean_min_clearance_m") is not None:
            o["clearances"].append(r["mean_min_clearance_m"])
    for v, o in out.items():
        p = pooled.get(v, {})
        o.update(crr=p.get("crr"), crr_ci95=p.get("crr_ci95"), crr_note=p.get("crr_note"),
                 collision_rate=o["collisions"] / o["episodes"] if o["episodes"] else None,
                 mean_lead_time_s=sum(o["leads"]) / len(o["leads"]) if o["leads"] else None,
                 mean_min_clearance_m=sum(o["clearances"]) / len(o["clearances"]) if o["clearances"] else None)
    return out
