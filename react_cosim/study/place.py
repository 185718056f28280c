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
highest CRR (ties: the longer mean alert lead time, then the larger mean minimum clearance, then the
candidate listed first; a choice that only the list order decided, or whose CRR is undefined, is
marked as carrying no evidence). The scenario's own RSUs are removed first. The coverage-only rule
picks, greedily, the candidate that adds the most road length (the study scenarios' network, every
car lane sampled every 5 m) within communication range; its choices are run in closed loop on the
same seeds.

A nominal baseline ignores alerts, so it does not depend on where the RSUs stand: it runs once per
scenario and seed, without RSUs, into ``baseline/``, and is paired with every candidate set (the
same rows as running it beside each set, at a fraction of the episodes). ``place`` refuses to rank
when that baseline never collides (every CRR undefined) and warns when it collides fewer than
``stats.FEW_BASELINE_COLLISIONS`` times. Another baseline runs beside every set, as in a study;
when it collided beside none of step 1's sets, ``place`` stops there.

Each step is an ordinary study folder (``step1/``, ..., ``coverage1/``, ...) with its results
database, so ``react-cosim report`` reads it (with a shared baseline, the pairing and CRR are in
``place.json``). ``place_run.json`` records what the folder was made with; the same ``--out``
resumes, or extends to a larger budget reusing every episode, only with the same record.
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


TIE_BREAKS = ("CRR", "mean alert lead time", "mean minimum clearance", "list order")
"""What decides a greedy step, in order; a step decided by the list order alone carries no evidence."""
ONLY_ONE = "only candidate left"


def _rank_key(row: dict) -> tuple[float, float, float]:
    """A summary row's ranking key, smaller first: CRR, mean alert lead time (s) and mean minimum
    clearance (m), each higher first; a value that is missing ranks last."""
    def desc(v):
        return -v if v is not None else math.inf
    return (desc(row.get("crr")), desc(row.get("mean_alert_lead_time_s")), desc(row.get("mean_min_clearance_m")))


def pick(results: list[dict], names: dict[str, list[str]]) -> tuple[str, dict, str] | None:
    """The best variant of one greedy step from its summary rows: highest CRR, then the longest mean
    alert lead time, then the largest mean minimum clearance, then the first listed;
    ``(variant name, row, what decided it)``, what decided it being one of ``TIE_BREAKS``: the first key on
    which the best row beats every other (``list order`` when they tie on all of them;
    ``ONLY_ONE`` when there was nothing to choose from)."""
    rows = [r for r in results if r.get("role") == "planner" and r["variant"] in names]
    if not rows:
        return None
    order = {n: i for i, n in enumerate(names)}
    ranked = sorted(rows, key=lambda r: (_rank_key(r), order[r["variant"]]))
    best = ranked[0]
    decided = ONLY_ONE if len(ranked) == 1 else TIE_BREAKS[-1]
    if len(ranked) > 1:
        a, b = _rank_key(best), _rank_key(ranked[1])
        decided = next((TIE_BREAKS[i] for i in range(3) if a[i] != b[i] and a[i] != math.inf), TIE_BREAKS[-1])
    return best["variant"], best, decided


def evidence_note(decided_by: str, crr) -> str:
    """Why a greedy step's choice does or does not carry evidence (for the page and ``place.json``);
    empty when its CRR decided it."""
    how = {TIE_BREAKS[-1]: "the first listed was kept", ONLY_ONE: "the only candidate left"}.get(
        decided_by, f"decided by the {decided_by}")
    if crr is None:
        return f"no evidence on safety: CRR undefined (no baseline collision on these seeds); {how}"
    if decided_by == TIE_BREAKS[-1]:
        return f"no evidence: the candidates tied on CRR, lead time and clearance; {how}"
    if decided_by == ONLY_ONE:
        return how
    if decided_by != TIE_BREAKS[0]:
        return f"the candidates tied on CRR; {how}"
    return ""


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


SHARED_BASELINES = ("nominal",)
"""Baselines whose episodes do not depend on the roadside units (the nominal stack ignores alerts):
``place`` runs them once per seed, without RSUs, and pairs every candidate set with them."""
MANIFEST = "place_run.json"


def _step_study(study: spec.Study, name: str, planners: tuple[str, ...], baseline: str | None,
                variants: list[spec.Variant]) -> spec.Study:
    return spec.Study(path=study.path, name=name, description=study.description, scenarios=study.scenarios,
                      seeds=study.seeds, planners=planners, baseline=baseline, variants=tuple(variants))


