"""``react-cosim place``: choose K roadside-unit placements greedily by their safety outcome, and
compare with the placements a coverage-only rule would choose, on the same seeds.

A placement study is a study file with two more keys:

```yaml
rsu_candidates:               # where an RSU may stand (one or more of these)
  every_m: 100                #   every 100 m along these edges (default: the first ego's route)
  edges: [A1B1, B1C1]
  junctions: true             #   at the end of every edge of the route that enters a junction
  list: [{edge: A1B1, pos_m: 50}]
rsu: {comm_range_m: 300}      # every candidate's settings (default: the scenario's first RSU's)
```

Step k (1..K) evaluates, in closed loop over the study's seeds, every remaining candidate added to
the k - 1 already chosen (their alerts interact) against the baseline, and keeps the one with the
highest CRR (ties: the longer mean alert lead time, then the candidate listed first). The scenario's
own RSUs are removed first. The coverage-only rule picks, greedily, the candidate that adds the most
road length (the study scenarios' network, every car lane sampled every 5 m) within communication
range; its choices are run in closed loop on the same seeds. Each step is an ordinary study folder
(``step1/``, ``coverage1/``, ...) with its results database, so ``react-cosim report`` reads it.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from react_cosim.study import spec
from react_cosim.world import geometry, network

SAMPLE_M = 5.0
MAX_CANDIDATES = 200


@dataclass(frozen=True)
class Candidate:
    """A place an RSU may stand: ``name`` (c00, c01, ...), edge, position along it (m), its map
    position (m) and the RSU settings it gets."""

    name: str
    edge: str
    pos_m: float
    x_m: float
    y_m: float
    rsu: dict

    def entry(self) -> dict:
        """The ``rsus`` entry of this candidate."""
        settings = {k: v for k, v in self.rsu.items() if k != "offset_m"}
        return {"id": f"rsu_{self.name}", "at": {"edge": self.edge, "pos_m": round(self.pos_m, 1),
                                                 "offset_m": self.rsu.get("offset_m", 8.0)}, **settings}


RSU_DEFAULTS = {"sensing_radius_m": 150.0, "comm_range_m": 300.0, "height_m": 6.0, "offset_m": 8.0}
RSU_KEYS = set(RSU_DEFAULTS) | {"detection", "repeat_interval_s", "validity_s", "heading_deg", "relevance_distance_m",
                                "channel"}


def _fail(path: Path, field: str, what: str) -> spec.StudyError:
    return spec.StudyError(f"{path}: {field}: {what}")


def rsu_template(scenario_file: Path) -> dict:
    """The settings of the scenario's first RSU (as written in its file: ranges, height, detection,
    timing, the offset from the road), which the candidates inherit; {} without one."""
    from react_cosim.scenario import yaml_io  # noqa: PLC0415

    data = yaml_io.loads(Path(scenario_file).read_text(encoding="utf-8"))
    units = data.get("rsus") if isinstance(data, dict) else None
    if not units or not isinstance(units[0], dict):
        return {}
    first = units[0]
    out = {k: v for k, v in first.items() if k in RSU_KEYS}
    if isinstance(first.get("at"), dict) and "offset_m" in first["at"]:
        out["offset_m"] = first["at"]["offset_m"]
    return out


def candidates(study_path: Path, raw: dict, rsu_raw: dict | None, net_file: Path, ego_route: list[str],
               template: dict | None = None) -> list[Candidate]:
    """The candidates of a placement study's ``rsu_candidates`` on ``net_file`` (StudyError naming
    the field when invalid). Their settings: ``RSU_DEFAULTS``, then ``template`` (the scenario's
    first RSU), then the study's ``rsu:``."""
    if not isinstance(raw, dict) or not raw or set(raw) - {"every_m", "edges", "junctions", "list"}:
        raise _fail(study_path, "rsu_candidates", "expected a mapping with every_m (and edges), junctions or list")
    rsu = dict(RSU_DEFAULTS) | (template or {})
    if rsu_raw is not None:
        if not isinstance(rsu_raw, dict) or set(rsu_raw) - RSU_KEYS:
            raise _fail(study_path, "rsu", f"expected a mapping of {', '.join(sorted(RSU_KEYS))}")
        rsu.update(rsu_raw)
    net = network.load(str(net_file))
    lanes = {ln.lane_id: ln for ln in network.lanes(str(net_file))}
    places: list[tuple[str, float]] = []
    edges = raw.get("edges", ego_route)
    if not isinstance(edges, list) or not all(isinstance(e, str) and e in net.edges for e in edges):
        raise _fail(study_path, "rsu_candidates.edges", "expected a list of edges of the scenario's network")
    if "every_m" in raw:
        step = raw["every_m"]
        if isinstance(step, bool) or not isinstance(step, (int, float)) or step < 10:
            raise _fail(study_path, "rsu_candidates.every_m", "expected a number of metres, at least 10")
        for e in edges:
            length = net.edges[e].length_m
            places += [(e, float(p)) for p in np.arange(min(step / 2, length / 2), length, step)]
    if raw.get("junctions"):
        places += [(e, max(0.0, net.edges[e].length_m - 1.0)) for e in edges]
    for i, item in enumerate(raw.get("list", []) or []):
        if not isinstance(item, dict) or item.get("edge") not in net.edges or not isinstance(item.get("pos_m"), (int, float)):
            raise _fail(study_path, f"rsu_candidates.list[{i}]", "expected {edge: an edge of the network, pos_m: metres}")
        places.append((item["edge"], float(item["pos_m"])))
    if not places:
        raise _fail(study_path, "rsu_candidates", "gives no candidate")
    if len(places) > MAX_CANDIDATES:
        raise _fail(study_path, "rsu_candidates", f"{len(places)} candidates; at most {MAX_CANDIDATES}")
    out = []
    for k, (e, pos) in enumerate(places):
        shape = lanes[f"{e}_0"].shape if f"{e}_0" in lanes else np.asarray(net.edges[e].lane0_shape)
        x, y = geometry.polyline_point_at(shape, [pos])[0]
        out.append(Candidate(f"c{k:02d}", e, pos, float(x), float(y), rsu))
    return out


