"""Run a scenario over seeds (sim process): ``run(RunOptions)`` writes episodes.csv, timing.csv,
run.json and summary.json into the run's folder, one episode after the other through
``compose.compose_episode``; ``run_paired`` runs a baseline planner on the same seeds first and
adds the paired comparison (CRR, McNemar, travel-time cost)."""
from __future__ import annotations

import csv
import dataclasses
import json
import shutil
import sys
from pathlib import Path

from react_cosim.orchestrate import service
from react_cosim.orchestrate.compose import Configuration, compose_episode, configure
from react_cosim.orchestrate.connect import connect
from react_cosim.orchestrate.options import RunOptions
from react_cosim.orchestrate.progress import Progress
from react_cosim.report import metrics, outdir, plots
from react_cosim.report.results import ResultWriter
from react_cosim.scenario import draw
from react_cosim.sim.outputs import episode_folder
from react_cosim.sim.participants import ParticipantLink, RoleFailure
from react_cosim.sim.records import EgoRecord, EpisodeResult
from react_cosim.sim.staging import EpisodeOptions, EpisodePlace
from react_cosim.vehicle.vlm import client as planner_client


def run(opts: RunOptions) -> dict:
    """Run every seed of ``opts``; write episodes.csv, timing.csv, run.json and summary.json under
    ``opts.out_dir``; return the summary. Nothing in the folder is touched before the participants'
    link is up (``opts.mode`` decides what happens to results already there)."""
    config = configure(opts.scenario, opts.planner, latency_s=opts.latency_s, vlm=dict(opts.vlm or {}),
                       incidents=opts.incidents)
    name = config.planner_name
    drops_before = planner_client.drop_counts()
    tmp_root = opts.out_dir / ".tmp"
    try:
        with connect(opts.scenario, opts.topology, opts.quiet) as link:
            kept = outdir.prepare(opts.out_dir, opts.mode, config.identity, opts.keep_subdirs, seeds=opts.seeds,
                                  egos=len(opts.scenario.egos))
            writer = ResultWriter(opts.out_dir, kept, drawn=draw.has_drawn(opts.scenario),
                                  random_trips=opts.scenario.random_trips is not None, vlm=name == "vlm")
            todo = [s for s in opts.seeds if s not in kept.seeds]
            _episodes(config, todo, link, writer, Progress(len(todo), opts.quiet, name), tmp_root,
                      opts.episode_options())
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    summary = _summary(opts, config, name, writer, len(kept.seeds), link.drop_counts())
    if opts.topology.in_process and service.vlm_settings(config.planners):  # over Zenoh the egos print theirs
        summary["planner_answers_dropped"] = planner_client.drops_since(drops_before)
    line = service.active_line(config.planners)
    if line:
        summary["planner_service"] = line  # which service answered (model hash, device, threads)
    writer.close(summary)
    if opts.outputs.trace:
        plots.episode_plots({name: opts.out_dir}, {name: _csv_rows(opts.out_dir / "episodes.csv")}, opts.seeds,
                            opts.scenario.name)
    return summary


def _summary(opts: RunOptions, config: Configuration, name: str, writer: ResultWriter, resumed: int,
             dropped: dict[str, int]) -> dict:
    """The run's summary.json: the metrics over its rows, its identity and the messages dropped."""
    ident = config.identity
    summary = metrics.summarize(writer.rows, scenario=opts.scenario.name, planner=name, seeds=opts.seeds,
                                incidents=opts.incidents, sim_time_s=writer.sim_s, wall_time_s=writer.wall_s,
                                planner_wall_ms=writer.planner_wall_ms, deadline_misses=writer.deadline_misses)
    summary.update({"resumed_seeds": resumed, **{k: v for k, v in ident.items() if k != "resolved"},
                    "resolved_scenario": ident["resolved"]["scenario"], "messages_dropped": dict(sorted(dropped.items()))})
    return summary


def _episodes(config: Configuration, seeds: list[int], link: ParticipantLink, writer: ResultWriter,
              progress: Progress, tmp_root: Path, options: EpisodeOptions) -> None:
    """Run the seeds one after the other, writing each result as it ends; before each, the planner
    service (if any) is checked, and the seeds left are recorded as not run when it is gone."""
    tmp_root.mkdir(parents=True, exist_ok=True)
    watch = service.active_watch(config.planners)
    for i, seed in enumerate(seeds):
        problem = watch.check() if watch is not None else None
        if problem:
            _fail_unrun(config, seeds[i:], writer, progress, problem)
            return
        result = _episode(config, seed, link, writer.out_dir, progress, tmp_root, options)
        writer.add(result)
        progress.episode(result)