def _outcomes(summary: dict) -> dict[str, dict]:
    """Per variant: CRR and its interval pooled over the study's scenarios ('all'), collision rate,
    the mean alert lead time (s) and mean minimum clearance (m) over the scenarios."""
    pooled = {r["variant"]: r for r in summary["pooled"] if r["family"] == "all"}
    out: dict[str, dict] = {}
    for r in summary["results"]:
        if r.get("role") != "planner":
            continue
        o = out.setdefault(r["variant"], {"leads": [], "clearances": [], "collisions": 0, "episodes": 0})
        o["collisions"] += round((r["collision_rate"] or 0.0) * r["episodes"])
        o["episodes"] += r["episodes"]
        if r.get("mean_alert_lead_time_s") is not None:
            o["leads"].append(r["mean_alert_lead_time_s"])
        if r.get("mean_min_clearance_m") is not None:
            o["clearances"].append(r["mean_min_clearance_m"])
    for v, o in out.items():
        p = pooled.get(v, {})
        o.update(crr=p.get("crr"), crr_ci95=p.get("crr_ci95"), crr_note=p.get("crr_note"),
                 collision_rate=o["collisions"] / o["episodes"] if o["episodes"] else None,
                 mean_lead_time_s=sum(o["leads"]) / len(o["leads"]) if o["leads"] else None,
                 mean_min_clearance_m=sum(o["clearances"]) / len(o["clearances"]) if o["clearances"] else None)
    return out


def manifest(study: spec.Study, planner: str, cands: list[Candidate]) -> dict:
    """What a placement folder was made with, whatever the budget: the study as run (seeds included),
    the planner judged, the candidates and the digest of each scenario's inputs. A folder is resumed
    or extended to a larger budget only with the same manifest."""
    from react_cosim.study.worker import inputs_digest  # noqa: PLC0415

    return {"scenarios": [str(p) for p in study.scenarios], "seeds": f"{study.seeds.start}:{study.seeds.stop}",
            "baseline": study.baseline, "planner": planner, "candidates": [c.entry() for c in cands],
            "inputs": {str(p): inputs_digest(p) for p in study.scenarios}}


def claim_folder(out: Path, wanted: dict) -> None:
    """Use ``out`` for a placement with this ``manifest``: a new or empty folder, or one made with the
    same manifest (any budget: its episodes are reused). Anything else is refused before anything
    runs, with a StudyError naming what differs; nothing in the folder is changed then."""
    out = Path(out)
    path = out / MANIFEST
    if path.is_file():
        try:
            have = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise spec.StudyError(f"{path}: unreadable ({exc}); use another --out") from None
        differ = _differences(have, wanted) if have != wanted else []
        if differ == ["seeds"] and _only_baseline_ran(out):
            write_json(path, wanted)  # refused for want of baseline collisions: more seeds reuse the baseline's
        elif differ:
            raise spec.StudyError(f"{out}: made by 'place' with other {', '.join(differ)} (only --budget may change "
                                  "on the same --out, and a larger one reuses its episodes); use another --out")
        return
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise spec.StudyError(f"{out}: exists and is not a folder of 'place' (no {MANIFEST}); use another --out")
    out.mkdir(parents=True, exist_ok=True)
    write_json(path, wanted)


def _only_baseline_ran(out: Path) -> bool:
    """Whether ``out`` holds nothing but its record and the shared baseline's folder (a placement
    refused for want of baseline collisions)."""
    return all(p.name in (MANIFEST, "baseline") for p in Path(out).iterdir())


def _differences(have: dict, wanted: dict) -> list[str]:
    """The manifest fields whose values differ (the inputs' digests as the files they cover)."""
    names = {"inputs": "scenario, network or buildings files", "candidates": "candidates (rsu_candidates, rsu)"}
    return [names.get(k, k) for k in sorted(set(have) | set(wanted)) if have.get(k) != wanted.get(k)] or ["settings"]


class _Joined:
    """The rows of a step's planner episodes with the shared baseline's rows, which pair with every
    variant of the step (a stand-in for ``ResultsDB`` in ``study.run.summarize``)."""

    def __init__(self, baseline_rows: list[dict], step_rows: list[dict], variants: list[spec.Variant]):
        self._rows = [dict(r, variant=v.name) for v in variants for r in baseline_rows] + list(step_rows)

    def rows(self) -> list[dict]:
        """Every row, as ``ResultsDB.rows`` gives them."""
        return self._rows


def read_rows(folder: Path) -> list[dict]:
    """The episode rows of a study folder's results database."""
    from react_cosim.study.db import ResultsDB  # noqa: PLC0415

    db = ResultsDB(folder, [])
    try:
        return db.rows()
    finally:
        db.close()


