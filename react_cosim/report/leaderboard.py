"""The benchmark's tables from episode rows (``docs/metrics.md``; pure: standard library and the
report package): a leaderboard with one row per planner, and per scenario the collisions the
privileged bounds avoid and each planner's headroom-normalised CRR.

Rows are episodes rows as text or typed; a study's carry ``scenario_file`` and ``variant`` (a
single run's are keyed by ``scenario``). Pairs are the same scenario (variant), seed and ego.

* Leaderboard, per planner over its finished ego-episodes: the driving score (``report.score``; mean
  with a seeded bootstrap interval, which stays in [0, 1]); CRR against the baseline, pooled over
  the scenarios (stratified score interval, as the study's pooled CRR); at-fault collisions (Wilson
  interval of their rate); secondary collisions per episode (distinct pairs over its egos), hard
  brakes and the progress ratio against the nominal run per ego-episode (bootstrap intervals, at
  or above 0); the travel-time cost against the baseline (Student t).
* Bounds, per scenario (variant): avoidable collisions = nominal - ``oracle``, alert-avoidable =
  nominal - ``alert_oracle``, each with the share of nominal's collisions it is (the bound's CRR
  against nominal, Tang-Tang-Chan score interval).
* Headroom-normalised CRR of each planner = (nominal - planner) / (nominal - ``alert_oracle``)
  collisions over the seeds all three ran, with the seeded paired bootstrap interval over seeds
  (``stats.paired_ratio_ci``: undefined resamples counted, not dropped); undefined, and said so,
  where nominal and ``alert_oracle`` collide equally often.
"""
from __future__ import annotations

import math

from react_cosim.report import metrics, score, stats
from react_cosim.report.stats import format_ci
from react_cosim.scenario.settings import BOUND_PLANNERS

ALERT_ORACLE, ORACLE, NOMINAL = "alert_oracle", "oracle", score.NOMINAL
assert {ALERT_ORACLE, ORACLE} == set(BOUND_PLANNERS), BOUND_PLANNERS


REQUIRED_COLUMNS = ("scenario", "seed", "ego_id", "planner", "status", "collided", "travel_time_s", "progress_m")
"""The episodes columns the tables cannot do without (a missing benchmark column leaves its cells
undefined, said so; a missing one of these is an error: ``study.run_report``)."""


def _collided(r: dict) -> bool:
    return bool(score._flag(r["collided"]))


def _by_planner(rows: list[dict]) -> dict[tuple, dict[str, dict[tuple, dict]]]:
    """stratum -> planner -> pair -> row, finished rows only."""
    out: dict[tuple, dict[str, dict[tuple, dict]]] = {}
    for r in rows:
        if score._ok(r):
            out.setdefault(score.stratum_key(r), {}).setdefault(str(r["planner"]), {})[score.pair_key(r)] = r
    return out


def _mean(name: str, values: list[float], lower: float | None) -> dict:
    m = stats.mean_ci(values, lower)
    return {name: None if m is None else m[0], f"{name}_ci95": None if m is None else m[1], f"{name}_n": len(values)}


def _pair_ids(r: dict) -> list[str] | None:
    """The ``secondary_pairs`` of a row (typed: a list; text: ``;``-joined), None where unknown."""
    v = r.get("secondary_pairs")
    if isinstance(v, str):
        return [p for p in v.split(";") if p]
    return None if v is None else list(v)


def secondary_per_episode(rows: list[dict]) -> list[float]:
    """Secondary collisions per episode (scenario, variant, seed): the distinct pairs over its egos
    (``secondary_pairs``), so that two egos that braked in front of one follower count its pair
    once. A row with a count but without pair ids (written before the column) adds no more than
    its own count: the episode's value is then the largest of these (a lower bound)."""
    pairs: dict[tuple, set] = {}
    unknown: dict[tuple, int] = {}
    for r in rows:
        key = score.stratum_key(r) + (int(r["seed"]),)
        ids, count = _pair_ids(r), int(r.get("secondary_collisions") or 0)
        pairs.setdefault(key, set()).update(ids or ())
        if count and not ids:
            unknown[key] = max(unknown.get(key, 0), count)
    return [float(max(len(ps), unknown.get(key, 0))) for key, ps in pairs.items()]


