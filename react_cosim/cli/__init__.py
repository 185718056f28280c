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
from react_cosim.cli.common import EXIT_USAGE, _fail, _load, _tls, planner_arg, plugins_help
from react_cosim.cli.run_cmd import _table, cmd_run
from react_cosim.scenario import packaged
from react_cosim.wire.endpoints import SessionError

__all__ = ["EXIT_USAGE", "_fail", "_load", "_table", "_tls", "build_parser", "cmd_run", "main"]
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE
DEFAULT_SCENARIO = packaged.DEFAULT_SCENARIO_NAME


def _add_run_args(p: argparse.ArgumentParser, role: str) -> None:
    p.add_argument("scenario", nargs="?" if role == "run" else None, default=str(DEFAULT_SCENARIO) if role == "run" else None,
                   help="scenario: a YAML file, or the name of a packaged scenario (see 'react-cosim list')"
                        + (f" (default: {DEFAULT_SCENARIO})" if role == "run" else ""))
    p.add_argument("--seeds", default=None, help="half-open seed range A:B (A included, B excluded), or one seed N "
                                                 "(the same as N:N+1); default: the scenario's")
    p.add_argument("--planner", default=None, type=planner_arg, metavar="NAME",
                   help="ego planner: nominal (no REACT), alert_brake (stop on any valid alert), rule (transparent "
                        "REACT planner), vlm (the vision-language model), a registered plug-in's name, or a plug-in "
                        "as module:factory (imported by each ego's process; see docs/planners.md); default: the "
                        f"scenario's (nominal). {plugins_help()}")
    p.add_argument("--baseline", default=None, type=planner_arg, metavar="NAME",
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
        from react_cosim.vehicle.process import serve  # noqa: PLC0415
    else:
        from react_cosim.rsu.process import serve  # noqa: PLC0415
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
    ap = argparse.ArgumentParser(prog="react-cosim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=plugins_help() + " (docs/planners.md)")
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
