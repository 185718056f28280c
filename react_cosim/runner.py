"""The composition root: runs a scenario over seeds in the sim process, wiring the host to its
participants, either spawned here as processes (Zenoh), joined from elsewhere, or called
in-process (``InProcessLink``: same logic, no processes, no messaging). Only this module builds
ego and RSU agents in the sim's process."""
from __future__ import annotations

import collections
import contextlib
import csv
import json
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from react_cosim.report import metrics, outdir, plots, provenance
from react_cosim.report.results import ResultWriter
from react_cosim.scenario import PlannerSettings, RecordSettings, Scenario, draw, with_overrides
from react_cosim.sim import setup
from react_cosim.sim.host import Episode
from react_cosim.sim.links import ZenohLink
from react_cosim.sim.outputs import OutputOptions, episode_folder
from react_cosim.sim.records import EgoRecord, EpisodeResult, RoleFailure
from react_cosim.wire import auth, zsession
from react_cosim.wire.auth import Credentials
from rsu.station import Station
from vehicle.agent import EgoAgent
from vehicle.vlm import client as planner_client


class InProcessLink:
    """Calls the ego agents and RSU stations directly in the sim's process (no messaging)."""

    FACTORIES = {"ego": EgoAgent, "rsu": Station}

    def __init__(self, creds: dict[tuple[str, str], Credentials]) -> None:
        self.agents: dict = {}
        self.creds = creds
        self.dropped: dict = {}

    def start_episode(self, pid: tuple[str, str], msg: dict) -> None:
        """Build the participant's agent from its episode message (RoleFailure when its planner
        service is gone, as over Zenoh)."""
        with _episode_errors(pid, f"getting ready for seed {msg.seed}"):
            self.agents[pid] = self.FACTORIES[pid[0]](msg, self.creds[pid])

    def begin(self, seed: int) -> None:
        """Every agent is built at once: nothing to wait for."""

    def exchange(self, outgoing: dict, seed: int, step: int, timeout_s: float, while_waiting=None) -> dict:
        """Every participant's reply to its message of this step (``while_waiting`` runs first)."""
        if while_waiting is not None:
            while_waiting()
        replies = {}
        for pid, msg in outgoing.items():
            with _episode_errors(pid, f"step {step} of seed {seed}"):
                replies[pid] = self.agents[pid].reply(msg)
        return replies

    def end_episode(self, pid: tuple[str, str], seed: int, reason: str) -> None:
        """Drop the participant's agent (closing what it writes)."""
        agent = self.agents.pop(pid, None)
        if agent is not None and hasattr(agent, "close"):
            try:
                agent.close(reason)
            except Exception as exc:  # finishing an output must not end the run
                print(f"{pid[0]} {pid[1]}: could not finish the episode's outputs: {exc}", file=sys.stderr)


@contextlib.contextmanager
def _episode_errors(pid: tuple[str, str], waiting_for: str):
    """Turn a participant's episode-fatal error (its planner service gone or refusing) into the
    RoleFailure it reports over Zenoh (``wire.participant``): the episode fails in one line."""
    try:
        yield
    except planner_client.PlannerServiceError as exc:
        raise RoleFailure(pid, f"{pid[0]} {pid[1]}: {' '.join(str(exc).split())[:300]} ({waiting_for})",
                          reported=True) from None


def resolve_planners(scenario: Scenario, planner: str | None, latency_s: float | None,
                     vlm: dict | None) -> dict[str, PlannerSettings]:
    """Each ego's planner settings: the scenario's, with the run's overrides (planner name,
    latency, VLM options) applied and validated."""
    return {e.ego_id: with_overrides(e.planner, name=planner, latency_s=latency_s, vlm=vlm) for e in scenario.egos}


