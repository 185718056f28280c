"""The report of ``react-cosim place``: ``place.md`` and a self-contained ``place.html`` with the
greedy choices and the coverage-only ones side by side, the CRR-against-K curve of both with
intervals, and a map of the candidates (matplotlib with Agg, imported when drawn)."""
from __future__ import annotations

import html
from pathlib import Path

from react_cosim.report import placement
from react_cosim.report.stats import format_ci
from react_cosim.study.report import _plt, _png, _table_html, _table_md, write_pages
from react_cosim.world import network


def _fmt(v, spec=".2f") -> str:
    return "" if v is None else format(v, spec)


def _curve(result: dict) -> bytes:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
    for rows, label, fmt, shift in ((result["greedy"], "greedy by marginal CRR", "o-", -0.05),
                                    (result["coverage"], "coverage only", "s--", 0.05)):
        done = [r for r in rows if r["crr"] is not None]
        ks = [r["k"] + shift for r in done]
        vals = [max(-1.0, r["crr"]) for r in done]  # drawn clipped at -1
        lo = [v - (-1.0 if r["crr_ci95"][0] is None else max(-1.0, min(r["crr_ci95"][0], v))) for v, r in zip(vals, done)]
        hi = [max(r["crr_ci95"][1], v) - v for v, r in zip(vals, done)]
        ax.errorbar(ks, vals, yerr=[lo, hi], fmt=fmt, capsize=3, label=label)
    ax.set_xticks(range(1, result["budget"] + 1))
    ax.set_xlabel("number of RSUs (K)")
    ax.set_ylabel("CRR (95% score interval)")
    ax.set_ylim(-1.05, 1.05)
    ax.axhline(0.0, color="grey", linewidth=0.8)
    ax.legend(fontsize=8)
    return _png(fig)


def _map(result: dict) -> bytes | None:
    net = Path(result["network"])
    if not net.is_file():
        return None
    plt = _plt()
    from matplotlib.patches import Circle  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    bld = result.get("buildings")
    placement.draw_base(ax, network.lane_shapes(str(net)),
                        network.building_outlines(bld) if bld and Path(bld).is_file() else [],
                        placement.incident_points(net, result.get("incidents", [])), incident_zorder=5)
    cands = result["candidates"]
    reach = float(result["rsu"]["comm_range_m"])
    xs = [c["x_m"] for c in cands]
    ys = [c["y_m"] for c in cands]
    sc = ax.scatter(xs, ys, c=[c["alone_crr"] if c["alone_crr"] is not None else float("nan") for c in cands],
                    cmap="viridis", vmin=-1, vmax=1, s=40, edgecolors="black", linewidths=0.5, zorder=3)
    for row in result["greedy"]:
        ax.add_patch(Circle((row["x_m"], row["y_m"]), reach, fill=False, edgecolor="C3", linewidth=1.2, zorder=2))
        ax.scatter([row["x_m"]], [row["y_m"]], marker="*", s=260, color="C3", edgecolors="black", zorder=4)
        ax.annotate(f"greedy {row['k']}", (row["x_m"], row["y_m"]), xytext=(6, 6), textcoords="offset points",
                    fontsize=8, color="C3", zorder=5)
    for row in result["coverage"]:
        ax.scatter([row["x_m"]], [row["y_m"]], marker="s", s=90, facecolors="none", edgecolors="C0", linewidths=1.5,
                   zorder=4)
        ax.annotate(f"coverage {row['k']}", (row["x_m"], row["y_m"]), xytext=(6, -12), textcoords="offset points",
                    fontsize=8, color="C0", zorder=5)
    pad = reach + 50.0
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"RSU candidates coloured by their CRR alone;\ngreedy choices (stars, {reach:.0f} m range) "
                 "and coverage-only ones (squares)", fontsize=9)
    fig.colorbar(sc, ax=ax, label="CRR of the candidate alone", shrink=0.8)
    return _png(fig)


def write(folder: Path, result: dict) -> tuple[Path, Path]:
    """``place.md`` (plots in ``place_files/``) and ``place.html``."""
    head = ["K", "added", "edge", "pos (m)", "CRR", "95% CI", "marginal CRR", "collision rate", "mean lead time (s)",
            "lead-time gain (s)", "note"]
    greedy = [[r["k"], r["added"], r["edge"], r["pos_m"], _fmt(r["crr"]), format_ci(r["crr_ci95"]), _fmt(r["marginal_crr"]),
               _fmt(r["collision_rate"], ".3f"), _fmt(r["mean_lead_time_s"]), _fmt(r["lead_time_gain_s"]),
               r.get("crr_note") or ""] for r in result["greedy"]]
    chead = ["K", "added", "edge", "pos (m)", "road covered (km)", "CRR", "95% CI", "collision rate",
             "mean lead time (s)", "note"]
    cover = [[r["k"], r["added"], r["edge"], r["pos_m"], r["covered_road_km"], _fmt(r["crr"]), format_ci(r["crr_ci95"]),
              _fmt(r["collision_rate"], ".3f"), _fmt(r["mean_lead_time_s"]), r.get("crr_note") or ""]
             for r in result["coverage"]]
    verdict = ("The greedy and the coverage-only rule chose the same RSUs."
               if result["same_choice"] else "The greedy choice differs from the coverage-only one.")
    plots = [("CRR against the number of RSUs", _curve(result))]
    m = _map(result)
    if m:
        plots.append(("Candidates and choices", m))
    intro = (f"Planner {result['planner']} against {result['baseline']}, seeds {result['seeds']}, "
             f"{len(result['candidates'])} candidates, budget {result['budget']}. {verdict}")
    md = [f"# RSU placement: {result['study']}", "", intro, "", "## Greedy by marginal CRR", "", _table_md(head, greedy), "",
          "## Coverage only (most road within communication range)", "", _table_md(chead, cover), ""]
    body = [f"<h1>RSU placement: {html.escape(result['study'])}</h1><p>{html.escape(intro)}</p>",
            "<h2>Greedy by marginal CRR</h2>", _table_html(head, greedy),
            "<h2>Coverage only (most road within communication range)</h2>", _table_html(chead, cover)]
    return write_pages(folder, "place", f"RSU placement {result['study']}", md, body, plots)
