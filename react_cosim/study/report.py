"""``react-cosim report STUDY_DIR``: ``report.md`` and a self-contained ``report.html`` (tables and
PNG plots embedded as data URIs) from a study's results database (coordinating process; matplotlib
with Agg, imported when used).

Plots: collision rate per scenario and planner with Wilson intervals; CRR per family (pooled)
with score intervals; alert lead times per planner; and for each grid axis, CRR against its value
per scenario (a heat map when the study has exactly two axes).
"""
from __future__ import annotations

import base64
import html
import io
import json
import re
from pathlib import Path

from react_cosim.report import leaderboard, metrics, placement
from react_cosim.report.stats import format_ci, format_p
from react_cosim.study.db import DB_FILE, ResultsDB
from react_cosim.study.spec import label_maker


def _png(fig) -> bytes:
    """The figure as PNG bytes; the figure is closed."""
    import matplotlib.pyplot as plt  # noqa: PLC0415

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def _plt():
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def _interval_chart(points: list[tuple[str, float, float, float]], xlim: tuple[float, float], xlabel: str,
                    fmt: str, colour: str, zero_line: bool = False) -> bytes:
    """A horizontal chart of ``(label, value, lo, hi)`` points with their intervals, top to bottom."""
    plt = _plt()
    lines = sum(p[0].count("\n") + 1 for p in points)
    fig, ax = plt.subplots(figsize=(9, 0.22 * max(lines, 2) + 0.25 * len(points) + 1.2), constrained_layout=True)
    for i, (_, v, lo, hi) in enumerate(points):
        ax.errorbar(v, i, xerr=[[v - lo], [hi - v]], fmt=fmt, color=colour, capsize=3)
    ax.set_yticks(range(len(points)), [p[0] for p in points], fontsize=7)
    if zero_line:
        ax.axvline(0.0, color="grey", linewidth=0.8)
    ax.set_xlim(*xlim)
    ax.set_xlabel(xlabel)
    ax.invert_yaxis()
    return _png(fig)


def _collision_plot(results: list[dict], label) -> bytes:
    points = []
    for r in results:
        ci = r.get("collision_rate_ci95") or [r["collision_rate"], r["collision_rate"]]
        points.append((_tick(r["scenario"], label(r["variant"]), r["planner"]), r["collision_rate"], ci[0], ci[1]))
    return _interval_chart(points, (-0.02, 1.02), "collision rate (95% Wilson interval)", "o", "C0")


def _crr_plot(pooled: list[dict], label) -> bytes:
    points = []
    for r in pooled:
        if r.get("crr") is None:
            continue
        crr = max(-1.0, r["crr"])  # drawn clipped at -1, with its interval
        lo = -1.0 if r["crr_ci95"][0] is None else max(-1.0, min(r["crr_ci95"][0], crr))
        points.append((_tick(r["family"], label(r["variant"]), r["planner"]), crr, lo, max(r["crr_ci95"][1], crr)))
    return _interval_chart(points, (-1.05, 1.05), "CRR against the baseline (95% score interval; clipped at -1)", "s", "C1",
                           zero_line=True)


def _tick(*parts: str, width: int = 44) -> str:
    """A plot label of whole names (scenario, variant, planner) joined by spaces, wrapped at
    ``width`` characters after an underscore or at a space rather than cut (a piece longer than
    ``width`` is split where it must)."""
    pieces = re.findall(r"[^_ ]*_|[^_ ]+| ", " ".join(p for p in parts if p))
    lines, line = [], ""
    for piece in pieces:
        while len(piece) > width:
            piece, rest = piece[width:], piece[:width]
            lines += [line.rstrip()] if line.strip() else []
            lines.append(rest)
            line = ""
        if len(line) + len(piece) > width and line.strip():
            lines.append(line.rstrip())
            line = ""
        line += piece if line or piece != " " else ""
    if line.strip():
        lines.append(line.rstrip())
    return "\n".join(lines)


