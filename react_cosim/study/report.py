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
from pathlib import Path

from react_cosim.report import metrics, placement
from react_cosim.report.stats import format_ci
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
    fig, ax = plt.subplots(figsize=(8, 0.45 * max(len(points), 1) + 1.2), constrained_layout=True)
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
        points.append((f"{r['scenario'][:28]}\n{label(r['variant'])[:36]} {r['planner']}", r["collision_rate"], ci[0], ci[1]))
    return _interval_chart(points, (-0.02, 1.02), "collision rate (95% Wilson interval)", "o", "C0")


def _crr_plot(pooled: list[dict], label) -> bytes:
    points = []
    for r in pooled:
        if r.get("crr") is None:
            continue
        crr = max(-1.0, r["crr"])  # drawn clipped at -1, with its interval
        lo = -1.0 if r["crr_ci95"][0] is None else max(-1.0, min(r["crr_ci95"][0], crr))
        points.append((f"{r['family']} {label(r['variant'])[:36]} {r['planner']}", crr, lo, max(r["crr_ci95"][1], crr)))
    return _interval_chart(points, (-1.05, 1.05), "CRR against the baseline (95% score interval; clipped at -1)", "s", "C1",
                           zero_line=True)


def _lead_plot(rows: list[dict]) -> bytes | None:
    plt = _plt()
    by: dict[str, list[float]] = {}
    for r in rows:
        if r.get("alert_lead_time_s"):
            by.setdefault(r["planner"], []).append(float(r["alert_lead_time_s"]))
    if not by:
        return None
    fig, ax = plt.subplots(figsize=(7, 3.2), constrained_layout=True)
    ax.boxplot(list(by.values()), tick_labels=list(by), orientation="horizontal")
    ax.set_xlabel("alert lead time (s): first valid alert to closest approach")
    return _png(fig)


def _axis_plots(results: list[dict], variants: dict[str, dict]) -> list[tuple[str, bytes]]:
    """CRR against each grid axis's value, one line per scenario and planner; a heat map for two axes."""
    plt = _plt()
    axes = sorted({k for o in variants.values() for k in o})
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
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=f"{sc[:30]} {planner}")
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
    several per row joined by ``;``), each seed once, unlabelled."""
    seen, out = set(), []
    for r in rows:
        xs, ys = str(r.get("incident_x_m") or ""), str(r.get("incident_y_m") or "")
        if r.get("scenario") != scenario or not xs or (r["seed"], xs, ys) in seen:
            continue
        seen.add((r["seed"], xs, ys))
        out += [("", float(x), float(y)) for x, y in zip(xs.split(";"), ys.split(";")) if x and y]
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


def _table_md(header: list[str], rows: list[list]) -> str:
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                     + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows])


def _table_html(header: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def write(folder: Path) -> tuple[Path, Path]:
    """Write ``report.md`` (with the plots as PNG files in ``report_files/``) and ``report.html``."""
    from react_cosim.study import run as study_run  # noqa: PLC0415
    from react_cosim.study import spec  # noqa: PLC0415

    folder = Path(folder)
    db = ResultsDB(folder, [])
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
    t1_head = ["scenario", "variant", "planner", "episodes", "collision rate", "95% CI", "CRR", "CRR 95% CI",
               "McNemar p", "mean min clearance (m)", "mean lead time (s)", "travel-time cost (fraction)", "note"]
    t1 = [[r["scenario"], r["variant"], r["planner"], r["episodes"], f"{r['collision_rate']:.3f}",
           format_ci(r.get("collision_rate_ci95")), "" if r.get("crr") is None else f"{r['crr']:.2f}", format_ci(r.get("crr_ci95")),
           r.get("mcnemar_p", ""), _mean_cell(r, "mean_min_clearance_m"), _mean_cell(r, "mean_alert_lead_time_s"),
           _mean_cell(r, "travel_time_cost"), r.get("crr_note", "")] for r in res]
    t2_head = ["family", "variant", "planner", "pairs", "CRR", "95% CI", "McNemar p", "note"]
    t2 = [[r["family"], r["variant"], r["planner"], r["pairs"], "" if r.get("crr") is None else f"{r['crr']:.2f}",
           format_ci(r.get("crr_ci95")), r["mcnemar_p"], r.get("crr_note", "")] for r in pooled]
    plots = [("Collision rate per scenario and planner", _collision_plot(res, label))] if res else []
    if pooled:
        plots.append(("CRR per family (pooled pairs)", _crr_plot(pooled, label)))
    lead = _lead_plot(rows)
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
    md = [f"# Study {study.name}", "", study.description.strip(), "",
          f"Seeds {summary['seeds']}, baseline {summary['baseline']}. Intervals: Wilson for rates; the Tang-Tang-Chan "
          "score interval for CRR; exact McNemar test on the discordant pairs.", ""]
    body = [f"<h1>Study {html.escape(study.name)}</h1><p>{html.escape(study.description.strip())}</p>",
            f"<p>Seeds {summary['seeds']}, baseline {html.escape(str(summary['baseline']))}.</p>"]
    md += [f"Travel-time cost: {metrics.TRAVEL_TIME_COST_DEFINITION}.", ""]
    body.append(f"<p>Travel-time cost: {html.escape(metrics.TRAVEL_TIME_COST_DEFINITION)}.</p>")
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
        md += [f"## {caption}", "", f"![{caption}]({stem}_files/plot{k}.png)", ""]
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