class Progress:
    """One status line per episode on stderr, naming the planner (``[1/10] planner rule, seed 0: ...``);
    a live step counter when stderr is a terminal."""

    def __init__(self, total: int, quiet: bool = False, planner: str = ""):
        self.total, self.done, self.quiet = total, 0, quiet
        self.who = f"planner {planner}, " if planner else ""
        self.tty = sys.stderr.isatty()
        self.t0 = time.monotonic()

    def step(self, seed: int):
        """A step callback ``cb(k, n)`` that redraws the counter every 50 steps, or None when quiet or not a terminal."""
        if not self.tty or self.quiet:
            return None

        def cb(k: int, n: int) -> None:
            if k % 50 == 0:
                print(f"\r[{self.done}/{self.total}] {self.who}seed {seed}: step {k}/{n}", end="", file=sys.stderr, flush=True)
        return cb

    def episode(self, result: EpisodeResult) -> None:
        """Count a finished episode and print its outcome, times (s) and the ETA (s) of the rest."""
        self.done += 1
        if self.quiet:
            return
        outcome = "; ".join(f"{e.ego_id} {'COLLIDED at %.1f s' % e.collision_time_s if e.collided else 'no collision'}"
                            for e in result.egos) if result.status == "ok" else f"FAILED: {result.message}"
        eta = (time.monotonic() - self.t0) / self.done * (self.total - self.done)
        print(f"\r[{self.done}/{self.total}] {self.who}seed {result.seed}: {outcome} "
              f"({result.sim_time_s:.0f} s sim in {result.wall_time_s:.1f} s; ETA {eta:.0f} s)", file=sys.stderr, flush=True)


CHILD_IDLE_EXIT_S = 2 * 86400  # a spawned role ends with its parent; never for waiting on a slow peer


class RoleProcesses:
    """Ego and RSU processes spawned by ``react-cosim run`` (subprocesses: never fork a Zenoh session).

    Each child reads its credentials from a pipe it inherits (``--secret-fd``): its secret never
    touches the disk or the bus."""

    def __init__(self, creds: dict[tuple[str, str], Credentials], endpoint: str, allow_remote: bool = False, tls=None):
        self.creds, self.endpoint, self.allow_remote, self.tls = creds, endpoint, allow_remote, tls
        self.participants = list(creds)
        self.procs: dict[tuple[str, str], subprocess.Popen] = {}
        for p in self.participants:
            self.spawn(p)

    def spawn(self, pid: tuple[str, str]) -> None:
        """Start the ``react-cosim vehicle`` or ``rsu`` process of participant ``pid`` (role, name)."""
        role, name = pid
        read_fd, write_fd = os.pipe()
        cmd = [sys.executable, "-m", "react_cosim.cli", "vehicle" if role == "ego" else "rsu", "--connect",
               self.endpoint, "--ego" if role == "ego" else "--rsu", name,
               "--secret-fd", str(read_fd), "--parent-pid", str(os.getpid()), "--idle-exit-s", str(CHILD_IDLE_EXIT_S)]
        if self.allow_remote:
            cmd.append("--allow-remote")
        if self.tls is not None:
            cmd += ["--tls-ca", self.tls.ca, "--tls-cert", self.tls.cert, "--tls-key", self.tls.key]
        try:
            # a session of its own: Ctrl-C in the terminal reaches the sim alone, which ends its children
            self.procs[pid] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, start_new_session=True, pass_fds=(read_fd,))
        finally:
            os.close(read_fd)
        with os.fdopen(write_fd, "w", encoding="utf-8") as w:
            w.write(self.creds[pid].to_json())

    def state(self, pid: tuple[str, str]) -> str:
        """``running``, ``stopped`` (SIGSTOP, a debugger) or ``exited``, from the process table."""
        p = self.procs.get(pid)
        if p is None or p.poll() is not None:
            return "exited"
        try:
            fields = open(f"/proc/{p.pid}/stat", encoding="ascii").read().rsplit(")", 1)[1].split()
        except OSError:
            return "running"  # no /proc: a stopped child then fails the step only at its budget
        return "stopped" if fields[0] in ("T", "t") else "running"

    def kill(self, pid: tuple[str, str]) -> None:
        """End a participant's process (frozen ones too: SIGKILL needs no cooperation)."""
        p = self.procs.get(pid)
        if p is not None and p.poll() is None:
            p.kill()
            p.wait()

    def respawn_dead(self) -> list[tuple[str, str]]:
        """Restart every participant whose process has exited; return their ids."""
        dead = [e for e in self.participants if self.state(e) == "exited"]
        for e in dead:
            self.spawn(e)
        return dead

    def stop(self, timeout_s: float = 5.0) -> None:
        """Wait up to ``timeout_s`` (s) for the processes to exit, then terminate (or kill) the rest."""
        deadline = time.monotonic() + timeout_s
        for p in self.procs.values():
            while p.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()


