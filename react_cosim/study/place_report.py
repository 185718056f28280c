"""The report of ``react-cosim place``: ``place.md`` and a self-contained ``place.html`` with the
greedy choices and the coverage-only ones side by side, every candidate's outcome alone, the
CRR-against-K curve of both with intervals (or a message saying why it has no point), and a map of
every candidate coloured by its CRR alone, the ego's route highlighted and the choices labelled
without overlap (matplotlib with Agg, imported when drawn)."""
from __future__ import annotations

import html
from pathlib import Path

from react_cosim.report import placement
from react_cosim.report.stats import format_ci
from react_cosim.study.report import _plt, _png, _table_html, _table_md, write_pages
from react_cosim.world import network

NO_CRR = "CRR is undefined at every K: the baseline never collided on these seeds, so there is no point to draw"
UNDEFINED_COLOUR = "0.55"  # a candidate whose CRR alone is undefined: hollow, in this grey
ROUTE_COLOUR = "darkorange"


def _fmt(v, spec=".2f") -> str:
    return "" if v is None else format(v, spec)


def curve_message(result: dict) -> str | None:
    """Why the CRR-against-K plot has no point (None when it has one)."""
    if any(r.get("crr") is not None for r in result["greedy"] + result["coverage"]):
        return None
    return NO_CRR


def curve_figure(result: dict):
    """The CRR-against-K figure: greedy and coverage-only with their intervals, drawn clipped at -1;
    without any defined CRR, ``curve_message`` written across the empty axes."""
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
    message = curve_message(result)
    if message:
        ax.text(0.5, 0.7, message.replace(": ", ":\n", 1), transform=ax.transAxes, ha="center", va="center",
                fontsize=9, wrap=True, color="0.25")
    ax.set_xticks(range(1, result["budget"] + 1))
    ax.set_xlim(0.5, result["budget"] + 0.5)
    ax.set_xlabel("number of RSUs (K)")
    ax.set_ylabel("CRR (95% score interval)")
    ax.set_ylim(-1.05, 1.05)
    ax.axhline(0.0, color="grey", linewidth=0.8)
    if not message:
        ax.legend(fontsize=8)
    return fig


def map_labels(result: dict) -> dict[str, str]:
    """One label per chosen candidate (name -> text): its name and every rule and K that chose it,
    e.g. ``c03: greedy 1, coverage 2``; a candidate no rule chose has none."""
    picks: dict[str, list[str]] = {}
    for rule in ("greedy", "coverage"):
        for row in result[rule]:
            picks.setdefault(row["added"], []).append(f"{rule} {row['k']}")
    return {name: f"{name}: {', '.join(ps)}" for name, ps in picks.items()}


def _route_shapes(net: Path, route: list[str]) -> list:
    """Centre lines (K, 2) m of the normal lanes of the route's edges."""
    edges = set(route)
    return [ln.shape for ln in network.lanes(str(net)) if not ln.internal and ln.edge_id in edges]


def _place_labels(fig, ax, anchors: list[tuple[str, float, float, str]], fontsize: float = 8) -> list:
    """Annotate ``(text, x m, y m, colour)`` so that no two labels overlap: each takes the first of
    eight offsets around its point whose box meets no label placed before (the last one tried when
    none is free). The layout is fixed first, so the boxes are the drawn ones. The annotations."""
    fig.canvas.draw()
    fig.set_layout_engine("none")  # keep the axes where they are now, so the boxes stay true
    renderer = fig.canvas.get_renderer()
    offsets = [(6, 6), (6, -14), (-6, 6), (-6, -14), (8, 18), (8, -26), (-8, 18), (-8, -26)]
    placed: list = []
    boxes: list = []
    for text, x, y, colour in anchors:
        for dx, dy in offsets:
            ann = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                              color=colour, zorder=6, ha="left" if dx > 0 else "right",
                              bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
            box = ann.get_window_extent(renderer)
            if not any(box.overlaps(b) for b in boxes) or (dx, dy) == offsets[-1]:
                break
            ann.remove()
        placed.append(ann)
        boxes.append(box)
    return placed


