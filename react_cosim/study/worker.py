"""One study episode in a pooled worker process (started with ``spawn``): the in-process topology,
one libsumo simulation at a time, closed when the episode ends; torch limited to one thread."""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import time
from pathlib import Path


def init_worker() -> None:
    """Pool initializer: one thread for torch and BLAS whatever the number of jobs."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"


def inputs_digest(scenario_file: str | Path) -> str:
    """SHA-256 over what an episode's result depends on besides its overrides, seed and planner:
    the react-cosim version, and the bytes of the scenario file, its network and its buildings."""
    import react_cosim  # noqa: PLC0415
    from react_cosim.scenario import load  # noqa: PLC0415

    h = hashlib.sha256(react_cosim.__version__.encode())
    sc = load(scenario_file)
    for path in (Path(scenario_file), sc.network, sc.buildings):
        h.update(b"\0" if path is None else Path(path).read_bytes())
    return h.hexdigest()


def _scenario_here(scenario_file: str, digest: str | None) -> str | None:
    """The scenario file to run on this host: the coordinator's path, or else the packaged scenario
    of that name (a worker on another host with the project installed); None when neither holds a
    scenario whose inputs have the coordinator's digest."""
    from react_cosim.scenario import ScenarioError, packaged  # noqa: PLC0415

    for candidate in (Path(scenario_file), packaged.resolve(Path(scenario_file).stem)):
        try:
            if candidate.is_file() and (digest is None or inputs_digest(candidate) == digest):
                return str(candidate)
        except (ScenarioError, OSError):
            continue
    return None


EPISODES_DIR = "episodes"
_UNSAFE = re.compile(r"[^A-Za-z0-9._=+-]")


def _part(name: str) -> str:
    """One folder name for a scenario, variant or planner: its characters outside ``A-Z a-z 0-9 . _
    = + -`` replaced by ``_`` (and a short hash of the name added then, or when it is longer than 80
    characters, so two names never share a folder)."""
    safe = _UNSAFE.sub("_", name).lstrip(".") or "_"
    if safe != name or len(safe) > 80:
        safe = f"{safe[:60]}-{hashlib.sha256(name.encode()).hexdigest()[:8]}"
    return safe


def episode_dir(out: Path, scenario_stem: str, variant: str, planner: str, seed: int) -> Path:
    """The folder of one study episode's outputs: ``OUT/episodes/<scenario>/<variant>/<planner>/<seed>``."""
    return Path(out) / EPISODES_DIR / _part(scenario_stem) / _part(variant) / _part(planner) / str(int(seed))


def output_request(out: Path, task, sumo: tuple[str, ...] = (), trace: bool = False, video: str | None = None,
                   keep_replay: bool = False) -> dict | None:
    """What ``run_task`` writes per episode (plain data, sent to the worker): ``{"folder", "sumo",
    "trace", "video", "keep_replay"}``, or None when nothing is asked for. ``task``: a ``spec.Task``."""
    if not (sumo or trace or video or keep_replay):
        return None
    folder = episode_dir(out, task.scenario.stem, task.variant.name, task.planner, task.seed)
    return {"folder": str(Path(folder).resolve()), "sumo": list(sumo), "trace": bool(trace), "video": video,
            "keep_replay": bool(keep_replay)}


def task_vlm(vlm_model: str | None, planner: str) -> dict | None:
    """The VLM overrides of a study task: ``{"model": vlm_model}`` for a ``vlm`` planner when the
    study sets its model (``study --vlm-model``), else None (the scenario's VLM settings)."""
    return {"model": vlm_model} if vlm_model is not None and planner == "vlm" else None


def run_task(scenario_file: str, overrides: list[str], planner: str, seed: int, digest: str | None = None,
             outputs: dict | None = None, vlm: dict | None = None) -> dict:
    """Run one episode and return ``{"rows": episodes.csv rows (dicts of strings), "wall_s": s,
    "resolved": the resolved scenario, "config_hash": the identity's hash (VLM weights included),
    "planner_answers_dropped": by reason}``; a scenario, settings or model problem comes back as
    ``error``.

    ``digest``: the coordinator's ``inputs_digest``; a worker whose version of the project or copy of
    the scenario, network or buildings differs (another host) refuses the task rather than run
    another scenario. ``outputs`` (``output_request``): the episode's SUMO outputs, trace, video
    and replay files, written into its folder (started afresh; on another host, at the same path
    there); they change no row. ``vlm``: the task's VLM overrides (``task_vlm``). The episode and
    its identity are composed as ``react-cosim run`` composes them (``orchestrate.compose``)."""
    init_worker()  # a worker of someone else's cluster has not run our initializer
    t0 = time.perf_counter()
    here = _scenario_here(scenario_file, digest)
    if here is None:
        return {"error": f"{scenario_file}: not on this worker ({os.uname().nodename}) with the coordinator's "
                         "react-cosim version and scenario, network and buildings files; install the same version "
                         "there, or share the folder"}
    config = _configure(here, overrides, planner, vlm)
    if isinstance(config, str):
        return {"error": config}
    return {**_run_episode(config, seed, outputs), "wall_s": time.perf_counter() - t0}