def run_paired(scenario: Scenario, seeds: range, out_dir: Path, *, planner: str | None, baseline: str,
               mode: str = "new", **kw) -> dict:
    """Run the baseline planner and then the REACT planner on the same seeds; the baseline's files go
    to ``out_dir/baseline_<name>/``, the planner's to ``out_dir``, whose summary.json gains the
    paired comparison (``baseline_planner``, ``baseline_collision_rate``, ``crr``, ``crr_ci95``,
    ``travel_time_cost`` over ``travel_time_pairs`` pairs: ``metrics.TRAVEL_TIME_COST_DEFINITION``).
    ``planner`` None means the scenario's."""
    base_dir = Path(out_dir) / f"baseline_{baseline}"
    base = run(scenario, seeds, base_dir, planner=baseline, mode=mode, **kw)
    summary = run(scenario, seeds, out_dir, planner=planner, mode=mode, keep_subdirs=(base_dir.name,), **kw)
    rows = _csv_rows(Path(out_dir) / "episodes.csv")
    base_rows = _csv_rows(base_dir / "episodes.csv")
    pair = metrics.paired(rows, base_rows)
    if kw.get("outputs") is not None and kw["outputs"].trace:  # speed.png: the baseline and the planner overlaid
        plots.episode_plots({base["planner"]: base_dir, summary["planner"]: Path(out_dir)},
                            {base["planner"]: base_rows, summary["planner"]: rows}, seeds, scenario.name)
    summary.update({"baseline_planner": baseline, "baseline_collision_rate": pair.get("baseline_collision_rate"),
                    "crr": pair.get("crr"), "crr_ci95": pair.get("crr_ci95"), "mcnemar_p": pair.get("mcnemar_p"),
                    "discordant_pairs": pair.get("discordant_pairs"),
                    **({"crr_note": pair["crr_note"]} if "crr_note" in pair else {}),
                    "travel_time_cost": pair.get("travel_time_cost"), "travel_time_pairs": pair.get("travel_time_pairs"),
                    "paired_episodes": pair.get("paired_episodes"),
                    "baseline_summary": f"{base_dir.name}/summary.json",
                    "baseline_median_alert_lead_time_s": base.get("median_alert_lead_time_s")})
    path = Path(out_dir) / "summary.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
    return summary


def _csv_rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def model_hashes(planners: dict[str, PlannerSettings]) -> dict[str, str]:
    """SHA-256 of the weights of every VLM model the egos use, by model directory."""
    from vehicle.vlm.paths import resolve_model_dir  # noqa: PLC0415 - only for VLM planners (no torch here)

    out = {}
    for p in planners.values():
        if p.name == "vlm":
            d = resolve_model_dir(p.vlm.model)
            weights = sorted(Path(d).glob("*.safetensors"))
            out[str(d)] = ",".join(provenance.file_sha256(str(w)) for w in weights)
    return out