def map_figure(result: dict):
    """The map: lanes and buildings, the ego's route highlighted, every candidate as a dot coloured by
    its CRR alone (viridis, -1 to 1; hollow grey where undefined), the greedy choices as stars with
    their communication circles, the coverage-only ones as squares, the incidents as red crosses,
    and one label per chosen candidate and per named incident, none overlapping. None without the
    network file."""
    net = Path(result["network"])
    if not net.is_file():
        return None
    plt = _plt()
    from matplotlib.lines import Line2D  # noqa: PLC0415
    from matplotlib.patches import Circle  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    bld = result.get("buildings")
    incidents = placement.incident_points(net, result.get("incidents", []))
    placement.draw_base(ax, network.lane_shapes(str(net)),
                        network.building_outlines(bld) if bld and Path(bld).is_file() else [],
                        [("", x, y) for _, x, y in incidents], incident_zorder=5)
    for shape in _route_shapes(net, result.get("route", [])):
        ax.plot(shape[:, 0], shape[:, 1], color=ROUTE_COLOUR, linewidth=3.0, alpha=0.7, zorder=1.5,
                solid_capstyle="round")
    cands = result["candidates"]
    reach = float(result["rsu"]["comm_range_m"])
    known = [c for c in cands if c.get("alone_crr") is not None]
    unknown = [c for c in cands if c.get("alone_crr") is None]
    sc = ax.scatter([c["x_m"] for c in known], [c["y_m"] for c in known],
                    c=[max(-1.0, c["alone_crr"]) for c in known], cmap="viridis", vmin=-1, vmax=1, s=45,
                    edgecolors="black", linewidths=0.5, zorder=3)
    ax.scatter([c["x_m"] for c in unknown], [c["y_m"] for c in unknown], s=45, facecolors="none",
               edgecolors=UNDEFINED_COLOUR, linewidths=1.2, zorder=3)
    for row in result["greedy"]:
        ax.add_patch(Circle((row["x_m"], row["y_m"]), reach, fill=False, edgecolor="C3", linewidth=1.2, zorder=2))
        ax.scatter([row["x_m"]], [row["y_m"]], marker="*", s=260, facecolors="none", edgecolors="C3",
                   linewidths=1.5, zorder=4)
    for row in result["coverage"]:
        ax.scatter([row["x_m"]], [row["y_m"]], marker="s", s=110, facecolors="none", edgecolors="C0",
                   linewidths=1.5, zorder=4)
    xs = [c["x_m"] for c in cands]
    ys = [c["y_m"] for c in cands]
    pad = reach + 50.0
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Every RSU candidate coloured by its CRR alone (hollow grey: undefined); greedy choices\n"
                 f"(stars, {reach:.0f} m range circles), coverage-only ones (squares), the ego's route (orange)",
                 fontsize=9)
    fig.colorbar(sc, ax=ax, label="CRR of the candidate alone", shrink=0.8)
    ax.legend(handles=[Line2D([], [], color=ROUTE_COLOUR, linewidth=3, label="ego route"),
                       Line2D([], [], marker="X", color="red", linestyle="none", label="incident")],
              fontsize=7, loc="lower right")
    where = {c["name"]: (c["x_m"], c["y_m"]) for c in cands}
    anchors = [(text, *where[name], "black") for name, text in sorted(map_labels(result).items()) if name in where]
    anchors += [(name, x, y, "red") for name, x, y in incidents if name]
    _place_labels(fig, ax, anchors)
    return fig


def _verdict(result: dict) -> str:
    """What the page says of the choice: whether it carries evidence, and only then whether it
    differs from the coverage-only one."""
    base = ""
    if result.get("baseline_collisions") is not None:
        base = (f"The baseline collided in {result['baseline_collisions']} of its {result['baseline_episodes']} "
                "episodes (run once per seed, without RSUs). ")
    weak = [r for r in result["greedy"] if r.get("evidence_note", "").startswith("no evidence")]
    if weak:
        ks = ", ".join(str(r["k"]) for r in weak)
        return (base + f"The greedy choice carries no evidence at K = {ks} ({weak[0]['evidence_note']}): there it is "
                "not a ranking, and whether it beats the coverage-only choice cannot be told from these seeds.")
    same = ("The greedy and the coverage-only rule chose the same RSUs."
            if result["same_choice"] else "The greedy choice differs from the coverage-only one.")
    return base + same


def write(folder: Path, result: dict) -> tuple[Path, Path]:
    """``place.md`` (plots in ``place_files/``) and ``place.html``."""
    head = ["K", "added", "edge", "pos (m)", "CRR", "95% CI", "marginal CRR", "collision rate", "mean lead time (s)",
            "lead-time gain (s)", "mean min clearance (m)", "decided by", "note"]
    greedy = [[r["k"], r["added"], r["edge"], r["pos_m"], _fmt(r["crr"]), format_ci(r["crr_ci95"]), _fmt(r["marginal_crr"]),
               _fmt(r["collision_rate"], ".3f"), _fmt(r["mean_lead_time_s"]), _fmt(r["lead_time_gain_s"]),
               _fmt(r.get("mean_min_clearance_m")), r.get("decided_by", ""),
               "; ".join(n for n in (r.get("evidence_note"), r.get("crr_note")) if n)] for r in result["greedy"]]
    chead = ["K", "added", "edge", "pos (m)", "road covered (km)", "CRR", "95% CI", "collision rate",
             "mean lead time (s)", "note"]
    cover = [[r["k"], r["added"], r["edge"], r["pos_m"], r["covered_road_km"], _fmt(r["crr"]), format_ci(r["crr_ci95"]),
              _fmt(r["collision_rate"], ".3f"), _fmt(r["mean_lead_time_s"]), r.get("crr_note") or ""]
             for r in result["coverage"]]
    ahead = ["candidate", "edge", "pos (m)", "CRR alone", "mean lead time alone (s)", "mean min clearance alone (m)"]
    alone = [[c["name"], c["edge"], c["pos_m"], _fmt(c.get("alone_crr")) or "undefined",
              _fmt(c.get("alone_mean_lead_time_s")), _fmt(c.get("alone_mean_min_clearance_m"))]
             for c in result["candidates"]]
    message = curve_message(result)
    plots = [("CRR against the number of RSUs" + (f" ({message})" if message else ""), _png(curve_figure(result)))]
    fig = map_figure(result)
    if fig is not None:
        plots.append(("Candidates and choices", _png(fig)))
    intro = (f"Planner {result['planner']} against {result['baseline']}, seeds {result['seeds']}, "
             f"{len(result['candidates'])} candidates, budget {result['budget']}. {_verdict(result)}")
    sections = [("Greedy by marginal CRR", head, greedy),
                ("Coverage only (most road within communication range)", chead, cover),
                ("Every candidate alone (greedy step 1)", ahead, alone)]
    md = [f"# RSU placement: {result['study']}", "", intro, ""]
    body = [f"<h1>RSU placement: {html.escape(result['study'])}</h1><p>{html.escape(intro)}</p>"]
    for title, h, rows in sections:
        md += [f"## {title}", "", _table_md(h, rows), ""]
        body += [f"<h2>{html.escape(title)}</h2>", _table_html(h, rows)]
    if message:
        md += [message + ".", ""]
        body.append(f"<p>{html.escape(message)}.</p>")
    return write_pages(folder, "place", f"RSU placement {result['study']}", md, body, plots)
