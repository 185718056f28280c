"""Results files of a run: ``episodes.csv`` (deterministic), ``timing.csv`` (wall clock) and
``summary.json``. Pure: standard library only.

``episodes.csv`` holds everything that depends only on scenario and seed, so two runs of the same
scenario and seeds give byte-identical files; wall-clock times differ between runs and machines,
so they go to ``timing.csv`` (per episode) and ``summary.json``.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import NamedTuple

EPISODE_COLUMNS = ["scenario", "seed", "ego_id", "planner", "incidents", "status", "collided", "collision_time_s",
                   "collision_with", "min_clearance_m", "sim_time_s", "arrived", "travel_time_s",
                   "mean_tracking_error_m", "alerts_sent", "alerts_delivered", "alerts_lost", "alerts_out_of_range",
                   "alerts_accepted", "alerts_rejected", "rejected_by_reason", "first_valid_alert_s", "closest_approach_s",
                   "alert_lead_time_s", "attack_sent", "attack_delivered", "progress_m", "planner_calls",
                   "planner_active_steps", "format_failures", "clipped_plans",
                   "accident_frames", "framewise_collision_frames", "mean_mcd_m", "message"]
DRAWN_COLUMNS = ["incident_type", "incident_edge", "incident_lane", "incident_pos_m", "incident_x_m", "incident_y_m",
                 "incident_trigger_m"]  # after EPISODE_COLUMNS when the scenario draws incidents per seed
VLM_COLUMNS = ["answers_without_reasoning"]  # after DRAWN_COLUMNS, when the run's planner is the VLM
DEMAND_COLUMNS = ["stuck_vehicles"]  # last, when the scenario's demand comes from randomTrips
BENCH_COLUMNS = ["at_fault", "braking_induced", "secondary_collisions", "low_ttc_time_s", "hard_brakes",
                 "max_decel_mps2", "peak_jerk_mps3", "lane_changes", "collision_type", "secondary_pairs"]
"""The benchmark's per-episode measurements (``sim.bench_metrics``, ``docs/metrics.md``): last in
every episodes.csv, so that the columns before them read as they did before."""
STUDY_COLUMNS = EPISODE_COLUMNS + DRAWN_COLUMNS + VLM_COLUMNS + DEMAND_COLUMNS + BENCH_COLUMNS
"""Every column of a study's episodes table (a row that lacks some of them leaves them NULL)."""
TIMING_COLUMNS = ["seed", "ego_id", "wall_time_s", "sim_time_s", "real_time_factor", "planner_calls",
                  "planner_wall_ms_mean", "planner_wall_ms_p50", "planner_wall_ms_p95", "deadline_misses",
                  "messages_dropped"]


class ColumnType(NamedTuple):
    """The type of one results column: ``kind`` is ``str``, ``int``, ``bool``, ``float`` or ``counts``
    (reason -> count, written ``reason=n;...`` in episodes.csv); ``decimals``: a float's digits after
    the point in episodes.csv; ``is_list``: several values joined by ``;`` there (one per drawn
    incident). The database and its exports store the value (``sql``); ``parse`` reads the
    episodes.csv text ('' is no value: None, or an empty map for ``counts``), ``text`` writes it back."""

    kind: str
    decimals: int = 0
    is_list: bool = False

    @property
    def sql(self) -> str:
        """The DuckDB type."""
        base = {"str": "VARCHAR", "int": "BIGINT", "bool": "BOOLEAN", "float": "DOUBLE",
                "counts": "MAP(VARCHAR, BIGINT)"}[self.kind]
        return base + "[]" if self.is_list else base

    def parse(self, text):
        """The typed value of an episodes.csv cell (a value already typed is kept)."""
        if not isinstance(text, str):
            return text
        if self.is_list:
            return None if text == "" else [self._one(t) for t in text.split(";")]
        return self._one(text)

    def _one(self, text: str):
        if self.kind == "str":
            return text
        if self.kind == "counts":
            pairs = (item.split("=", 1) for item in text.split(";") if item)
            return {k: int(n) for k, n in sorted(pairs)}
        if text == "":
            return None
        if self.kind == "bool":
            if text not in ("0", "1", "True", "False", "true", "false"):
                raise ValueError(f"expected 0 or 1, got {text!r}")
            return text in ("1", "True", "true")
        return int(text) if self.kind == "int" else float(text)

    def text(self, value) -> str:
        """The episodes.csv cell of a typed value (the inverse of ``parse``)."""
        if self.is_list:
            return "" if value is None else ";".join(self._text_one(v) for v in value)
        return self._text_one(value)

    def _text_one(self, value) -> str:
        if value is None:
            return ""
        if self.kind == "counts":
            return ";".join(f"{k}={n}" for k, n in sorted(value.items()) if n)
        if self.kind == "bool":
            return str(int(value))
        return _fmt(value, self.decimals) if self.kind == "float" else str(value)