def lead_times(rows: list[dict]) -> dict[tuple[str, str, str], list[float]]:
    """Alert lead times (s) by (scenario file, variant, planner), over the episodes that finished
    ``ok`` with a valid alert; each scenario apart (their lead times are not one population)."""
    by: dict[tuple, list[float]] = {}
    for r in rows:
        if r.get("status") == "ok" and r.get("alert_lead_time_s") is not None:
            by.setdefault((r["scenario_file"], r["variant"], r["planner"]), []).append(float(r["alert_lead_time_s"]))
    return by


def _lead_plot(rows: list[dict], label=str) -> bytes | None:
    """One box of alert lead times per scenario, variant and planner (``lead_times``)."""
    plt = _plt()
    by = lead_times(rows)
    if not by:
        return None
    keys = sorted(by)
    ticks = [_tick(sc, label(v), planner) for sc, v, planner in keys]
    lines = sum(t.count("\n") + 1 for t in ticks)
    fig, ax = plt.subplots(figsize=(9, 0.22 * lines + 0.3 * len(keys) + 1.2), constrained_layout=True)
    ax.boxplot([by[k] for k in keys], tick_labels=ticks, orientation="horizontal")
    ax.tick_params(axis="y", labelsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("alert lead time (s): first valid alert to closest approach")
    return _png(fig)


def _axis_plots(results: list[dict], variants: dict[str, dict]) -> list[tuple[str, bytes]]:
    """CRR against each grid axis's value, one line per scenario and planner; a heat map for two axes."""
    plt = _plt()
    unplottable = {k for o in variants.values() for k, v in o.items() if isinstance(v, (list, dict))}  # place's rsus
    axes = sorted({k for o in variants.values() for k in o} - unplottable)
    out = []
    for axis in axes:
        fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
        series: dict[tuple, list[tuple]] = {}
        for r in results:
            o = variants.get(r["variant"], {})
            if axis in o and r.get("crr") is not None and isinstance(o[axis], (int, float)):
                series.setdefault((r["scenario"], r["planner"]), []).append((o[axis], r["crr"]))
        if not series:
            plt.close(fig)
            continue
        for (sc, planner), pts in sorted(series.items()):
            pts.sort()
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=_tick(sc, planner, width=60))
        ax.set_xlabel(axis)
        ax.set_ylabel("CRR")
        ax.legend(fontsize=7)
        out.append((f"CRR against {axis}", _png(fig)))
    if len(axes) == 2:
        for key in sorted({(r["scenario"], r["planner"]) for r in results}):
            xs = sorted({o[axes[0]] for o in variants.values() if axes[0] in o})
            ys = sorted({o[axes[1]] for o in variants.values() if axes[1] in o})
            grid = [[float("nan")] * len(xs) for _ in ys]
            for r in results:
                o = variants.get(r["variant"], {})
                if (r["scenario"], r["planner"]) == key and r.get("crr") is not None and axes[0] in o and axes[1] in o:
                    grid[ys.index(o[axes[1]])][xs.index(o[axes[0]])] = r["crr"]
            fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
            im = ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=-1, vmax=1, aspect="auto")
            ax.set_xticks(range(len(xs)), [str(x) for x in xs])
            ax.set_yticks(range(len(ys)), [str(y) for y in ys])
            ax.set_xlabel(axes[0])
            ax.set_ylabel(axes[1])
            fig.colorbar(im, ax=ax, label="CRR")
            out.append((f"CRR heat map, {key[0]} {key[1]}", _png(fig)))
    return out


def _drawn_points(rows: list[dict], scenario: str) -> list[tuple[str, float, float]]:
    """The places of the incidents drawn per seed in a scenario's rows (``incident_x_m``/``_y_m``,
    lists: one value per drawn incident), each seed once, unlabelled."""
    seen, out = set(), []
    for r in rows:
        xs, ys = tuple(r.get("incident_x_m") or ()), tuple(r.get("incident_y_m") or ())
        if r.get("scenario") != scenario or not xs or (r["seed"], xs, ys) in seen:
            continue
        seen.add((r["seed"], xs, ys))
        out += [("", float(x), float(y)) for x, y in zip(xs, ys) if x is not None and y is not None]
    return out


