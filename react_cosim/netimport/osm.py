"""Prepare a network for scenarios (``react-cosim import-net``): an OpenStreetMap extract through
SUMO's own ``netconvert`` and ``polyconvert``, or an existing SUMO network, into a folder with the
network, its building outlines (which block line of sight) and a ``.sumocfg`` for sumo-gui.

OpenStreetMap input may be ``.osm``, ``.osm.gz`` (both read by the SUMO tools directly) or
``.osm.pbf``, which netconvert does not read: the ``osmium`` package converts it to OSM XML first.
The SUMO tools come from the eclipse-sumo wheel (``sumo.SUMO_HOME``), run with ``SUMO_HOME`` and
the PROJ database of that wheel set, so that the projection to UTM works without a system PROJ.
"""
from __future__ import annotations

import gzip
import re
import shutil
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path

from react_cosim.sim import sumotools

# the options a SUMO user would pick for vehicle traffic on an OSM import (SUMO documentation,
# "Networks/Import/OpenStreetMap" and "Further Options"): geometry nodes removed with the edges'
# shape kept, ramps and clustered junctions guessed and joined, traffic lights from OSM (signals
# guessed and joined, simple ones dropped), only roads that passenger cars may use, no isolated pieces
NETCONVERT_OSM_OPTIONS = (
    "--geometry.remove", "--ramps.guess", "--junctions.join", "--tls.guess-signals", "--tls.discard-simple",
    "--tls.join", "--tls.default-type", "actuated", "--keep-edges.by-vclass", "passenger",
    "--remove-edges.isolated", "--output.street-names", "--output.original-names",
)
OSM_SUFFIXES = (".osm", ".osm.gz", ".osm.xml", ".osm.pbf")
NET_SUFFIXES = (".net.xml", ".net.xml.gz")
PROLOG_MAX_BYTES = 1 << 20  # the XML declaration and comments before the root element: at most this much
_PROLOG_SKIPS = ((b"<?", b"?>"), (b"<!--", b"-->"))
_NAME_START = re.compile(rb"<[A-Za-z_:]")


class NetImportError(RuntimeError):
    """The network could not be imported (one line: what and why)."""


@dataclass(frozen=True)
class Imported:
    """What an import wrote: the network, the building outlines (None without any), the sumo-gui
    configuration."""

    net: Path
    buildings: Path | None
    sumocfg: Path


sumo_home = sumotools.sumo_home


def run_tool(name: str, args: list[str]) -> str:
    """Run a SUMO tool (``netconvert``, ``polyconvert``, ...) of the wheel; its output, or
    NetImportError with the tool's last error lines."""
    try:
        return sumotools.run_tool(name, args)
    except sumotools.ToolError as exc:
        raise NetImportError(str(exc)) from None


def attribution(src: Path) -> str:
    """The notice for files derived from an OpenStreetMap extract (the ODbL asks for it)."""
    return (f"# Derived from OpenStreetMap data\n\nThe network and polygon files here were made by `react-cosim import-net` "
            f"(SUMO's netconvert and polyconvert) from `{src.name}`.\n\n**Map data (c) OpenStreetMap contributors**, "
            "available under the Open Database License (ODbL) 1.0: https://www.openstreetmap.org/copyright and "
            "https://opendatacommons.org/licenses/odbl/1-0/. These files are a derived database of OpenStreetMap data "
            "and are likewise under the ODbL; keep this notice with them.\n")


def kind_of(path: Path) -> str:
    """``osm`` or ``net`` from the file name; NetImportError naming the expected suffixes otherwise."""
    name = path.name.lower()
    if name.endswith(OSM_SUFFIXES):
        return "osm"
    if name.endswith(NET_SUFFIXES):
        return "net"
    raise NetImportError(f"{path}: expected an OpenStreetMap file ({', '.join(OSM_SUFFIXES)}) or a SUMO network "
                       f"({', '.join(NET_SUFFIXES)})")


def _prolog(path: Path) -> bytes:
    """The bytes of an XML file (gunzipped for ``.gz``) before its root element's start tag, at
    most PROLOG_MAX_BYTES plus one read; NetImportError when the file cannot be read."""
    head = b""
    try:
        with (gzip.open(path, "rb") if path.name.lower().endswith(".gz") else open(path, "rb")) as f:
            while len(head) <= PROLOG_MAX_BYTES:
                chunk = f.read(1 << 16)
                if not chunk:
                    break
                head += chunk
                if _root_at(head) is not None:
                    break
    except (EOFError, zlib.error, gzip.BadGzipFile) as exc:
        raise NetImportError(f"{path}: not a readable XML file (damaged compressed data: {exc})") from None
    return head