def _score_note(has_oracle: bool, mine: list[dict], values: list) -> str:
    """Why the score's mean is undefined or over fewer episodes, and the unclassified collisions."""
    if not has_oracle:
        return "undefined: the study has no oracle rows, so EP (and the score) is undefined"
    notes = []
    if len(values) < len(mine):
        notes.append(f"over the {len(values)} of {len(mine)} episodes with an oracle row")
    k = sum(1 for r in mine if score.unclassified(r))
    if k:
        notes.append(f"{k} collision(s) without a classified fault counted as NC = {score.NC_OTHER_COLLISION:g}")
    return "; ".join(notes)


def _planners(rows: list[dict], baseline: str | None) -> list[str]:
    """The planners: the baseline first, the bounds last, the others between in name order."""
    names = sorted({str(r["planner"]) for r in rows})
    rest = [p for p in names if p != baseline and p not in BOUND_PLANNERS]
    return ([baseline] if baseline in names else []) + rest + [p for p in BOUND_PLANNERS if p in names]


def _versus_baseline(by: dict, planner: str, baseline: str | None) -> dict:
    """CRR (pooled over strata) and travel-time cost of ``planner`` against ``baseline``."""
    if baseline is None or planner == baseline:
        return {"crr_note": "the baseline" if planner == baseline else "no baseline"}
    tables, matched = [], []
    for st in by.values():
        mine, base = st.get(planner, {}), st.get(baseline, {})
        pairs = [(mine[k], base[k]) for k in sorted(mine) if k in base]
        if pairs:
            tables.append(stats.PairedCounts.from_outcomes([(_collided(a), _collided(b)) for a, b in pairs]))
            matched += pairs
    if not tables:
        return {"crr_note": f"no episode paired with the baseline {baseline}"}
    crr = stats.crr_summary(tables)
    return {"crr": crr["crr"], "crr_ci95": crr["crr_ci95"], "crr_note": crr.get("crr_note", ""),
            **_mean("travel_time_cost", metrics.travel_time_costs(matched), None)}


def leaderboard_items(rows: list[dict], baseline: str | None) -> list[dict]:
    """One dict per planner (``_planners`` order): episodes, score (mean, interval, count, note),
    CRR against the baseline, at-fault collisions (count, rate interval), secondary collisions per
    episode (``secondary_per_episode``) and hard brakes per ego-episode, travel-time cost."""
    rows = list(rows)
    scored = [r for r in score.score_rows(rows) if score._ok(r)]
    by = _by_planner(rows)
    has_oracle = any(r["planner"] == ORACLE for r in scored)
    out = []
    for p in _planners(scored, baseline):
        mine = [r for r in scored if r["planner"] == p]
        values = [r["score"] for r in mine if r["score"] is not None]
        item = {"planner": p, "episodes": len(mine), **_mean("score", values, 0.0)}
        note = _score_note(has_oracle, mine, values)
        if note:
            item["score_note"] = note
        faults = sum(1 for r in mine if score._flag(r.get("at_fault")))
        secondary = secondary_per_episode(mine)
        item.update(at_fault=faults, at_fault_rate_ci95=stats.wilson(faults, len(mine)), secondary_total=int(sum(secondary)))
        item.update(_mean("secondary", secondary, 0.0))
        item.update(_mean("hard_brakes", [float(r.get("hard_brakes") or 0) for r in mine], 0.0))
        item.update(_mean("progress_ratio", [r["progress_ratio_nominal"] for r in mine
                                             if r["progress_ratio_nominal"] is not None], 0.0))
        item.update(_versus_baseline(by, p, baseline))
        out.append(item)
    return out


def _f(v, nd: int = 2) -> str:
    return "" if v is None else f"{v:.{nd}f}"


LEADERBOARD_HEAD = ["planner", "episodes", "score", "score 95% CI", "CRR vs baseline", "CRR 95% CI",
                    "at-fault collisions", "at-fault rate 95% CI", "secondary collisions", "secondary per episode",
                    "95% CI", "travel-time cost", "95% CI", "hard brakes per episode", "95% CI",
                    "progress / nominal's", "95% CI", "note"]