def _types(kind: str, names: str, decimals: int = 0, is_list: bool = False) -> dict[str, ColumnType]:
    return {n: ColumnType(kind, decimals, is_list) for n in names.split()}


COLUMN_TYPES: dict[str, ColumnType] = {
    **_types("str", "scenario ego_id planner status collision_with message collision_type"),
    **_types("int", "secondary_collisions hard_brakes lane_changes"),
    **_types("bool", "at_fault braking_induced"),
    **_types("str", "secondary_pairs", is_list=True),
    **_types("float", "low_ttc_time_s max_decel_mps2 peak_jerk_mps3", 2),
    **_types("int", "seed alerts_sent alerts_delivered alerts_lost alerts_out_of_range alerts_accepted alerts_rejected "
                    "attack_sent attack_delivered planner_calls planner_active_steps format_failures clipped_plans "
                    "accident_frames framewise_collision_frames stuck_vehicles answers_without_reasoning"),
    **_types("bool", "incidents collided arrived"),
    **_types("float", "collision_time_s sim_time_s travel_time_s first_valid_alert_s closest_approach_s "
                      "alert_lead_time_s progress_m", 1),
    **_types("float", "min_clearance_m mean_tracking_error_m mean_mcd_m", 3),
    **_types("counts", "rejected_by_reason"),
    **_types("str", "incident_type incident_edge", is_list=True),
    **_types("int", "incident_lane", is_list=True),
    **_types("float", "incident_pos_m incident_x_m incident_y_m incident_trigger_m", 2, is_list=True),
}
"""The type of every column of ``episode_columns`` (the one place: the study database, its Parquet
export and every reader take it from here; a column without a type is refused there)."""


def column_type(name: str) -> ColumnType:
    """The type of an episodes column; a clear error for a column that has none."""
    try:
        return COLUMN_TYPES[name]
    except KeyError:
        raise KeyError(f"episodes column {name!r} has no type in report.results.COLUMN_TYPES") from None


def typed_row(row: dict) -> dict:
    """An episodes.csv row (strings) with each value typed by ``COLUMN_TYPES``; a missing column is no value."""
    return {c: column_type(c).parse(v) for c, v in row.items()}


def text_row(row: dict, names=None) -> dict[str, str]:
    """A typed row's ``names`` (default: all) as episodes.csv writes them (the inverse of ``typed_row``)."""
    return {c: column_type(c).text(row[c]) for c in (row if names is None else names)}


