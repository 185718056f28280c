"""``react-cosim study``: run a study file into a results database."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from react_cosim.cli import planner_cmd
from react_cosim.cli.common import plugins_help

MAX_JOBS = 256  # = study.cluster.MAX_JOBS (not imported here: the parser stays light)


def add_parser(sub) -> None:
    """The ``study`` sub-command."""
    p = sub.add_parser("study", help="run scenarios x variants x planners x seeds into a results database",
                       description="Run a study file: every scenario (names, paths or globs), every variant of its "
                                   "grid of overrides, every planner and the baseline over the seeds, one episode per "
                                   "task in a pool of worker processes (in-process topology, results identical to "
                                   "'react-cosim run'). Each finished episode is committed at once to "
                                   "OUT/results.duckdb; --resume runs only what is missing. Prints the paired "
                                   "summary (collision rates, CRR with score intervals, McNemar) and writes "
                                   "OUT/summary.json.")
    p.add_argument("study", help="a study YAML file")
    p.add_argument("--jobs", type=int, default=None,
                   help=f"worker processes, 1 to {MAX_JOBS} (default: the number of cores, here "
                        f"{os.cpu_count() or 1}; with VLM episodes and the planner service, twice the service's max "
                        "batch: many episodes in flight fill its batches, and a worker waiting for an answer costs "
                        "no CPU)")
    p.add_argument("--out", default=None, help="study folder (default: ./results/<study name>/<date-time>/, with "
                                               "./results/<study name>/latest pointing at it); locked while the "
                                               "study runs; never a run's folder")
    p.add_argument("--resume", action="store_true",
                   help="finish the study in --out (same study; seeds may grow; refused when a scenario, network, "
                        "buildings file or model changed since its episodes ran)")
    p.add_argument("--scenarios", nargs="+", default=None, help="override the study's scenarios")
    p.add_argument("--planners", default=None,
                   help="override the study's planners, comma-separated: built-in names, registered plug-ins' names "
                        "or plug-ins as module:factory (each worker imports the factory itself; see "
                        f"docs/planners.md). {plugins_help()}")
    p.add_argument("--seeds", default=None, help="override the study's seeds (A:B)")
    p.add_argument("--vlm-model", default=None, metavar="DIR",
                   help="the VLM model directory of every vlm planner of the study (default: each scenario's); its "
                        "weights' hash goes into every episode's config_hash, and --resume is refused when the "
                        "weights differ from those the study's episodes ran with")
    p.add_argument("--executor", default="local", choices=("local", "dask"),
                   help="local: a process pool (default); dask: a Dask distributed local cluster of --jobs "
                        "single-threaded workers on 127.0.0.1, or the workers of --scheduler (the 'cluster' extra)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT|tls://HOST:PORT",
                   help="a running Dask scheduler ('dask scheduler', with 'dask worker ADDRESS --nthreads 1' on the "
                        "hosts); implies --executor dask. Loopback by default; beyond loopback only tls:// with "
                        "--allow-remote and certificates. Workers need the same react-cosim installed (packaged "
                        "scenarios are found by name) or the scenario files at the same paths, and every planner "
                        "plug-in the study names (each worker imports it itself)")
    p.add_argument("--allow-remote", action="store_true",
                   help="accept a --scheduler beyond loopback (Dask carries pickles: tls:// with certificates only)")
    g = p.add_argument_group("TLS for a tls:// scheduler (Dask Security; encryption required)")
    g.add_argument("--tls-ca", default=None, metavar="PEM", help="the CA certificate that signed the cluster's")
    g.add_argument("--tls-cert", default=None, metavar="PEM", help="this client's certificate")
    g.add_argument("--tls-key", default=None, metavar="PEM", help="this client's private key")
    p.add_argument("--quiet", action="store_true", help="no progress bar or table")
    _add_output_args(p)
    planner_cmd.add_client_args(p)


def _add_output_args(p) -> None:
    """Per-episode outputs, as 'react-cosim run' writes them, into OUT/episodes/<scenario>/<variant>/<planner>/<seed>/."""
    from react_cosim.sim.outputs import SUMO_OUTPUTS, VIDEO_FORMATS  # noqa: PLC0415

    g = p.add_argument_group("per-episode outputs (into OUT/episodes/<scenario>/<variant>/<planner>/<seed>/; "
                             "they change no result)")
    g.add_argument("--sumo-output", default=None, metavar="LIST",
                   help=f"SUMO's own outputs, comma-separated: {', '.join(SUMO_OUTPUTS)}")
    g.add_argument("--trace", action="store_true", help="a per-step trace (trace.csv.gz) and speed.png with the "
                                                        "baseline overlaid")
    g.add_argument("--video", action="store_true", help="each ego's BEV video")
    g.add_argument("--video-format", default=None, choices=VIDEO_FORMATS, help="the video's format, with --video "
                                                                              "(default mp4)")
    g.add_argument("--keep-replay", action="store_true", help="the route file and commands of each episode")


def _outputs(args: argparse.Namespace) -> dict:
    """``study.run``'s ``outputs`` from the per-episode output options (ValueError for a bad list)."""
    from react_cosim.sim.outputs import VIDEO_FORMATS, parse_sumo_outputs  # noqa: PLC0415

    if args.video_format and not args.video:
        raise ValueError(f"--video-format {args.video_format}: only with --video")
    sumo = parse_sumo_outputs(args.sumo_output) if args.sumo_output is not None else ()
    return {"sumo": sumo, "trace": args.trace, "video": (args.video_format or VIDEO_FORMATS[0]) if args.video else None,
            "keep_replay": args.keep_replay}


