"""Study files (``react-cosim study STUDY.yaml``): scenarios x variants x planners x seeds. Pure.

```yaml
version: 1
name: rsu_range_highway
scenarios: [highway_truck_hides_rear_end_on_curve, "../scenarios/downtown_*.yaml"]
seeds: "0:50"
planners: [rule, vlm]        # built-in names, registered plug-ins' names, or plug-ins as module:factory
baseline: nominal
grid:                        # every combination is a variant (any --set path, a list of values)
  rsus.0.comm_range_m: [100, 300, 600]
variants:                    # or / and: explicit variants, each a mapping of --set paths to values
  - {channel.loss_p: 0.5}
```

Scenarios are packaged names, paths or globs (relative to the study file). The baseline runs once
per scenario, variant and seed; every planner of that variant is paired with it.
"""
from __future__ import annotations

import glob
import itertools
import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from react_cosim.scenario import packaged, plugins, yaml_io
from react_cosim.scenario.settings import planner_names
from react_cosim.world.seeds import parse_seed_range

STUDY_VERSION = 1
KEYS = {"version", "name", "description", "scenarios", "seeds", "planners", "baseline", "grid", "variants",
        "rsu_candidates", "rsu"}  # the last two: placement studies ('react-cosim place'; a plain study ignores them)
MAX_VARIANTS = 1000
MAX_EPISODES = 200_000  # scenarios x variants x (planners + baseline) x seeds, checked before anything is built
NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")  # a folder name, as a scenario's name (scenario.loader)


class StudyError(ValueError):
    """A study file is invalid (the message names the file and the field)."""


@dataclass(frozen=True)
class Variant:
    """One combination of overrides: ``name`` (``base`` without any) and ``(path, value)`` pairs."""

    name: str
    overrides: tuple[tuple[str, object], ...]

    def set_args(self) -> list[str]:
        """The overrides as ``--set`` arguments (values as JSON, which the YAML reader takes)."""
        return [f"{k}={json.dumps(v)}" for k, v in self.overrides]


@dataclass(frozen=True)
class Study:
    """A validated study: scenario files, seeds, planners compared, the baseline, the variants."""

    path: Path
    name: str
    description: str
    scenarios: tuple[Path, ...]
    seeds: range
    planners: tuple[str, ...]
    baseline: str | None
    variants: tuple[Variant, ...]
    placement: dict | None = None  # {"rsu_candidates": ..., "rsu": ...} of a placement study
    vlm_model: str | None = None  # the VLM model directory of every vlm planner ('study --vlm-model'); None: the scenarios'


def to_record(study: Study) -> str:
    """The study as run (after command-line overrides), as JSON for the database's provenance."""
    return json.dumps({"path": str(study.path), "name": study.name, "description": study.description,
                       "scenarios": [str(p) for p in study.scenarios],
                       "seeds": f"{study.seeds.start}:{study.seeds.stop}", "planners": list(study.planners),
                       "baseline": study.baseline, "variants": [[v.name, [list(o) for o in v.overrides]]
                                                                for v in study.variants],
                       **({"vlm_model": study.vlm_model} if study.vlm_model is not None else {})})


def from_record(text: str) -> Study:
    """The study recorded by ``to_record`` (a report reads the study as it ran, not its file today)."""
    d = json.loads(text)
    a, b = (int(x) for x in d["seeds"].split(":"))
    return Study(path=Path(d["path"]), name=d["name"], description=d["description"],
                 scenarios=tuple(Path(p) for p in d["scenarios"]), seeds=range(a, b), planners=tuple(d["planners"]),
                 baseline=d["baseline"], variants=tuple(Variant(n, tuple((k, v) for k, v in o))
                                                        for n, o in d["variants"]), vlm_model=d.get("vlm_model"))


@dataclass(frozen=True)
class Task:
    """One episode to run: scenario file, variant, planner, seed; ``baseline`` for the baseline's."""

    scenario: Path
    variant: Variant
    planner: str
    seed: int
    baseline: bool

    @property
    def key(self) -> tuple[str, str, str, int]:
        """What identifies the episode in the results (scenario file stem, variant, planner, seed)."""
        return (self.scenario.stem, self.variant.name, self.planner, self.seed)


_PATH_IN_NAME = re.compile(r"(^|,)([A-Za-z0-9_.]+[+-]?)=")


