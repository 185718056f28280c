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
         "buildings": "buildings file", "models": "VLM model weights",
         "plugins": "planner plug-ins (their versions)"}  # as the refusal names them


def study_inputs(study: spec.Study) -> dict[str, dict[str, str]]:
    """Per ``"<scenario file stem> [<variant>]"``: SHA-256 of what its episodes depend on besides
    seed and planner: the resolved scenario (after the variant's overrides, as the ``variants``
    table records it), the bytes of its network and buildings files, and the weights of the VLM
    models its planners use and the versions of its planner plug-ins ("" where there is none)."""
    from react_cosim.scenario import load  # noqa: PLC0415

    out = {}
    for path in study.scenarios:
        for v in study.variants:
            sc = load(path, v.set_args())
            out[f"{path.stem} [{v.name}]"] = {
                "scenario": sha256_text(_resolved_json(sc)),
                "network": provenance.file_sha256(str(sc.network)),
                "buildings": provenance.file_sha256(str(sc.buildings)) if sc.buildings else "",
                "models": _models_digest(sc, (*study.planners, study.baseline), study.vlm_model),
                "plugins": _plugins_digest(sc, (*study.planners, study.baseline))}
    return out


def sha256_text(text: str) -> str:
    """Hex SHA-256 of a text (UTF-8)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _resolved_json(sc) -> str:
    """The resolved scenario as the worker records it in the ``variants`` table (JSON, sorted keys)."""
    resolved = provenance.identity(sc, {}, True, {})["resolved"]["scenario"]
    return json.dumps(resolved, sort_keys=True, default=str)


def _models_digest(sc, planners, vlm_model: str | None = None) -> str:
    """SHA-256 over the model weights of the VLM planners among ``planners`` ("" without one), as
    the workers' configurations hash them (``orchestrate.compose.configure``); ``vlm_model``: the
    study's VLM model (``study --vlm-model``)."""
    if "vlm" not in planners:
        return ""
    from react_cosim.orchestrate.compose import configure  # noqa: PLC0415
    from react_cosim.study.worker import task_vlm  # noqa: PLC0415

    try:
        hashes = configure(sc, "vlm", vlm=task_vlm(vlm_model, "vlm")).identity["resolved"]["models"]
    except Exception as exc:  # a model that cannot be found: its episodes report it; compare what was said
        hashes = {"unavailable": type(exc).__name__}
    return sha256_text(json.dumps(hashes, sort_keys=True))


def _plugins_digest(sc, planners) -> str:
    """SHA-256 over the versions of the planner plug-ins among ``planners`` ("" without one), as the
    workers' configurations record them (``orchestrate.compose.plugin_versions``)."""
    from react_cosim.orchestrate.compose import configure  # noqa: PLC0415
    from react_cosim.scenario.settings import is_plugin  # noqa: PLC0415

    versions: dict = {}
    for p in sorted({p for p in planners if p and is_plugin(p)}):
        try:
            versions.update(configure(sc, p).identity["resolved"]["models"])
        except Exception as exc:  # a plug-in that cannot be loaded: its episodes report it; compare what was said
            versions[f"unavailable {p}"] = type(exc).__name__
    return sha256_text(json.dumps(versions, sort_keys=True)) if versions else ""
