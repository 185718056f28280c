"""Record (or compare) the results that a redesign must leave unchanged.

For every packaged scenario: ``episodes.csv`` with the nominal and rule planners on seeds 0:3 and
with the VLM on seeds 0:2, each run in-process (``react-cosim run NAME --in-process``). With
``--out DIR`` the files are written to DIR as ``NAME.PLANNER.episodes.csv``; with ``--compare
DIR`` they are recorded afresh in a temporary folder and compared byte for byte with DIR's, and
the differing files are listed (exit 1 when any differs). Since issue 28 a run adds columns after
the old ones (``BENCH_COLUMNS``): a fresh file is compared in the columns both files have, cell for
cell as text (``report.results.shared_column_differences``), and must keep every pinned column. VLM rows are comparable only on the same
machine kind (floating point of the CPU's kernels).

    python benchmarks/pin_results.py --out tests/data/results_issue27
    python benchmarks/pin_results.py --compare tests/data/results_issue27 [--only vlm]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RUNS = (("nominal", "0:3"), ("rule", "0:3"), ("vlm", "0:2"))


def scenarios() -> list[str]:
    """The packaged scenario names, sorted."""
    return sorted(p.stem for p in (ROOT / "scenarios").glob("*.yaml"))


def record(out: Path, planners: set[str]) -> None:
    """Run every scenario with each planner in ``planners`` and write its episodes.csv into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HF_HUB_OFFLINE": "1"}
    todo = [(s, p, seeds) for s in scenarios() for p, seeds in RUNS if p in planners]
    for i, (name, planner, seeds) in enumerate(todo, 1):
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            run_dir = Path(tmp) / "run"
            proc = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", name, "--seeds", seeds, "--planner",
                                   planner, "--in-process", "--no-planner-server", "--quiet", "--out", str(run_dir)],
                                  cwd=tmp, env=env, capture_output=True, text=True)
            if proc.returncode != 0:
                sys.exit(f"{name} with {planner}: the run failed: {proc.stderr.strip()[-1500:]}")
            (out / f"{name}.{planner}.episodes.csv").write_bytes((run_dir / "episodes.csv").read_bytes())
        print(f"[{i}/{len(todo)}] {name} {planner} seeds {seeds}: {time.perf_counter() - t0:.0f} s", flush=True)


def _differences(pinned: Path, fresh: Path) -> list[str]:
    """How a fresh file differs from its pinned namesake in their shared columns (empty: none)."""
    sys.path.insert(0, str(ROOT))
    from react_cosim.report.results import shared_column_differences  # noqa: PLC0415 - from the checkout

    if not pinned.exists():
        return ["no pinned file"]
    return shared_column_differences(pinned.read_text(encoding="utf-8"), fresh.read_text(encoding="utf-8"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--out", type=Path, help="write the episodes.csv files here")
    mode.add_argument("--compare", type=Path, help="record afresh and compare with this folder's files")
    ap.add_argument("--only", nargs="+", choices=[p for p, _ in RUNS], default=[p for p, _ in RUNS],
                    help="planners to run (default: all three)")
    args = ap.parse_args()
    if args.out:
        record(args.out, set(args.only))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        record(Path(tmp), set(args.only))
        fresh = sorted(Path(tmp).glob("*.episodes.csv"))
        differ = {p.name: _differences(args.compare / p.name, p) for p in fresh}
        differ = {name: why for name, why in differ.items() if why}
    print(f"{len(fresh) - len(differ)} of {len(fresh)} files identical with {args.compare} in every column both have")
    for name, why in differ.items():
        print(f"  differs: {name}: {'; '.join(why[:5])}{' ...' if len(why) > 5 else ''}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
