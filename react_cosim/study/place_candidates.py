"""The candidates of a placement study (``rsu_candidates`` and ``rsu``, see ``study.place``): where
an RSU may stand and the settings it gets, and the coverage-only rule that ranks them by the road
length they cover. Pure but for the network files it reads.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from react_cosim.scenario import fields
from react_cosim.scenario.model import At, Rsu
from react_cosim.study import spec
from react_cosim.world import geometry, network

SAMPLE_M = 5.0
MAX_CANDIDATES = 200


@dataclass(frozen=True)
class Candidate:
    """A place an RSU may stand: ``name`` (c00, c01, ...), edge, position along it (m), its map
    position (m) and the RSU settings it gets."""

    name: str
    edge: str
    pos_m: float
    x_m: float
    y_m: float
    rsu: dict[str, Any]

    def entry(self) -> dict[str, Any]:
        """The ``rsus`` entry of this candidate."""
        settings = {k: v for k, v in self.rsu.items() if k != "offset_m"}
        return {"id": f"rsu_{self.name}", "at": {"edge": self.edge, "pos_m": round(self.pos_m, 1),
                                                 "offset_m": self.rsu.get("offset_m", RSU_DEFAULTS["offset_m"])}, **settings}


RSU_DEFAULTS = {"sensing_radius_m": fields.default(Rsu, "sensing_radius_m"),
                "comm_range_m": fields.default(Rsu, "comm_range_m"), "height_m": fields.default(Rsu, "height_m"),
                "offset_m": fields.default(At, "offset_m")}
"""A candidate's ranges and height (m) and its offset from the road (m, ``at.offset_m``) when neither the
scenario's first RSU nor the study's ``rsu:`` gives them: the scenario schema's defaults
(``model.Rsu``, ``model.At``), so a candidate is the RSU a scenario file would get."""
RSU_KEYS = (set(fields.specs(Rsu)) - {"id", "station_id", "key_file"}) | {"offset_m"}
"""The RSU keys a candidate inherits and a study's ``rsu:`` may give (an ``rsus`` entry's, but its
id, station id and key file, plus ``offset_m``)."""


def _fail(path: Path, field: str, what: str) -> spec.StudyError:
    return spec.StudyError(f"{path}: {field}: {what}")


def rsu_template(scenario_file: Path) -> dict[str, Any]:
    """The settings of the scenario's first RSU (as written in its file: ranges, height, detection,
    timing, the offset from the road), which the candidates inherit; {} without one."""
    from react_cosim.scenario import yaml_io  # noqa: PLC0415

    data = yaml_io.loads(Path(scenario_file).read_text(encoding="utf-8"))
    units = data.get("rsus") if isinstance(data, dict) else None
    if not units or not isinstance(units[0], dict):
        return {}
    first = units[0]
    out = {k: v for k, v in first.items() if k in RSU_KEYS}
    if isinstance(first.get("at"), dict) and "offset_m" in first["at"]:
        out["offset_m"] = first["at"]["offset_m"]
    return out


def candidates(study_path: Path, raw: dict[str, Any], rsu_raw: dict[str, Any] | None, net_file: Path, ego_route: list[str],
               template: dict[str, Any] | None = None) -> list[Candidate]:
    """The candidates of a placement study's ``rsu_candidates`` on ``net_file`` (StudyError naming
    the field when invalid). Their settings: ``RSU_DEFAULTS``, then ``template`` (the scenario's
    first RSU), then the study's ``rsu:``."""
    if not isinstance(raw, dict) or not raw or set(raw) - {"every_m", "edges", "junctions", "list"}:
        raise _fail(study_path, "rsu_candidates", "expected a mapping with every_m (and edges), junctions or list")
    rsu = dict(RSU_DEFAULTS) | (template or {})
    if rsu_raw is not None:
        if not isinstance(rsu_raw, dict) or set(rsu_raw) - RSU_KEYS:
            raise _fail(study_path, "rsu", f"expected a mapping of {', '.join(sorted(RSU_KEYS))}")
        rsu.update(rsu_raw)
    net = network.load(str(net_file))
    lanes = {ln.lane_id: ln for ln in network.lanes(str(net_file))}
    places: list[tuple[str, float]] = []
    edges = raw.get("edges", ego_route)
    if not isinstance(edges, list) or not all(isinstance(e, str) and e in net.edges for e in edges):
        raise _fail(study_path, "rsu_candidates.edges", "expected a list of edges of the scenario's network")
    if "every_m" in raw:
        step = raw["every_m"]
        if isinstance(step, bool) or not isinstance(step, (int, float)) or step < 10:
            raise _fail(study_path, "rsu_candidates.every_m", "expected a number of metres, at least 10")
        for e in edges:
            length = net.edges[e].length_m
            places += [(e, float(p)) for p in np.arange(min(step / 2, length / 2), length, step)]
    if raw.get("junctions"):
        places += [(e, max(0.0, net.edges[e].length_m - 1.0)) for e in edges]
    for i, item in enumerate(raw.get("list", []) or []):
        if not isinstance(item, dict) or item.get("edge") not in net.edges or not isinstance(item.get("pos_m"), (int, float)):
            raise _fail(study_path, f"rsu_candidates.list[{i}]", "expected {edge: an edge of the network, pos_m: metres}")
        places.append((item["edge"], float(item["pos_m"])))
    if not places:
        raise _fail(study_path, "rsu_candidates", "gives no candidate")
    if len(places) > MAX_CANDIDATES:
        raise _fail(study_path, "rsu_candidates", f"{len(places)} candidates; at most {MAX_CANDIDATES}")
    out = []
    for k, (e, pos) in enumerate(places):
        shape = lanes[f"{e}_0"].shape if f"{e}_0" in lanes else np.asarray(net.edges[e].lane0_shape)
        x, y = geometry.polyline_point_at(shape, np.array([pos], dtype=float))[0]
        out.append(Candidate(f"c{k:02d}", e, pos, float(x), float(y), rsu))
    return out