def _configure(scenario_file: str, overrides: list[str], planner: str, vlm: dict | None):
    """The task's ``orchestrate.compose.Configuration``, or the problem in one line."""
    from react_cosim.orchestrate.compose import configure  # noqa: PLC0415 - the worker's heavy imports, after spawn
    from react_cosim.scenario import ScenarioError, load  # noqa: PLC0415
    from react_cosim.scenario.fields import SettingsError  # noqa: PLC0415
    from react_cosim.vehicle.plugins import PluginError  # noqa: PLC0415
    from react_cosim.vehicle.vlm.paths import ModelError  # noqa: PLC0415

    try:  # a plug-in planner's factory is imported here, by the worker itself (only its name travels)
        return configure(load(scenario_file, overrides), planner, vlm=vlm)
    except (ScenarioError, SettingsError, ModelError, PluginError) as exc:
        return str(exc)


def _run_episode(config, seed: int, outputs: dict | None) -> dict:
    """The episode of ``seed`` (in-process), its rows, identity and planner answers dropped."""
    from react_cosim.orchestrate.compose import compose_episode  # noqa: PLC0415
    from react_cosim.orchestrate.links import InProcessLink  # noqa: PLC0415
    from react_cosim.report.results import episode_rows  # noqa: PLC0415
    from react_cosim.sim import setup  # noqa: PLC0415
    from react_cosim.vehicle.vlm import client as planner_client  # noqa: PLC0415

    link = InProcessLink(setup.credentials(config.scenario, "study"))
    drops_before = planner_client.drop_counts()
    result = compose_episode(config, seed, link, **_output_args(outputs)).run()
    rows = [{k: "" if v is None else str(v) for k, v in r.items()} for r in episode_rows(result)]
    return {"rows": rows, "resolved": config.identity["resolved"]["scenario"], "config_hash": config.config_hash,
            "planner_answers_dropped": planner_client.drops_since(drops_before)}


def _output_args(outputs: dict | None) -> dict:
    """``compose_episode`` keywords for an ``output_request`` (none without one); the folder starts
    afresh (a rerun task's old files go)."""
    if not outputs:
        return {}
    from react_cosim.sim.outputs import OutputOptions  # noqa: PLC0415
    from react_cosim.sim.staging import EpisodeOptions, EpisodePlace  # noqa: PLC0415

    folder = Path(outputs["folder"])
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    opts = OutputOptions(sumo=tuple(outputs["sumo"]), keep_replay=outputs["keep_replay"], trace=outputs["trace"],
                         video=outputs["video"])
    return {"options": EpisodeOptions(outputs=opts), "place": EpisodePlace(folder=folder)}


def speed_plots(out: Path, rows: list[dict]) -> list[Path]:
    """``speed.png`` in each traced study episode's folder (``report.plots``): its planner's speed and
    gap to the leader, with the baseline's of the same scenario, variant and seed overlaid. ``rows``:
    the study database's (typed) rows. Coordinating process."""
    from react_cosim.report import plots  # noqa: PLC0415

    by: dict[tuple, dict[str, dict]] = {}
    for r in rows:
        key = (r["scenario_file"], r["variant"], r["seed"])
        entry = by.setdefault(key, {}).setdefault(r["planner"], {"role": r["role"], "hits": {}, "scenario": r["scenario"]})
        entry["hits"][r["ego_id"]] = r["collision_time_s"] if r["collided"] else None
    written = []
    for (sc, variant, seed), planners in sorted(by.items()):
        traces = {p: episode_dir(out, sc, variant, p, seed) / plots.TRACE_FILE for p in planners}
        base = [p for p, e in planners.items() if e["role"] == "baseline" and traces[p].is_file()]
        for p, e in sorted(planners.items()):
            if not traces[p].is_file():
                continue
            labels = ([] if e["role"] == "baseline" else base) + [p]
            runs = {q: (plots.read_trace(traces[q]), planners[q]["hits"]) for q in labels}
            written.append(plots.speed_plot(runs, traces[p].parent / plots.PLOT_FILE,
                                            f"{e['scenario']} [{variant}], seed {seed}: {' vs '.join(runs)}"))
    return written