def run(scenario: Scenario, seeds: range, out_dir: Path, *, planner: str | None = None, incidents: bool = True,
        endpoint: str | None = None, spawn_egos: bool = True, run_id: str = "react", gui: bool = False,
        in_process: bool = False, quiet: bool = False, latency_s: float | None = None,
        dump_bev: str | None = None, dump_every: int = 5, vlm: dict | None = None, record: RecordSettings | None = None,
        mode: str = "new", keep_subdirs: tuple[str, ...] = (), allow_remote: bool = False,
        secrets_dir: str | None = None, tls=None, outputs: OutputOptions | None = None) -> dict:
    """Run every seed; write episodes.csv, timing.csv, run.json and summary.json under out_dir;
    return the summary.

    ``planner`` overrides the scenario's ego planner (nominal, alert_brake, rule, vlm); ``vlm``
    overrides its VLM options; ``record`` makes the egos write training samples (see dataset);
    ``outputs`` asks for SUMO's outputs, replay files and traces per episode (``sim.outputs``).
    ``mode`` (``new``, ``overwrite``, ``resume``: see ``report.outdir``) says what to do with
    results already in out_dir; nothing there is touched before the participants' link is up."""
    planners = resolve_planners(scenario, planner, latency_s, vlm)
    planner_name = planners[scenario.egos[0].ego_id].name if scenario.egos else (planner or "nominal")
    ident = provenance.identity(scenario, planners, incidents, model_hashes(planners))
    creds = setup.credentials(scenario, run_id)
    session = link = procs = None
    drops_before = planner_client.drop_counts()
    try:
        session, link, procs = _connect(scenario, creds, in_process, endpoint, spawn_egos, quiet, allow_remote, secrets_dir,
                                        tls)
        kept = outdir.prepare(out_dir, mode, ident, keep_subdirs, seeds=seeds, egos=len(scenario.egos))
        writer = ResultWriter(out_dir, kept, drawn=draw.has_drawn(scenario), random_trips=scenario.random_trips is not None,
                              vlm=planner_name == "vlm")
        ctx = dict(planners=planners, incidents=incidents, gui=gui, record=record,
                   dump_dir=str(Path(dump_bev).resolve()) if dump_bev else None, dump_every=dump_every,
                   outputs=outputs or OutputOptions())
        _episodes(scenario, [s for s in seeds if s not in kept.seeds], link, procs, writer, planner_name,
                  Progress(len(seeds) - len(kept.seeds), quiet, planner_name), Path(out_dir) / ".tmp", ctx)
    finally:
        _disconnect(session, link, procs)
        shutil.rmtree(Path(out_dir) / ".tmp", ignore_errors=True)
    summary = metrics.summarize(writer.rows, scenario=scenario.name, planner=planner_name, seeds=seeds,
                                incidents=incidents, sim_time_s=writer.sim_s, wall_time_s=writer.wall_s,
                                planner_wall_ms=writer.planner_wall_ms, deadline_misses=writer.deadline_misses)
    summary.update({"resumed_seeds": len(kept.seeds), **{k: v for k, v in ident.items() if k != "resolved"},
                    "resolved_scenario": ident["resolved"]["scenario"],
                    "messages_dropped": dict(sorted(getattr(link, "dropped", {}).items()))})
    if in_process and vlm_settings(planners):  # over Zenoh the ego processes hold the clients and print theirs
        summary["planner_answers_dropped"] = planner_client.drops_since(drops_before)
    if ACTIVE_SERVICE and vlm_settings(planners):
        summary["planner_service"] = ACTIVE_SERVICE[-1]  # which service answered (model hash, device, threads)
    writer.close(summary)
    if outputs is not None and outputs.trace:
        plots.episode_plots({planner_name: Path(out_dir)}, {planner_name: _csv_rows(Path(out_dir) / "episodes.csv")},
                            seeds, scenario.name)
    return summary


def _connect(scenario: Scenario, creds: dict, in_process: bool, endpoint: str | None, spawn_egos: bool,
             quiet: bool, allow_remote: bool = False, secrets_dir: str | None = None, tls=None) -> tuple:
    """(session, link, processes): the participants' link, in-process or over Zenoh. Without
    spawning, each participant's credentials are written to ``secrets_dir`` (mode 0600)."""
    if in_process:
        return None, InProcessLink(creds), None
    endpoint = endpoint or f"tcp/127.0.0.1:{zsession.free_port()}"
    session = zsession.open_session(listen=[endpoint], allow_remote=allow_remote, tls=tls)
    procs = None
    try:
        link = ZenohLink(session, creds, scenario.sim)
        if spawn_egos:
            procs = RoleProcesses(creds, endpoint, allow_remote, tls)
            link.state = procs.state
        else:
            write_credentials(Path(secrets_dir), creds)
    except BaseException:
        _disconnect(session, None, procs)
        raise
    if not quiet and not spawn_egos:
        names = ", ".join(f"{r} {i}" for r, i in creds)
        print(f"sim listening on {endpoint}; waiting for {names}; their credentials are in {secrets_dir}/",
              file=sys.stderr)
    return session, link, procs