def _placement_maps(cands: list, resolved: dict, rows: list[dict]) -> tuple[list[tuple[str, bytes]], list[str]]:
    """One placement map per scenario and planner (the scenario's network and buildings), and a
    note for each map left out because its network file is not where the study ran it. The map
    marks each scripted incident, and each place drawn per seed in the rows."""
    out, notes = [], []
    for key in sorted({(c.scenario, c.planner) for c in cands}):
        group = [c for c in cands if (c.scenario, c.planner) == key]
        sc = resolved[(group[0].scenario, group[0].variant)]
        net, bld = Path(sc["network"]), sc.get("buildings")
        n_panels = len(placement.panels(group))
        if n_panels > placement.MAX_PANELS:
            notes.append(f"The map of {key[0]} {key[1]} shows the first {placement.MAX_PANELS} of {n_panels} range "
                         "settings; the table lists them all.")
        if net.is_file():
            out.append((f"RSU placement map, {key[0]} {key[1]}",
                        placement.map_png(net, Path(bld) if bld else None, group, f"{key[0]}, {key[1]}",
                                          placement.incident_points(net, [i for i in sc.get("incidents", [])
                                                                          if not i.get("region")])
                                          + _drawn_points(rows, sc.get("name", "")))))
        else:
            notes.append(f"No map for {key[0]} {key[1]}: its network {net} is not on this machine.")
    return out, notes


def _mean_cell(r: dict, name: str) -> str:
    """``mean [lo, hi] (n)`` of a summary's mean item; '' without values."""
    if r.get(name) is None:
        return ""
    return f"{r[name]:.2f} {format_ci(r.get(name + '_ci95'))} (n={r[name + '_n']})".replace("  ", " ")


_MD_SPECIAL = re.compile(r"([\\`*|~#])|(?<![A-Za-z0-9])_|_(?![A-Za-z0-9])|\](?=[(\[:])")


def md_text(value) -> str:
    """Text for Markdown as it reads, never as markup: HTML's ``& < >`` as entities; backslash-escaped
    ``\\ ` * | ~ #``, an ``_`` that could start or end emphasis (not one inside a word such as
    ``pos_m``) and a ``]`` that could close a link or image (before ``(``, ``[`` or ``:``); line
    breaks as spaces."""
    text = " ".join(str(value).split())
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MD_SPECIAL.sub(lambda m: "\\" + m.group(0), text)


def _table_md(header: list[str], rows: list[list]) -> str:
    return "\n".join(["| " + " | ".join(md_text(h) for h in header) + " |", "|" + "---|" * len(header)]
                     + ["| " + " | ".join(md_text(c) for c in r) + " |" for r in rows])