def road_samples(net_file: Path) -> np.ndarray:
    """Points (P, 2), every SAMPLE_M metres along every car lane of the network (not inside junctions)."""
    pts = []
    for ln in network.lanes(str(net_file)):
        if ln.internal or not ln.for_cars:
            continue
        total = geometry.polyline_lengths(ln.shape)[-1]
        pts.append(geometry.polyline_point_at(ln.shape, np.arange(0.0, total + 1e-9, SAMPLE_M)))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def coverage_order(cands: list[Candidate], samples: np.ndarray, budget: int) -> list[tuple[Candidate, float]]:
    """The coverage-only rule: greedily the candidate whose communication circle adds the most road
    (sample count x SAMPLE_M metres; ties: listed first); ``(candidate, covered road m so far)``."""
    covered = np.zeros(len(samples), dtype=bool)
    masks = [np.hypot(samples[:, 0] - c.x_m, samples[:, 1] - c.y_m) <= float(c.rsu["comm_range_m"]) for c in cands]
    chosen: list[tuple[Candidate, float]] = []
    left = list(range(len(cands)))
    for _ in range(min(budget, len(cands))):
        gains = [int(np.count_nonzero(masks[i] & ~covered)) for i in left]
        best = left[int(np.argmax(gains))]
        covered |= masks[best]
        left.remove(best)
        chosen.append((cands[best], float(np.count_nonzero(covered)) * SAMPLE_M))
    return chosen


def variant_for(chosen: list[Candidate]) -> spec.Variant:
    """The overrides that replace the scenario's RSUs by ``chosen``."""
    overrides: list[tuple[str, object]] = [("rsus", [])]
    overrides += [("rsus+", c.entry()) for c in chosen]
    return spec.Variant("+".join(c.name for c in chosen) or "none", tuple(overrides))
