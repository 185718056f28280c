"""Benchmark: VLM planner throughput, side by side in one run on this machine.

1. **Batched decoding** (the planner service's core, in this process): queries per second and the
   p50 / p95 latency of a query (the wall time of the batch that answers it) for batch sizes 1, 4,
   8 and 16, on recorded queries (``react-cosim dataset``, made here unless ``--data`` is given).
2. **The service end to end over Zenoh**: a ``react-cosim planner-server`` and K client processes
   that each ask one query after another (as egos do): queries per second and per-query latency
   seen by the clients.
3. **VLM episodes per minute of a small study** (``benchmarks/studies/vlm_throughput_small.yaml``):
   * sequential in-ego VLM runs of an older commit (default ``8e009ba``, checked out beside this
     one with ``git worktree``): ``react-cosim run FILE --planner vlm --in-process`` per scenario,
     once with that commit's own shipped model (``x own``; left out with
     ``--skip-own-model-baseline``) and once with this checkout's model (``--vlm-model``,
     ``x same``). A model that asks fewer queries makes episodes faster by itself, so only
     ``x same`` compares the code alone;
   * the same with this checkout (the model in the ego, one episode at a time);
   * ``react-cosim study`` with the planner service (many episodes in flight, two worker cores).

   Every row also gives its VLM queries (the episodes' ``planner_calls``). The rows on this
   checkout's model are compared episode by episode (``status``, ``collided``, ``planner_calls``,
   ``min_clearance_m``): served against in-ego episodes of this checkout must agree (exit 1 if
   not); against the older commit the agreement is reported. A ``--study`` must be VLM-only, on
   packaged scenarios, without variants or a baseline.

    python benchmarks/vlm_throughput.py [--data DIR] [--queries 256] [--clients 1 8 16]
        [--baseline-commit 8e009ba] [--study FILE] [--skip-own-model-baseline] [--skip-episodes]
"""
from __future__ import annotations

import argparse
import csv
import multiprocessing as mp
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
STUDY = ROOT / "benchmarks" / "studies" / "vlm_throughput_small.yaml"
DATA_SCENARIOS = ["highway_truck_hides_rear_end_on_curve", "downtown_midblock_crash_hidden_by_van"]


def pct(values: list[float], q: float) -> float:
    from react_cosim.report.results import percentile  # noqa: PLC0415

    return percentile(sorted(values), q)


def load_queries(data: Path, n: int) -> list:
    from react_cosim.learn import dataset  # noqa: PLC0415
    from react_cosim.learn.train import load_pairs  # noqa: PLC0415

    recs = (dataset.load_samples(data, "train") + dataset.load_samples(data, "val"))[:n]
    pairs = load_pairs(data, recs)
    return [(r["prompt_compact"], pairs[i]) for i, r in enumerate(recs)]


def make_data(out: Path) -> Path:
    cmd = [sys.executable, "-m", "react_cosim.cli", "dataset", "--scenarios",
           *[str(ROOT / "scenarios" / f"{s}.yaml") for s in DATA_SCENARIOS], "--seeds", "0:2", "--every-steps", "1",
           "--val-every", "1000", "--out", str(out), "--quiet"]
    subprocess.run(cmd, check=True, cwd=ROOT)
    return out


def batched(queries: list) -> None:
    from react_cosim.scenario.settings import VlmSettings  # noqa: PLC0415
    from react_cosim.vehicle.vlm import model as vm  # noqa: PLC0415

    runner = vm.get_runner(VlmSettings())
    runner.generate_many(queries[:16])  # warm up
    print(f"\n1. batched decoding in this process ({len(queries)} recorded queries, 1 torch thread)")
    print(f"   {'batch':>5} {'queries/s':>10} {'p50 ms':>8} {'p95 ms':>8} {'ms per query':>13}")
    for b in (1, 4, 8, 16):
        lat, t0 = [], time.perf_counter()
        for i in range(0, len(queries), b):
            chunk = queries[i:i + b]
            t = time.perf_counter()
            runner.generate_many(chunk)
            lat += [(time.perf_counter() - t) * 1e3] * len(chunk)
        wall = time.perf_counter() - t0
        print(f"   {b:>5} {len(queries) / wall:>10.1f} {pct(lat, 50):>8.1f} {pct(lat, 95):>8.1f} "
              f"{wall / len(queries) * 1e3:>13.2f}")


def _client(info_json: str, queries: list, out) -> None:
    from react_cosim.scenario.settings import VlmSettings  # noqa: PLC0415
    from react_cosim.vehicle.vlm import client  # noqa: PLC0415
    from react_cosim.vehicle.vlm.paths import shipped_model_dir, weights_sha256  # noqa: PLC0415

    info = client.ServiceInfo.from_json(info_json, "benchmark")
    c = client.ServiceClient(info, client.want_of(VlmSettings(), 6, weights_sha256(shipped_model_dir())))
    lat = []
    for prompt, bev in queries:
        t = time.perf_counter()
        c.generate(prompt, bev)
        lat.append((time.perf_counter() - t) * 1e3)
    c.close()
    out.put(lat)