def write_credentials(folder: Path, creds: dict) -> None:
    """One private credentials file per participant (``<role>_<id>.secret``) and the trusted RSU
    keys (``trust.json``) for separately started roles (``--secret-file``, ``--trust-file``)."""
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)
    for (role, name), c in creds.items():
        auth.write_private(folder / f"{role}_{name}.secret", c.to_json())
    trusted = next((c.trusted_keys for c in creds.values() if c.role == "ego"), {})
    (folder / "trust.json").write_text(json.dumps(trusted, indent=2, sort_keys=True) + "\n", encoding="utf-8")


def _episodes(scenario: Scenario, seeds: list[int], link, procs, writer: ResultWriter, planner_name: str,
              progress: Progress, tmp_root: Path, ctx: dict) -> None:
    """Run the seeds one after the other, writing each result as it ends."""
    ego_ids = [e.ego_id for e in scenario.egos]
    tmp_root.mkdir(parents=True, exist_ok=True)
    service = ACTIVE_WATCH[-1] if ACTIVE_WATCH and vlm_settings(ctx["planners"]) else None
    for i, seed in enumerate(seeds):
        problem = service.check() if service is not None else None
        if problem:
            _fail_unrun(scenario, seeds[i:], planner_name, ctx["incidents"], ego_ids, writer, progress, problem)
            return
        if isinstance(link, ZenohLink):
            if procs:
                for e in procs.respawn_dead():
                    link.hello_seen.discard(e)
            try:
                link.wait_for_participants()
            except RoleFailure as exc:
                _after_failure(link, procs, exc.pid, exc.reported)
                result = EpisodeResult(scenario.name, seed, planner_name, ctx["incidents"], "failed", str(exc), 0.0, 0.0,
                                       egos=[EgoRecord(e) for e in ego_ids])
                writer.add(result)
                progress.episode(result)
                continue
        before = sum(getattr(link, "dropped", {}).values())
        folder = episode_folder(writer.out_dir, seed)
        shutil.rmtree(folder, ignore_errors=True)  # a rerun (resumed) seed starts its folder afresh
        result = Episode(scenario, seed, link, progress=progress.step(seed), tmp_root=tmp_root, folder=folder, **ctx).run()
        result.messages_dropped = sum(getattr(link, "dropped", {}).values()) - before
        if result.status != "ok" and isinstance(link, ZenohLink) and result.failed_pid is not None:
            _after_failure(link, procs, result.failed_pid, result.failed_reported)
        writer.add(result)
        progress.episode(result)


def _fail_unrun(scenario: Scenario, seeds: list[int], planner_name: str, incidents: bool, ego_ids: list[str],
                writer: ResultWriter, progress: Progress, problem: str) -> None:
    """Record ``seeds`` as failed without running them (``--resume`` runs them again), saying why in one line."""
    message = f"not run: {problem}"
    print(f"{problem}: seed(s) {', '.join(map(str, seeds))} not run (finish them with --resume)", file=sys.stderr,
          flush=True)
    for seed in seeds:
        writer.add(EpisodeResult(scenario.name, seed, planner_name, incidents, "failed", message, 0.0, 0.0,
                                 egos=[EgoRecord(e) for e in ego_ids]))
        progress.done += 1


def _after_failure(link: ZenohLink, procs, pid: tuple[str, str], reported: bool = False) -> None:
    """A participant failed an episode: a spawned child is killed (dead, frozen, or hung past its
    budget) and respawned before the next seed, unless it failed the episode itself and lives on
    (``reported``); every failed participant must say hello again."""
    if procs is not None and not reported:
        procs.kill(pid)
    link.forget(pid)


