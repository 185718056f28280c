"""What a study's episodes depend on besides seed and planner, per scenario file and variant, as
digests: ``--resume`` compares them with those the database recorded and refuses a study whose
scenario (after the variant's overrides), network, buildings, VLM weights or planner plug-in
(its distribution's version, or its module's) changed meanwhile."""
from __future__ import annotations

import hashlib
import json

from react_cosim.report import provenance
from react_cosim.study import spec

NAMES = {"scenario": "scenario (after the variant's overrides)", "network": "network file",
         "buildings": "buildings file", "models": "VLM model weights or planner plug-ins"}  # as the refusal names them


def study_inputs(study: spec.Study) -> dict[str, dict[str, str]]:
    """Per ``"<scenario file stem> [<variant>]"``: SHA-256 of what its episodes depend on besides
    seed and planner: the resolved scenario (after the variant's overrides, as the ``variants``
    table records it), the bytes of its network and buildings files, and the weights of the VLM
    models its planners use ("" where there is none)."""
    from react_cosim.scenario import load  # noqa: PLC0415

    out = {}
    for path in study.scenarios:
        for v in study.variants:
            sc = load(path, v.set_args())
            out[f"{path.stem} [{v.name}]"] = {
                "scenario": sha256_text(_resolved_json(sc)),
                "network": provenance.file_sha256(str(sc.network)),
                "buildings": provenance.file_sha256(str(sc.buildings)) if sc.buildings else "",
                "models": _models_digest(sc, (*study.planners, study.baseline), study.vlm_model)}
    return out


def sha256_text(text: str) -> str:
    """Hex SHA-256 of a text (UTF-8)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _resolved_json(sc) -> str:
    """The resolved scenario as the worker records it in the ``variants`` table (JSON, sorted keys)."""
    resolved = provenance.identity(sc, {}, True, {})["resolved"]["scenario"]
    return json.dumps(resolved, sort_keys=True, default=str)


def _models_digest(sc, planners, vlm_model: str | None = None) -> str:
    """SHA-256 over the model weights of the VLM planners among ``planners`` and the versions of its
    plug-ins ("" without either), as the workers' configurations hash them
    (``orchestrate.compose.configure``); ``vlm_model``: the study's VLM model (``study --vlm-model``)."""
    from react_cosim.scenario.settings import is_plugin  # noqa: PLC0415

    hashes: dict = {}
    if "vlm" in planners:
        hashes.update(_models_of(sc, "vlm", vlm_model))
    for p in sorted({p for p in planners if p and is_plugin(p)}):
        hashes.update(_models_of(sc, p, vlm_model))
    return sha256_text(json.dumps(hashes, sort_keys=True)) if hashes else ""


def _models_of(sc, planner: str, vlm_model: str | None) -> dict:
    """The ``models`` of the identity of ``planner`` on scenario ``sc`` (VLM weights, plug-in versions)."""
    from react_cosim.orchestrate.compose import configure  # noqa: PLC0415
    from react_cosim.study.worker import task_vlm  # noqa: PLC0415

    try:
        return dict(configure(sc, planner, vlm=task_vlm(vlm_model, planner)).identity["resolved"]["models"])
    except Exception as exc:  # a model that cannot be found: its episodes report it; compare what was said
        return {f"unavailable {planner}" if planner != "vlm" else "unavailable": type(exc).__name__}