class _Steps:
    """Runs the candidate sets of one placement: with a shared baseline, the step folders hold the
    planner's episodes only and are paired here with ``baseline/``'s; otherwise each step runs the
    baseline beside every set (``summarize`` as for any study either way)."""

    def __init__(self, study: spec.Study, out: Path, planner: str, run_study, rows_of=read_rows):
        self.study, self.out, self.planner = study, Path(out), planner
        self.run_study, self.rows_of = run_study, rows_of
        self.shared = study.baseline in SHARED_BASELINES
        self.baseline_rows: list[dict] = []

    def _ours(self, row: dict) -> bool:
        """Whether a database row belongs to this placement's seeds."""
        return int(row["seed"]) in self.study.seeds

    def run_baseline(self) -> list[dict] | None:
        """Run the shared baseline once per scenario and seed (no RSU) into ``baseline/``; its rows on
        the placement's seeds (None when the baseline is not shared)."""
        if not self.shared:
            return None
        none = spec.Variant("none", (("rsus", []),))
        folder = self.out / "baseline"
        self.run_study(_step_study(self.study, f"{self.study.name}_baseline", (), self.study.baseline, [none]), folder)
        self.baseline_rows = [r for r in self.rows_of(folder) if r["role"] == "baseline" and self._ours(r)]
        return self.baseline_rows

    def outcomes(self, name: str, folder: str, variants: list[spec.Variant]) -> dict[str, dict]:
        """Run these candidate sets into ``out/folder``; ``_outcomes`` of their summary."""
        from react_cosim.study.run import summarize  # noqa: PLC0415

        paired = _step_study(self.study, f"{self.study.name}_{name}", (self.planner,), self.study.baseline, variants)
        if not self.shared:
            return _outcomes(self.run_study(paired, self.out / folder))
        step = _step_study(self.study, f"{self.study.name}_{name}", (self.planner,), None, variants)
        self.run_study(step, self.out / folder)
        rows = [r for r in self.rows_of(self.out / folder) if r["role"] == "planner" and self._ours(r)]
        return _outcomes(summarize(_Joined(self.baseline_rows, rows, variants), paired))


def baseline_evidence(rows: list[dict] | None) -> tuple[int, int] | None:
    """(collisions, episodes x egos) over the shared baseline's finished rows on the placement's
    seeds; None without a shared baseline."""
    if rows is None:
        return None
    ok = [r for r in rows if r["status"] == "ok"]
    return sum(str(r["collided"]).strip().lower() in ("1", "true") for r in ok), len(ok)


def _check_evidence(study: spec.Study, out: Path, evidence: tuple[int, int] | None, warn) -> None:
    """Refuse a placement whose shared baseline never collided (every CRR undefined: the ranking would
    be noise); warn when it collided fewer than ``stats.FEW_BASELINE_COLLISIONS`` times."""
    from react_cosim.report.stats import FEW_BASELINE_COLLISIONS  # noqa: PLC0415

    if evidence is None:
        return
    hits, n = evidence
    seeds = f"seeds {study.seeds.start}:{study.seeds.stop}"
    if n == 0:
        raise spec.StudyError(f"{study.path}: no episode of the baseline {study.baseline} finished ({seeds}); see "
                              f"{out / 'baseline'}")
    if hits == 0:
        raise spec.StudyError(f"{study.path}: the baseline {study.baseline} collided in none of its {n} episodes "
                              f"({seeds}, {out / 'baseline'}): CRR is undefined for every candidate set and a "
                              "placement would rank noise; use more seeds or a scene whose baseline collides")
    if hits < FEW_BASELINE_COLLISIONS:
        warn(f"warning: the baseline {study.baseline} collided in {hits} of {n} episodes ({seeds}): fewer than "
             f"{FEW_BASELINE_COLLISIONS}, so the CRR of a candidate set carries little evidence; run more seeds")