def _root_at(head: bytes) -> int | None:
    """Where the root element starts in ``head``, after the XML declaration, processing
    instructions, comments and declarations (``<!DOCTYPE``); None when not within ``head``."""
    i = 3 if head.startswith(b"\xef\xbb\xbf") else 0
    while True:
        while i < len(head) and head[i:i + 1].isspace():
            i += 1
        if i >= len(head):
            return None
        for start, end in _PROLOG_SKIPS:
            if head.startswith(start, i):
                j = head.find(end, i + len(start))
                if j < 0:
                    return None
                i = j + len(end)
                break
        else:
            if head.startswith(b"<!", i):  # a declaration: <!DOCTYPE ...> (refused by the caller)
                return i
            return i if _NAME_START.match(head, i) else -1


def check_xml_input(path: Path) -> None:
    """Refuse an XML input before any tool reads it: one that declares a document type
    (``<!DOCTYPE``, where entities are defined, whose nested expansion makes netconvert run
    without end), one that does not start as UTF-8 XML, or one whose root element does not begin
    within PROLOG_MAX_BYTES. NetImportError names the file and what was expected."""
    head = _prolog(path)
    at = _root_at(head)
    if at is None:
        if len(head) > PROLOG_MAX_BYTES:
            raise NetImportError(f"{path}: no root element within the first {PROLOG_MAX_BYTES // 1024} KiB "
                                 "(expected XML whose root element follows a short declaration)")
        raise NetImportError(f"{path}: expected an XML file, found no root element")
    if at < 0:
        raise NetImportError(f"{path}: expected UTF-8 XML starting with '<' (an element or '<?xml ...?>')")
    if head.startswith(b"<!", at):
        raise NetImportError(f"{path}: declares a document type (<!DOCTYPE ...>), which may define entities that "
                             "expand without bound; refused (OpenStreetMap and SUMO files need none): remove the "
                             "<!DOCTYPE ...> declaration")


def pbf_to_osm(src: Path, dst: Path) -> Path:
    """Convert an ``.osm.pbf`` to OSM XML with osmium (nodes, ways and relations, in file order)."""
    try:
        import osmium  # noqa: PLC0415
    except ImportError:
        raise NetImportError("reading .osm.pbf needs the 'osmium' package (pip install osmium)") from None
    writer = osmium.SimpleWriter(str(dst), overwrite=True)
    try:
        for obj in osmium.FileProcessor(str(src)):
            if obj.is_node():  # type: ignore[union-attr]  # a plain FileProcessor yields no changesets
                writer.add_node(obj)
            elif obj.is_way():  # type: ignore[union-attr]
                writer.add_way(obj)
            elif obj.is_relation():  # type: ignore[union-attr]
                writer.add_relation(obj)
    except RuntimeError as exc:  # osmium's error for a damaged or foreign file
        raise NetImportError(f"{src}: cannot be read as OpenStreetMap PBF ({exc})") from None
    finally:
        writer.close()
    return dst


def import_osm(src: Path, out: Path, name: str) -> Imported:
    """netconvert + polyconvert of an OSM extract into ``out/<name>.net.xml.gz`` and
    ``out/<name>.poly.xml.gz``; with ``out/<name>.sumocfg``."""
    net = out / f"{name}.net.xml.gz"
    poly = out / f"{name}.poly.xml.gz"
    with tempfile.TemporaryDirectory(prefix="react_osm_") as tmp:
        osm = pbf_to_osm(src, Path(tmp) / "input.osm") if src.name.lower().endswith(".osm.pbf") else src
        run_tool("netconvert", ["--osm-files", str(osm), "-o", str(net), *NETCONVERT_OSM_OPTIONS, "--no-warnings"])
        typemap = sumo_home() / "data" / "typemap" / "osmPolyconvert.typ.xml"
        run_tool("polyconvert", ["--osm-files", str(osm), "-n", str(net), "--type-file", str(typemap), "-o", str(poly),
                                 "--no-warnings"])
    from react_cosim.world import network  # noqa: PLC0415

    buildings = poly if network.building_outlines(poly) else None
    return Imported(net, buildings, write_sumocfg(out / f"{name}.sumocfg", net, poly))


def import_net(src: Path, out: Path, name: str, buildings: Path | None = None) -> Imported:
    """Copy a SUMO network (and optionally its polygons) into ``out``, with a ``.sumocfg``."""
    suffix = ".net.xml.gz" if src.name.endswith(".gz") else ".net.xml"
    net = out / f"{name}{suffix}"
    if src.resolve() != net.resolve():
        shutil.copyfile(src, net)
    poly = None
    if buildings is not None:
        poly = out / f"{name}.poly.xml{'.gz' if buildings.name.endswith('.gz') else ''}"
        if buildings.resolve() != poly.resolve():
            shutil.copyfile(buildings, poly)
    return Imported(net, poly, write_sumocfg(out / f"{name}.sumocfg", net, poly))


def write_sumocfg(path: Path, net: Path, poly: Path | None) -> Path:
    """A sumo-gui configuration of the network (and its polygons), paths relative to it."""
    extra = f'\n        <additional-files value="{poly.name}"/>' if poly is not None else ""
    path.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- written by react-cosim import-net: open with sumo-gui -c {path.name} -->
<configuration>
    <input>
        <net-file value="{net.name}"/>{extra}
    </input>
</configuration>
""", encoding="utf-8")
    return path
