"""The study's results database: one embedded DuckDB file, written only by the coordinating process.

Tables:

* ``episodes``: one row per episode and ego, every ``episodes.csv`` column (as ``react-cosim run``
  writes it, but typed by ``report.results.COLUMN_TYPES``: integers, doubles, booleans, lists of
  the drawn incidents' values, a map of rejected alerts by reason; an empty value, such as the collision time of an episode
  without a collision, is NULL, and so are the drawn incident's, the VLM's and the demand's columns
  where they do not apply), plus ``variant``,
  ``role`` (``baseline`` or ``planner``), the scenario file's
  stem ``scenario_file`` and one column per override path of the study (JSON text of its value);
* ``variants``: per scenario file and variant, its overrides and resolved scenario (JSON) and the
  configuration hash;
* ``provenance``: key / value (project version, git commit, package versions, the study file).

Each finished episode is committed in one transaction, so an interrupted study loses at most the
episodes in flight. A database written before the columns were typed (every column text) is
converted in place, in one transaction, when it is opened for writing (``study --resume``), and
read through a typed copy in memory when it is opened read-only (``report``, ``export``), which
leaves the file as it is. A file that is damaged, not a study database or held by another process
is refused with a ``DatabaseError`` of one line, before anything is written to it.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import duckdb

from react_cosim.report.results import STUDY_COLUMNS, column_type

DB_FILE = "results.duckdb"
KEY_COLUMNS = ("scenario_file", "variant", "planner", "seed")
ROW_COLUMNS = ("scenario_file", "variant", "role")  # before the episodes.csv columns
TABLES = ("episodes", "variants", "provenance")
# no extension is fetched or loaded behind our back (a file that looks like SQLite would try to)
_CONFIG: dict[str, str | bool | int | float | list[str]] = {"autoload_known_extensions": False,
                                                            "autoinstall_known_extensions": False}


class DatabaseError(RuntimeError):
    """The results database cannot be used; the message (one line) names the file and says why."""


EngineError = duckdb.Error
"""What the database engine raises on a failed statement (duckdb's base error): callers catch it
by this name and so import no duckdb themselves (an import-linter contract keeps duckdb here)."""


def _q(name: str) -> str:
    """A quoted SQL identifier."""
    return '"' + name.replace('"', '""') + '"'


def _why(path: Path, exc: BaseException) -> str:
    """One line for a DuckDB error on ``path``: held by another process, or damaged."""
    text = " ".join(str(exc).split())
    if "Conflicting lock" in text or "Could not set lock" in text:
        pid = re.search(r"PID (\d+)", text)
        return (f"{path}: in use by another process{f' (PID {pid.group(1)})' if pid else ''}, a study that is "
                "still running: wait for it to finish (or stop it), then try again")
    return (f"{path}: damaged or not a study database ({text[:160]}); the file was left as it is: restore it "
            "from a copy, or run the study again into another --out")


def _connect(path: Path, read_only: bool) -> duckdb.DuckDBPyConnection:
    try:
        return duckdb.connect(str(path), read_only=read_only, config=_CONFIG)
    except duckdb.Error as exc:
        raise DatabaseError(_why(path, exc)) from None


def _column_types(con, table: str = "episodes") -> dict[str, str]:
    """Column name -> DuckDB type of a table, in table order (empty when there is no such table)."""
    return dict(con.execute("SELECT column_name, data_type FROM information_schema.columns WHERE table_name = ? "
                            "ORDER BY ordinal_position", [table]).fetchall())


def _check(con, path: Path, need_all: bool) -> None:
    """Read every block of the study's tables (DuckDB checks each block's checksum as it reads it);
    ``need_all``: the three tables must be there."""
    try:
        have = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
        if need_all and not set(TABLES) <= have:
            missing = ", ".join(t for t in TABLES if t not in have)
            raise DatabaseError(f"{path}: not a study database (no table {missing})")
        for table in TABLES:
            if table in have:
                con.execute(f"SELECT count(*), bit_xor(hash(t)) FROM {table} t").fetchall()
    except duckdb.Error as exc:
        raise DatabaseError(_why(path, exc)) from None


def _legacy(types: dict[str, str]) -> bool:
    """Whether an episodes table holds a column of the schema under another type (written before
    the columns were typed)."""
    return any(c in types and column_type(c).sql != types[c] for c in STUDY_COLUMNS)


def _typed_copy(src, dst, target: str, path: Path) -> None:
    """Create table ``target`` on connection ``dst`` with the rows of ``src``'s episodes table, each
    schema column converted from its text to its type; other columns (overrides) kept as text."""
    every = STUDY_COLUMNS
    old = _column_types(src)
    extra = [c for c in old if c not in every and c not in ROW_COLUMNS]
    cols = list(ROW_COLUMNS) + every + extra
    decl = [f"{_q(c)} {column_type(c).sql if c in every else 'VARCHAR'}" for c in cols]
    dst.execute(f"CREATE TABLE {_q(target)} ({', '.join(decl)})")
    cur = src.execute("SELECT * FROM episodes")
    names = [d[0] for d in cur.description]
    recs = []
    for n, values in enumerate(cur.fetchall()):
        row = dict(zip(names, values))
        try:
            recs.append([column_type(c).parse(row.get(c)) if c in every else row.get(c) for c in cols])
        except ValueError as exc:
            raise DatabaseError(f"{path}: row {n + 1} of its episodes table cannot be typed ({exc}); "
                                "export it with an earlier react-cosim ('react-cosim export')") from None
    if recs:
        dst.executemany(f"INSERT INTO {_q(target)} VALUES ({', '.join('?' * len(cols))})", recs)


class ResultsDB:
    """Open (or create) ``folder/results.duckdb`` for a study with these override paths.

    ``read_only``: open an existing file without writing to it (``report``, ``export``; a database
    written before the columns were typed is read through a typed copy in memory). Raises
    ``DatabaseError`` (one line) for a missing, damaged, foreign or locked file."""

    def __init__(self, folder: Path, override_paths: list[str], read_only: bool = False):
        self.path = Path(folder) / DB_FILE
        self.override_paths = list(override_paths)
        self.columns = STUDY_COLUMNS
        if read_only:
            self.con = self._open_read_only()
            return
        if self.path.exists():  # checked read-only first: a damaged file is never opened for writing
            probe = _connect(self.path, read_only=True)
            try:
                _check(probe, self.path, need_all=False)
            finally:
                probe.close()
        self.con = _connect(self.path, read_only=False)
        try:
            self._prepare()
        except BaseException:
            self.con.close()
            raise

    def _open_read_only(self):
        if not self.path.is_file():
            raise DatabaseError(f"{self.path}: no such file (is {self.path.parent} a study folder?)")
        con = _connect(self.path, read_only=True)
        try:
            _check(con, self.path, need_all=True)
            if not _legacy(_column_types(con)):
                return con
            mem = duckdb.connect(":memory:", config=_CONFIG)
            try:
                _typed_copy(con, mem, "episodes", self.path)
                for table in ("variants", "provenance"):
                    cur = con.execute(f"SELECT * FROM {table}")
                    decl = ", ".join(f"{_q(d[0])} VARCHAR" for d in cur.description)
                    mem.execute(f"CREATE TABLE {table} ({decl})")
                    rows = cur.fetchall()
                    if rows:
                        mem.executemany(f"INSERT INTO {table} VALUES ({', '.join('?' * len(rows[0]))})", rows)
            except BaseException:
                mem.close()
                raise
            con.close()
            return mem
        except BaseException:
            con.close()
            raise

    def _prepare(self) -> None:
        """Create the tables, type a legacy episodes table in place, add columns that are missing."""
        types = _column_types(self.con)
        if types and _legacy(types):
            self._migrate()
            types = _column_types(self.con)
        cols = [f"{_q(c)} VARCHAR" for c in ROW_COLUMNS]
        cols += [f"{_q(c)} {column_type(c).sql}" for c in self.columns]
        cols += [f"{_q('set:' + p)} VARCHAR" for p in self.override_paths]
        self.con.execute(f"CREATE TABLE IF NOT EXISTS episodes ({', '.join(cols)})")
        types = _column_types(self.con)
        for c in self.columns:
            if c not in types:  # a folder written before these columns existed: add them (NULL for its rows)
                self.con.execute(f"ALTER TABLE episodes ADD COLUMN {_q(c)} {column_type(c).sql}")
        for p in self.override_paths:
            if "set:" + p not in types:
                self.con.execute(f"ALTER TABLE episodes ADD COLUMN {_q('set:' + p)} VARCHAR")
        self.con.execute("CREATE TABLE IF NOT EXISTS variants (scenario_file VARCHAR, variant VARCHAR, "
                         "overrides VARCHAR, resolved VARCHAR, config_hash VARCHAR)")
        self.con.execute("CREATE TABLE IF NOT EXISTS provenance (key VARCHAR, value VARCHAR)")

    def _migrate(self) -> None:
        """Type a legacy episodes table in place, in one transaction (nothing changes if it fails)."""
        self.con.execute("BEGIN")
        try:
            self.con.execute("DROP TABLE IF EXISTS episodes_typed")
            _typed_copy(self.con, self.con, "episodes_typed", self.path)
            self.con.execute("DROP TABLE episodes")
            self.con.execute("ALTER TABLE episodes_typed RENAME TO episodes")
            self.con.execute("COMMIT")
        except BaseException:
            self.con.execute("ROLLBACK")
            raise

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
        """One finished episode: its rows (episodes.csv text, typed here), and its variant's record the
        first time (one transaction)."""
        values = dict(variant.overrides)
        names = list(ROW_COLUMNS) + self.columns + ["set:" + p for p in self.override_paths]
        insert = f"INSERT INTO episodes ({', '.join(map(_q, names))}) VALUES ({', '.join('?' * len(names))})"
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
                rec += [column_type(c).parse(row.get(c, "")) for c in self.columns]
                rec += [json.dumps(values[p]) if p in values else None for p in self.override_paths]
                self.con.execute(insert, rec)
            self.con.execute("COMMIT")
        except BaseException:
            self.con.execute("ROLLBACK")
            raise

    def export(self, folder: Path) -> list[Path]:
        """Write ``episodes.parquet`` and ``episodes.csv`` into ``folder`` (DuckDB writes both itself,
        with the table's types; through temporary names, so a reader never sees half a file)."""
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
        """Episode rows as dicts of typed values (optionally filtered), ordered by key and ego."""
        cur = self.con.execute(f"SELECT * FROM episodes {where} ORDER BY scenario_file, variant, role, planner, seed, "
                               "ego_id", params or [])
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]