def run(study: spec.Study, out: Path, *, budget: int, planner: str, jobs: int, quiet: bool, run_study,
        warn=print) -> dict:
    """Greedy placement by marginal CRR, then the coverage-only choice, on the study's seeds.
    ``run_study(study, folder)`` runs one step's study (resuming a folder that has a database) and
    returns its summary; ``warn`` gets one-line warnings.

    Folders under ``out``: ``baseline/`` (a shared baseline's episodes, once per seed), ``step1/`` ...
    ``stepK/`` (the greedy steps), ``coverage1/`` ... ``coverageK/`` (the coverage-only sets, one
    per K, so that a larger budget on the same ``out`` reuses every episode of a smaller one)."""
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
    claim_folder(out, manifest(study, planner, cands))
    runner = _Steps(study, out, planner, run_study)
    evidence = baseline_evidence(runner.run_baseline())
    _check_evidence(study, out, evidence, warn)
    steps, first_step = _greedy(runner, cands, budget)
    coverage = _coverage(runner, cands, budget, road_samples(first.network))
    result = {"study": study.name, "planner": planner, "baseline": study.baseline,
              "seeds": f"{study.seeds.start}:{study.seeds.stop}", "budget": budget,
              "baseline_shared": runner.shared,
              "baseline_collisions": None if evidence is None else evidence[0],
              "baseline_episodes": None if evidence is None else evidence[1],
              "candidates": [{"name": c.name, "edge": c.edge, "pos_m": round(c.pos_m, 1), "x_m": c.x_m, "y_m": c.y_m,
                              **{f"alone_{k}": first_step.get(variant_for([c]).name, {}).get(k)
                                 for k in ("crr", "mean_lead_time_s", "mean_min_clearance_m")}} for c in cands],
              "greedy": steps, "coverage": coverage,
              "same_choice": [s["added"] for s in steps] == [c["added"] for c in coverage],
              "network": str(first.network), "buildings": str(first.buildings) if first.buildings else None,
              "route": list(first.egos[0].route),
              "incidents": incident_places(first, study.seeds),
              "rsu": cands[0].rsu}
    write_json(out / "place.json", result)
    return result


_FIGURES = ("crr", "crr_ci95", "crr_note", "collision_rate", "mean_lead_time_s", "mean_min_clearance_m")


def _greedy(runner: _Steps, cands: list[Candidate], budget: int) -> tuple[list[dict], dict[str, dict]]:
    """The greedy steps (rows of ``place.json``'s ``greedy``) and step 1's outcome per candidate alone."""
    chosen: list[Candidate] = []
    steps: list[dict] = []
    first_step: dict[str, dict] = {}
    for k in range(1, budget + 1):
        left = [c for c in cands if c not in chosen]
        variants = [variant_for(chosen + [c]) for c in left]
        outcomes = runner.outcomes(f"step{k}", f"step{k}", variants)
        if k == 1:
            first_step = {v.name: outcomes.get(v.name, {}) for v in variants}
            if not runner.shared and outcomes and all(o.get("crr") is None for o in outcomes.values()):
                raise spec.StudyError(f"{runner.study.path}: the baseline {runner.study.baseline} collided beside no "
                                      f"candidate set of step 1 ({runner.out / 'step1'}): CRR is undefined for every "
                                      "set and a placement would rank noise; use more seeds or a scene whose "
                                      "baseline collides")
        names = {v.name: [c.name for c in chosen] + [c.name] for v, c in zip(variants, left)}
        rows = [{"variant": n, "role": "planner", "crr": outcomes[n]["crr"],
                 "mean_alert_lead_time_s": outcomes[n]["mean_lead_time_s"],
                 "mean_min_clearance_m": outcomes[n]["mean_min_clearance_m"]} for n in names if n in outcomes]
        best = pick(rows, names)
        if best is None:
            raise spec.StudyError(f"step {k}: no candidate set finished (see {runner.out / f'step{k}'})")
        best_cand = next(c for v, c in zip(variants, left) if v.name == best[0])
        chosen.append(best_cand)
        o = outcomes[best[0]]
        prev = steps[-1] if steps else None
        steps.append({"k": k, "added": best_cand.name, "edge": best_cand.edge, "pos_m": round(best_cand.pos_m, 1),
                      "x_m": best_cand.x_m, "y_m": best_cand.y_m, "set": [c.name for c in chosen],
                      **{f: o[f] for f in _FIGURES},
                      "decided_by": best[2], "evidence_note": evidence_note(best[2], o["crr"]),
                      "marginal_crr": None if o["crr"] is None else round(o["crr"] - ((prev or {}).get("crr") or 0.0), 6),
                      "lead_time_gain_s": None if o["mean_lead_time_s"] is None or prev is None
                      or prev["mean_lead_time_s"] is None else round(o["mean_lead_time_s"] - prev["mean_lead_time_s"], 3)})
    return steps, first_step


def _coverage(runner: _Steps, cands: list[Candidate], budget: int, samples: np.ndarray) -> list[dict]:
    """The coverage-only sets for K = 1..budget, each run into its own ``coverageK/``."""
    cover = coverage_order(cands, samples, budget)
    rows = []
    for k, (c, metres) in enumerate(cover, start=1):
        v = variant_for([x for x, _ in cover[:k]])
        o = runner.outcomes(f"coverage{k}", f"coverage{k}", [v]).get(v.name, {})
        rows.append({"k": k, "added": c.name, "edge": c.edge, "pos_m": round(c.pos_m, 1), "x_m": c.x_m, "y_m": c.y_m,
                     "covered_road_km": round(metres / 1000.0, 3), "set": [x.name for x, _ in cover[:k]],
                     **{f: o.get(f) for f in _FIGURES}})
    return rows
