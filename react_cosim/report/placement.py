"""Roadside-unit placement in a study report: a table and a map of outcome against where the RSUs
stand and how far they reach (matplotlib with Agg, imported when drawn; the network through the
pure ``world.network`` reader).

A study is a placement study when one of its override paths starts with ``rsus`` (a position, a
range, an appended or removed unit). Each variant's RSUs come from its resolved scenario:
``x_m``, ``y_m`` (map metres), ``comm_range_m`` and ``sensing_radius_m``.
"""
from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from react_cosim.world import geometry, network

MAX_PANELS = 6


@dataclass(frozen=True)
class Candidate:
    """One variant's placement and its outcome for one planner against the baseline.

    ``rsus``: ``(id, x m, y m, communication range m, sensing radius m)`` per unit;
    ``crr`` / ``crr_ci95``: None when the baseline never collided."""

    scenario: str
    variant: str
    planner: str
    rsus: tuple[tuple[str, float, float, float, float], ...]
    collision_rate: float | None
    crr: float | None
    crr_ci95: list | None


def is_placement_study(override_paths) -> bool:
    """Whether any override changes the roadside units."""
    return any(p == "rsus" or p.startswith(("rsus.", "rsus+", "rsus-")) for p in override_paths)


def candidates(results: list[dict], resolved: dict[tuple[str, str], dict]) -> list[Candidate]:
    """Per planner's summary row (scenario, variant, planner; not the baseline's) with a resolved
    scenario: its RSUs and outcome."""
    out = []
    for r in results:
        if r.get("role") == "baseline":
            continue
        sc = resolved.get((r["scenario"], r["variant"]))
        if sc is None:
            continue
        units = tuple((str(u.get("rsu_id", "")), float(u["x_m"]), float(u["y_m"]), float(u["comm_range_m"]),
                       float(u["sensing_radius_m"])) for u in sc.get("rsus", []))
        out.append(Candidate(r["scenario"], r["variant"], r["planner"], units, r.get("collision_rate"),
                             r.get("crr"), r.get("crr_ci95")))
    return out


def table(cands: list[Candidate], label=str) -> tuple[list[str], list[list]]:
    """Header and rows: scenario, variant (``label`` shortens its name), planner, RSU positions (m),
    ranges (m), sensing radii (m), collision rate, CRR, its interval."""
    from react_cosim.report.stats import format_ci  # noqa: PLC0415

    head = ["scenario", "variant", "planner", "RSU x, y (m)", "comm range (m)", "sensing radius (m)", "collision rate",
            "CRR", "CRR 95% CI"]
    rows = []
    for c in sorted(cands, key=lambda c: (c.scenario, c.planner, [u[1:] for u in c.rsus], c.variant)):
        rows.append([c.scenario, label(c.variant), c.planner,
                     "; ".join(f"{u[1]:.0f}, {u[2]:.0f}" for u in c.rsus) or "none",
                     "; ".join(f"{u[3]:.0f}" for u in c.rsus), "; ".join(f"{u[4]:.0f}" for u in c.rsus),
                     "" if c.collision_rate is None else f"{c.collision_rate:.3f}",
                     "" if c.crr is None else f"{c.crr:.2f}", format_ci(c.crr_ci95)])
    return head, rows


def panels(cands: list[Candidate]) -> list[tuple[str, list[Candidate]]]:
    """Candidates grouped by their RSUs' ranges (one panel per range setting); the map draws the
    first MAX_PANELS."""
    groups: dict[tuple, list[Candidate]] = {}
    for c in cands:
        groups.setdefault(tuple(u[3] for u in c.rsus), []).append(c)
    out = []
    for ranges, cs in sorted(groups.items()):
        label = "comm range " + (", ".join(f"{r:.0f}" for r in ranges) + " m" if ranges else "none (no RSU)")
        out.append((label, cs))
    return out


def incident_points(net_file: Path, incidents: list[dict]) -> list[tuple[str, float, float]]:
    """``(incident id, x m, y m)`` of each incident (``edge``, ``lane``, ``pos_m`` of the resolved
    scenario) on the network's lane centre lines; incidents on lanes not in the network are left out."""
    shapes = {ln.lane_id: ln.shape for ln in network.lanes(str(net_file))}
    out = []
    for inc in incidents:
        shape = shapes.get(f"{inc.get('edge')}_{inc.get('lane', 0)}")
        if shape is not None and inc.get("pos_m") is not None:
            x, y = geometry.polyline_point_at(shape, [float(inc["pos_m"])])[0]
            out.append((str(inc.get("incident_id", "incident")), float(x), float(y)))
    return out


