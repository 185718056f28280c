"""What a network holds, for ``react-cosim import-net`` to report (pure: ElementTree through
``world.network``): edges, junctions, traffic lights, building outlines, road length, extent."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from react_cosim.world import network


@dataclass(frozen=True)
class NetSummary:
    """Counts and sizes: normal edges, junctions (not internal), traffic lights, edges cars may
    use, building outlines, the summed length of the normal edges (km) and the extent (m)."""

    edges: int
    junctions: int
    traffic_lights: int
    car_edges: int
    buildings: int
    road_length_km: float
    width_m: float
    height_m: float

    def lines(self) -> list[str]:
        """The summary as ``key  value`` lines."""
        return [f"edges           {self.edges} ({self.car_edges} open to cars)",
                f"junctions       {self.junctions}",
                f"traffic lights  {self.traffic_lights}",
                f"buildings       {self.buildings}",
                f"road length     {self.road_length_km:.1f} km (summed over edges, one direction each)",
                f"extent          {self.width_m:.0f} m x {self.height_m:.0f} m"]


def summarize(net_file: Path, buildings_file: Path | None = None) -> NetSummary:
    """Read a ``.net.xml`` (or ``.gz``) and optional polygons; ValueError if it is not a network."""
    root = network.parse_xml(net_file).getroot()
    if root is None or root.tag != "net":
        raise ValueError(f"{net_file} is not a SUMO network (root element <{getattr(root, 'tag', None)}>)")
    edges = [e for e in root.iter("edge") if e.get("function") != "internal" and not e.get("id", "").startswith(":")]
    car_edges = sum(1 for e in edges if any(network.vehicle_lane(ln.get("allow"), ln.get("disallow"))
                                            for ln in e.iter("lane")))
    length = sum(float(next(iter(e.iter("lane"))).get("length", "0")) for e in edges if next(iter(e.iter("lane")), None)
                 is not None)
    junctions = sum(1 for j in root.iter("junction") if j.get("type") != "internal")
    tls = len({t.get("id") for t in root.iter("tlLogic")})
    loc = root.find("location")
    width = height = 0.0
    boundary = loc.get("convBoundary") if loc is not None else None
    if boundary:
        x0, y0, x1, y1 = (float(v) for v in boundary.split(","))
        width, height = x1 - x0, y1 - y0
    n_buildings = len(network.building_outlines(buildings_file)) if buildings_file else 0
    return NetSummary(len(edges), junctions, tls, car_edges, n_buildings, round(length / 1000.0, 3), width, height)