def _disconnect(session, link, procs) -> None:
    """Stop the participant processes and close the Zenoh session (each step tolerates the others failing)."""
    if isinstance(link, ZenohLink):
        try:
            link.shutdown()
        except Exception:
            pass
    if procs:
        procs.stop()
    if session is not None:
        zsession.close_all(session, link.parts() if isinstance(link, ZenohLink) else [])


class PlannerServerError(RuntimeError):
    """A planner service that was to be started did not come up."""


def vlm_settings(planners) -> list:
    """The VLM settings of every ego (in id order) that uses the vlm planner."""
    return [p.vlm for _, p in sorted(planners.items()) if p.name == "vlm"]


def service_vlm(vlm_settings: list):
    """The one VLM setting a started service can serve for all of ``vlm_settings`` (egos or study
    tasks), or None (each ego keeps its own model) when there are none, when they differ in model,
    dtype, attention, device or threads, or when they use int8 (whose answers depend on the batch)."""
    if not vlm_settings:
        return None
    first = vlm_settings[0]
    same = {(v.model, v.dtype, v.attn, v.device, v.threads) for v in vlm_settings}
    if len(same) > 1 or first.dtype == "int8":
        return None
    return first


@contextlib.contextmanager
def planner_service(choice, vlm, max_batch: int = 16, quiet: bool = False):
    """Within this block, every VLM ego of this process and of the processes it starts asks one
    planner service (``REACT_COSIM_PLANNER_SERVICE``): ``choice`` ``"start"`` starts a
    ``react-cosim planner-server`` for the VLM settings ``vlm`` and stops it at the end; a
    ``ServiceInfo`` uses that running service. ``choice`` None keeps every model in its ego (an
    inherited service setting is ignored); ``vlm`` None with ``"start"`` too (no VLM ego, or egos
    that one service cannot serve: see ``service_vlm``). Yields a line saying which ('' for none).
    Runs check the service before each seed (``ServiceWatch.check``)."""
    old = os.environ.get(planner_client.ENV_VAR)
    folder = watch = None
    try:
        if choice is None or (choice == "start" and vlm is None):
            os.environ.pop(planner_client.ENV_VAR, None)
            yield ""
            return
        folder = Path(tempfile.mkdtemp(prefix="react-planner-"))  # mode 0700
        path = folder / "planner.service"
        if choice == "start":
            info = planner_client.new_service(f"tcp/127.0.0.1:{zsession.free_port()}")
            planner_client.write_service_file(path, info)
            watch = ServiceWatch(info, path, (vlm, max_batch), quiet)
            line = watch.start()
        else:
            planner_client.write_service_file(path, choice)
            watch = ServiceWatch(choice, path)
            line = f"using {choice.endpoint} ({choice.service_id})"
        os.environ[planner_client.ENV_VAR] = str(path)
        ACTIVE_SERVICE.append(line)
        ACTIVE_WATCH.append(watch)
        yield line
    finally:
        if watch is not None and ACTIVE_WATCH and ACTIVE_WATCH[-1] is watch:
            ACTIVE_WATCH.pop()
            ACTIVE_SERVICE.pop()
        if old is None:
            os.environ.pop(planner_client.ENV_VAR, None)
        else:
            os.environ[planner_client.ENV_VAR] = old
        if watch is not None:
            watch.stop()
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)


ACTIVE_SERVICE: list[str] = []  # the ready line of the service in use in this process (innermost last)
ACTIVE_WATCH: list["ServiceWatch"] = []  # that service, checked before each seed (innermost last)
PLANNER_READY_WAIT_S = 600.0  # a started service that is not ready by then (model load, warm-up) fails the run
PLANNER_RESTARTS = 3  # a started service that exits is started again at most this often per run


