"""``react-cosim run`` and ``react-cosim sim``: the run's options checked before anything starts,
then the seeds (and the baseline's) run inside the planner service's block
(``orchestrate.run``), the results table printed."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from react_cosim.cli import ml as cli_ml
from react_cosim.cli import planner_cmd
from react_cosim.cli import watch as cli_watch
from react_cosim.cli.common import EXIT_USAGE, _fail, _load, _tls
from react_cosim.report import metrics, outdir
from react_cosim.sim.adapter import GuiError
from react_cosim.sim.sumotools import ToolError
from react_cosim.wire.endpoints import SessionError


def _table(summary: dict, out: Path) -> None:
    keys = ["scenario", "planner", "incidents", "seeds", "episodes", "failed_episodes", "ego_collisions", "collision_rate",
            "collision_rate_ci95", "mean_min_clearance_m", "alerts_delivered", "alerts_accepted", "alerts_rejected",
            "median_alert_lead_time_s", "planner_calls", "format_failures", "answers_without_reasoning", "planner_latency_ms_p50",
            "planner_latency_ms_p95", "framewise_collision_rate", "mean_mcd_m",
            "baseline_planner", "baseline_collision_rate", "crr", "crr_ci95", "crr_note", "mcnemar_p", "travel_time_cost",
            "sim_time_s", "wall_time_s", "real_time_factor"]
    width = max(len(k) for k in keys)
    for k in keys:
        if k == "travel_time_cost" and k in summary:  # its unit and the pairs it covers, in words
            text = metrics.travel_time_cost_text(summary[k], summary.get("travel_time_pairs"), summary.get("paired_episodes"))
            print(f"{k:<{width}}  {text}")
        elif k in summary:
            print(f"{k:<{width}}  {summary.get(k)}")
    print(f"{'results':<{width}}  {out}/episodes.csv, {out}/summary.json")


def cmd_run(args: argparse.Namespace, role: str) -> int:
    """``run`` and ``sim``: validate everything first, then run the seeds (and the baseline)."""
    from react_cosim.orchestrate import service  # noqa: PLC0415
    from react_cosim.orchestrate.compose import resolve_planners  # noqa: PLC0415

    sc, err = _load(args.scenario, args.set)
    if err:
        print(err, file=sys.stderr)
        return EXIT_USAGE
    opts, lock, out, problem = _run_options(args, role, sc)
    if problem:
        return _fail(problem)
    try:
        choice = planner_cmd.service_choice(args) if role == "run" else None
        wanted = service.vlm_settings(resolve_planners(opts.scenario, args.planner, args.planner_latency_s, opts.vlm))
        vlm = service.service_vlm(wanted)
        if choice == "start" and wanted and vlm is None and not args.quiet:
            print("note: no planner service (int8, or egos with different VLM settings): each ego runs its own "
                  "model", file=sys.stderr)
    except ValueError as exc:
        lock.release()
        _tidy_default_folder(args, out)
        return _fail(str(exc))
    summary, code = _run_locked(args, opts, choice, vlm, lock, out)
    if summary is None:
        return code
    if not args.quiet:
        _table(summary, out)
    return 0 if summary["failed_episodes"] == 0 else 1


def _run_options(args: argparse.Namespace, role: str, sc):
    """(RunOptions, the folder's lock, the folder, None) from the arguments and the loaded scenario
    ``sc``, or (None, None, None, the problem in one line); nothing starts before they all check."""
    from react_cosim.orchestrate.options import RunOptions, Topology  # noqa: PLC0415

    seeds, endpoint, problem = _run_inputs(args, sc)
    if not problem and args.overwrite and args.resume:
        problem = "--overwrite and --resume: choose one"
    tls, problem = (None, problem) if problem else _tls(args)
    outputs, problem = (None, problem) if problem else cli_watch.outputs_from_args(args)
    if problem:
        return None, None, None, problem
    assert seeds is not None and outputs is not None  # no problem: both were made
    mode = "overwrite" if args.overwrite else "resume" if args.resume else "new"
    out = Path(args.out) if args.out else outdir.default_folder(Path.cwd(), sc.name)
    try:
        topology = Topology(in_process=getattr(args, "in_process", False), endpoint=endpoint, spawn=(role == "run"),
                            run_id=args.run_id, allow_remote=args.allow_remote,
                            secrets_dir=getattr(args, "secrets_dir", None), tls=tls)
        opts = RunOptions(sc, seeds, out, planner=args.planner, latency_s=args.planner_latency_s,
                          vlm=cli_ml.vlm_overrides(args), incidents=not args.no_incidents, dump_bev=args.dump_bev,
                          dump_every=args.dump_every, outputs=outputs, gui=getattr(args, "gui", False), mode=mode,
                          quiet=args.quiet, topology=topology)
    except ValueError as exc:
        return None, None, None, str(exc)
    try:
        outdir.check_mode(out, mode)
        return opts, outdir.Lock(out), out, None
    except outdir.OutputError as exc:
        return None, None, None, f"--out {exc}"


def _run_locked(args: argparse.Namespace, opts, choice, vlm, lock, out: Path) -> tuple[dict | None, int]:
    """(summary, 0) of the run (with its baseline) inside the planner service's block, or (None,
    exit code) after a one-line error; the folder's lock is released at the end."""
    from react_cosim.orchestrate import service  # noqa: PLC0415
    from react_cosim.orchestrate.run import run, run_paired  # noqa: PLC0415

    try:
        with service.planner_service(choice, vlm, getattr(args, "planner_max_batch", 16), args.quiet):
            return (run_paired(opts, args.baseline) if args.baseline else run(opts)), 0
    except service.PlannerServerError as exc:
        return None, _fail(str(exc))
    except KeyboardInterrupt:
        print(f"interrupted; the episodes finished so far are in {out}/episodes.csv (finish them with --resume)",
              file=sys.stderr)
        return None, 130
    except outdir.OutputError as exc:
        return None, _fail(f"--out {exc}")
    except (SessionError, GuiError) as exc:
        return None, _fail(str(exc))
    except ToolError as exc:  # randomTrips / duarouter for the scenario's demand
        return None, _fail(f"{opts.scenario.path}: demand.random_trips: {exc}")
    except OSError as exc:  # e.g. a --secrets-dir that cannot be written
        return None, _fail(f"{exc.filename or ''}: {exc.strerror or exc}")
    finally:
        lock.release()
        _tidy_default_folder(args, out)