def add_export_parser(sub) -> None:
    """The ``export`` sub-command."""
    p = sub.add_parser("export", help="write a study's episodes as Parquet and CSV",
                       description="Write STUDY_DIR/episodes.parquet and STUDY_DIR/episodes.csv from its results.duckdb "
                                   "(DuckDB writes Parquet itself; pandas.read_parquet or duckdb read them).")
    p.add_argument("study_dir", help="a study folder (the --out of 'react-cosim study')")


def add_report_parser(sub) -> None:
    """The ``report`` sub-command."""
    p = sub.add_parser("report", help="write a study's (or a run's) report.md and report.html",
                       description="Write STUDY_DIR/report.md (plots in report_files/) and a self-contained "
                                   "STUDY_DIR/report.html: collision rates with Wilson intervals, CRR per scenario and "
                                   "pooled per family with score intervals, lead times, CRR against each grid axis, and the "
                                   "benchmark's leaderboard, bounds and headroom tables (docs/metrics.md). Given a "
                                   "single run's folder (the --out of 'react-cosim run'), the benchmark's tables of its "
                                   "episodes.csv and its baseline's.")
    p.add_argument("study_dir", help="a study folder (the --out of 'react-cosim study') or a run folder")


def _report_run(folder: Path) -> int:
    """``report`` of a single run's folder (its episodes.csv: the benchmark's tables)."""
    from react_cosim.study import run_report  # noqa: PLC0415

    if not run_report.is_run_folder(folder):
        print(f"error: {folder}: no results.duckdb and no episodes.csv (is this a study or run folder?)",
              file=sys.stderr)
        return 2
    return _write_report(run_report.write, folder, (run_report.RunReportError,))


