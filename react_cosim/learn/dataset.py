"""``react-cosim dataset``: build a chain-of-thought SFT data set from the closed loop. No torch.

Each scenario runs on the given seeds with a reference planner (``rule`` by default); its egos
record every ``every_steps``-th REACT query (see ``react_cosim.vehicle.recorder``): several frames around each
hazard encounter per episode, as the paper augments. With ``label`` set, ``planner`` (e.g. ``vlm``)
drives and the ``label`` planner answers every recorded frame: the states a learned planner
really visits, with the reference's answers (DAgger-style data aggregation). The result under
``out``::

    dataset.json     manifest: format version, scenarios, seeds, split, counts
    train.jsonl      samples of the training seeds
    val.jsonl        samples of the validation seeds (never in train.jsonl)
    bev/*.png        the BEV pairs (64x64 RGB, ``_t0`` now, ``_t1`` dt ago)
    runs/<scenario>/ the runs' episodes.csv, summary.json and run.json (the resolved scenario)

The split is by seed: ``val_every``-th seeds (seed % val_every == 0) go to validation.
Only seeds of 100000 and above may be trained on: ``lineage.training_provenance`` refuses a set
with any lower seed (those are the evaluation seeds).
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from react_cosim.scenario.settings import RecordSettings

FORMAT_VERSION = 1


def split_of(seed: int, val_every: int) -> str:
    """The split of a seed: ``"val"`` when ``val_every`` > 0 divides it, else ``"train"``."""
    return "val" if val_every > 0 and seed % val_every == 0 else "train"


def build(scenarios: list, seeds: range, out: Path, *, every_steps: int = 3, val_every: int = 5,
          planner: str = "rule", label: str | None = None, vlm: dict | None = None, in_process: bool = True,
          quiet: bool = False) -> dict:
    """Run and record; return the manifest. ``scenarios``: loaded Scenario objects; ``planner``
    drives; ``label`` (default: ``planner``) gives the recorded answers; ``vlm``: options of a
    driving VLM planner."""
    from react_cosim.orchestrate.options import IN_PROCESS, RunOptions, Topology  # noqa: PLC0415
    from react_cosim.orchestrate.run import run  # noqa: PLC0415

    out = Path(out)
    driver = {}
    if planner == "vlm":  # the driving model's own training record (read first: a bad one fails at once)
        from react_cosim.learn.lineage import model_record  # noqa: PLC0415
        from react_cosim.vehicle.vlm.paths import resolve_model_dir  # noqa: PLC0415
        model_dir = resolve_model_dir((vlm or {}).get("model", ""))
        driver = {"driving_vlm": {**(vlm or {}), "model_dir": str(model_dir), "training_data": model_record(model_dir)}}
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    label = label or planner
    for sc in scenarios:
        summary = run(RunOptions(sc, seeds, out / "runs" / sc.name, planner=planner, vlm=vlm, quiet=quiet,
                                 record=RecordSettings(dir=str(out.resolve()), every_steps=every_steps, label=label),
                                 topology=IN_PROCESS if in_process else Topology()))
        runs[sc.name] = {"episodes": summary["episodes"], "ego_collisions": summary["ego_collisions"],
                         "planner_calls": summary["planner_calls"]}
    counts = merge(out, val_every)
    manifest = {"format_version": FORMAT_VERSION, "reference_planner": label, "driving_planner": planner,
                **driver, "scenarios": [s.name for s in scenarios],
                "seeds": f"{seeds.start}:{seeds.stop}", "val_every": val_every,
                "val_seeds": [s for s in seeds if split_of(s, val_every) == "val"], "every_steps": every_steps,
                "samples": counts, "runs": runs}
    (out / "dataset.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return manifest


def merge(out: Path, val_every: int) -> dict:
    """parts/*.jsonl -> train.jsonl / val.jsonl (sorted, so the files are deterministic)."""
    rows: dict[str, list[str]] = {"train": [], "val": []}
    for part in sorted((out / "parts").glob("*.jsonl")):
        for line in part.read_text(encoding="utf-8").splitlines():
            if line.strip():
                rec = json.loads(line)
                rows[split_of(int(rec["seed"]), val_every)].append(line)
    for split, lines in rows.items():
        lines.sort(key=lambda ln: json.loads(ln)["id"])
        (out / f"{split}.jsonl").write_text("".join(ln + "\n" for ln in lines), encoding="utf-8")
    shutil.rmtree(out / "parts", ignore_errors=True)
    return {k: len(v) for k, v in rows.items()}


def load_samples(data_dir: Path, split: str) -> list[dict]:
    """Samples of one split, with a clear error for a folder that is not a data set."""
    data_dir = Path(data_dir)
    man = data_dir / "dataset.json"
    if not man.is_file():
        raise FileNotFoundError(f"{data_dir}: not a data set (no dataset.json); build one with react-cosim dataset")
    version = json.loads(man.read_text(encoding="utf-8")).get("format_version")
    if version != FORMAT_VERSION:
        raise ValueError(f"{man}: format_version {version!r}, expected {FORMAT_VERSION}")
    path = data_dir / f"{split}.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing")
    out = []
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}:{i}: not JSON ({exc.msg})") from None
        for key in ("id", "seed", "prompt_compact", "prompt_full", "target", "residuals", "bev"):
            if key not in rec:
                raise ValueError(f"{path}:{i}: sample lacks '{key}'")
        out.append(rec)
    return out
