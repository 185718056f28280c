"""Light-weight facts about a SUMO ``.net.xml`` (edges, lanes, lengths, connections).

Pure: parsed with ElementTree, no libsumo. Used by scenario validation to check that routes,
lanes and positions exist, and by tests. Internal (junction) edges, whose ids start with ':',
are skipped.
"""
from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class EdgeInfo:
    """One normal edge: lane count, length (m, of lane 0) and end nodes."""

    edge_id: str
    num_lanes: int
    length_m: float
    from_node: str
    to_node: str
    lane0_shape: tuple = ()  # ((x, y), ...) centre line of the rightmost lane


@dataclass(frozen=True)
class NetInfo:
    """Edges by id and the set of (from_edge, to_edge) connections."""

    edges: dict
    connections: frozenset

    def connected(self, a: str, b: str) -> bool:
        """True when some lane of edge ``a`` connects to edge ``b``."""
        return (a, b) in self.connections


@functools.lru_cache(maxsize=16)
def load(path: str) -> NetInfo:
    """Parse ``path`` (a .net.xml file). Raises ValueError if it is not a SUMO network."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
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
