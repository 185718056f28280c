"""One study episode in a pooled worker process (started with ``spawn``): the in-process topology,
one libsumo simulation at a time, closed when the episode ends; torch limited to one thread."""
from __future__ import annotations

import hashlib
import os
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


def run_task(scenario_file: str, overrides: list[str], planner: str, seed: int, digest: str | None = None) -> dict:
    """Run one episode and return ``{"rows": episodes.csv rows (dicts of strings), "wall_s": s,
    "resolved": the resolved scenario}``; a scenario or settings problem comes back as ``error``.

    ``digest``: the coordinator's ``inputs_digest``; a worker whose version of the project or copy of
    the scenario, network or buildings differs (another host) refuses the task rather than run
    another scenario."""
    init_worker()  # a worker of someone else's cluster has not run our initializer
    from react_cosim import runner  # noqa: PLC0415 - the worker's heavy imports, after spawn
    from react_cosim.report import provenance  # noqa: PLC0415
    from react_cosim.report.results import episode_rows  # noqa: PLC0415
    from react_cosim.scenario import ScenarioError, load  # noqa: PLC0415
    from react_cosim.scenario.fields import SettingsError  # noqa: PLC0415
    from react_cosim.sim import setup  # noqa: PLC0415
    from react_cosim.sim.host import Episode  # noqa: PLC0415

    t0 = time.perf_counter()
    here = _scenario_here(scenario_file, digest)
    if here is None:
        return {"error": f"{scenario_file}: not on this worker ({os.uname().nodename}) with the coordinator's "
                         "react-cosim version and scenario, network and buildings files; install the same version "
                         "there, or share the folder"}
    try:
        sc = load(here, overrides)
        planners = runner.resolve_planners(sc, planner, None, None)
    except (ScenarioError, SettingsError) as exc:
        return {"error": str(exc)}
    from vehicle.vlm import client as planner_client  # noqa: PLC0415

    link = runner.InProcessLink(setup.credentials(sc, "study"))
    drops_before = planner_client.drop_counts()
    result = Episode(sc, seed, link, planners=planners).run()
    rows = [{k: "" if v is None else str(v) for k, v in r.items()} for r in episode_rows(result)]
    ident = provenance.identity(sc, planners, True, runner.model_hashes(planners))  # as runner.run's
    return {"rows": rows, "wall_s": time.perf_counter() - t0, "resolved": ident["resolved"]["scenario"],
            "config_hash": ident["config_hash"], "planner_answers_dropped": planner_client.drops_since(drops_before)}