def road_samples(net_file: Path) -> np.ndarray:
    """Points (P, 2), every SAMPLE_M metres along every car lane of the network (not inside junctions)."""
    pts = []
    for ln in network.lanes(str(net_file)):
        if ln.internal or not ln.for_cars:
            continue
        total = geometry.polyline_lengths(ln.shape)[-1]
        pts.append(geometry.polyline_point_at(ln.shape, np.arange(0.0, total + 1e-9, SAMPLE_M)))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def coverage_order(cands: list[Candidate], samples: np.ndarray, budget: int) -> list[tuple[Candidate, float]]:
    """The coverage-only rule: greedily the candidate whose communication circle adds the most road
    (sample count x SAMPLE_M metres; ties: listed first); ``(candidate, covered road m so far)``."""
    covered = np.zeros(len(samples), dtype=bool)
    masks = [np.hypot(samples[:, 0] - c.x_m, samples[:, 1] - c.y_m) <= float(c.rsu["comm_range_m"]) for c in cands]
    chosen: list[tuple[Candidate, float]] = []
    left = list(range(len(cands)))
    for _ in range(min(budget, len(cands))):
        gains = [int(np.count_nonzero(masks[i] & ~covered)) for i in left]
        best = left[int(np.argmax(gains))]
        covered |= masks[best]
        left.remove(best)
        chosen.append((cands[best], float(np.count_nonzero(covered)) * SAMPLE_M))
    return chosen


def variant_for(chosen: list[Candidate]) -> spec.Variant:
    """The overrides that replace the scenario's RSUs by ``chosen``."""
    overrides: list[tuple[str, object]] = [("rsus", [])]
    overrides += [("rsus+", c.entry()) for c in chosen]
    return spec.Variant("+".join(c.name for c in chosen) or "none", tuple(overrides))