def _episode(config: Configuration, seed: int, link: ParticipantLink, out_dir: Path, progress: Progress,
             tmp_root: Path, options: EpisodeOptions) -> EpisodeResult:
    """One seed: wait for the participants, run the episode, and after a failure let the link
    restart (or re-greet) the participant that failed it."""
    try:
        link.wait()
    except RoleFailure as exc:
        link.forget(exc.pid, exc.reported)
        return _failed(config, seed, str(exc))
    before = sum(link.drop_counts().values())
    folder = episode_folder(out_dir, seed)
    shutil.rmtree(folder, ignore_errors=True)  # a rerun (resumed) seed starts its folder afresh
    result = compose_episode(config, seed, link, options=options, place=EpisodePlace(folder=folder, tmp_root=tmp_root),
                             progress=progress.step(seed)).run()
    result.messages_dropped = sum(link.drop_counts().values()) - before
    if result.status != "ok" and result.failed_pid is not None:
        link.forget(result.failed_pid, result.failed_reported)
    return result


def _failed(config: Configuration, seed: int, message: str) -> EpisodeResult:
    """The result of a seed that failed before its episode started (every ego recorded, nothing run)."""
    sc = config.scenario
    return EpisodeResult(sc.name, seed, config.planner_name, config.incidents, "failed", message, 0.0, 0.0,
                         egos=[EgoRecord(e.ego_id) for e in sc.egos])


def _fail_unrun(config: Configuration, seeds: list[int], writer: ResultWriter, progress: Progress, problem: str) -> None:
    """Record ``seeds`` as failed without running them (``--resume`` runs them again), saying why in one line."""
    print(f"{problem}: seed(s) {', '.join(map(str, seeds))} not run (finish them with --resume)", file=sys.stderr,
          flush=True)
    for seed in seeds:
        writer.add(_failed(config, seed, f"not run: {problem}"))
        progress.done += 1


def run_paired(opts: RunOptions, baseline: str) -> dict:
    """Run the ``baseline`` planner and then ``opts``' planner on the same seeds; the baseline's
    files go to ``out_dir/baseline_<name>/``, the planner's to ``out_dir``, whose summary.json gains
    the paired comparison (``baseline_planner``, ``baseline_collision_rate``, ``crr``, ``crr_ci95``,
    ``travel_time_cost`` over ``travel_time_pairs`` pairs: ``metrics.TRAVEL_TIME_COST_DEFINITION``)."""
    out_dir = opts.out_dir
    base_dir = out_dir / f"baseline_{baseline}"
    base = run(dataclasses.replace(opts, out_dir=base_dir, planner=baseline))
    summary = run(dataclasses.replace(opts, keep_subdirs=(*opts.keep_subdirs, base_dir.name)))
    rows, base_rows = _csv_rows(out_dir / "episodes.csv"), _csv_rows(base_dir / "episodes.csv")
    pair = metrics.paired(rows, base_rows)
    if opts.outputs.trace:  # speed.png: the baseline and the planner overlaid
        plots.episode_plots({base["planner"]: base_dir, summary["planner"]: out_dir},
                            {base["planner"]: base_rows, summary["planner"]: rows}, opts.seeds, opts.scenario.name)
    summary.update({"baseline_planner": baseline, **{k: pair.get(k) for k in PAIRED_KEYS[:5]},
                    **({"crr_note": pair["crr_note"]} if "crr_note" in pair else {}),
                    **{k: pair.get(k) for k in PAIRED_KEYS[5:]},
                    "baseline_summary": f"{base_dir.name}/summary.json",
                    "baseline_median_alert_lead_time_s": base.get("median_alert_lead_time_s")})
    path = out_dir / "summary.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
    return summary


PAIRED_KEYS = ("baseline_collision_rate", "crr", "crr_ci95", "mcnemar_p", "discordant_pairs", "travel_time_cost",
               "travel_time_pairs", "paired_episodes")


def _csv_rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
