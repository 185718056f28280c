"""``react-cosim import-net``: an OpenStreetMap extract or a SUMO network, prepared for scenarios."""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path


def add_parser(sub) -> None:
    """The ``import-net`` sub-command."""
    p = sub.add_parser(
        "import-net", help="prepare an OpenStreetMap extract or a SUMO network for scenarios",
        description="Import a road network into a folder for scenarios. --osm runs SUMO's netconvert with the "
                    "options for vehicle traffic (geometry nodes removed with the shape kept, ramps and junctions "
                    "guessed, traffic lights from OSM, roads open to passenger cars only) and polyconvert for the "
                    "building outlines that block line of sight; .osm.pbf is converted with osmium first. --net "
                    "copies an existing SUMO network (optionally with --buildings). Writes NAME.net.xml.gz (or the "
                    "network as given), NAME.poly.xml.gz, NAME.sumocfg for sumo-gui and network.json, and prints "
                    "what the network holds.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--osm", metavar="FILE", help="an OpenStreetMap extract: .osm, .osm.gz or .osm.pbf")
    src.add_argument("--net", metavar="FILE", help="a SUMO network: .net.xml or .net.xml.gz")
    p.add_argument("--buildings", metavar="FILE", help="with --net: a SUMO polygon file (.poly.xml[.gz])")
    p.add_argument("--name", default=None, help="base name of the files (default: the input's name)")
    p.add_argument("--out", default=None, help="the folder to write (default: ./networks/NAME)")
    p.add_argument("--overwrite", action="store_true", help="replace --out when it exists")


def _stem(path: Path) -> str:
    name = path.name
    for suffix in (".osm.pbf", ".osm.gz", ".osm.xml", ".osm", ".net.xml.gz", ".net.xml"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)] or "network"
    return path.stem


def cmd_import_net(args: argparse.Namespace) -> int:
    """Import, summarize; exit 2 on bad input or a failing SUMO tool (one line, nothing left behind)."""
    from react_cosim.netimport import osm, summary  # noqa: PLC0415

    src = Path(args.osm or args.net)
    try:
        kind = osm.kind_of(src)
        if kind != ("osm" if args.osm else "net"):
            raise osm.NetImportError(f"{src}: {'--osm' if args.osm else '--net'} expects "
                                     f"{'an OpenStreetMap file' if args.osm else 'a SUMO network'}")
        if not src.is_file():
            raise osm.NetImportError(f"{src}: file not found")
        if args.buildings and not args.net:
            raise osm.NetImportError("--buildings goes with --net (an OSM import makes its own)")
        if args.buildings and not Path(args.buildings).is_file():
            raise osm.NetImportError(f"{args.buildings}: file not found")
        name = args.name or _stem(src)
        if not name or any(c in name for c in "/\\\0") or name.startswith("."):
            raise osm.NetImportError(f"--name {name!r}: expected a file name without slashes")
        out = Path(args.out) if args.out else Path.cwd() / "networks" / name
        if out.exists() and any(out.iterdir()) and not args.overwrite:
            raise osm.NetImportError(f"{out}: exists and is not empty (use --overwrite or another --out)")
        out.parent.mkdir(parents=True, exist_ok=True)
        # built in a sibling folder and moved into place at the end: a failure leaves --out as it was
        work = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=out.parent))
        os.chmod(work, 0o755)  # mkdtemp makes it private; the result is an ordinary folder
        try:
            if kind == "osm":
                done = osm.import_osm(src, work, name)
            else:
                done = osm.import_net(src, work, name, Path(args.buildings) if args.buildings else None)
            facts = summary.summarize(done.net, done.buildings)
            (work / "network.json").write_text(json.dumps(
                {"source": str(src.resolve()), "kind": kind, "net": done.net.name,
                 "buildings": done.buildings.name if done.buildings else None, "sumocfg": done.sumocfg.name,
                 "netconvert_options": list(osm.NETCONVERT_OSM_OPTIONS) if kind == "osm" else None,
                 **facts.__dict__}, indent=2) + "\n", encoding="utf-8")
            if out.exists():
                shutil.rmtree(out)
            work.rename(out)
        except BaseException:
            shutil.rmtree(work, ignore_errors=True)
            raise
    except (osm.NetImportError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"imported {src} into {out}/")
    for line in facts.lines():
        print(f"  {line}")
    net_rel = out / done.net.name
    print(f"  files           {done.net.name}" + (f", {done.buildings.name}" if done.buildings else "")
          + f", {done.sumocfg.name}, network.json")
    print(f"next: in a scenario, network: {net_rel}" + (f" and buildings: {out / done.buildings.name}"
                                                        if done.buildings else "")
          + f"; view it with sumo-gui -c {out / done.sumocfg.name}")
    return 0