def _table_html(header: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


METHODS = ("Intervals: Wilson for rates; the Tang-Tang-Chan score interval for CRR; a percentile bootstrap (2,000 "
           "seeded resamples) for mean clearances and lead times, which like the values cannot go below 0; Student t "
           "for the travel-time cost; exact McNemar test on the discordant pairs.")


def _seed_text(seeds: list[int]) -> str:
    """Seeds as ranges ``A:B`` (B excluded), comma-separated."""
    parts: list[str] = []
    run: list[int] = []
    for s in sorted(set(seeds)):
        if run and s != run[-1] + 1:
            parts.append(f"{run[0]}:{run[-1] + 1}")
            run = []
        run.append(s)
    if run:
        parts.append(f"{run[0]}:{run[-1] + 1}")
    return ", ".join(parts) or "none"


def _file_study(prov: dict):
    """The study file as it reads now (None when it is gone or no longer loads)."""
    from react_cosim.study import spec  # noqa: PLC0415

    try:
        return spec.load(prov["study_file"]) if prov.get("study_file") else None
    except (spec.StudyError, OSError, ValueError):
        return None


def _header(study, file_study, rows: list[dict]) -> list[str]:
    """The report's opening lines: what ran (from the study as it ran and the rows committed), then
    the study file's description, said to be the file's, with the file's own seeds, planners and
    scenarios where the run overrode them (``--seeds``, ``--planners``, ``--scenarios``)."""
    seeds = [r["seed"] for r in rows]
    ok = sum(1 for r in rows if r["status"] == "ok")
    planners = f"planner(s) {', '.join(study.planners)}" if study.planners else "no planner beside the baseline"
    against = f" against the baseline {study.baseline}" if study.baseline else " without a baseline"
    ran = (f"Ran: {len(study.scenarios)} scenario(s) ({', '.join(p.stem for p in study.scenarios)}); {planners}"
           f"{against}; seeds {study.seeds.start}:"
           f"{study.seeds.stop} ({len(study.seeds)} seed(s)); {len(study.variants)} variant(s). Committed: "
           f"{len(rows)} episode row(s), {ok} ok, seeds {_seed_text(seeds)}.")
    out = [ran]
    if study.description.strip():
        out.append(f"The study file's description: {study.description.strip()}")
    if file_study is not None:
        diff = []
        if file_study.seeds != study.seeds:
            diff.append(f"seeds {file_study.seeds.start}:{file_study.seeds.stop}")
        if tuple(file_study.planners) != tuple(study.planners):
            diff.append(f"planners {', '.join(file_study.planners)}")
        if tuple(p.stem for p in file_study.scenarios) != tuple(p.stem for p in study.scenarios):
            diff.append(f"scenarios {', '.join(p.stem for p in file_study.scenarios)}")
        if diff:
            out.append(f"The study file {file_study.path.name} names {'; '.join(diff)}; this run overrode them on "
                       "the command line, so its description may not fit what ran (the figures here are what ran).")
    return out


def write(folder: Path) -> tuple[Path, Path]:
    """Write ``report.md`` (with the plots as PNG files in ``report_files/``) and ``report.html``."""
    from react_cosim.study import run as study_run  # noqa: PLC0415
    from react_cosim.study import spec  # noqa: PLC0415

    folder = Path(folder)
    db = ResultsDB(folder, [], read_only=True)
    try:
        prov = db.provenance()
        # the study as it ran (its file may have changed since, and --seeds etc. are not in it)
        study = spec.from_record(prov["study_as_run"]) if "study_as_run" in prov else spec.load(prov["study_file"])
        summary = study_run.summarize(db, study)
        rows = db.rows()
        variants = {name: json.loads(o) for name, o in
                    db.con.execute("SELECT DISTINCT variant, overrides FROM variants").fetchall()}
        resolved = {(sc, name): json.loads(r) for sc, name, r in
                    db.con.execute("SELECT scenario_file, variant, resolved FROM variants").fetchall()}
    finally:
        db.close()
    res, pooled = summary["results"], summary["pooled"]
    label = label_maker(v.name for v in study.variants)
    made_by_place = (folder.parent / "place_run.json").is_file()  # a step of 'place' (study.place_folder.MANIFEST)
    header = _header(study, None if made_by_place else _file_study(prov), rows)
    if made_by_place:  # its planners, baseline and variants are the placement's, not the file's
        header.append(f"A step of 'react-cosim place' in {folder.parent.name}/: its place.md and place.html pair "
                      "the steps with the baseline and rank the candidates.")
    t1_head = ["scenario", "variant", "planner", "episodes", "collision rate", "95% CI", "CRR", "CRR 95% CI",
               "McNemar p", "mean min clearance (m)", "mean lead time (s)", "travel-time cost (fraction)", "note"]
    t1 = [[r["scenario"], r["variant"], r["planner"], r["episodes"],
           "" if r.get("collision_rate") is None else f"{r['collision_rate']:.3f}",
           format_ci(r.get("collision_rate_ci95")), "" if r.get("crr") is None else f"{r['crr']:.2f}", format_ci(r.get("crr_ci95")),
           format_p(r.get("mcnemar_p")), _mean_cell(r, "mean_min_clearance_m"), _mean_cell(r, "mean_alert_lead_time_s"),
           _mean_cell(r, "travel_time_cost"), r.get("crr_note", "")] for r in res]
    t2_head = ["family", "variant", "planner", "pairs", "CRR", "95% CI", "McNemar p", "note"]
    t2 = [[r["family"], r["variant"], r["planner"], r["pairs"], "" if r.get("crr") is None else f"{r['crr']:.2f}",
           format_ci(r.get("crr_ci95")), format_p(r["mcnemar_p"]), r.get("crr_note", "")] for r in pooled]
    plots = [("Collision rate per scenario and planner", _collision_plot(res, label))] if res else []
    if pooled:
        plots.append(("CRR per family (pooled pairs)", _crr_plot(pooled, label)))
    lead = _lead_plot(rows, label)
    if lead:
        plots.append(("Alert lead times", lead))
    plots += _axis_plots(res, variants)
    tables = [("Per scenario", t1_head, t1), ("Pooled", t2_head, t2)]
    if placement.is_placement_study({k for o in variants.values() for k in o}):
        cands = placement.candidates(res, resolved)
        head, rows_ = placement.table(cands, label)
        maps, notes = _placement_maps(cands, resolved, rows)
        tables.append(("RSU placement", head, rows_ + [[n] + [""] * (len(head) - 1) for n in notes]))
        plots += maps
    tables += leaderboard.tables(rows, study.baseline)  # the benchmark's leaderboard, bounds and headroom
    header.append(f"Travel-time cost: {metrics.TRAVEL_TIME_COST_DEFINITION}.")
    header += [METHODS, *leaderboard.NOTES]
    md = [f"# Study {md_text(study.name)}", ""] + [x for line in header for x in (md_text(line), "")]
    body = [f"<h1>Study {html.escape(study.name)}</h1>"] + [f"<p>{html.escape(line)}</p>" for line in header]
    for title, head, trows in tables:
        md += [f"## {title}", ""]
        body.append(f"<h2>{html.escape(title)}</h2>")
        if title == "Pooled":
            md += [summary["pooled_method"], ""]
            body.append(f"<p>{html.escape(summary['pooled_method'])}</p>")
        md += [_table_md(head, trows), ""]
        body.append(_table_html(head, trows))
    return write_pages(folder, "report", f"Study {study.name}", md, body, plots)


def write_pages(folder: Path, stem: str, title: str, md: list[str], body: list[str],
                plots: list[tuple[str, bytes]]) -> tuple[Path, Path]:
    """Add the plots to a report's Markdown lines (PNG files in ``<stem>_files/``) and HTML parts
    (embedded as data URIs, so the page is self-contained) and write ``<stem>.md`` and ``<stem>.html``."""
    files = folder / f"{stem}_files"
    files.mkdir(exist_ok=True)
    md, body = list(md), list(body)
    for k, (caption, png) in enumerate(plots):
        (files / f"plot{k}.png").write_bytes(png)
        md += [f"## {md_text(caption)}", "", f"![{md_text(caption)}]({stem}_files/plot{k}.png)", ""]
        body.append(f"<h2>{html.escape(caption)}</h2><img alt=\"{html.escape(caption)}\" "
                    f"src=\"data:image/png;base64,{base64.b64encode(png).decode('ascii')}\">")
    md_path, html_path = folder / f"{stem}.md", folder / f"{stem}.html"
    md_path.write_text("\n".join(md), encoding="utf-8")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse;"
             "font-size:12px}td,th{border:1px solid #bbb;padding:3px 6px}img{max-width:100%}")
    html_path.write_text(f"<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>{html.escape(title)}"
                         f"</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n", encoding="utf-8")
    return md_path, html_path


def has_db(folder: Path) -> bool:
    """Whether ``folder`` holds a study database."""
    return (Path(folder) / DB_FILE).is_file()

