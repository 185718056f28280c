"""The study's results database: one embedded DuckDB file, written only by the coordinating process.

Tables:

* ``episodes``: one row per episode and ego, every ``episodes.csv`` column (as ``react-cosim run``
  writes it, text; the drawn incident's and the demand's columns empty where they do not apply), plus ``variant``,
  ``role`` (``baseline`` or ``planner``), the scenario file's
  stem ``scenario_file`` and one column per override path of the study (JSON text of its value);
* ``variants``: per scenario file and variant, its overrides and resolved scenario (JSON) and the
  configuration hash;
* ``provenance``: key / value (project version, git commit, package versions, the study file).

Each finished episode is committed in one transaction, so an interrupted study loses at most the
episodes in flight.
"""
from __future__ import annotations

import json
from pathlib import Path

import duckdb

from react_cosim.report.results import DEMAND_COLUMNS, DRAWN_COLUMNS, EPISODE_COLUMNS

DB_FILE = "results.duckdb"
KEY_COLUMNS = ("scenario_file", "variant", "planner", "seed")


def _q(name: str) -> str:
    """A quoted SQL identifier."""
    return '"' + name.replace('"', '""') + '"'


class ResultsDB:
    """Open (or create) ``folder/results.duckdb`` for a study with these override paths."""

    def __init__(self, folder: Path, override_paths: list[str]):
        self.path = Path(folder) / DB_FILE
        self.override_paths = list(override_paths)
        self.con = duckdb.connect(str(self.path))
        cols = ["scenario_file VARCHAR", "variant VARCHAR", "role VARCHAR"]
        every = EPISODE_COLUMNS + DRAWN_COLUMNS + DEMAND_COLUMNS
        cols += [f"{_q(c)} {'INTEGER' if c == 'seed' else 'VARCHAR'}" for c in every]
        cols += [f"{_q('set:' + p)} VARCHAR" for p in self.override_paths]
        self.con.execute(f"CREATE TABLE IF NOT EXISTS episodes ({', '.join(cols)})")
        have = {r[0] for r in self.con.execute("SELECT column_name FROM information_schema.columns "
                                               "WHERE table_name = 'episodes'").fetchall()}
        for c in every:
            if c not in have:  # a folder written before these columns existed: add them (empty for its rows)
                self.con.execute(f"ALTER TABLE episodes ADD COLUMN {_q(c)} VARCHAR")
        self.columns = every
        self.con.execute("CREATE TABLE IF NOT EXISTS variants (scenario_file VARCHAR, variant VARCHAR, "
                         "overrides VARCHAR, resolved VARCHAR, config_hash VARCHAR)")
        self.con.execute("CREATE TABLE IF NOT EXISTS provenance (key VARCHAR, value VARCHAR)")

    def close(self) -> None:
        """Close the connection."""
        self.con.close()

    def provenance(self) -> dict[str, str]:
        """The provenance table as a dict."""
        return dict(self.con.execute("SELECT key, value FROM provenance").fetchall())

    def set_provenance(self, values: dict[str, str]) -> None:
        """Replace the provenance table."""
        self.con.execute("BEGIN")
        self.con.execute("DELETE FROM provenance")
        self.con.executemany("INSERT INTO provenance VALUES (?, ?)", [(k, str(v)) for k, v in values.items()])
        self.con.execute("COMMIT")

    def committed(self) -> set[tuple[str, str, str, int]]:
        """Keys of the tasks whose every row finished ``ok`` (a resumed study skips them)."""
        rows = self.con.execute(
            "SELECT scenario_file, variant, planner, seed FROM episodes GROUP BY ALL HAVING bool_and(status = 'ok')"
        ).fetchall()
        return {(a, b, c, int(d)) for a, b, c, d in rows}

    def drop_unfinished(self) -> int:
        """Remove the rows of tasks that did not finish ``ok`` (they run again); return how many."""
        unfinished = ("WHERE (scenario_file, variant, planner, seed) IN (SELECT scenario_file, variant, planner, seed "
                      "FROM episodes GROUP BY ALL HAVING NOT bool_and(status = 'ok'))")
        n = self.con.execute(f"SELECT count(*) FROM episodes {unfinished}").fetchone()[0]
        self.con.execute(f"DELETE FROM episodes {unfinished}")
        return int(n)

    def commit(self, scenario_file: str, variant, role: str, result: dict) -> None:
        """One finished episode: its rows, and its variant's record the first time (one transaction)."""
        values = dict(variant.overrides)
        self.con.execute("BEGIN")
        try:
            seen = self.con.execute("SELECT count(*) FROM variants WHERE scenario_file = ? AND variant = ?",
                                    [scenario_file, variant.name]).fetchone()[0]
            if not seen and "resolved" in result:
                self.con.execute("INSERT INTO variants VALUES (?, ?, ?, ?, ?)",
                                 [scenario_file, variant.name, json.dumps(values, sort_keys=True),
                                  json.dumps(result["resolved"], sort_keys=True, default=str), result.get("config_hash")])
            for row in result["rows"]:
                rec = [scenario_file, variant.name, role]
                rec += [int(row[c]) if c == "seed" else row.get(c, "") for c in self.columns]
                rec += [json.dumps(values[p]) if p in values else None for p in self.override_paths]
                self.con.execute(f"INSERT INTO episodes VALUES ({', '.join('?' * len(rec))})", rec)
            self.con.execute("COMMIT")
        except BaseException:
            self.con.execute("ROLLBACK")
            raise

    def export(self, folder: Path) -> list[Path]:
        """Write ``episodes.parquet`` and ``episodes.csv`` into ``folder`` (DuckDB writes both itself;
        through temporary names, so a reader never sees half a file)."""
        out = []
        for name, fmt in (("episodes.parquet", "(FORMAT parquet)"), ("episodes.csv", "(FORMAT csv, HEADER true)")):
            final = Path(folder) / name
            tmp = final.with_name(name + ".tmp")
            path_sql = str(tmp).replace("'", "''")
            self.con.execute(f"COPY (SELECT * FROM episodes ORDER BY scenario_file, variant, role, planner, seed, ego_id) "
                             f"TO '{path_sql}' {fmt}")
            tmp.replace(final)
            out.append(final)
        return out

    def rows(self, where: str = "", params: list | None = None) -> list[dict]:
        """Episode rows as dicts (optionally filtered), ordered by key and ego."""
        cur = self.con.execute(f"SELECT * FROM episodes {where} ORDER BY scenario_file, variant, role, planner, seed, "
                               "ego_id", params or [])
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]
