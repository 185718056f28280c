"""``react-cosim``: run packaged REACT co-simulation scenarios, or one role of the topology.

Commands:
  run       run a scenario over seeds (starts the sim here and one process per ego)
  sim       the sim role alone: listens on --listen and waits for external ego processes
  vehicle   one ego process: connects to a sim with --connect
  rsu       one roadside-unit process: connects to a sim with --connect
  validate  check scenario files strictly (exit 2 on any problem)
  list      list the packaged scenarios
  replay    rerun one episode of a run folder from its kept files (sumo-gui with --gui)
  study     scenarios x variants x planners x seeds in parallel into a results database
  export    a study's episodes as Parquet and CSV
  report    a study's report.md and report.html (tables, plots)
  dataset   record a chain-of-thought training set from the closed loop
  train     train a SmolVLM-architecture planner model on such a set
  eval-model  offline metrics of a model (minADE, minFDE, mIOU, VPQ, latency)
"""
# The top layer: runs in the user's shell (and as the entry point of spawned participant
# processes); it may import every package below it (see docs/architecture.md).
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

from react_cosim.cli import ml as cli_ml
from react_cosim.cli import netimport_cmd, planner_cmd, study_cmd
from react_cosim.cli import watch as cli_watch
from react_cosim.report import metrics, outdir
from react_cosim.scenario import packaged
from react_cosim.scenario.settings import PLANNERS
from react_cosim.sim.adapter import GuiError
from react_cosim.sim.sumotools import ToolError
from react_cosim.wire.endpoints import SessionError

EXIT_USAGE = 2
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE
DEFAULT_SCENARIO = packaged.DEFAULT_SCENARIO_NAME


def _fail(msg: str) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _load(path: str, overrides: list[str] | None = None):
    from react_cosim.scenario import ScenarioError, load  # noqa: PLC0415

    try:
        return load(packaged.resolve(path), overrides), None
    except ScenarioError as exc:
        hint = packaged.name_hint(path) if exc.problems == ["file not found"] else None
        return None, f"{exc}; {hint}" if hint else str(exc)


def _add_run_args(p: argparse.ArgumentParser, role: str) -> None:
    p.add_argument("scenario", nargs="?" if role == "run" else None, default=str(DEFAULT_SCENARIO) if role == "run" else None,
                   help="scenario: a YAML file, or the name of a packaged scenario (see 'react-cosim list')"
                        + (f" (default: {DEFAULT_SCENARIO})" if role == "run" else ""))
    p.add_argument("--seeds", default=None, help="half-open seed range A:B (A included, B excluded), or one seed N "
                                                 "(the same as N:N+1); default: the scenario's")
    p.add_argument("--planner", default=None, choices=PLANNERS,
                   help="ego planner: nominal (no REACT), alert_brake (stop on any valid alert), rule (transparent "
                        "REACT planner), vlm (the vision-language model); default: the scenario's (nominal)")
    p.add_argument("--baseline", default=None, choices=PLANNERS,
                   help="also run this planner on the same seeds and report paired metrics (CRR with a 95%% "
                        "score interval, exact McNemar test, travel-time cost); the planner compared is --planner, or the "
                        "scenario's, and must differ from it")
    p.add_argument("--planner-latency-s", type=float, default=None, metavar="S",
                   help="REACT query latency in sim time (default: the backend's, 0.1 s for rule)")
    p.add_argument("--dump-bev", default=None, metavar="DIR",
                   help="write annotated BEV dumps under DIR/<scenario>/<planner>/seed<N>/<ego>/ every --dump-every steps, "
                        "for every planner: the model's input pair, a labelled view with legend and plans, and "
                        "each REACT query's prompt and answer")
    p.add_argument("--no-incidents", action="store_true", help="run the same traffic without scripted incidents")
    p.add_argument("--out", default=None, help="output folder (default: a new ./results/<scenario name>/<date-time>/, "
                                               "with ./results/<scenario name>/latest pointing at it)")
    p.add_argument("--overwrite", action="store_true", help="--out holds results: remove them and start over")
    p.add_argument("--resume", action="store_true",
                   help="--out holds an unfinished run: keep its complete seeds and run the others (same configuration)")
    p.add_argument("--run-id", default="react", help="Zenoh key prefix react/<run-id>/ (default: react)")
    p.add_argument("--quiet", action="store_true", help="no progress lines or table")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a scenario field before validation (repeatable, in order): "
                        "--set rsus.0.comm_range_m=50 replaces a value; --set 'rsus+={id: rsu1, at: {edge: E, "
                        "pos_m: 100}}' appends a list item; --set rsus-=0 removes item 0")
    p.add_argument("--allow-remote", action="store_true",
                   help="accept endpoints beyond loopback (then use tls/ endpoints with certificates; see README)")
    _add_tls_args(p)
    cli_ml.add_vlm_run_args(p)
    cli_watch.add_output_args(p)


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


