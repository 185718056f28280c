"""The REACT driving score of one ego-episode, in the style of NAVSIM's PDM score (the one place
it is computed; formulas and thresholds in ``docs/metrics.md``). Pure: standard library only.

    score = NC x (5 TTC + 5 EP + 2 C) / 12

* NC (no collision): 0 for an at-fault or a braking-induced collision of the ego, 1/2 for any
  other collision of the ego (one whose fault was not classified included), 1 for none;
* TTC: 1 if the ego's time to collision never fell under 1.5 s (``low_ttc_time_s`` = 0), else 0;
* EP (ego progress): the ego's ``progress_m`` over the ``oracle`` planner's on the same scenario
  (variant), seed and ego, capped at 1 (1 where the oracle itself progressed less than
  ``EP_MIN_PROGRESS_M``); undefined without an oracle row, and then so is the score;
* C (comfort): 1 within nuPlan's thresholds (peak deceleration <= 4.05 m/s^2, peak |jerk| <= 4.13
  m/s^3), else 0.

Rows are episodes.csv rows as text or typed (``report.results.typed_row``, the study database's).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable

ORACLE = "oracle"
NOMINAL = "nominal"
WEIGHT_TTC, WEIGHT_EP, WEIGHT_C = 5.0, 5.0, 2.0
NC_OTHER_COLLISION = 0.5
TTC_BOUND_S = 1.5  # the episodes.csv column counts the time under this (sim.bench_metrics.TTC_THRESHOLD_S)
COMFORT_DECEL_MPS2 = 4.05
COMFORT_JERK_MPS3 = 4.13
EP_MIN_PROGRESS_M = 5.0  # below this oracle progress, EP is 1 (NAVSIM's progress threshold)

DEFINITION = (f"Driving score = NC x ({WEIGHT_TTC:g} TTC + {WEIGHT_EP:g} EP + {WEIGHT_C:g} C) / "
              f"{WEIGHT_TTC + WEIGHT_EP + WEIGHT_C:g} per ego-episode (docs/metrics.md): NC = 0 for an at-fault or "
              f"braking-induced collision, {NC_OTHER_COLLISION:g} for another collision (an unclassified one "
              f"included), 1 for none; TTC = 1 if the ego's TTC never fell under {TTC_BOUND_S:g} s; EP = progress "
              f"over the oracle's on the same variant, seed and ego, capped at 1; C = 1 within "
              f"{COMFORT_DECEL_MPS2:g} m/s^2 deceleration and {COMFORT_JERK_MPS3:g} m/s^3 jerk. Without oracle rows "
              "EP and the score are undefined.")


def _num(v) -> float | None:
    """A cell as a number: None for no value."""
    return None if v is None or v == "" else float(v)


def _flag(v) -> bool | None:
    """A cell as a truth value: None for no value."""
    if v is None or v == "":
        return None
    return v in ("1", "True", "true") if isinstance(v, str) else bool(v)


def _ok(row: dict) -> bool:
    return row.get("status") == "ok" and _flag(row.get("collided")) is not None


def unclassified(row: dict) -> bool:
    """A finished ego-episode whose collision has no fault (``at_fault`` empty: its parties were
    gone when it was registered); it counts as "any other collision" (NC = 1/2)."""
    return _ok(row) and bool(_flag(row["collided"])) and _flag(row.get("at_fault")) is None


def no_collision(row: dict) -> float | None:
    """NC of an ego-episode; None when it did not finish. An unclassified collision (``unclassified``)
    is "any other collision": 1/2."""
    if not _ok(row):
        return None
    if not _flag(row["collided"]):
        return 1.0
    fault, induced = _flag(row.get("at_fault")), _flag(row.get("braking_induced"))
    return 0.0 if fault or induced else NC_OTHER_COLLISION


def ttc_within_bound(row: dict) -> float | None:
    """TTC term: 1 when the time with TTC under the bound is 0, else 0; None without the column."""
    low = _num(row.get("low_ttc_time_s"))
    return None if low is None else float(low <= 0.0)


def comfort(row: dict) -> float | None:
    """C term: 1 within both comfort thresholds, else 0; None without the columns."""
    decel, jerk = _num(row.get("max_decel_mps2")), _num(row.get("peak_jerk_mps3"))
    if decel is None or jerk is None:
        return None
    return float(decel <= COMFORT_DECEL_MPS2 and jerk <= COMFORT_JERK_MPS3)


def ego_progress(row: dict, oracle_row: dict | None) -> float | None:
    """EP: progress over the oracle's on the same key, capped at 1; None without an oracle row."""
    mine = _num(row.get("progress_m"))
    best = None if oracle_row is None or not _ok(oracle_row) else _num(oracle_row.get("progress_m"))
    if mine is None or best is None:
        return None
    if best < EP_MIN_PROGRESS_M:
        return 1.0
    return max(0.0, min(1.0, mine / best))


