"""The one parser of SUMO network and polygon files: edges, lanes, lengths and connections of a
``.net.xml`` and the building outlines of a ``.poly.xml`` (either gzip-compressed, ``.gz``, as
SUMO itself reads and ships them).

Pure: parsed with ElementTree, no libsumo. Used by scenario validation (routes, lanes and
positions exist), by the sim (buildings block line of sight) and by the ego's BEV raster. Internal (junction) edges,
whose ids start with ':', are skipped.
"""
from __future__ import annotations

import functools
import gzip
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from react_cosim.world import geometry
from react_cosim.world.spatial import SegmentGrid


class Link(NamedTuple):
    """One connection ahead of a vehicle or out of a lane (SUMO's getNextLinks / getLinks row):
    the next normal lane, right of way, whether it is open, a foe, the junction-internal lane it
    runs through ('' for none), its state character (``G`` major, ``g``, ``m`` minor, ``s`` stop,
    ``=`` all-way, ``r``/``y`` signal), its direction (``s``, ``l``, ``r``, ``t``, ...) and length (m)."""

    lane_id: str
    has_priority: bool
    is_open: bool
    has_foe: bool
    via_lane_id: str
    state: str
    direction: str
    length_m: float


class TrafficLight(NamedTuple):
    """A traffic light ahead of a vehicle: its id, the link index it controls, the distance (m)
    and the signal state character (``r``, ``y``, ``g``, ``G``, ...)."""

    tls_id: str
    link_index: int
    dist_m: float
    state: str


@dataclass(frozen=True)
class EdgeInfo:
    """One normal edge: lane count, length (m, of lane 0) and end nodes."""

    edge_id: str
    num_lanes: int
    length_m: float
    from_node: str
    to_node: str
    lane0_shape: tuple[tuple[float, ...], ...] = ()  # ((x, y), ...) centre line of the rightmost lane


def parse_xml(path: str | Path) -> ET.ElementTree[ET.Element[str]]:
    """An XML file, gunzipped when its name ends in ``.gz``; ValueError naming the file when it is
    not well-formed XML or not a complete gzip stream (OSError when it cannot be opened)."""
    try:
        if str(path).endswith(".gz"):
            with gzip.open(path) as f:
                return ET.parse(f)
        return ET.parse(path)
    except (ET.ParseError, EOFError, gzip.BadGzipFile, zlib.error) as exc:  # zlib.error: damaged compressed data
        raise ValueError(f"{path}: not a readable XML file ({exc})") from None


def is_building(poly_type: str | None) -> bool:
    """Whether a polygon type is a building: ``building`` (the project's files) or the
    ``building.*`` types that polyconvert gives OpenStreetMap outlines (``building.yes``,
    ``building.residential``, ...). Untyped polygons count as buildings."""
    t = poly_type or "building"
    return t == "building" or t.startswith("building.")


def vehicle_lane(allow: str | None, disallow: str | None, vclass: str = "passenger") -> bool:
    """Whether a lane with these ``allow`` / ``disallow`` attributes admits ``vclass`` (SUMO's
    rules: neither given admits every class; ``all`` in ``allow`` admits all). Sidewalks
    (``allow="pedestrian"``) and bike lanes (``allow="bicycle"``) do not admit cars."""
    if allow:
        classes = allow.split()
        return vclass in classes or "all" in classes
    return not disallow or vclass not in disallow.split() and "all" not in disallow.split()


@dataclass(frozen=True)
class NetInfo:
    """Edges by id and the set of (from_edge, to_edge) connections."""

    edges: dict[str, EdgeInfo]
    connections: frozenset[tuple[str | None, str | None]]

    def connected(self, a: str, b: str) -> bool:
        """True when some lane of edge ``a`` connects to edge ``b``."""
        return (a, b) in self.connections


