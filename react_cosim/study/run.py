"""Run a study (coordinating process): every task not yet committed, one episode per task on the
executor of ``study.cluster`` (a spawned local process pool by default), each result committed to
the DuckDB file as it arrives; then the paired summary per scenario, variant and planner."""
from __future__ import annotations

import contextlib
import itertools
import json
import signal
import sys
import threading
from collections import Counter
from pathlib import Path

import react_cosim
from react_cosim.report import outdir, provenance
from react_cosim.study import cluster, inputs, spec, worker
from react_cosim.study.db import DB_FILE, DatabaseError, ResultsDB
from react_cosim.study.summary import scenario_facts, summarize
from react_cosim.study.worker import inputs_digest, run_task
from react_cosim.wire import auth

__all__ = ["StudyRunError", "Terminated", "check_out", "open_folder", "run", "summarize"]


class StudyRunError(RuntimeError):
    """The study folder cannot be used (the message says why)."""


class Terminated(KeyboardInterrupt):
    """The study process got SIGTERM (what SLURM and other schedulers send at a time limit): it
    ends as after Ctrl-C, its workers stopped and every finished episode committed."""


@contextlib.contextmanager
def sigterm_as_interrupt():
    """While inside: SIGTERM raises ``Terminated`` in the main thread (elsewhere: no change)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Terminated(f"signal {signum}")

    before = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM wait while inside (one episode's commit is never cut in half); one that
    came meanwhile acts when the block ends, as it would have."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    before = {s: signal.signal(s, lambda signum, frame: got.append(signum)) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)
        if got:
            h = before[got[0]]
            if callable(h):
                h(got[0], None)
            elif h == signal.SIG_DFL:
                signal.raise_signal(got[0])


def _fingerprint(study: spec.Study) -> str:
    """What must not change for --resume: scenarios, planners, baseline, variants (seeds may)."""
    return json.dumps({"scenarios": [str(p) for p in study.scenarios], "planners": list(study.planners),
                       "baseline": study.baseline, "variants": [v.name for v in study.variants]}, sort_keys=True)


def check_out(out: Path, resume: bool) -> None:
    """Refuse a study folder that cannot be used, before anything is created or written: a file, a
    path under a file, the folder of a run (``react-cosim run``: results are never replaced), a
    folder with a study unless ``resume``, or ``resume`` without one."""
    out = Path(out)
    for parent in reversed(out.parents):
        if parent.exists() and not parent.is_dir():
            raise StudyRunError(f"--out {out}: {parent} is a file, not a folder")
    if out.exists() and not out.is_dir():
        raise StudyRunError(f"--out {out}: is a file, not a folder")
    exists = (out / DB_FILE).exists()
    if not exists and outdir.holds_results(out):
        raise StudyRunError(f"--out {out}: holds the results of a run ('react-cosim run'), which a study would "
                            "replace; choose another --out")
    if exists and not resume:
        raise StudyRunError(f"{out}: holds a study already (use --resume to finish it, or another --out)")
    if resume and not exists:
        raise StudyRunError(f"{out}: no {DB_FILE} to resume")


def lock_folder(out: Path) -> outdir.Lock:
    """The study folder, created and locked for this process (as a run's: one writer at a time)."""
    try:
        return outdir.Lock(out)
    except outdir.OutputError as exc:
        raise StudyRunError(f"--out {exc}") from None


def open_folder(study: spec.Study, out: Path, resume: bool) -> ResultsDB:
    """The study's database in ``out`` (new, or resumed with the same study and the same inputs:
    scenarios after each variant's overrides, networks, buildings and models). Call it with the
    folder checked (``check_out``) and locked."""
    out = Path(out)
    check_out(out, resume)
    out.mkdir(parents=True, exist_ok=True)
    paths = sorted({k for v in study.variants for k, _ in v.overrides})
    now = inputs.study_inputs(study)
    if resume and (out / DB_FILE).exists():  # compared read-only first: a refused study leaves its file as it was
        try:
            probe = ResultsDB(out, paths, read_only=True)
        except DatabaseError as exc:  # held by another process (DuckDB locks the file), damaged, or not a study's
            raise StudyRunError(str(exc)) from None
        try:
            _check_same_study(out, study, probe, now)
        finally:
            probe.close()
    try:
        db = ResultsDB(out, paths)
    except DatabaseError as exc:
        raise StudyRunError(str(exc)) from None
    try:
        db.set_provenance({"study": _fingerprint(study), "study_file": str(study.path),
                           "study_as_run": spec.to_record(study), "inputs": json.dumps(now, sort_keys=True),
                           "version": react_cosim.__version__, "commit": provenance.git_commit() or "",
                           "packages": json.dumps(_versions(), sort_keys=True)})
    except BaseException:
        db.close()
        raise
    return db


def _check_same_study(out: Path, study: spec.Study, db: ResultsDB, now: dict[str, dict[str, str]]) -> None:
    """StudyRunError when the study in ``out`` was made with other scenarios, planners, baseline or
    variants, or with other inputs (``_check_same_inputs``)."""
    recorded = db.provenance()
    before = recorded.get("study")
    if before is not None and before != _fingerprint(study):
        raise StudyRunError(f"{out}: --resume needs the same scenarios, planners, baseline and variants as the "
                            "study that made it (seeds may grow)")
    _check_same_inputs(out, db, recorded, now)


def _check_same_inputs(out: Path, db: ResultsDB, recorded: dict[str, str], now: dict[str, dict[str, str]]) -> None:
    """StudyRunError when a scenario, network, buildings file or model changed since the recorded
    episodes ran (a resumed study must not mix two configurations in one table). A database
    written before inputs were recorded is compared on its resolved scenarios."""
    if "inputs" in recorded:
        before = json.loads(recorded["inputs"])
    else:
        before = {f"{sc} [{var}]": {"scenario": inputs.sha256_text(text)} for sc, var, text in
                  db.con.execute("SELECT scenario_file, variant, resolved FROM variants").fetchall() if text}
    for key, was in sorted(before.items()):
        for field, digest in sorted(was.items()):
            if key in now and now[key].get(field, digest) != digest:
                raise StudyRunError(f"{out}: --resume: {key}: its {inputs.NAMES.get(field, field)} changed since the "
                                    f"study's episodes ran ({digest[:12]} -> {now[key][field][:12]}); one study holds "
                                    "one configuration: restore it, or run the study into another --out")


def _versions() -> dict[str, str]:
    from importlib import metadata  # noqa: PLC0415

    out = {}
    for name in ("eclipse-sumo", "libsumo", "eclipse-zenoh", "numpy", "torch", "transformers", "duckdb"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def run(study: spec.Study, out: Path, *, jobs: int = 1, resume: bool = False, quiet: bool = False,
        executor: str = "local", scheduler: cluster.Scheduler | None = None, planner_service=None,
        planner_max_batch: int = 16, outputs: dict | None = None) -> dict:
    """Run the study's uncommitted tasks with ``jobs`` worker processes (``executor`` ``local``: a
    process pool; ``dask``: a Dask distributed local cluster on 127.0.0.1), or on the workers of a
    running Dask ``scheduler``; return the summary.

    ``planner_service`` (``orchestrate.service.planner_service``'s choice: None, ``"start"`` or a running
    service's ``ServiceInfo``): whether the VLM episodes ask one planner service (started here for
    the first VLM task's settings) instead of a model in every worker; results are the same.
    ``outputs``: ``worker.output_request``'s keywords (``sumo``, ``trace``, ``video``,
    ``keep_replay``): what every episode writes into ``OUT/episodes/<scenario>/<variant>/<planner>/<seed>/``.

    SIGTERM raises ``Terminated`` (a ``KeyboardInterrupt``): the workers are stopped, the finished
    episodes stay committed, and ``resume`` finishes the study."""
    with sigterm_as_interrupt():
        return _run_with_service(study, out, jobs=jobs, resume=resume, quiet=quiet, executor=executor,
                                 scheduler=scheduler, planner_service=planner_service,
                                 planner_max_batch=planner_max_batch, outputs=outputs)


def _run_with_service(study: spec.Study, out: Path, *, jobs: int, resume: bool, quiet: bool, executor: str,
                      scheduler: cluster.Scheduler | None, planner_service, planner_max_batch: int,
                      outputs: dict | None) -> dict:
    """``run`` inside its SIGTERM handler."""
    from react_cosim.orchestrate import service  # noqa: PLC0415 - the service helpers (zenoh), only when a study runs

    cluster.check_jobs(jobs)
    check_out(out, resume)  # before a service or a cluster starts or anything is written
    spec.check_variants(study)
    check_plugins(study)
    vlm = _study_vlm(study) if planner_service is not None and scheduler is None else None
    with service.planner_service(planner_service, vlm, planner_max_batch, quiet) as line:
        # which service answered the VLM episodes (model hash, device, threads)
        extra = {"planner_service": line} if line else {}
        return _run(study, out, jobs=jobs, resume=resume, quiet=quiet, executor=executor, scheduler=scheduler,
                    extra=extra, outputs=outputs)


def check_plugins(study: spec.Study) -> None:
    """Load the factory of every planner plug-in of the study here once (``compose.plugin_versions``;
    the workers import it again themselves): StudyError naming the plug-in for one that is missing."""
    from react_cosim.orchestrate.compose import plugin_versions  # noqa: PLC0415
    from react_cosim.scenario.settings import PlannerSettings  # noqa: PLC0415

    for name in (*study.planners, *([study.baseline] if study.baseline else [])):
        try:
            plugin_versions({"ego": PlannerSettings(name=name)})
        except ValueError as exc:  # vehicle.plugins.PluginError
            raise spec.StudyError(f"{study.path}: planners: {exc}") from None


def _study_vlm(study: spec.Study):
    """The VLM settings one service can serve for every VLM task of the study (``service.service_vlm``;
    None when there is no VLM task or the tasks need different models or settings)."""
    from react_cosim.orchestrate import service  # noqa: PLC0415
    from react_cosim.orchestrate.compose import resolve_planners  # noqa: PLC0415
    from react_cosim.scenario import load  # noqa: PLC0415

    wanted, seen = [], set()
    for t in spec.tasks(study):
        if t.planner == "vlm" and (t.scenario, t.variant.name) not in seen:
            seen.add((t.scenario, t.variant.name))
            sc = load(t.scenario, t.variant.set_args())
            wanted += service.vlm_settings(resolve_planners(sc, t.planner, None, worker.task_vlm(study.vlm_model, t.planner)))
    return service.service_vlm(wanted)


def _run(study: spec.Study, out: Path, *, jobs: int, resume: bool, quiet: bool, executor: str,
         scheduler: cluster.Scheduler | None, extra: dict, outputs: dict | None = None) -> dict:
    """The study's work behind ``run``; ``extra``: fields added to the summary before it is written."""
    # the executor before the folder: a scheduler that cannot be reached leaves nothing behind
    pool = cluster.open_pool(jobs, executor, scheduler) if executor != "local" or scheduler else None
    lock = None
    try:
        lock = lock_folder(out)
        db = open_folder(study, out, resume)
        try:
            dropped = db.drop_unfinished() if resume else 0
            done = db.committed()
            every = spec.tasks(study)
            todo = _longest_first([t for t in every if t.key not in done])
            if not quiet:
                print(f"study {study.name}: {len(every)} episodes, {len(done)} committed before"
                      f"{f', {dropped} unfinished rows removed' if dropped else ''}; running {len(todo)} "
                      f"{f'on the workers of {scheduler.address}' if scheduler else f'with {jobs} job(s)'}",
                      file=sys.stderr)
            pool = pool or cluster.open_pool(jobs, executor)  # a local pool starts its processes when used
            drops: Counter = Counter()
            lost = _execute(db, todo, pool, quiet, spec.label_maker(v.name for v in study.variants), drops,
                            window=max(64, 4 * jobs), outputs=outputs, vlm_model=study.vlm_model)
            if outputs and outputs.get("trace"):
                worker.speed_plots(out, db.rows())
            summary = summarize(db, study)
            summary["not_run"] = len(lost)
            if any(t.planner == "vlm" for t in todo):  # counted over this invocation's episodes
                summary["planner_answers_dropped"] = dict(sorted(drops.items()))
            summary.update(extra)
        finally:
            db.close()
        _write_summary(Path(out), summary)
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
        if lock is not None:
            lock.release()
    return summary


def _write_summary(out: Path, summary: dict) -> None:
    """``out/summary.json``, through a temporary name (a reader never sees half a file)."""
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    tmp.replace(out / "summary.json")


def _longest_first(todo: list[spec.Task]) -> list[spec.Task]:
    """Longer scenarios first (by their duration), so that the pool does not end waiting on one long
    episode; the order changes no result."""
    return sorted(todo, key=lambda t: -scenario_facts(t.scenario)[0])


def _execute(db: ResultsDB, todo: list[spec.Task], pool, quiet: bool, label=str,
             drops: Counter | None = None, window: int = 64, outputs: dict | None = None,
             vlm_model: str | None = None) -> list[spec.Task]:
    """Run the tasks on ``pool``; return those that did not come back (a worker died or raised).
    ``label``: the variant name as shown in the progress bar; ``drops``: gets the planner service
    answers the episodes' clients dropped, by reason (forged, malformed, replayed, a rogue's);
    ``window``: at most this many tasks submitted and not yet back (memory stays bounded). On any
    exception (Ctrl-C and SIGTERM included) the workers are stopped before it goes on. ``vlm_model``:
    the study's VLM model (``worker.task_vlm``)."""
    from tqdm import tqdm  # noqa: PLC0415

    lost: list[spec.Task] = []
    bar = tqdm(total=len(todo), unit="episode", disable=quiet, file=sys.stderr, dynamic_ncols=True)
    try:
        digests = {path: inputs_digest(path) for path in {t.scenario for t in todo}}
        queue = iter(todo)
        pending: dict = {}

        def top_up() -> None:
            for t in itertools.islice(queue, max(0, window - len(pending))):
                try:
                    fut = pool.submit(run_task, str(t.scenario), t.variant.set_args(), t.planner, t.seed,
                                      digests[t.scenario],
                                      worker.output_request(db.path.parent, t, **outputs) if outputs else None,
                                      worker.task_vlm(vlm_model, t.planner))
                except Exception as exc:  # a broken pool (a worker died): not committed, so --resume reruns them
                    rest = [t, *queue]
                    bar.write(f"not run: {len(rest)} more episode(s): the workers cannot take them "
                              f"({' '.join(str(exc).split())[:200] or type(exc).__name__})")
                    lost.extend(rest)
                    bar.update(len(rest))
                    return
                pending[fut] = t

        top_up()
        while pending:
            finished, _ = pool.wait(pending)
            for fut in finished:
                t = pending.pop(fut)
                try:
                    res = fut.result()
                except Exception as exc:  # a worker that died or raised: not committed, so --resume reruns it
                    bar.write(f"not run: {t.scenario.stem} [{t.variant.name}] {t.planner} seed {t.seed}: "
                              f"{' '.join(str(exc).split())[:200] or type(exc).__name__}")
                    lost.append(t)
                    bar.update(1)
                    continue
                if "error" in res:
                    raise spec.StudyError(f"{t.scenario.name} variant {t.variant.name}: {res['error']}")
                with _signals_held():
                    db.commit(t.scenario.stem, t.variant, "baseline" if t.baseline else "planner", res)
                dropped = res.get("planner_answers_dropped") or {}
                if dropped:
                    bar.write(f"planner service answers dropped: {t.scenario.stem} [{t.variant.name}] seed {t.seed}: "
                              + auth.describe_drops(dropped))
                    if drops is not None:
                        drops.update(dropped)
                for row in res["rows"]:
                    if row["status"] != "ok":
                        bar.write(f"failed: {t.scenario.stem} [{t.variant.name}] {t.planner} seed {t.seed}: {row['message']}")
                bar.set_description(f"{label(t.variant.name)[:40]} {t.planner}")
                bar.update(1)
            top_up()
    except BaseException:
        pool.stop()
        raise
    finally:
        bar.close()
    return lost