def _add_participant_args(p: argparse.ArgumentParser, id_flag: str, id_help: str, whose: str) -> None:
    """The options shared by ``vehicle`` and ``rsu``."""
    p.add_argument("--connect", required=True, help="sim endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument(id_flag, required=True, help=id_help)
    p.add_argument("--secret-file", default=None, metavar="FILE", help=f"{whose} credentials, written by the sim")
    p.add_argument("--secret-fd", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--idle-exit-s", type=float, default=1800.0,
                   help="exit after this long without messages (default 1800; above the sim's step budget)")
    p.add_argument("--allow-remote", action="store_true", help="accept a --connect endpoint beyond loopback")
    _add_tls_args(p)


def _add_tls_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("TLS (tls/ endpoints; mutual authentication)")
    g.add_argument("--tls-ca", default=None, metavar="PEM", help="the CA certificate that signed every participant's")
    g.add_argument("--tls-cert", default=None, metavar="PEM", help="this process's certificate")
    g.add_argument("--tls-key", default=None, metavar="PEM", help="this process's private key")


def _tls(args: argparse.Namespace):
    """(TlsFiles or None, problem)."""
    from react_cosim.wire.endpoints import TlsFiles  # noqa: PLC0415

    given = [args.tls_ca, args.tls_cert, args.tls_key]
    if not any(given):
        return None, None
    if not all(given):
        return None, "--tls-ca, --tls-cert and --tls-key go together"
    try:
        return TlsFiles(*given).check(), None
    except ValueError as exc:
        return None, str(exc)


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
    from react_cosim.orchestrate.compose import resolve_planners  # noqa: PLC0415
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
    if args.baseline and args.baseline in {p.name for p in planners.values()}:
        return None, None, (f"--baseline {args.baseline}: the planner to compare is {args.baseline} as well "
                            f"({'--planner' if args.planner else 'the scenario'}); pick another with --planner")
    for p in [*planners.values(), *base.values()]:
        if p.name == "vlm":
            err = cli_ml.check_vlm(p.vlm.model)
            if err:
                return None, None, err
    return seeds, endpoint, None


def cmd_participant(args: argparse.Namespace) -> int:
    """One ego (``vehicle``) or RSU (``rsu``) process connected to a sim."""
    from react_cosim.wire import endpoints  # noqa: PLC0415

    try:
        endpoints.check(args.connect, args.allow_remote)
    except ValueError as exc:
        return _fail(str(exc))
    role, name = ("ego", args.ego) if args.command == "vehicle" else ("rsu", args.rsu)
    creds, problem = _credentials(args, role, name)
    tls, tls_problem = _tls(args)
    if problem or tls_problem:
        return _fail(problem or tls_problem)
    if role == "ego":
        from vehicle.process import serve  # noqa: PLC0415
    else:
        from rsu.process import serve  # noqa: PLC0415
    if args.secret_fd is None:  # started by hand: say what it does while it waits
        print(f"{role} {name}: connecting to the sim at {args.connect} (run '{creds.run_id}'); waiting for episodes "
              f"(exits after {args.idle_exit_s:.0f} s without any)", file=sys.stderr, flush=True)
    try:
        return serve(creds, connect=[args.connect], parent_pid=args.parent_pid, idle_exit_s=args.idle_exit_s,
                     allow_remote=args.allow_remote, tls=tls)
    except SessionError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return 130


def _credentials(args: argparse.Namespace, role: str, name: str):
    """(credentials, problem): from the inherited pipe of a spawned process, or from --secret-file
    (and --trust-file for an ego), checked against the role and id asked for."""
    from react_cosim.wire import auth  # noqa: PLC0415

    try:
        if args.secret_fd is not None:
            with os.fdopen(args.secret_fd, encoding="utf-8") as f:
                creds = auth.Credentials.from_json(f.read(), "--secret-fd")
        elif args.secret_file:
            creds = auth.Credentials.from_json(auth.read_private(Path(args.secret_file)), args.secret_file)
        else:
            return None, ("--secret-file: required; the sim writes one per participant into its --secrets-dir "
                          "(react-cosim sim ... --secrets-dir DIR)")
        if getattr(args, "trust_file", None):
            try:
                trusted = json.loads(Path(args.trust_file).read_text(encoding="utf-8")[:1 << 20])
            except RecursionError:
                trusted = None
            if not isinstance(trusted, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in trusted.items()):
                raise ValueError(f"{args.trust_file}: expected a JSON object of RSU id -> public key (hex)")
            if creds.trusted_keys and trusted != creds.trusted_keys:
                raise ValueError(f"{args.trust_file}: its keys differ from those of this run in {args.secret_file} "
                                 "(a trust file of another run?)")
            creds = dataclasses.replace(creds, trusted_keys=trusted)
    except (OSError, ValueError) as exc:
        return None, str(exc)
    if (creds.role, creds.pid) != (role, name):
        return None, f"the credentials are for {creds.role} {creds.pid}, not {role} {name}"
    return creds, None


def cmd_validate(args: argparse.Namespace) -> int:
    """``validate``: load each scenario file strictly; exit status 2 if any fails, else 0."""
    bad = 0
    for path in args.scenarios:
        sc, err = _load(path)
        if err:
            bad += 1
            print(err, file=sys.stderr)
        else:
            print(f"ok  {path}  ({sc.family}, {len(sc.egos)} ego, {len(sc.incidents)} incident(s), "
                  f"conditions {sc.conditions})")
    return EXIT_USAGE if bad else 0


def cmd_list(args: argparse.Namespace) -> int:
    """``list``: print each packaged scenario's name and the first sentence of its description."""
    for path in packaged.scenario_paths():
        sc, err = _load(str(path))
        desc = sc.description.split(".")[0] if sc else f"INVALID: {err.splitlines()[0]}"
        print(f"{path.stem}\n    {desc}")
    print(f"(packaged in {packaged.scenarios_dir()}; run one by name or by path)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``react-cosim`` argument parser with every sub-command."""
    ap = argparse.ArgumentParser(prog="react-cosim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scenario over seeds with spawned ego and RSU processes",
                       description="Run one episode per seed. Starts the sim here, listening on 127.0.0.1, and one "
                                   "process per ego and per RSU (Zenoh peer mode, multicast scouting off).")
    _add_run_args(p, "run")
    p.add_argument("--zenoh-endpoint", default=None, help="where the sim listens, tcp/HOST:PORT (default: tcp/127.0.0.1:<free port>)")
    p.add_argument("--gui", action="store_true", help="show the run in sumo-gui (needs a display)")
    p.add_argument("--in-process", action="store_true", help="call the planners in this process (no Zenoh; for debugging)")
    planner_cmd.add_client_args(p)
    p = sub.add_parser("sim", help="the sim role alone; egos join with 'react-cosim vehicle'",
                       description="Listen on --listen and wait for 'react-cosim vehicle' processes (one per ego).")
    _add_run_args(p, "sim")
    p.add_argument("--listen", required=True, help="endpoint to listen on, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--secrets-dir", default="react_cosim_secrets", metavar="DIR",
                   help="where to write each participant's credentials (<role>_<id>.secret, mode 0600) and the "
                        "trusted RSU keys (trust.json) for 'react-cosim vehicle|rsu --secret-file' (default: "
                        "./react_cosim_secrets)")
    p = sub.add_parser("vehicle", help="one ego process", description="Connect to a sim and plan for one ego.")
    _add_participant_args(p, "--ego", "ego id as in the scenario (e.g. ego0)", "this ego's")
    p.add_argument("--trust-file", default=None, metavar="FILE", help="trusted RSU public keys (trust.json of the sim)")
    p = sub.add_parser("rsu", help="one roadside-unit process",
                       description="Connect to a sim, detect incidents in the RSU's sensing area, send signed alerts.")
    _add_participant_args(p, "--rsu", "RSU id as in the scenario (e.g. rsu0)", "this RSU's")
    p = sub.add_parser("validate", help="validate scenario files", description="Strictly validate scenario files.")
    p.add_argument("scenarios", nargs="+", help="scenario YAML files")
    sub.add_parser("list", help="list packaged scenarios")
    cli_watch.add_replay_parser(sub)
    study_cmd.add_parser(sub)
    study_cmd.add_export_parser(sub)
    study_cmd.add_report_parser(sub)
    study_cmd.add_place_parser(sub)
    netimport_cmd.add_parser(sub)
    netimport_cmd.add_new_scenario_parser(sub)
    cli_ml.add_parsers(sub)
    planner_cmd.add_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: ``sys.argv[1:]``), dispatch to the sub-command and return its exit status.

    Output piped into a reader that stops early (``react-cosim list | head``) ends quietly with the
    status of a broken pipe (141), as other command-line tools do."""
    args = build_parser().parse_args(argv)
    try:
        return _dispatch(args)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at interpreter exit
        return EXIT_BROKEN_PIPE


def _dispatch(args: argparse.Namespace) -> int:
    handlers = {
        "run": lambda a: cmd_run(a, "run"), "sim": lambda a: cmd_run(a, "sim"),
        "vehicle": cmd_participant, "rsu": cmd_participant, "validate": cmd_validate,
        "replay": cli_watch.cmd_replay, "study": study_cmd.cmd_study, "export": study_cmd.cmd_export,
        "report": study_cmd.cmd_report, "place": study_cmd.cmd_place, "import-net": netimport_cmd.cmd_import_net,
        "new-scenario": netimport_cmd.cmd_new_scenario, "dataset": lambda a: cli_ml.cmd_dataset(a, _load),
        "train": cli_ml.cmd_train, "eval-model": cli_ml.cmd_eval,
        "planner-server": planner_cmd.cmd_planner_server,
    }
    return handlers.get(args.command, cmd_list)(args)


if __name__ == "__main__":
    sys.exit(main())
