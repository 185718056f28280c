"""What a model was trained on, and the rule that it never saw an evaluation seed. No torch.

Seeds below ``TRAINING_SEED_MIN`` (100000) are evaluation seeds. ``training_provenance`` reads a
data set folder of ``react-cosim dataset`` and refuses it when it holds such a seed (in
``dataset.json`` or in any sample) or when the model that drove it was trained on one; the
record it returns (scenarios, networks, seeds, planners, counts) is what ``train`` writes into
``training_data.json`` of the model folder and what a model card quotes.

A model folder's record (``model_record``) is its ``training_data.json``. A folder made by
``react-cosim train`` without one (trained before seeds were recorded) has an unknown lineage and
is refused wherever a lineage is checked; a model from elsewhere (no ``train_config.json``, e.g.
a Hugging Face download) never saw this project's seeds and is recorded as such.
"""
from __future__ import annotations

import json
from pathlib import Path

from react_cosim.world.seeds import TRAINING_SEED_MIN, parse_seed_range

UNRECORDED = "unknown: trained by react-cosim train before seeds were recorded (no training_data.json)"
FOREIGN = "none of this project's data: not trained by react-cosim train (no train_config.json)"


def read_json(path: Path) -> object:
    """The JSON document in ``path``; ValueError naming the file when it cannot be read or parsed."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None


def model_record(model_dir: Path) -> dict | str:
    """The training record of a model folder: its ``training_data.json`` (checked for shape), or
    ``UNRECORDED`` / ``FOREIGN`` when it has none (see the module docstring)."""
    model_dir = Path(model_dir)
    path = model_dir / "training_data.json"
    if not path.is_file():
        return UNRECORDED if (model_dir / "train_config.json").is_file() else FOREIGN
    rec = read_json(path)
    evaluation_lineage(rec, str(path))  # raises on a malformed record
    assert isinstance(rec, (dict, str))  # evaluation_lineage refuses anything but a record or a marker
    return rec


def evaluation_lineage(record: object, where: str) -> list[str]:
    """The seed ranges below ``TRAINING_SEED_MIN`` anywhere in a training record: its data sets,
    the records of the models that drove them and of a base model, recursively. ``where`` names
    the record in errors. An unrecorded lineage counts as one bad entry; ValueError when the
    record is not of the form ``train`` writes."""
    if record == FOREIGN:
        return []
    if record == UNRECORDED:
        return ["unknown"]
    if not isinstance(record, dict) or not isinstance(record.get("data_sets"), list) or not record["data_sets"]:
        raise ValueError(f"{where}: expected a training record with a non-empty list 'data_sets'")
    bad = []
    for i, ds in enumerate(record["data_sets"]):
        if not isinstance(ds, dict) or not isinstance(ds.get("seeds"), str):
            raise ValueError(f"{where}: field 'data_sets[{i}].seeds': expected a seed range 'A:B'")
        try:
            seeds = parse_seed_range(ds["seeds"])
        except ValueError as exc:
            raise ValueError(f"{where}: field 'data_sets[{i}].seeds': {exc}") from None
        if seeds.start < TRAINING_SEED_MIN:
            bad.append(ds["seeds"])
        driver = ds.get("driving_vlm")
        if isinstance(driver, dict) and "training_data" in driver:
            bad += evaluation_lineage(driver["training_data"], f"{where} (data_sets[{i}].driving_vlm)")
    base = record.get("base")
    if isinstance(base, dict) and "training_data" in base:
        bad += evaluation_lineage(base["training_data"], f"{where} (base)")
    return bad


def check_model(record: dict | str, where: str, role: str) -> None:
    """ValueError naming ``where`` when a model's record (``model_record``) shows evaluation seeds
    or an unknown lineage; ``role`` says which model it is ('the base model', ...)."""
    bad = evaluation_lineage(record, where)
    if bad == ["unknown"]:
        raise ValueError(f"{where}: {role} has no training_data.json although react-cosim train made it, so its "
                         f"seeds are unknown; expected a model trained (and recorded) on seeds "
                         f"{TRAINING_SEED_MIN} and above")
    if bad:
        raise ValueError(f"{where}: {role} was trained on seeds {', '.join(bad)}, below {TRAINING_SEED_MIN} "
                         f"(evaluation seeds); expected a model trained on seeds {TRAINING_SEED_MIN} and above")


def _network_name(path: str) -> str:
    """A network file as the model card names it: relative to the project's ``sumo_networks/``
    when it lies there (``downtown/downtown.net.xml``), else the path as recorded."""
    parts = Path(path).parts
    return "/".join(parts[parts.index("sumo_networks") + 1:]) if "sumo_networks" in parts else str(path)


def _sample_seeds(data_dir: Path) -> list[tuple[str, int, int]]:
    """(file, line, seed) of every sample below ``TRAINING_SEED_MIN``; ValueError for a sample
    without an integer seed."""
    low = []
    for split in ("train", "val"):
        path = data_dir / f"{split}.jsonl"
        if not path.is_file():
            raise ValueError(f"{path} is missing (not a complete data set)")
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if not line.strip():
                continue
            try:
                seed = json.loads(line).get("seed")
            except (json.JSONDecodeError, AttributeError):
                raise ValueError(f"{path}:{i}: not a JSON object") from None
            if not isinstance(seed, int) or isinstance(seed, bool):
                raise ValueError(f"{path}:{i}: field 'seed' is {seed!r}; expected an integer")
            if seed < TRAINING_SEED_MIN:
                low.append((path.name, i, seed))
    return low


def training_provenance(data_dir: Path) -> dict:
    """What a model trained on the set ``data_dir`` is trained on (see the module docstring);
    ValueError naming the file and field when the set may not be trained on or is malformed."""
    data_dir = Path(data_dir)
    man_path = data_dir / "dataset.json"
    if not man_path.is_file():
        raise FileNotFoundError(f"{data_dir}: not a data set (no dataset.json); build one with react-cosim dataset")
    man = read_json(man_path)
    if not isinstance(man, dict):
        raise ValueError(f"{man_path}: expected a JSON object (the manifest react-cosim dataset writes)")
    try:
        seeds = parse_seed_range(str(man.get("seeds", "")))
    except ValueError as exc:
        raise ValueError(f"{man_path}: field 'seeds': {exc}") from None
    if seeds.start < TRAINING_SEED_MIN:
        raise ValueError(f"{man_path}: field 'seeds' is {man['seeds']}: seeds below {TRAINING_SEED_MIN} are "
                         f"evaluation seeds; expected a set built with --seeds {TRAINING_SEED_MIN}:... or higher")
    low = _sample_seeds(data_dir)
    if low:
        name, line, seed = low[0]
        raise ValueError(f"{data_dir / name}:{line}: field 'seed' is {seed} ({len(low)} samples below "
                         f"{TRAINING_SEED_MIN}, evaluation seeds) although dataset.json says {man['seeds']}; "
                         f"expected only seeds {TRAINING_SEED_MIN} and above")
    driver = man.get("driving_vlm")
    if man.get("driving_planner") == "vlm":
        if not isinstance(driver, dict) or "training_data" not in driver:
            raise ValueError(f"{man_path}: field 'driving_vlm.training_data' is missing: a model drove this set and "
                             f"its seeds are unknown; expected a set built by this version of react-cosim dataset")
        check_model(driver["training_data"], f"{man_path}: field 'driving_vlm.training_data'", "the model that drove this set")
    names = man.get("scenarios")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{man_path}: field 'scenarios': expected a non-empty list of scenario names")
    networks = {}
    for name in names:
        run_json = data_dir / "runs" / name / "run.json"
        net = read_json(run_json)
        for key in ("resolved", "scenario", "network"):
            net = net.get(key) if isinstance(net, dict) else None
        if not isinstance(net, str):
            raise ValueError(f"{run_json}: field 'resolved.scenario.network': expected the network file's path")
        networks[name] = _network_name(net)
    return {"data": str(data_dir), "scenarios": names, "networks": networks, "seeds": man["seeds"],
            "val_seeds": man.get("val_seeds", []), "driving_planner": man.get("driving_planner"),
            "reference_planner": man.get("reference_planner"), **({"driving_vlm": driver} if driver else {}),
            "samples": man.get("samples", {})}