class ServiceWatch:
    """The planner service of a run, checked before each seed. ``start``: (VLM settings, max
    batch) of a service this process starts (and starts again when it has exited), None for one
    started elsewhere (then only told gone when its endpoint refuses connections)."""

    def __init__(self, info: "planner_client.ServiceInfo", path: Path, start: tuple | None = None, quiet: bool = False):
        self.info, self.path, self.start_args, self.quiet = info, path, start, quiet
        self.proc: subprocess.Popen | None = None
        self.restarts = 0

    def start(self) -> str:
        """Start the service and wait for its ready line (printed unless quiet); PlannerServerError when it does not start."""
        self.proc = _spawn_planner_server(self.path, *self.start_args)
        line = _wait_ready(self.proc)
        if not self.quiet:
            print(f"planner service: {line}", file=sys.stderr, flush=True)
        return line

    def check(self) -> str | None:
        """None when the service can answer the next seed's queries (a paused one too: its clients
        wait for it); a started one that has exited is started again first. Else the problem, in words."""
        if self.start_args is None:
            if planner_client.endpoint_refuses(self.info.endpoint):
                return f"the planner service {self.info.service_id} at {self.info.endpoint} is gone (connection refused)"
            return None
        code = self.proc.poll() if self.proc is not None else None
        if code is None:
            return None
        if self.restarts >= PLANNER_RESTARTS:
            return f"the planner service exited (code {code}) {self.restarts + 1} times"
        self.restarts += 1
        print(f"the planner service exited (code {code}); starting it again", file=sys.stderr, flush=True)
        try:
            self.start()
        except PlannerServerError as exc:
            return f"the planner service exited (code {code}) and could not be started again ({exc})"
        return None

    def stop(self) -> None:
        """Stop a started service and print its answered/dropped counts (unless quiet)."""
        if self.proc is None:
            return
        _stop(self.proc)
        counts = [w.strip() for w in self.proc.last_words if w.startswith("planner service: answered")]
        if counts and not self.quiet:
            print(counts[-1], file=sys.stderr)


def _spawn_planner_server(path: Path, vlm, max_batch: int) -> subprocess.Popen:
    """Spawn ``planner-server --service-file path``; its stderr is read from the start (kept: the last lines)."""
    cmd = [sys.executable, "-m", "react_cosim.cli", "planner-server", "--service-file", str(path),
           "--model", vlm.model, "--dtype", vlm.dtype, "--attn", vlm.attn, "--device", vlm.device,
           "--threads", str(vlm.threads), "--max-new-tokens", str(vlm.max_new_tokens), "--max-batch", str(max_batch),
           "--parent-pid", str(os.getpid())]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    proc.last_words = collections.deque(maxlen=20)
    threading.Thread(target=_drain, args=(proc.stderr, proc.last_words), daemon=True).start()
    return proc


def _wait_ready(proc: subprocess.Popen) -> str:
    """The service's ``ready`` line (the model loaded and warmed up); PlannerServerError with its
    last words if it exits first or is not ready within PLANNER_READY_WAIT_S."""
    lines: queue.Queue = queue.Queue()

    def read() -> None:
        for line in proc.stdout:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + PLANNER_READY_WAIT_S
    while True:
        try:
            line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
        except queue.Empty:
            raise PlannerServerError(f"the planner service was not ready within {PLANNER_READY_WAIT_S:.0f} s") from None
        if line is None:
            proc.wait()
            words = [w for w in proc.last_words if w.strip()]
            raise PlannerServerError(f"the planner service did not start (exit {proc.returncode}): "
                                     f"{words[-1].strip() if words else 'no message'}")
        if line.startswith("ready "):
            return line.strip()


def _drain(stream, keep: "collections.deque") -> None:
    """Read a started service's stderr to its end (so that it never blocks on a full pipe), keeping the last lines."""
    with contextlib.suppress(Exception):
        for line in stream:
            keep.append(line)


def _stop(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """Terminate a started service (SIGCONT first: a paused one could not act on SIGTERM), killing it after ``timeout_s``."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(OSError):
        proc.send_signal(signal.SIGCONT)
    proc.terminate()
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