def leaderboard_table(items: list[dict]) -> list[list]:
    """The leaderboard's cells (``LEADERBOARD_HEAD``)."""
    return [[it["planner"], it["episodes"], _f(it["score"], 3), format_ci(it["score_ci95"]), _f(it.get("crr")),
             format_ci(it.get("crr_ci95")), it["at_fault"], format_ci(it["at_fault_rate_ci95"]), it["secondary_total"],
             _f(it["secondary"]), format_ci(it["secondary_ci95"]), _f(it.get("travel_time_cost"), 3),
             format_ci(it.get("travel_time_cost_ci95")), _f(it["hard_brakes"]), format_ci(it["hard_brakes_ci95"]),
             _f(it["progress_ratio"]), format_ci(it["progress_ratio_ci95"]),
             "; ".join(n for n in (it.get("score_note", ""), it.get("crr_note", "")) if n)] for it in items]


def _bound(nominal: dict, bound: dict, name: str) -> dict:
    """Collisions of nominal and a bound over the pairs both ran, the difference and the bound's
    CRR against nominal (the share of nominal's collisions it avoids) with its score interval."""
    keys = sorted(k for k in nominal if k in bound)
    if not bound:
        return {f"{name}_note": f"no {name} rows"}
    if not keys:
        return {f"{name}_note": f"no {name} episode paired with nominal"}
    counts = stats.PairedCounts.from_outcomes([(_collided(bound[k]), _collided(nominal[k])) for k in keys])
    crr = stats.crr_summary(counts)
    return {f"{name}_pairs": len(keys), f"{name}_nominal": crr["baseline_collisions"],
            f"{name}_collisions": crr["planner_collisions"],
            f"{name}_avoidable": crr["baseline_collisions"] - crr["planner_collisions"],
            f"{name}_share": crr["crr"], f"{name}_share_ci95": crr["crr_ci95"], f"{name}_note": crr.get("crr_note", "")}


def headroom_items(rows: list[dict]) -> tuple[list[dict], list[dict]]:
    """(per scenario (variant): the bounds' avoidable collisions (``_bound``); per scenario and
    planner other than nominal and alert_oracle: the headroom-normalised CRR with its paired
    bootstrap interval, or a note why it is undefined). No scenario is left out."""
    bounds, headroom = [], []
    for st, planners in sorted(_by_planner(rows).items()):
        nominal, alert = planners.get(NOMINAL, {}), planners.get(ALERT_ORACLE, {})
        base = {"scenario": st[0], "variant": st[1]}
        if not nominal:
            bounds.append({**base, "note": "no nominal rows: the bounds cannot be compared"})
        else:
            bounds.append({**base, **_bound(nominal, planners.get(ORACLE, {}), ORACLE),
                           **_bound(nominal, alert, ALERT_ORACLE)})
        for p in sorted(set(planners) - {NOMINAL, ALERT_ORACLE}):
            headroom.append({**base, "planner": p, **_headroom(nominal, planners[p], alert)})
    return bounds, headroom


def _headroom(nominal: dict, mine: dict, alert: dict) -> dict:
    """(nominal - planner) / (nominal - alert_oracle) collisions over the pairs all three ran."""
    if not nominal or not alert:
        return {"note": f"undefined: no {'nominal' if not nominal else ALERT_ORACLE} rows"}
    keys = sorted(k for k in mine if k in nominal and k in alert)
    if not keys:
        return {"note": "undefined: no seed that nominal, this planner and alert_oracle all ran"}
    n = [float(_collided(nominal[k])) for k in keys]
    x = [a - float(_collided(mine[k])) for a, k in zip(n, keys)]
    y = [a - float(_collided(alert[k])) for a, k in zip(n, keys)]
    out = {"pairs": len(keys), "nominal": int(sum(n)), "collisions": int(sum(n) - sum(x)),
           "alert_oracle": int(sum(n) - sum(y))}
    if sum(y) == 0:
        return {**out, "note": f"undefined: nominal and alert_oracle collide equally often ({out['nominal']} of "
                               f"{len(keys)}): no headroom to normalise by"}
    ratio, ci, note = stats.paired_ratio_ci(x, y)
    return {**out, "headroom_crr": ratio, "headroom_crr_ci95": ci, "note": note}