def progress_ratio(row: dict, nominal_row: dict | None) -> float | None:
    """Progress over the nominal run's on the same key (not capped); None without one or when the
    nominal ego did not move."""
    mine = _num(row.get("progress_m"))
    base = None if nominal_row is None or not _ok(nominal_row) else _num(nominal_row.get("progress_m"))
    if mine is None or base is None or base <= 0.0:
        return None
    return mine / base


def score(row: dict, oracle_row: dict | None) -> dict:
    """The terms and the score of one ego-episode (``nc``, ``ttc``, ``ep``, ``c``, ``score``), and
    ``score_note`` saying why the score is undefined (None) where it is."""
    terms = {"nc": no_collision(row), "ttc": ttc_within_bound(row), "ep": ego_progress(row, oracle_row),
             "c": comfort(row)}
    missing = [k for k, v in terms.items() if v is None]
    nc, ttc, ep, c = terms["nc"], terms["ttc"], terms["ep"], terms["c"]
    if nc is not None and ttc is not None and ep is not None and c is not None:
        total = WEIGHT_TTC * ttc + WEIGHT_EP * ep + WEIGHT_C * c
        return {**terms, "score": nc * total / (WEIGHT_TTC + WEIGHT_EP + WEIGHT_C), "score_note": ""}
    if not _ok(row):
        why = "the episode did not finish"
    elif missing == ["ep"] and oracle_row is None:
        why = "no oracle row for this scenario, variant, seed and ego: EP is undefined"
    else:
        why = f"no value for {', '.join(missing)}"
    return {**terms, "score": None, "score_note": why}


def stratum_key(row: dict) -> tuple[str, str]:
    """The scenario (file) and variant of a row (a single run's rows have no variant: ''; a missing
    or empty variant is '')."""
    return str(row.get("scenario_file", row.get("scenario"))), str(row.get("variant") or "")


def pair_key(row: dict) -> tuple[int, str]:
    """What pairs rows inside a stratum: seed and ego."""
    return int(row["seed"]), str(row["ego_id"])


def row_key(row: dict) -> tuple:
    """What pairs a row with the oracle's and the nominal run's (the one pairing key of the
    benchmark's tables): ``stratum_key`` + ``pair_key``."""
    return stratum_key(row) + pair_key(row)


def score_rows(rows: Iterable[dict], key: Callable[[dict], tuple] = row_key) -> list[dict]:
    """Each row with its score's terms (``score``), and ``progress_ratio_nominal`` against the
    nominal planner's row of the same key (None without one)."""
    rows = list(rows)
    oracle = {key(r): r for r in rows if r.get("planner") == ORACLE}
    nominal = {key(r): r for r in rows if r.get("planner") == NOMINAL}
    return [{**r, **score(r, oracle.get(key(r))), "progress_ratio_nominal": progress_ratio(r, nominal.get(key(r)))}
            for r in rows]
