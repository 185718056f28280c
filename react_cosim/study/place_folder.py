"""The record of a placement folder (``place_run.json``): what it was made with, and the claim that
refuses a folder made otherwise before anything runs (``study.place``).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from react_cosim.study import spec
from react_cosim.study.place_candidates import Candidate

MANIFEST = "place_run.json"


def write_json(path: Path, data: Any) -> None:
    """JSON with a trailing newline."""
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


def manifest(study: spec.Study, planner: str, cands: list[Candidate]) -> dict:
    """What a placement folder was made with, whatever the budget: the study as run (seeds included),
    the planner judged, the candidates and the digest of each scenario's inputs. A folder is resumed
    or extended to a larger budget only with the same manifest."""
    from react_cosim.study.worker import inputs_digest  # noqa: PLC0415

    return {"scenarios": [str(p) for p in study.scenarios], "seeds": f"{study.seeds.start}:{study.seeds.stop}",
            "baseline": study.baseline, "planner": planner, "candidates": [c.entry() for c in cands],
            "inputs": {str(p): inputs_digest(p) for p in study.scenarios}}


def claim_folder(out: Path, wanted: dict) -> None:
    """Use ``out`` for a placement with this ``manifest``: a new or empty folder, or one made with the
    same manifest (any budget: its episodes are reused). Anything else is refused before anything
    runs, with a StudyError naming what differs; nothing in the folder is changed then."""
    out = Path(out)
    path = out / MANIFEST
    if path.is_file():
        try:
            have = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise spec.StudyError(f"{path}: unreadable ({exc}); use another --out") from None
        differ = _differences(have, wanted) if have != wanted else []
        if differ == ["seeds"] and _only_baseline_ran(out):
            write_json(path, wanted)  # refused for want of baseline collisions: more seeds reuse the baseline's
        elif differ:
            raise spec.StudyError(f"{out}: made by 'place' with other {', '.join(differ)} (only --budget may change "
                                  "on the same --out, and a larger one reuses its episodes); use another --out")
        return
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise spec.StudyError(f"{out}: exists and is not a folder of 'place' (no {MANIFEST}); use another --out")
    out.mkdir(parents=True, exist_ok=True)
    write_json(path, wanted)


def _only_baseline_ran(out: Path) -> bool:
    """Whether ``out`` holds nothing but its record and the shared baseline's folder (a placement
    refused for want of baseline collisions)."""
    return all(p.name in (MANIFEST, "baseline") for p in Path(out).iterdir())


def _differences(have: dict, wanted: dict) -> list[str]:
    """The manifest fields whose values differ (the inputs' digests as the files they cover)."""
    names = {"inputs": "scenario, network or buildings files", "candidates": "candidates (rsu_candidates, rsu)"}
    return [names.get(k, k) for k in sorted(set(have) | set(wanted)) if have.get(k) != wanted.get(k)] or ["settings"]