BOUNDS_HEAD = ["scenario", "variant", "pairs", "nominal collisions", "oracle collisions", "avoidable (nominal - oracle)",
               "avoidable share", "95% CI", "alert_oracle collisions", "alert-avoidable (nominal - alert_oracle)",
               "alert-avoidable share", "95% CI", "note"]
HEADROOM_HEAD = ["scenario", "variant", "planner", "pairs", "nominal collisions", "planner collisions",
                 "alert_oracle collisions", "headroom-normalised CRR", "95% CI (paired bootstrap)", "note"]


def bounds_table(items: list[dict]) -> list[list]:
    """The bounds table's cells (``BOUNDS_HEAD``)."""
    out = []
    for it in items:
        o, a = ORACLE, ALERT_ORACLE
        notes = [it.get("note", "")] + [f"{name}: {it[f'{name}_note']}" for name in (o, a) if it.get(f"{name}_note")]
        out.append([it["scenario"], it["variant"], it.get(f"{o}_pairs", it.get(f"{a}_pairs", "")),
                    it.get(f"{o}_nominal", it.get(f"{a}_nominal", "")), it.get(f"{o}_collisions", ""),
                    it.get(f"{o}_avoidable", ""), _f(it.get(f"{o}_share")), format_ci(it.get(f"{o}_share_ci95")),
                    it.get(f"{a}_collisions", ""), it.get(f"{a}_avoidable", ""), _f(it.get(f"{a}_share")),
                    format_ci(it.get(f"{a}_share_ci95")), "; ".join(n for n in notes if n)])
    return out


def headroom_table(items: list[dict]) -> list[list]:
    """The headroom table's cells (``HEADROOM_HEAD``)."""
    return [[it["scenario"], it["variant"], it["planner"], it.get("pairs", ""), it.get("nominal", ""),
             it.get("collisions", ""), it.get("alert_oracle", ""), _f(it.get("headroom_crr")),
             _ci_open(it.get("headroom_crr_ci95")), it.get("note", "")] for it in items]


def _ci_open(ci) -> str:
    """``format_ci`` for an interval whose ends may lie on either side of 0 or beyond 1, or be
    unbounded (None below, ``inf`` above)."""
    if not ci:
        return ""
    lo = "-inf" if ci[0] is None else f"{ci[0]:.2f}"
    return f"[{lo}, {'inf' if math.isinf(ci[1]) else f'{ci[1]:.2f}'}]"


def tables(rows: list[dict], baseline: str | None) -> list[tuple[str, list[str], list[list]]]:
    """The report's benchmark tables: (title, header, cells) of the leaderboard, the bounds and the
    headroom-normalised CRR."""
    rows = list(rows)
    bounds, headroom = headroom_items(rows)
    return [("Leaderboard", LEADERBOARD_HEAD, leaderboard_table(leaderboard_items(rows, baseline))),
            ("Privileged bounds per scenario", BOUNDS_HEAD, bounds_table(bounds)),
            ("Headroom-normalised CRR", HEADROOM_HEAD, headroom_table(headroom))]


NOTES = (score.DEFINITION,
         "Leaderboard intervals: a seeded bootstrap for the mean score, secondary collisions (per episode, each pair "
         "once over its egos), hard brakes and the progress ratio against the nominal run of the same seed; the "
         "stratified score interval for CRR (pooled over the scenarios); Wilson for the at-fault rate; Student t for "
         "the travel-time cost.",
         "Bounds: avoidable = nominal - oracle collisions, alert-avoidable = nominal - alert_oracle, over the seeds "
         "both ran; the share is the bound's CRR against nominal (Tang-Tang-Chan score interval). Headroom-normalised "
         "CRR = (nominal - planner) / (nominal - alert_oracle) collisions, with the percentile interval of a seeded "
         "paired bootstrap over seeds (2,000 resamples; a resample without headroom has no ratio: it is counted beyond "
         "both ends, and the note gives their share); no interval where every seed gives the same ratio; undefined "
         "where nominal and alert_oracle collide equally often.")
"""The definitions the report prints above the benchmark tables."""