@functools.lru_cache(maxsize=16)
def load(path: str) -> NetInfo:
    """Parse ``path`` (a .net.xml file). Raises ValueError if it is not a SUMO network."""
    try:
        root = parse_xml(path).getroot()
    except (ValueError, OSError) as exc:
        raise ValueError(f"cannot read SUMO network {path}: {exc}") from None
    if root.tag != "net":
        raise ValueError(f"{path} is not a SUMO network (root element <{root.tag}>, expected <net>)")
    edges = {}
    for e in root.iter("edge"):
        eid = e.get("id", "")
        if eid.startswith(":") or e.get("function") == "internal":
            continue
        lanes = e.findall("lane")
        if not lanes:
            continue
        shape = tuple(tuple(float(v) for v in p.split(",")[:2]) for p in lanes[0].get("shape", "").split())
        edges[eid] = EdgeInfo(eid, len(lanes), float(lanes[0].get("length", "0")),
                              e.get("from", ""), e.get("to", ""), shape)
    conns = frozenset((c.get("from"), c.get("to")) for c in root.iter("connection")
                      if not str(c.get("from", "")).startswith(":"))
    return NetInfo(edges=edges, connections=conns)


def network_path(path: Path) -> str:
    """Normalised string key for the cache."""
    return str(Path(path).resolve())


def building_outlines(path: str | Path | None) -> list[np.ndarray]:
    """Outlines of the ``building`` polygons of a SUMO polygon file, each (K, 2) in metres (map
    frame); empty without a file. Shared by line of sight in the sim and the ego's BEV."""
    if path is None:
        return []
    out = []
    for poly in parse_xml(path).getroot().iter("poly"):
        if not is_building(poly.get("type")):
            continue
        pts = np.asarray([[float(v) for v in p.split(",")[:2]] for p in poly.get("shape", "").split()])
        if len(pts) >= 3:
            out.append(pts)
    return out


@functools.lru_cache(maxsize=8)
def building_edges(path: Path | None) -> np.ndarray:
    """Every building outline edge as (E, 2, 2) segments (m; empty when none; cached per file)."""
    edges = [geometry.polygon_edges(pts) for pts in building_outlines(path)]
    return np.concatenate(edges) if edges else np.zeros((0, 2, 2))


@functools.lru_cache(maxsize=8)
def building_grid(path: Path | None) -> SegmentGrid:
    """The building edges in a ``SegmentGrid`` for line of sight (built once per file)."""
    return SegmentGrid(building_edges(path))


@dataclass(frozen=True)
class LaneInfo:
    """One lane of a network: id, edge, index on the edge (0 = rightmost), centre line (K, 2) in m,
    width and length (m), speed limit (m/s), and whether it lies inside a junction."""

    lane_id: str
    edge_id: str
    index: int
    shape: np.ndarray
    width_m: float
    length_m: float
    max_speed_mps: float
    internal: bool
    for_cars: bool = True  # admits passenger cars (not a sidewalk or bike lane)


@functools.lru_cache(maxsize=8)
def lanes(path: str) -> tuple[LaneInfo, ...]:
    """Every lane of a ``.net.xml``, junction-internal ones included, in file order (cached)."""
    out = []
    for edge in parse_xml(path).getroot().iter("edge"):
        internal = edge.get("function") == "internal"
        for lane in edge.iter("lane"):
            shape = np.array([[float(v) for v in p.split(",")[:2]] for p in lane.get("shape", "").split()])
            if len(shape) >= 2:
                out.append(LaneInfo(lane.get("id", ""), edge.get("id", ""), int(lane.get("index", "0")), shape,
                                    float(lane.get("width", "3.2")), float(lane.get("length", "0")),
                                    float(lane.get("speed", "13.89")), internal,
                                    vehicle_lane(lane.get("allow"), lane.get("disallow"))))
    return tuple(out)


def lane_shapes(path: str) -> list[tuple[np.ndarray, float, bool]]:
    """``(centre line (K, 2) m, width m, True for a normal lane)`` of every lane (see ``lanes``)."""
    return [(ln.shape, ln.width_m, not ln.internal) for ln in lanes(path)]
