"""``react-cosim report RUN_DIR`` for a single run's folder (``react-cosim run --out RUN_DIR``, no
study database): ``report.md`` and ``report.html`` with the benchmark's leaderboard, bounds and
headroom tables (``report.leaderboard``) from its ``episodes.csv`` and, for a run with
``--baseline``, its ``baseline_<name>/episodes.csv`` (the baseline's rows). A single run holds one
planner (two with a baseline), so the bounds' tables stay undefined unless one of them is a bound;
the tables say so."""
from __future__ import annotations

import csv
import html
from pathlib import Path

from react_cosim.report import leaderboard
from react_cosim.report.results import typed_row


class RunReportError(ValueError):
    """A run folder's episodes.csv cannot be read (the message names the file and why)."""


def is_run_folder(folder: Path) -> bool:
    """Whether ``folder`` holds a single run's ``episodes.csv``."""
    return (Path(folder) / "episodes.csv").is_file()


def _read(path: Path) -> list[dict]:
    """A run's episodes.csv rows, typed; a bad file -> ``RunReportError`` naming it."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            missing = [c for c in leaderboard.REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise RunReportError(f"{path}: missing column(s) {', '.join(missing)}: the benchmark's tables need "
                                     f"{', '.join(leaderboard.REQUIRED_COLUMNS)}")
            rows = [typed_row(r) for r in reader]
    except RunReportError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise RunReportError(f"{path}: cannot be read as a run's episodes.csv ({exc})") from None
    for n, r in enumerate(rows, 2):
        if not r.get("planner") or r.get("seed") is None:
            raise RunReportError(f"{path}: line {n}: expected a planner and a seed")
    return rows


def write(folder: Path) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` of a run folder; returns their paths."""
    from react_cosim.study.report import _table_html, _table_md, md_text, write_pages  # noqa: PLC0415

    folder = Path(folder)
    rows = _read(folder / "episodes.csv")
    baselines = sorted(p for p in folder.glob("baseline_*/episodes.csv"))
    baseline = None
    for path in baselines:
        base_rows = _read(path)
        baseline = baseline or (str(base_rows[0]["planner"]) if base_rows else None)
        rows += base_rows
    planners = sorted({str(r["planner"]) for r in rows})
    intro = [f"Run folder {folder.name}: {len(rows)} episode row(s) of planner(s) {', '.join(planners) or 'none'}"
             + (f", against the baseline {baseline}." if baseline else " (no baseline run)."), *leaderboard.NOTES]
    md = [f"# Run {md_text(folder.name)}", ""] + [x for line in intro for x in (md_text(line), "")]
    body = [f"<h1>Run {html.escape(folder.name)}</h1>"] + [f"<p>{html.escape(line)}</p>" for line in intro]
    for title, head, cells in leaderboard.tables(rows, baseline):
        md += [f"## {md_text(title)}", "", _table_md(head, cells), ""]
        body += [f"<h2>{html.escape(title)}</h2>", _table_html(head, cells)]
    return write_pages(folder, "report", f"Run {folder.name}", md, body, [])