def pick(results: list[dict], names: dict[str, list[str]]) -> tuple[str, dict] | None:
    """The best variant of one greedy step from its summary rows: highest CRR, then the longest mean
    alert lead time, then the first listed; ``(variant name, row)``."""
    rows = [r for r in results if r.get("role") == "planner" and r["variant"] in names]
    if not rows:
        return None
    order = {n: i for i, n in enumerate(names)}

    def key(r):
        crr = r.get("crr")
        return (-(crr if crr is not None else -math.inf), -(r.get("mean_alert_lead_time_s") or 0.0), order[r["variant"]])

    best = min(rows, key=key)
    return best["variant"], best


def incident_places(scenario, seeds: range) -> list[dict]:
    """Where the scenario's incidents happen on these seeds (``edge``, ``lane``, ``pos_m``,
    ``incident_id``): each scripted incident once, each incident drawn per seed once per seed
    (with an empty id, so the map leaves the many crosses unlabelled)."""
    from react_cosim.scenario import draw  # noqa: PLC0415

    out = [dict(edge=i.edge, lane=i.lane, pos_m=i.pos_m, incident_id=i.incident_id)
           for i in scenario.incidents if i.region is None]
    if draw.has_drawn(scenario):
        for seed in seeds:
            out += [dict(edge=d.edge, lane=d.lane, pos_m=d.pos_m, incident_id="") for d in draw.for_seed(scenario, seed)[1]]
    return out


def write_json(path: Path, data) -> None:
    """JSON with a trailing newline."""
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


def _step_study(study: spec.Study, name: str, planner: str, variants: list[spec.Variant]) -> spec.Study:
    return spec.Study(path=study.path, name=name, description=study.description, scenarios=study.scenarios,
                      seeds=study.seeds, planners=(planner,), baseline=study.baseline, variants=tuple(variants))


def _outcomes(summary: dict) -> dict[str, dict]:
    """Per variant: CRR and its interval pooled over the study's scenarios ('all'), collision rate
    and the mean alert lead time over the scenarios."""
    pooled = {r["variant"]: r for r in summary["pooled"] if r["family"] == "all"}
    out: dict[str, dict] = {}
    for r in summary["results"]:
        if r.get("role") != "planner":
            continue
        o = out.setdefault(r["variant"], {"leads": [], "collisions": 0, "episodes": 0})
        o["collisions"] += round((r["collision_rate"] or 0.0) * r["episodes"])
        o["episodes"] += r["episodes"]
        if r.get("mean_alert_lead_time_s") is not None:
            o["leads"].append(r["mean_alert_lead_time_s"])
    for v, o in out.items():
        p = pooled.get(v, {})
        o.update(crr=p.get("crr"), crr_ci95=p.get("crr_ci95"), crr_note=p.get("crr_note"),
                 collision_rate=o["collisions"] / o["episodes"] if o["episodes"] else None,
                 mean_lead_time_s=sum(o["leads"]) / len(o["leads"]) if o["leads"] else None)
    return out