def draw_base(ax, lanes: list, outlines: list, incidents=(), incident_zorder: float = 2.5) -> None:
    """The map's base layer on a matplotlib axis: the normal lanes (``network.lane_shapes``) in
    grey, building outlines filled light grey, incidents ``(id, x m, y m)`` as red crosses, labelled
    with their id (an empty id, as for the places drawn per seed: unlabelled)."""
    for shape, _, normal in lanes:
        if normal:
            ax.plot(shape[:, 0], shape[:, 1], color="0.6", linewidth=0.8, zorder=1)
    for poly in outlines:
        ax.fill(poly[:, 0], poly[:, 1], color="0.85", edgecolor="0.7", linewidth=0.3, zorder=0)
    for name, x, y in incidents:
        ax.scatter([x], [y], s=40, marker="X", color="red", zorder=incident_zorder)
        if name:
            ax.annotate(name, (x, y), textcoords="offset points", xytext=(5, -10), fontsize=7, color="red",
                        zorder=incident_zorder)


def map_png(net_file: Path, buildings_file: Path | None, cands: list[Candidate], title: str,
            incidents: Sequence[tuple[str, float, float]] = ()) -> bytes:
    """The network (lanes, buildings) with each candidate's RSUs as markers coloured by CRR
    (viridis, -1 to 1; hollow grey without a baseline collision) and their communication-range
    circles (solid; sensing radius dotted), the incidents as red crosses; one panel per range
    setting, the first MAX_PANELS of them. PNG bytes."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    from matplotlib.patches import Circle  # noqa: PLC0415

    shown = panels(cands)[:MAX_PANELS]
    lanes = network.lane_shapes(str(net_file))
    outlines = network.building_outlines(buildings_file) if buildings_file else []
    units = [u for c in cands for u in c.rsus]
    if units:  # the view: every range circle, with a margin
        x0 = min(u[1] - u[3] for u in units)
        x1 = max(u[1] + u[3] for u in units)
        y0 = min(u[2] - u[3] for u in units)
        y1 = max(u[2] + u[3] for u in units)
    elif lanes:
        pts = [p for shape, _, _ in lanes for p in shape]
        x0, x1 = min(p[0] for p in pts), max(p[0] for p in pts)
        y0, y1 = min(p[1] for p in pts), max(p[1] for p in pts)
    else:
        x0, x1, y0, y1 = 0.0, 1.0, 0.0, 1.0
    pad = 0.05 * max(x1 - x0, y1 - y0, 1.0)
    cmap = plt.get_cmap("viridis")
    cols = min(len(shown), 3) or 1
    rows = math.ceil(len(shown) / cols) or 1
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.6 * rows), squeeze=False, constrained_layout=True)
    for ax in axes.flat[len(shown):]:
        ax.axis("off")
    for ax, (label, cs) in zip(axes.flat, shown):
        draw_base(ax, lanes, outlines, incidents)
        for c in cs:
            colour = "0.5" if c.crr is None else cmap((max(-1.0, c.crr) + 1.0) / 2.0)
            for _, x, y, reach, sensing in c.rsus:
                ax.add_patch(Circle((x, y), reach, fill=False, edgecolor=colour, linewidth=1.0, alpha=0.8, zorder=2))
                ax.add_patch(Circle((x, y), sensing, fill=False, edgecolor=colour, linewidth=0.6, alpha=0.6,
                                    linestyle=":", zorder=2))
                ax.scatter([x], [y], s=70, marker="^", zorder=3, edgecolors="black", linewidths=0.6,
                           facecolors="none" if c.crr is None else [colour])
                ax.annotate("n/a" if c.crr is None else f"{c.crr:.2f}", (x, y), textcoords="offset points",
                            xytext=(5, 6), fontsize=7, zorder=4)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"{title}\n{label}", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=matplotlib.colors.Normalize(-1.0, 1.0))
    fig.colorbar(sm, ax=axes.ravel().tolist(), label="CRR against the baseline (hollow: no baseline collision)",
                 shrink=0.8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