def _write_report(write, folder: Path, shown: tuple[type[Exception], ...], study_errors: tuple[type[Exception], ...] = ()) -> int:
    """Run a report writer ``write(folder)`` and print the paths it returns; 0, or 2 with one line on
    stderr for an error of ``shown`` (its message names the file), of ``study_errors`` (the study
    the folder was made from cannot be read) or an OSError (the report cannot be written)."""
    try:
        for path in write(folder):
            print(path)
    except shown as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except study_errors as exc:
        print(f"error: {folder}: cannot read the study it was made from ({exc})", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {folder}: cannot write the report ({exc.strerror or exc})", file=sys.stderr)
        return 2
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """``report``: tables and plots of a finished (or running) study."""
    from react_cosim.study import report  # noqa: PLC0415
    from react_cosim.study.db import DatabaseError  # noqa: PLC0415
    from react_cosim.study.spec import StudyError  # noqa: PLC0415

    folder = Path(args.study_dir)
    if not report.has_db(folder):
        return _report_run(folder)
    # a DatabaseError: damaged, not a study's, or held by a study still running
    return _write_report(report.write, folder, (DatabaseError,), (StudyError, KeyError))


def cmd_export(args: argparse.Namespace) -> int:
    """``export``: the episodes table as files."""
    from react_cosim.study.db import DB_FILE, DatabaseError, EngineError, ResultsDB  # noqa: PLC0415

    folder = Path(args.study_dir)
    if not (folder / DB_FILE).is_file():
        print(f"error: {folder}: no {DB_FILE} (is this a study folder?)", file=sys.stderr)
        return 2
    try:
        db = ResultsDB(folder, [], read_only=True)
    except DatabaseError as exc:  # damaged, not a study's, or held by a study still running
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        for path in db.export(folder):
            print(path)
    except (EngineError, OSError) as exc:
        print(f"error: {folder}: cannot write the export ({' '.join(str(exc).split())[:200]})", file=sys.stderr)
        return 2
    finally:
        db.close()
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    """Validate the study, run it, print its summary; exit 2 on bad input, 1 when episodes failed."""
    from react_cosim.report import outdir  # noqa: PLC0415
    from react_cosim.study import run as study_run  # noqa: PLC0415
    from react_cosim.study import spec  # noqa: PLC0415

    if args.jobs is not None and not 1 <= args.jobs <= MAX_JOBS:
        print(f"error: --jobs {args.jobs}: expected 1 to {MAX_JOBS} worker processes", file=sys.stderr)
        return 2
    try:
        service = planner_cmd.service_choice(args)
        outputs = _outputs(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        st = spec.load(args.study, scenarios=args.scenarios, seeds=args.seeds, vlm_model=_vlm_model(args.vlm_model),
                       planners=[p.strip() for p in args.planners.split(",")] if args.planners else None)
    except (spec.StudyError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        scheduler = _scheduler(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else outdir.default_folder(Path.cwd(), st.name)
    if scheduler is not None:
        service = None  # workers on other hosts run their own model
    jobs = _jobs(args, service is not None and "vlm" in st.planners)
    from react_cosim.orchestrate.service import PlannerServerError  # noqa: PLC0415

    try:
        summary = study_run.run(st, out, jobs=jobs, resume=args.resume, quiet=args.quiet,
                                executor="dask" if scheduler else args.executor, scheduler=scheduler,
                                planner_service=service, planner_max_batch=args.planner_max_batch, outputs=outputs)
    except (study_run.StudyRunError, spec.StudyError, study_run.cluster.ClusterError, PlannerServerError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        what = "terminated (SIGTERM)" if isinstance(exc, study_run.Terminated) else "interrupted"
        print(f"{what}; the workers are stopped and the finished episodes are committed in {out}/results.duckdb "
              "(finish with --resume)", file=sys.stderr)
        return 143 if isinstance(exc, study_run.Terminated) else 130
    if not args.out:
        outdir.point_latest(out)  # results/<study name>/latest, as for runs
    if not args.quiet:
        _table(summary)
        _pooled(summary)
        print(f"results: {out}/results.duckdb, {out}/summary.json")
    return 1 if summary["not_run"] or any(r["failed"] for r in summary["results"]) else 0


def _scheduler(args: argparse.Namespace):
    """The checked ``--scheduler`` address (None: a local study) with its TLS files. ValueError (the
    message) for options that go only with it, or TLS files given in part."""
    given = [args.tls_ca, args.tls_cert, args.tls_key]
    if any(given) and not all(given):
        raise ValueError("--tls-ca, --tls-cert and --tls-key go together")
    if not args.scheduler:
        if any(given) or args.allow_remote:
            raise ValueError("--allow-remote and --tls-* apply only with --scheduler")
        return None
    from react_cosim.study import cluster  # noqa: PLC0415
    from react_cosim.wire.endpoints import TlsFiles  # noqa: PLC0415

    try:
        scheduler = cluster.check_scheduler(args.scheduler, args.allow_remote, TlsFiles(*given) if all(given) else None)
    except cluster.ClusterError as exc:
        raise ValueError(str(exc)) from None
    if args.planner_server:
        raise ValueError("--planner-server applies to local studies; with --scheduler every worker runs its own model")
    return scheduler


def _jobs(args: argparse.Namespace, served_vlm: bool) -> int:
    """Worker processes: ``--jobs``, else one per CPU core, at least two per batch slot of a shared
    planner service when the VLM is served (``served_vlm``), at most ``MAX_JOBS``."""
    jobs = args.jobs
    if jobs is None:
        jobs = os.cpu_count() or 1
        if served_vlm:
            jobs = max(jobs, 2 * args.planner_max_batch)
        jobs = min(jobs, MAX_JOBS)
    return jobs


def _vlm_model(path: str | None) -> str | None:
    """``--vlm-model``: the model directory, checked (ValueError saying why it cannot be used)."""
    if path is None:
        return None
    from react_cosim.vehicle.vlm.paths import ModelError, resolve_model_dir  # noqa: PLC0415

    try:
        resolve_model_dir(path)
    except ModelError as exc:
        raise ValueError(f"--vlm-model: {exc}") from None
    return path


def _variant_cell(label: str, width: int = 30) -> str:
    """A variant's short label in a fixed-width cell (cut with '~' when longer)."""
    return f"{label if len(label) <= width else label[:width - 1] + '~':<{width}}"


def _labels(summary: dict):
    from react_cosim.study.spec import label_maker  # noqa: PLC0415

    return label_maker({r["variant"] for r in summary["results"]})


def _pooled(summary: dict) -> None:
    from react_cosim.report.stats import format_ci, format_p  # noqa: PLC0415

    if not summary.get("pooled"):
        return
    label = _labels(summary)
    print(f"\npooled CRR against {summary['baseline']} ({summary['pooled_method']}):")
    for r in summary["pooled"]:
        ci_txt = format_ci(r.get("crr_ci95"))
        crr = "" if r.get("crr") is None else f"{r['crr']:.2f}"
        print(f"  {r['family']:<13} {_variant_cell(label(r['variant']))} {r['planner']:<11} pairs {r['pairs']:>4}  CRR {crr:>6} "
              f"{ci_txt:<16} McNemar p {format_p(r['mcnemar_p'])}" + (f"  ({r['crr_note']})" if r.get("crr_note") else ""))


def _table(summary: dict) -> None:
    from react_cosim.report.stats import format_ci, format_p  # noqa: PLC0415

    print(f"{'scenario':<48} {'variant':<30} {'planner':<11} {'n':>4} {'coll.':>6} {'CRR':>7}  95% interval     McNemar p")
    label = _labels(summary)
    for r in summary["results"]:
        ci_txt = format_ci(r.get("crr_ci95"))
        crr = r.get("crr")
        print(f"{r['scenario'][:48]:<48} {_variant_cell(label(r['variant']))} {r['planner']:<11} {r['episodes']:>4} "
              f"{'' if r['collision_rate'] is None else format(r['collision_rate'], '.3f'):>6} "
              f"{'' if crr is None else f'{crr:.2f}':>7}  {ci_txt:<16} {format_p(r.get('mcnemar_p'))}"
              + (f"  ({r['crr_note']})" if r.get("crr_note") else ""))


def add_place_parser(sub) -> None:
    """The ``place`` sub-command."""
    p = sub.add_parser(
        "place", help="choose K RSU placements greedily by safety outcome, against a coverage-only rule",
        description="Read a placement study (a study file with rsu_candidates: every_m along edges, junctions, or a "
                    "list; and rsu: the candidates' settings). Step k runs every remaining candidate added to the k - 1 "
                    "chosen, in closed loop over the seeds against the baseline, and keeps the one with the highest "
                    "CRR (ties: lead time, then clearance; a choice without evidence is marked); the coverage-only "
                    "rule (most road within communication range) is run on the same seeds. A nominal baseline runs "
                    "once per seed, without RSUs (OUT/baseline); placement is refused when it never collides and "
                    "warned about when it collides fewer than 5 times. Writes OUT/place.json, place.md and place.html "
                    "(tables, CRR against K with intervals, a map); each step is a study folder (OUT/step1, ..., "
                    "OUT/coverage1, ...) that 'react-cosim report' reads. Rerunning with the same --out resumes, and "
                    "a larger --budget reuses every episode of a smaller one; other seeds, planner, scenarios or "
                    "candidates on the same --out are refused before anything runs.")
    p.add_argument("study", help="a placement study YAML file")
    p.add_argument("--budget", type=int, required=True, help="how many RSUs to place (K)")
    p.add_argument("--planner", default=None, help="the planner judged (default: the study's first; rule or vlm)")
    p.add_argument("--seeds", default=None, help="override the study's seeds (A:B)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: the cores)")
    p.add_argument("--out", default=None, help="folder (default: ./results/<study name>_place/<date-time>/)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def cmd_place(args: argparse.Namespace) -> int:
    """Validate, place, report; exit 2 on bad input."""
    from react_cosim.report import outdir  # noqa: PLC0415
    from react_cosim.scenario import ScenarioError  # noqa: PLC0415
    from react_cosim.study import place, place_report, spec  # noqa: PLC0415
    from react_cosim.study import run as study_run  # noqa: PLC0415
    from react_cosim.study.db import DB_FILE  # noqa: PLC0415

    if args.jobs < 1:
        print(f"error: --jobs {args.jobs}: expected at least 1", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else None
    try:
        st = spec.load(args.study, seeds=args.seeds,
                       planners=[args.planner] if args.planner else None)
        planner = st.planners[0]
        out = out or outdir.default_folder(Path.cwd(), f"{st.name}_place")

        def run_study(step: spec.Study, folder: Path) -> dict:
            if not args.quiet:
                print(f"{folder.name}: {len(step.variants)} candidate set(s) x {len(step.seeds)} seeds", file=sys.stderr)
            return study_run.run(step, folder, jobs=args.jobs, quiet=args.quiet, resume=(folder / DB_FILE).exists())

        result = place.run(st, out, budget=args.budget, planner=planner, jobs=args.jobs, quiet=args.quiet,
                           run_study=run_study, warn=lambda line: print(line, file=sys.stderr))
        md, page = place_report.write(out, result)
    except (spec.StudyError, study_run.StudyRunError, study_run.cluster.ClusterError, ScenarioError, ValueError,
            OSError) as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted" + (f"; rerun with --out {out} to resume" if out else ""), file=sys.stderr)
        return 130
    for r in result["greedy"]:
        print(f"greedy   K={r['k']}: +{r['added']} ({r['edge']} @ {r['pos_m']} m)  CRR {r['crr']} {r['crr_ci95']}  "
              f"marginal {r['marginal_crr']}" + (f"  ({r['evidence_note']})" if r.get("evidence_note") else ""))
    for r in result["coverage"]:
        print(f"coverage K={r['k']}: +{r['added']} ({r['edge']} @ {r['pos_m']} m, {r['covered_road_km']} km covered)  "
              f"CRR {r['crr']} {r['crr_ci95']}")
    print(f"results: {out}/place.json, {md}, {page}")
    return 0
