"""``react-cosim dataset``: build a chain-of-thought SFT data set from the closed loop. No torch.

Each scenario runs on the given seeds with a reference planner (``rule`` by default); its egos
record every ``every_steps``-th REACT query (see ``vehicle.recorder``): several frames around each
hazard encounter per episode, as the paper augments. With ``label`` set, ``planner`` (e.g. ``vlm``)
drives and the ``label`` planner answers every recorded frame: the states a learned planner
really visits, with the reference's answers (DAgger-style data aggregation). The result under
``out``::

    dataset.json     manifest: format version, scenarios, seeds, split, counts
    train.jsonl      samples of the training seeds
    val.jsonl        samples of the validation seeds (never in train.jsonl)
    bev/*.png        the BEV pairs (64x64 RGB, ``_t0`` now, ``_t1`` dt ago)
    runs/<scenario>/ the runs' episodes.csv and summary.json

The split is by seed: ``val_every``-th seeds (seed % val_every == 0) go to validation.
Only seeds of ``TRAINING_SEED_MIN`` (100000) and above may be trained on: ``training_provenance``
refuses a set with any lower seed (those are the evaluation seeds).
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from react_cosim.scenario.settings import RecordSettings
from react_cosim.world.seeds import TRAINING_SEED_MIN, evaluation_seeds, parse_seed_range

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
    from react_cosim import runner  # noqa: PLC0415

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    label = label or planner
    for sc in scenarios:
        summary = runner.run(sc, seeds, out / "runs" / sc.name, planner=planner, in_process=in_process, quiet=quiet,
                             vlm=vlm, record=RecordSettings(dir=str(out.resolve()), every_steps=every_steps, label=label))
        runs[sc.name] = {"episodes": summary["episodes"], "ego_collisions": summary["ego_collisions"],
                         "planner_calls": summary["planner_calls"]}
    counts = merge(out, val_every)
    driver = {}
    if planner == "vlm":  # the driving model's own training record, so a card can show the whole lineage
        from vehicle.vlm.paths import resolve_model_dir  # noqa: PLC0415
        model_dir = resolve_model_dir((vlm or {}).get("model", ""))
        rec = model_dir / "training_data.json"
        driver = {"driving_vlm": {**(vlm or {}), "model_dir": str(model_dir), "training_data": json.loads(rec.read_text(encoding="utf-8"))
                                  if rec.is_file() else "unknown (no training_data.json)"}}
    manifest = {"format_version": FORMAT_VERSION, "reference_planner": label, "driving_planner": planner,
                **driver, "scenarios": [s.name for s in scenarios],
                "seeds": f"{seeds.start}:{seeds.stop}", "val_every": val_every,
                "val_seeds": [s for s in seeds if split_of(s, val_every) == "val"], "every_steps": every_steps,
                "samples": counts, "runs": runs}
    (out / "dataset.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return manifest


def merge(out: Path, val_every: int) -> dict:
    """parts/*.jsonl -> train.jsonl / val.jsonl (sorted, so the files are deterministic)."""
    rows = {"train": [], "val": []}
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


def evaluation_lineage(record: dict) -> list[str]:
    """The seed ranges below ``TRAINING_SEED_MIN`` anywhere in a ``training_data.json`` record: its
    data sets, the records of the models that drove them and of a base model, recursively."""
    bad = []
    for ds in record.get("data_sets", []):
        try:
            seeds = parse_seed_range(str(ds.get("seeds", "")))
        except ValueError:
            bad.append(str(ds.get("seeds")))
            continue
        if evaluation_seeds(seeds[:1]):
            bad.append(ds["seeds"])
        driver = (ds.get("driving_vlm") or {}).get("training_data")
        if isinstance(driver, dict):
            bad += evaluation_lineage(driver)
    base = (record.get("base") or {}).get("training_data")
    if isinstance(base, dict):
        bad += evaluation_lineage(base)
    return bad


def _network_name(path: str) -> str:
    """A network file as the model card names it: relative to the project's ``sumo_networks/``
    when it lies there (``downtown/downtown.net.xml``), else the path as recorded."""
    parts = Path(path).parts
    return "/".join(parts[parts.index("sumo_networks") + 1:]) if "sumo_networks" in parts else str(path)


def training_provenance(data_dir: Path) -> dict:
    """What a model trained on the set ``data_dir`` was trained on: its scenarios, their networks
    (from ``runs/<scenario>/run.json``), seeds, validation seeds, the driving and reference planners
    and the sample counts. Raises ValueError naming the file and field when the set holds an
    evaluation seed (below ``TRAINING_SEED_MIN``), in its manifest or in any sample."""
    data_dir = Path(data_dir)
    man_path = data_dir / "dataset.json"
    if not man_path.is_file():
        raise FileNotFoundError(f"{data_dir}: not a data set (no dataset.json); build one with react-cosim dataset")
    man = json.loads(man_path.read_text(encoding="utf-8"))
    try:
        seeds = parse_seed_range(str(man.get("seeds", "")))
    except ValueError as exc:
        raise ValueError(f"{man_path}: field 'seeds': {exc}") from None
    sample_seeds = {int(rec["seed"]) for split in ("train", "val") for rec in load_samples(data_dir, split)}
    low = evaluation_seeds(list(seeds[:1]) + sorted(sample_seeds))
    if low:
        raise ValueError(f"{man_path}: field 'seeds' is {man.get('seeds')} and the samples hold seeds "
                         f"{', '.join(map(str, low[:5]))}{' ...' if len(low) > 5 else ''}: seeds below "
                         f"{TRAINING_SEED_MIN} are evaluation seeds; expected a set built with --seeds "
                         f"{TRAINING_SEED_MIN}:... or higher (react-cosim dataset)")
    driver_rec = (man.get("driving_vlm") or {}).get("training_data")
    bad = evaluation_lineage(driver_rec) if isinstance(driver_rec, dict) else []
    if bad:
        raise ValueError(f"{man_path}: field 'driving_vlm.training_data': the model that drove this set was trained "
                         f"on seeds {', '.join(bad)}, below {TRAINING_SEED_MIN} (evaluation seeds); expected a "
                         f"driving model trained on seeds {TRAINING_SEED_MIN} and above")
    networks = {}
    for name in man.get("scenarios", []):
        run_json = data_dir / "runs" / name / "run.json"
        try:
            net = json.loads(run_json.read_text(encoding="utf-8"))["resolved"]["scenario"]["network"]
        except (OSError, ValueError, KeyError, TypeError):
            raise ValueError(f"{run_json}: missing or without 'resolved.scenario.network' (the set is incomplete)") from None
        networks[name] = _network_name(net)
    return {"data": str(data_dir), "scenarios": list(man.get("scenarios", [])), "networks": networks,
            "seeds": man["seeds"], "val_seeds": man.get("val_seeds", []),
            "driving_planner": man.get("driving_planner"), "reference_planner": man.get("reference_planner"),
            **({"driving_vlm": man["driving_vlm"]} if man.get("driving_vlm") else {}),
            "samples": man.get("samples", {})}
