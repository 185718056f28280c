"""``react-cosim place``: choose K roadside-unit placements greedily by their safety outcome, and
compare with the placements a coverage-only rule would choose, on the same seeds.

A placement study is a study file with two more keys:

```yaml
rsu_candidates:               # where an RSU may stand (one or more of these)
  every_m: 100                #   every 100 m along these edges (default: the first ego's route)
  edges: [A1B1, B1C1]
  junctions: true             #   at the end of every edge of the route that enters a junction
  list: [{edge: A1B1, pos_m: 50}]
rsu: {comm_range_m: 300}      # every candidate's settings (default: the scenario's first RSU's,
                              #   then the schema's RSU defaults, place_candidates.RSU_DEFAULTS)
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

Modules: the candidates and the coverage-only rule (``place_candidates``), the folder's record and
claim (``place_folder``), the ranking of a step's candidate sets (``place_rank``), the page
(``place_report``); this one runs the steps.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from react_cosim.study import spec
from react_cosim.study.place_candidates import (
    Candidate,
    candidates,
    coverage_order,
    road_samples,
    rsu_template,
    variant_for,
)
from react_cosim.study.place_folder import claim_folder, manifest, write_json
from react_cosim.study.place_rank import evidence_note, outcomes, pick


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


SHARED_BASELINES = ("nominal",)
"""Baselines whose episodes do not depend on the roadside units (the nominal stack ignores alerts):
``place`` runs them once per seed, without RSUs, and pairs every candidate set with them."""


def _step_study(study: spec.Study, name: str, planners: tuple[str, ...], baseline: str | None,
                variants: list[spec.Variant]) -> spec.Study:
    return spec.Study(path=study.path, name=name, description=study.description, scenarios=study.scenarios,
                      seeds=study.seeds, planners=planners, baseline=baseline, variants=tuple(variants))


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
        """Run these candidate sets into ``out/folder``; ``place_rank.outcomes`` of their summary."""
        from react_cosim.study.run import summarize  # noqa: PLC0415

        paired = _step_study(self.study, f"{self.study.name}_{name}", (self.planner,), self.study.baseline, variants)
        if not self.shared:
            return outcomes(self.run_study(paired, self.out / folder))
        step = _step_study(self.study, f"{self.study.name}_{name}", (self.planner,), None, variants)
        self.run_study(step, self.out / folder)
        rows = [r for r in self.rows_of(self.out / folder) if r["role"] == "planner" and self._ours(r)]
        return outcomes(summarize(_Joined(self.baseline_rows, rows, variants), paired))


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