def label_maker(names) -> Callable[[str], str]:
    """A function that shortens variant names for tables and plot labels: each override path cut to
    its shortest dotted suffix that no other path of these variants ends with, so that labels stay
    distinct (``rsus.0.at.pos_m=300,rsus.0.comm_range_m=150`` -> ``pos_m=300,comm_range_m=150``;
    ``rsus.0.comm_range_m`` and ``rsus.1.comm_range_m`` keep ``0.`` and ``1.``)."""
    paths = {m.group(2) for n in names for m in _PATH_IN_NAME.finditer(n)}
    short = {}
    for p in paths:
        parts = p.split(".")
        for k in range(1, len(parts) + 1):
            suffix = ".".join(parts[-k:])
            if not any(q != p and (q == suffix or q.endswith("." + suffix)) for q in paths):
                break
        short[p] = suffix

    def label(name: str) -> str:
        return _PATH_IN_NAME.sub(lambda m: m.group(1) + short.get(m.group(2), m.group(2)) + "=", name)

    return label


def _fail(path: Path, field: str, what: str) -> StudyError:
    return StudyError(f"{path}: {field}: {what}")


def load(path: str | Path, *, scenarios: list[str] | None = None, planners: list[str] | None = None,
         seeds: str | None = None, vlm_model: str | None = None) -> Study:
    """Read and validate a study file (or a packaged study by name); the keyword arguments override
    its fields (command line); ``vlm_model``: the model directory of every vlm planner (made
    absolute here, '' for the shipped model)."""
    path = packaged.resolve_study(path)
    try:
        data = yaml_io.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise StudyError(f"{path}: {exc.strerror or exc}") from None
    except yaml_io.YamlError as exc:
        raise StudyError(f"{path}: {exc}") from None
    if not isinstance(data, dict):
        raise StudyError(f"{path}: expected a mapping at the top level")
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise _fail(path, unknown[0], f"unknown key (expected one of {', '.join(sorted(KEYS))})")
    if data.get("version") != STUDY_VERSION:
        raise _fail(path, "version", f"expected {STUDY_VERSION}, got {data.get('version')!r}")
    name = data.get("name")
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise _fail(path, "name", "expected a name usable as a folder name (letters, digits, '_', '.', '-'; at most "
                                  f"100, not starting with '.' or '-'), got {json.dumps(name)[:60]}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise _fail(path, "description", "expected text")
    files = _scenarios(path, scenarios if scenarios is not None else data.get("scenarios"))
    raw_seeds = seeds if seeds is not None else data.get("seeds")
    try:
        seed_range = parse_seed_range(str(raw_seeds)) if raw_seeds is not None else None
    except ValueError as exc:
        raise _fail(path, "seeds", str(exc)) from None
    if seed_range is None:
        raise _fail(path, "seeds", "required: a half-open range A:B")
    plan = planners if planners is not None else data.get("planners")
    known = planner_names()
    if not isinstance(plan, list) or not plan or not all(_planner(p, known) for p in plan):
        raise _fail(path, "planners", f"expected a non-empty list among {', '.join(known)} or plug-ins as "
                                      f"module:factory, got {json.dumps(plan)[:120]}")
    base = data.get("baseline")
    if base is not None and not _planner(base, known):
        raise _fail(path, "baseline", f"expected one of {', '.join(known)} or a plug-in as module:factory, got "
                                      f"{json.dumps(base)[:80]}")
    plan = [p for p in dict.fromkeys(plan) if p != base]
    if not plan:
        raise _fail(path, "planners", "every planner is the baseline; nothing to compare")
    _check_size(path, len(files), data.get("grid"), data.get("variants"), len(plan) + (base is not None),
                len(seed_range))
    placement = ({"rsu_candidates": data["rsu_candidates"], "rsu": data.get("rsu")}
                 if "rsu_candidates" in data else None)
    return Study(path=path, name=name, description=desc, scenarios=tuple(files), seeds=seed_range,
                 planners=tuple(plan), baseline=base, variants=tuple(_variants(path, data.get("grid"), data.get("variants"))),
                 placement=placement, vlm_model=str(Path(vlm_model).expanduser().resolve()) if vlm_model else vlm_model)


def _planner(name, known: tuple[str, ...]) -> bool:
    """Whether a study may name planner ``name``: a built-in or registered plug-in's name (``known``),
    or a plug-in's ``module:factory`` (a study file, unlike a scenario file, may name code to run)."""
    return isinstance(name, str) and (name in known or plugins.is_reference(name))


def _scenarios(path: Path, items) -> list[Path]:
    if isinstance(items, str):
        items = [items]
    if not isinstance(items, list) or not items or not all(isinstance(s, str) and s for s in items):
        raise _fail(path, "scenarios", "expected a non-empty list of scenario names, paths or globs")
    out: list[Path] = []
    for item in items:
        if any(ch in item for ch in "*?["):
            found = sorted(Path(p) for p in glob.glob(str(path.parent / item)))
            if not found:
                raise _fail(path, "scenarios", f"{item!r} matches no file (globs are relative to the study file)")
        else:
            rel = path.parent / item
            found = [rel if rel.is_file() else packaged.resolve(item)]
            if not found[0].is_file():
                raise _fail(path, "scenarios", f"{item!r}: no such scenario file or packaged scenario")
        out.extend(p.resolve() for p in found)
    return list(dict.fromkeys(out))


def _count_variants(grid, explicit) -> int:
    """How many variants the grid and the explicit list make (computed, not built; a malformed
    field counts 1 here and is refused by ``_variants``)."""
    n = 0
    if isinstance(grid, dict) and grid:
        n = 1
        for values in grid.values():
            n *= len(values) if isinstance(values, list) and values else 1
    if isinstance(explicit, list):
        n += len(explicit)
    return max(n, 1)


def _check_size(path: Path, scenarios: int, grid, explicit, planners: int, seeds: int) -> None:
    """Refuse a study of more than ``MAX_VARIANTS`` variants or ``MAX_EPISODES`` episodes before any
    variant or task is built (a grid of 7 axes of 10 values is 10 million variants)."""
    variants = _count_variants(grid, explicit)
    if variants > MAX_VARIANTS:
        raise _fail(path, "grid", f"{variants} variants; at most {MAX_VARIANTS}")
    episodes = scenarios * variants * planners * seeds
    if episodes > MAX_EPISODES:
        raise _fail(path, "seeds", f"{episodes} episodes ({scenarios} scenario(s) x {variants} variant(s) x {planners} "
                                   f"planner(s) with the baseline x {seeds} seeds); at most {MAX_EPISODES} in one "
                                   "study: use fewer seeds or variants, or split the study")


def _variants(path: Path, grid, explicit) -> list[Variant]:
    out: list[Variant] = []
    if grid is not None:
        if not isinstance(grid, dict) or not grid:
            raise _fail(path, "grid", "expected a mapping of override paths to lists of values")
        axes = []
        for k, values in grid.items():
            if not isinstance(k, str) or not k or not isinstance(values, list) or not values:
                raise _fail(path, f"grid.{k}", "expected a non-empty list of values")
            axes.append([(k, v) for v in values])
        for combo in itertools.product(*axes):
            out.append(Variant(",".join(f"{k}={json.dumps(v)}" for k, v in combo), tuple(combo)))
    if explicit is not None:
        if not isinstance(explicit, list) or not all(isinstance(v, dict) and v for v in explicit):
            raise _fail(path, "variants", "expected a list of non-empty mappings of override paths to values")
        for v in explicit:
            combo = tuple(v.items())  # in the file's order: list appends and removals depend on it
            out.append(Variant(",".join(f"{k}={json.dumps(x)}" for k, x in combo), combo))
    if len(out) > MAX_VARIANTS:
        raise _fail(path, "grid", f"{len(out)} variants; at most {MAX_VARIANTS}")
    if len({v.name for v in out}) != len(out):
        raise _fail(path, "variants", "two variants have the same overrides")
    return out or [Variant("base", ())]


def check_variants(study: Study) -> None:
    """Load every scenario with every variant's overrides (before anything runs): StudyError naming
    the scenario, the variant and the scenario loader's message for the first that fails."""
    from react_cosim.scenario import ScenarioError  # noqa: PLC0415
    from react_cosim.scenario import load as load_scenario  # noqa: PLC0415

    stems: dict[str, Path] = {}
    for sc in study.scenarios:
        if sc.stem in stems:
            raise _fail(study.path, "scenarios", f"{sc} and {stems[sc.stem]} have the same name; rename one")
        stems[sc.stem] = sc
        for v in study.variants:
            try:
                load_scenario(sc, v.set_args())
            except ScenarioError as exc:
                raise StudyError(f"{study.path}: variant {v.name} does not apply to {sc.name}: {exc}") from None


def tasks(study: Study) -> list[Task]:
    """Every episode of the study: per scenario and variant, the baseline's seeds, then each planner's."""
    out: list[Task] = []
    for sc in study.scenarios:
        for v in study.variants:
            if study.baseline:
                out.extend(Task(sc, v, study.baseline, s, True) for s in study.seeds)
            for p in study.planners:
                out.extend(Task(sc, v, p, s, False) for s in study.seeds)
    return out