def _tidy_default_folder(args: argparse.Namespace, out: Path) -> None:
    """A default (dated) folder: point ``latest`` at it once it holds a run, remove it if the run never started."""
    if args.out:
        return
    if (out / "run.json").exists():
        outdir.point_latest(out)
    elif all(p.name == ".lock" for p in out.iterdir()):
        (out / ".lock").unlink(missing_ok=True)
        out.rmdir()


def _run_inputs(args: argparse.Namespace, sc) -> tuple[range | None, str | None, str | None]:
    """(seeds, endpoint, problem): the run's inputs checked before anything starts."""
    from react_cosim.orchestrate.compose import plugin_versions, resolve_planners  # noqa: PLC0415
    from react_cosim.scenario.fields import SettingsError  # noqa: PLC0415
    from react_cosim.wire import endpoints  # noqa: PLC0415
    from react_cosim.world.seeds import parse_seed_range  # noqa: PLC0415

    try:
        seeds = parse_seed_range(args.seeds) if args.seeds else sc.seeds
    except ValueError as exc:
        return None, None, f"--seeds: {exc}"
    endpoint = getattr(args, "zenoh_endpoint", None) or getattr(args, "listen", None)
    if endpoint:
        try:
            endpoints.check(endpoint, args.allow_remote)
        except ValueError as exc:
            return None, None, str(exc)
    if getattr(args, "gui", False):
        from react_cosim.sim.display import display_problem  # noqa: PLC0415

        problem = display_problem()
        if problem:
            return None, None, problem
    try:
        planners = resolve_planners(sc, args.planner, args.planner_latency_s, cli_ml.vlm_overrides(args))
        base = resolve_planners(sc, args.baseline, args.planner_latency_s, cli_ml.vlm_overrides(args)) \
            if args.baseline else {}
    except SettingsError as exc:
        return None, None, f"planner options: {exc}"
    try:  # a plug-in's factory is loaded here once, so that a missing one is refused before anything starts
        plugin_versions({f"{k} {e}": p for k, group in (("planner", planners), ("baseline", base)) for e, p in group.items()})
    except ValueError as exc:  # vehicle.plugins.PluginError, naming the plug-in
        return None, None, str(exc)
    if args.baseline and args.baseline in {p.name for p in planners.values()}:
        return None, None, (f"--baseline {args.baseline}: the planner to compare is {args.baseline} as well "
                            f"({'--planner' if args.planner else 'the scenario'}); pick another with --planner")
    for p in [*planners.values(), *base.values()]:
        if p.name == "vlm":
            err = cli_ml.check_vlm(p.vlm.model)
            if err:
                return None, None, err
    return seeds, endpoint, None