def _fmt(v: float | None, nd: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    return f"{v:.{nd}f}"


def percentile(values: list[float], q: float) -> float | None:
    """Linear-interpolation percentile (numpy's default), None for no values."""
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q / 100.0
    lo = math.floor(k)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def episode_columns(drawn: bool = False, random_trips: bool = False, vlm: bool = False) -> list[str]:
    """The columns of ``episodes.csv``: ``EPISODE_COLUMNS``, then ``DRAWN_COLUMNS`` for a scenario
    that draws its incidents per seed (where the drawn incident was: type, edge, lane, position along
    the edge and map position in m, trigger distance in m; several drawn incidents joined by ``;``),
    then ``VLM_COLUMNS`` for a run of the VLM planner (its answers that parsed but had no reasoning
    line before the residuals, as the prompt asks; they are used, unlike format failures),
    then ``DEMAND_COLUMNS`` for one whose demand comes from randomTrips (background vehicles standing
    still 60 s or more at the end of the episode: a gridlock, or a queue behind a wreck that still
    blocks; an episode shorter than 60 s cannot show any), and last ``BENCH_COLUMNS`` (every run)."""
    return EPISODE_COLUMNS + (DRAWN_COLUMNS if drawn else []) + (VLM_COLUMNS if vlm else []) + \
        (DEMAND_COLUMNS if random_trips else []) + BENCH_COLUMNS


def drawn_fields(drawn: list) -> dict[str, str]:
    """The ``DRAWN_COLUMNS`` of one episode's drawn incidents (``react_cosim.scenario.draw.Drawn``);
    empty without any."""
    if not drawn:
        return {}
    names = ("type", "edge", "lane", "pos_m", "x_m", "y_m", "trigger_m")
    return {col: ";".join(_fmt(v, 2) if v is None or isinstance(v, float) else str(v)
                          for v in (getattr(d, n) for d in drawn)) for col, n in zip(DRAWN_COLUMNS, names)}


def bench_fields(e, ok: bool) -> dict:
    """The ``BENCH_COLUMNS`` of one ego's record (``EgoRecord.bench``): fault and braking-induced
    only for a collision that was classified, the floats only for an ego that departed; every cell
    empty for a record without measurements (a test double)."""
    b = getattr(e, "bench", None)
    if b is None:
        return dict.fromkeys(BENCH_COLUMNS, "")
    hit = ok and e.collided and b.at_fault is not None
    ran = e.departed_s is not None
    return {"at_fault": int(b.at_fault) if hit else "", "braking_induced": int(bool(b.braking_induced)) if hit else "",
            "secondary_collisions": len(b.secondary_pairs), "low_ttc_time_s": _fmt(b.low_ttc_time_s if ran else None, 2),
            "hard_brakes": b.hard_brakes, "max_decel_mps2": _fmt(b.max_decel_mps2 if ran else None, 2),
            "peak_jerk_mps3": _fmt(b.peak_jerk_mps3 if ran else None, 2), "lane_changes": b.lane_changes,
            "collision_type": b.collision_type if hit else "", "secondary_pairs": pair_ids(b.secondary_pairs)}


def pair_ids(pairs) -> str:
    """The ``secondary_pairs`` cell: each pair's two vehicle ids sorted and joined by ``|``, the
    pairs sorted and joined by ``;`` (SUMO refuses both characters in an id)."""
    return ";".join(sorted("|".join(sorted(p)) for p in pairs))


def episode_rows(result) -> list[dict]:
    """One dict per ego of an EpisodeResult, keyed by EPISODE_COLUMNS (and DRAWN_COLUMNS when its
    incidents were drawn, VLM_COLUMNS when its planner is the VLM)."""
    rows = []
    for e in result.egos:
        links = result.v2x_links.get(e.ego_id, {})
        rsu = links.get("rsu", {})
        att = links.get("attack", {})
        rej = e.v2x.get("rejected", {})
        travel = (e.arrival_time_s - e.departed_s) if (e.arrived and e.departed_s is not None) else None
        rows.append({
            "scenario": result.scenario, "seed": result.seed, "ego_id": e.ego_id, "planner": result.planner,
            "incidents": int(result.incidents), "status": result.status,
            "collided": int(e.collided) if result.status == "ok" else "",
            "collision_time_s": _fmt(e.collision_time_s, 1), "collision_with": e.collision_with,
            "min_clearance_m": _fmt(e.min_clearance_m), "sim_time_s": _fmt(result.sim_time_s, 1),
            "arrived": int(e.arrived), "travel_time_s": _fmt(travel, 1),
            "mean_tracking_error_m": _fmt(e.tracking_err_sum_m / e.tracking_n if e.tracking_n else None),
            "alerts_sent": rsu.get("sent", 0), "alerts_delivered": rsu.get("delivered", 0),
            "alerts_lost": rsu.get("lost", 0), "alerts_out_of_range": rsu.get("out_of_range", 0),
            "alerts_accepted": e.v2x.get("accepted", 0), "alerts_rejected": sum(rej.values()),
            "rejected_by_reason": ";".join(f"{k}={v}" for k, v in sorted(rej.items()) if v),
            "first_valid_alert_s": _fmt(e.v2x.get("first_valid_t_s"), 1),
            "closest_approach_s": _fmt(e.closest_hazard_s, 1), "alert_lead_time_s": _fmt(e.alert_lead_time_s, 1),
            "attack_sent": att.get("sent", 0), "attack_delivered": att.get("delivered", 0),
            "progress_m": _fmt(e.progress_m, 1), "planner_calls": e.react.get("calls", 0),
            "planner_active_steps": e.react.get("active_steps", 0),
            "format_failures": e.react.get("format_failures", 0),
            "clipped_plans": e.react.get("clipped", 0), "accident_frames": e.accident_frames,
            "framewise_collision_frames": e.framewise_collision_frames,
            "mean_mcd_m": _fmt(e.mcd_sum_m / e.mcd_n if e.mcd_n else None),
            "message": result.message if result.status != "ok" else ("" if e.departed_s is not None else "ego never departed"),
            **drawn_fields(getattr(result, "drawn", [])),
            **({"answers_without_reasoning": e.react.get("answers_without_reasoning", 0)} if result.planner == "vlm" else {}),
            **({} if getattr(result, "stuck_vehicles", None) is None else {"stuck_vehicles": result.stuck_vehicles}),
            **bench_fields(e, result.status == "ok"),
        })
    return rows


class ResultWriter:
    """Appends rows as episodes finish (flushed each time), then writes summary.json.

    ``kept`` (a resumed folder's complete seeds, ``report.outdir.Kept``) is written first; at
    ``close`` both CSV files are rewritten in seed order, so a resumed run's files equal those of a
    run that never stopped. ``drawn``: the scenario draws incidents per seed (``DRAWN_COLUMNS`` too);
    ``random_trips``: its demand comes from randomTrips (``DEMAND_COLUMNS`` too); ``vlm``: the run's
    planner is the VLM (``VLM_COLUMNS`` too)."""

    def __init__(self, out_dir: Path, kept=None, drawn: bool = False, random_trips: bool = False, vlm: bool = False):
        self.out_dir = Path(out_dir)
        self.columns = episode_columns(drawn, random_trips, vlm)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.rows: list[dict] = []
        self.timing_rows: list[dict] = []
        self.wall_s = 0.0
        self.sim_s = 0.0
        if kept is not None:
            self._keep(kept)
        # the kept rows are in place (written through a temporary file) before the files are opened to append
        _write_csv(self.out_dir / "episodes.csv", self.columns, self.rows)
        _write_csv(self.out_dir / "timing.csv", TIMING_COLUMNS, self.timing_rows)
        self._ep = open(self.out_dir / "episodes.csv", "a", newline="", encoding="utf-8")
        self._tm = open(self.out_dir / "timing.csv", "a", newline="", encoding="utf-8")
        self.ep_writer = csv.DictWriter(self._ep, fieldnames=self.columns, lineterminator="\n")
        self.tm_writer = csv.DictWriter(self._tm, fieldnames=TIMING_COLUMNS, lineterminator="\n")
        self.planner_wall_ms: list[float] = []  # every REACT query's wall time (ms), all episodes
        self.deadline_misses = 0  # queries whose wall time exceeded their sim-time latency

    def _keep(self, kept) -> None:
        """Take a resumed folder's rows of complete seeds and count their times."""
        self.rows.extend({k: r.get(k, "") for k in self.columns} for r in kept.episodes)
        self.timing_rows.extend({k: r.get(k, "") for k in TIMING_COLUMNS} for r in kept.timing)
        for seed in sorted({int(r["seed"]) for r in kept.timing}):
            first = next(r for r in kept.timing if int(r["seed"]) == seed)
            self.wall_s += float(first["wall_time_s"] or 0.0)
            self.sim_s += float(first["sim_time_s"] or 0.0)

    def add(self, result) -> list[dict]:
        """Write one episode's per-ego rows to episodes.csv and timing.csv, add its times to the totals; return the rows."""
        rows = episode_rows(result)
        for r in rows:
            self.ep_writer.writerow(r)
            rtf = result.sim_time_s / result.wall_time_s if result.wall_time_s > 0 else 0.0
            ego = next((e for e in result.egos if e.ego_id == r["ego_id"]), None)
            walls = ego.wall_ms if ego else []
            misses = int(ego.react.get("deadline_misses", 0)) if ego else 0
            self.planner_wall_ms.extend(walls)
            self.deadline_misses += misses
            row = {"seed": result.seed, "ego_id": r["ego_id"], "wall_time_s": _fmt(result.wall_time_s),
                   "sim_time_s": _fmt(result.sim_time_s, 1), "real_time_factor": _fmt(rtf, 1),
                   "planner_calls": len(walls), "planner_wall_ms_mean": _fmt(sum(walls) / len(walls) if walls else None),
                   "planner_wall_ms_p50": _fmt(percentile(walls, 50)),
                   "planner_wall_ms_p95": _fmt(percentile(walls, 95)), "deadline_misses": misses,
                   "messages_dropped": getattr(result, "messages_dropped", 0)}
            self.tm_writer.writerow(row)
            self.timing_rows.append(_as_read(row))
        self._ep.flush()
        self._tm.flush()
        self.rows.extend(_as_read(r) for r in rows)
        self.wall_s += result.wall_time_s
        self.sim_s += result.sim_time_s
        return rows

    def close(self, summary: dict) -> Path:
        """Close both CSV files (rewritten in seed order) and write ``summary`` to summary.json
        (through a temporary file); return its path."""
        self._ep.close()
        self._tm.close()
        for name, cols, rows in (("episodes.csv", self.columns, self.rows), ("timing.csv", TIMING_COLUMNS, self.timing_rows)):
            ordered = sorted(rows, key=lambda r: int(r["seed"]))
            if ordered != rows:
                _write_csv(self.out_dir / name, cols, ordered)
        path = self.out_dir / "summary.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        tmp.replace(path)
        return path


def _as_read(row: dict) -> dict:
    """A row as csv.DictReader gives it back: every value a string ('' for None)."""
    return {k: "" if v is None else str(v) for k, v in row.items()}


def _write_csv(path: Path, columns: list[str], rows: list[dict]) -> None:
    """Replace a CSV file atomically."""
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in columns})
    tmp.replace(path)


def shared_column_differences(old_text: str, new_text: str) -> list[str]:
    """How two episodes.csv texts differ in the columns both have (the cells compared as text, so
    byte for byte), and which of the old file's columns the new one lacks; empty when they agree.
    New columns of the new file are not compared (a run may add columns, never change one)."""
    old, new = list(csv.reader(old_text.splitlines())), list(csv.reader(new_text.splitlines()))
    if not old or not new:
        return [] if old == new else ["one file is empty"]
    problems = [f"column {c} is gone" for c in old[0] if c not in new[0]]
    if len(old) != len(new):
        return problems + [f"{len(old) - 1} rows before, {len(new) - 1} now"]
    at = {c: new[0].index(c) for c in old[0] if c in new[0]}
    for n, (a, b) in enumerate(zip(old[1:], new[1:]), 1):
        problems += [f"row {n} column {c}: {a[k]!r} -> {b[at[c]]!r}" for k, c in enumerate(old[0])
                     if c in at and a[k] != b[at[c]]]
    return problems