def run(study: spec.Study, out: Path, *, budget: int, planner: str, jobs: int, quiet: bool, run_study) -> dict:
    """Greedy placement by marginal CRR, then the coverage-only choice, on the study's seeds.
    ``run_study(study, folder)`` runs one step's study and returns its summary."""
    if study.placement is None:
        raise spec.StudyError(f"{study.path}: rsu_candidates: a placement study needs rsu_candidates (see "
                              "'react-cosim place --help')")
    if not study.baseline:
        raise spec.StudyError(f"{study.path}: baseline: a placement study needs a baseline planner")
    from react_cosim.scenario import load as load_scenario  # noqa: PLC0415

    scenarios = [load_scenario(p) for p in study.scenarios]
    nets = {sc.network for sc in scenarios}
    if len(nets) != 1:
        raise spec.StudyError(f"{study.path}: scenarios: a placement study needs scenarios on one network")
    first = scenarios[0]
    cands = candidates(study.path, study.placement["rsu_candidates"], study.placement.get("rsu"), first.network,
                       list(first.egos[0].route), rsu_template(study.scenarios[0]))
    if budget < 1 or budget > len(cands):
        raise spec.StudyError(f"--budget {budget}: expected 1 to the number of candidates ({len(cands)})")
    out.mkdir(parents=True, exist_ok=True)
    chosen: list[Candidate] = []
    steps: list[dict] = []
    first_step: dict[str, dict] = {}
    for k in range(1, budget + 1):
        left = [c for c in cands if c not in chosen]
        variants = [variant_for(chosen + [c]) for c in left]
        summary = run_study(_step_study(study, f"{study.name}_step{k}", planner, variants), out / f"step{k}")
        outcomes = _outcomes(summary)
        if k == 1:
            first_step = {v.name: outcomes.get(v.name, {}) for v in variants}
        names = {v.name: [c.name for c in chosen] + [c.name] for v, c in zip(variants, left)}
        rows = [{"variant": n, "role": "planner", "crr": outcomes[n]["crr"],
                 "mean_alert_lead_time_s": outcomes[n]["mean_lead_time_s"]} for n in names if n in outcomes]
        best = pick(rows, names)
        if best is None:
            raise spec.StudyError(f"step {k}: no candidate set finished (see {out / f'step{k}'})")
        best_cand = next(c for v, c in zip(variants, left) if v.name == best[0])
        chosen.append(best_cand)
        o = outcomes[best[0]]
        prev = steps[-1] if steps else None
        steps.append({"k": k, "added": best_cand.name, "edge": best_cand.edge, "pos_m": round(best_cand.pos_m, 1),
                      "x_m": best_cand.x_m, "y_m": best_cand.y_m, "set": [c.name for c in chosen],
                      "crr": o["crr"], "crr_ci95": o["crr_ci95"], "crr_note": o["crr_note"],
                      "collision_rate": o["collision_rate"], "mean_lead_time_s": o["mean_lead_time_s"],
                      "marginal_crr": None if o["crr"] is None else round(o["crr"] - ((prev or {}).get("crr") or 0.0), 6),
                      "lead_time_gain_s": None if o["mean_lead_time_s"] is None or prev is None
                      or prev["mean_lead_time_s"] is None else round(o["mean_lead_time_s"] - prev["mean_lead_time_s"], 3)})
    samples = road_samples(first.network)
    cover = coverage_order(cands, samples, budget)
    cover_variants = [variant_for([c for c, _ in cover[:k]]) for k in range(1, budget + 1)]
    csum = _outcomes(run_study(_step_study(study, f"{study.name}_coverage", planner, cover_variants), out / "coverage"))
    coverage = [{"k": k, "added": c.name, "edge": c.edge, "pos_m": round(c.pos_m, 1), "x_m": c.x_m, "y_m": c.y_m,
                 "covered_road_km": round(m / 1000.0, 3), "set": [x.name for x, _ in cover[:k]],
                 **{f: csum.get(v.name, {}).get(f) for f in ("crr", "crr_ci95", "crr_note", "collision_rate",
                                                              "mean_lead_time_s")}}
                for k, ((c, m), v) in enumerate(zip(cover, cover_variants), start=1)]
    result = {"study": study.name, "planner": planner, "baseline": study.baseline,
              "seeds": f"{study.seeds.start}:{study.seeds.stop}", "budget": budget,
              "candidates": [{"name": c.name, "edge": c.edge, "pos_m": round(c.pos_m, 1), "x_m": c.x_m, "y_m": c.y_m,
                              "alone_crr": first_step.get(variant_for([c]).name, {}).get("crr")} for c in cands],
              "greedy": steps, "coverage": coverage, "same_choice": [s["added"] for s in steps] == [c["added"] for c in coverage],
              "network": str(first.network), "buildings": str(first.buildings) if first.buildings else None,
              "incidents": incident_places(first, study.seeds),
              "rsu": cands[0].rsu}
    write_json(out / "place.json", result)
    return result