def service(queries: list, clients: list[int]) -> None:
    from react_cosim.orchestrate import service  # noqa: PLC0415
    from react_cosim.scenario.settings import VlmSettings  # noqa: PLC0415
    from react_cosim.vehicle.vlm import client  # noqa: PLC0415

    print("\n2. the planner service over Zenoh (loopback), K client processes asking one query after another")
    with service.planner_service("start", VlmSettings(), 16, quiet=True) as line:
        print(f"   service: {line}")
        info = client.configured()
        ctx = mp.get_context("spawn")
        print(f"   {'K':>3} {'queries/s':>10} {'p50 ms':>8} {'p95 ms':>8}")
        for k in clients:
            per = max(8, len(queries) // k)
            out = ctx.Queue()
            procs = [ctx.Process(target=_client, args=(info.to_json(), queries[(i * per) % len(queries):][:per], out))
                     for i in range(k)]
            t0 = time.perf_counter()
            for p in procs:
                p.start()
            lat = []
            for _ in procs:
                lat += out.get(timeout=600)
            wall = time.perf_counter() - t0
            for p in procs:
                p.join(30)
            print(f"   {k:>3} {len(lat) / wall:>10.1f} {pct(lat, 50):>8.1f} {pct(lat, 95):>8.1f}"
                  f"   (wall {wall:.1f} s incl. client start-up)")


def _study_scenarios(study: Path) -> tuple[list[Path], str]:
    """(packaged scenario files, seeds "A:B") of a part-3 study; SystemExit naming the problem when
    the sequential rows could not run the same episodes (they run ``scenarios/<name>`` with the VLM
    planner, no variants and no baseline)."""
    from react_cosim.study import spec  # noqa: PLC0415

    st = spec.load(study)
    problems = []
    if list(st.planners) != ["vlm"] or st.baseline:
        problems.append("'planners: [vlm]' and no 'baseline'")
    if len(st.variants) != 1 or st.variants[0].overrides:
        problems.append("no 'grid' or 'variants'")
    foreign = [str(sc) for sc in st.scenarios if sc.resolve() != (ROOT / "scenarios" / sc.name).resolve()]
    if foreign:
        problems.append(f"packaged scenarios only (scenarios/*.yaml), not {', '.join(foreign)}")
    if problems:
        raise SystemExit(f"error: {study}: part 3 needs a study with " + "; ".join(problems))
    return list(st.scenarios), f"{st.seeds.start}:{st.seeds.stop}"


def _text(value) -> str:
    """A CSV or database field as text ('' when empty); numbers as the CSV writes them."""
    if value is None:
        return ""
    if isinstance(value, bool):  # the database's booleans as the CSV writes them
        return str(int(value))
    if isinstance(value, float):
        return repr(round(value, 3))
    return str(value)


def _outcomes(rows) -> tuple[int, dict]:
    """(VLM queries, {(scenario, seed, ego): (status, collided, planner_calls, min_clearance_m to
    the mm)}) of episode rows: what rows run with the same model must agree on. A failed episode
    has empty fields; it counts no queries and differs from an ``ok`` one."""
    out, queries = {}, 0
    for r in rows:
        clearance = _text(None if r["min_clearance_m"] in ("", None) else float(r["min_clearance_m"]))
        calls = _text(r["planner_calls"])
        out[(r["scenario"], int(r["seed"]), str(r["ego_id"]))] = (r["status"], _text(r["collided"]), calls, clearance)
        queries += int(calls) if calls else 0
    return queries, out


def sequential(src: Path, scenarios: list[Path], seeds: str, tmp: Path, label: str,
               model: Path | None = None) -> tuple[int, float, int, dict]:
    """(episodes, wall s, VLM queries, outcomes) of ``react-cosim run FILE --planner vlm
    --in-process`` per scenario, code from ``src``, with ``model`` (``--vlm-model``) or the shipped one."""
    env = {**os.environ, "PYTHONPATH": str(src), "HF_HUB_OFFLINE": "1"}
    env.pop("REACT_COSIM_PLANNER_SERVICE", None)
    rows, t0 = [], time.perf_counter()
    for sc in scenarios:
        out = tmp / f"{label}_{sc.stem}"
        cmd = [sys.executable, "-m", "react_cosim.cli", "run", str(src / "scenarios" / sc.name), "--seeds", seeds,
               "--planner", "vlm", "--in-process", "--quiet", "--out", str(out)]
        if model is not None:
            cmd += ["--vlm-model", str(model)]
        if src == ROOT:
            cmd.append("--no-planner-server")
        subprocess.run(cmd, check=True, cwd=src, env=env, stdout=subprocess.DEVNULL)
        with open(out / "episodes.csv", newline="") as f:
            rows += list(csv.DictReader(f))
    wall = time.perf_counter() - t0
    return (len(rows), wall, *_outcomes(rows))


def _agree(a: dict, b: dict) -> tuple[bool, str]:
    """(whether episode outcomes ``a`` and ``b`` are the same, in words)."""
    same = sum(1 for k in a if b.get(k) == a[k])
    ok = same == len(a) == len(b)
    return ok, f"{same} of {len(a)} episodes agree" + ("" if ok else f" (DIFFERENT; {len(b)} against {len(a)})")


def episodes(baseline_commit: str, tmp: Path, own_model_baseline: bool = True, study: Path = STUDY) -> bool:
    """Part 3; False when this checkout's in-ego and served episodes differ (same code, same model:
    they must not)."""
    from react_cosim.vehicle.vlm.paths import shipped_model_dir  # noqa: PLC0415

    scenarios, seeds = _study_scenarios(study)
    model = shipped_model_dir()
    print(f"\n3. VLM episodes per minute: {len(scenarios)} scenarios x seeds {seeds} ({study.name}); load average before: "
          f"{os.getloadavg()[0]:.2f}")
    print(f"   this checkout's model: {model}")
    rows = {}  # tag: (label, episodes, wall s, queries, outcomes)
    wt = tmp / f"wt_{baseline_commit}"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-f", "--detach", str(wt), baseline_commit], check=True,
                   capture_output=True)
    try:
        if own_model_baseline:
            rows["own"] = (f"sequential in-ego, commit {baseline_commit}, its own model",
                           *sequential(wt, scenarios, seeds, tmp, "old_own"))
        rows["same"] = (f"sequential in-ego, commit {baseline_commit}, this checkout's model",
                        *sequential(wt, scenarios, seeds, tmp, "old_same", model))
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)], capture_output=True)
    rows["new"] = ("sequential in-ego, this checkout", *sequential(ROOT, scenarios, seeds, tmp, "new"))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "react_cosim.cli", "study", str(study), "--out", str(tmp / "served"),
                    "--quiet"], check=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    wall = time.perf_counter() - t0
    from react_cosim.study.db import ResultsDB  # noqa: PLC0415

    db = ResultsDB(tmp / "served", [])
    served = db.rows()
    db.close()
    rows["served"] = (f"study with the planner service ({os.cpu_count()} cores, default jobs)", len(served), wall,
                      *_outcomes(served))
    bases = [(tag, rows[tag][1] / rows[tag][2]) for tag in ("own", "same") if tag in rows]
    head = "".join(f" {'x ' + tag:>8}" for tag, _ in bases)
    print(f"   {'how':<62} {'episodes':>8} {'queries':>8} {'wall s':>8} {'per min':>8}{head}")
    for how, n, wall, queries, _ in rows.values():
        ratios = "".join(f" {n / wall / rate:>8.2f}" for _, rate in bases)
        print(f"   {how:<62} {n:>8} {queries:>8} {wall:>8.1f} {n / wall * 60:>8.2f}{ratios}")
    legend = {"own": "x own: against the older commit with its own model",
              "same": "x same: against the older commit with this checkout's model"}
    print("   " + "; ".join(legend[tag] for tag, _ in bases))
    print("   outcomes (status, collided, planner_calls, min_clearance_m) of the rows on this checkout's model:")
    identical, words = _agree(rows["new"][4], rows["served"][4])
    print(f"     served against in-ego, this checkout (must agree): {words}")
    for tag in ("new", "served"):
        print(f"     {rows[tag][0]} against commit {baseline_commit}: {_agree(rows['same'][4], rows[tag][4])[1]}")
    print(f"   load average after: {os.getloadavg()[0]:.2f}")
    return identical


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None, help="a data set of recorded queries (default: recorded here)")
    ap.add_argument("--queries", type=int, default=256, help="queries for parts 1 and 2 (default 256)")
    ap.add_argument("--clients", type=int, nargs="+", default=[1, 8, 16], help="client processes for part 2")
    ap.add_argument("--baseline-commit", default="8e009ba", help="the commit of the sequential baseline")
    ap.add_argument("--study", type=Path, default=STUDY,
                    help=f"the study of part 3 (default {STUDY.relative_to(ROOT)}; VLM planner only)")
    ap.add_argument("--skip-own-model-baseline", action="store_true",
                    help="part 3 without the older commit's run on its own model (the slowest row)")
    ap.add_argument("--skip-episodes", action="store_true", help="parts 1 and 2 only")
    args = ap.parse_args()
    if not args.skip_episodes:
        _study_scenarios(args.study)  # a study part 3 cannot run is refused before parts 1 and 2
    import torch  # noqa: PLC0415

    torch.set_num_threads(1)
    print(f"cpu: {os.cpu_count()} cores, torch {torch.__version__} ({torch.backends.cpu.get_cpu_capability()})")
    with tempfile.TemporaryDirectory(prefix="vlm_throughput_") as tmp:
        tmp = Path(tmp)
        data = Path(args.data) if args.data else make_data(tmp / "data")
        queries = load_queries(data, args.queries)
        batched(queries)
        service(queries, args.clients)
        if not args.skip_episodes and not episodes(args.baseline_commit, tmp, not args.skip_own_model_baseline,
                                                   args.study):
            print("error: served and in-ego episodes of this checkout differ", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
