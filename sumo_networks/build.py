"""Regenerate every packaged SUMO network from its plain-XML sources or netgenerate recipe.

Usage::

    python sumo_networks/build.py            # rewrite the generated files in place
    python sumo_networks/build.py --check    # exit 1 if a generated file drifts from its sources
    python sumo_networks/build.py --out DIR  # write the generated files under DIR instead

Generated per family: ``<name>.net.xml``, ``<name>.sumocfg`` and, for downtown, ``downtown.poly.xml``
(buildings as polygons, which the co-simulation uses to block line of sight at corners). Besides
the families, ``arterial`` is a netgenerate recipe too: a straight three-lane road each way (two
700 m edges per direction, 100 km/h, no traffic lights), the generated multi-lane network of the
benchmark scenes (family ``other``).
SUMO's own header comment (date, options) is stripped so that the output is byte-stable.
"""
from __future__ import annotations

import argparse
import difflib
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
FAMILIES = ("intersection", "highway", "downtown")
GENERATED = ("arterial",)  # netgenerate recipes that are no family of their own

# Arterial recipe: a netgenerate grid of 3 x 1 junctions, i.e. one straight road of two 700 m edges.
ARTERIAL_NODES = 3
ARTERIAL_EDGE_M = 700.0
ARTERIAL_LANES = 3
ARTERIAL_SPEED_MPS = 27.78

# Downtown grid recipe: 5 x 5 signalized junctions = 4 x 4 blocks of 150 m, two lanes per direction.
DOWNTOWN_GRID_NODES = 5
DOWNTOWN_BLOCK_M = 150.0
DOWNTOWN_ATTACH_M = 200.0
DOWNTOWN_LANES = 2
DOWNTOWN_SPEED_MPS = 13.89
# Building footprint set back this far from each street centre line (half road 6.4 m + sidewalk).
BUILDING_SETBACK_M = 11.0


def _tool(name: str) -> str:
    """Path of a SUMO binary (netconvert, netgenerate) from the eclipse-sumo wheel or PATH."""
    found = shutil.which(name)
    if found:
        return found
    try:
        import sumolib  # pure python, ships with eclipse-sumo

        return sumolib.checkBinary(name)
    except Exception as exc:  # pragma: no cover - environment problem
        raise SystemExit(f"error: cannot find SUMO tool '{name}' ({exc}); pip install eclipse-sumo") from exc


def _run(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"error: {' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}")


def _strip_header(path: Path) -> None:
    """Remove SUMO's '<!-- generated on ... -->' comment so the file does not change per run."""
    text = path.read_text(encoding="utf-8")
    text = re.sub(r"<!-- generated on .*?-->\n*", "", text, count=1, flags=re.S)
    path.write_text(text, encoding="utf-8")


def _sumocfg(net_name: str, extra_additional: str | None = None) -> str:
    add = f'\n        <additional-files value="{extra_additional}"/>' if extra_additional else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Open with: sumo-gui -c {net_name}.sumocfg   (network only; scenarios add demand at run time) -->
<configuration>
    <input>
        <net-file value="{net_name}.net.xml"/>{add}
    </input>
    <processing>
        <collision.action value="warn"/>
        <collision.check-junctions value="true"/>
        <collision.mingap-factor value="0"/>
        <time-to-teleport value="-1"/>
    </processing>
</configuration>
"""


def build_plain(family: str, out: Path) -> None:
    """netconvert the family's .nod/.edg(/.con) sources into out/<family>.net.xml."""
    src = HERE / family
    cmd = [_tool("netconvert"), "--node-files", str(src / f"{family}.nod.xml"),
           "--edge-files", str(src / f"{family}.edg.xml")]
    con = src / f"{family}.con.xml"
    if con.exists():
        cmd += ["--connection-files", str(con)]
    cmd += ["--no-turnarounds", "true", "--tls.default-type", "static",
            "--output-file", str(out / f"{family}.net.xml"), "--no-warnings", "true"]
    _run(cmd)


def build_downtown(out: Path) -> None:
    """netgenerate the downtown grid and write its buildings as polygons."""
    _run([_tool("netgenerate"), "--grid", "--grid.number", str(DOWNTOWN_GRID_NODES),
          "--grid.length", str(DOWNTOWN_BLOCK_M), "--grid.attach-length", str(DOWNTOWN_ATTACH_M),
          "--default.lanenumber", str(DOWNTOWN_LANES), "--default.speed", str(DOWNTOWN_SPEED_MPS),
          "--default-junction-type", "traffic_light", "--tls.default-type", "static",
          "--no-turnarounds", "true", "--output-file", str(out / "downtown.net.xml"),
          "--no-warnings", "true"])
    (out / "downtown.poly.xml").write_text(downtown_buildings_xml(), encoding="utf-8")


def build_arterial(out: Path) -> None:
    """netgenerate the arterial: a straight road, ARTERIAL_LANES lanes each way, no traffic lights."""
    _run([_tool("netgenerate"), "--grid", "--grid.x-number", str(ARTERIAL_NODES), "--grid.y-number", "1",
          "--grid.length", str(ARTERIAL_EDGE_M), "--default.lanenumber", str(ARTERIAL_LANES),
          "--default.speed", str(ARTERIAL_SPEED_MPS), "--no-turnarounds", "true",
          "--output-file", str(out / "arterial.net.xml"), "--no-warnings", "true"])


def downtown_buildings_xml() -> str:
    """One building polygon per block, set back BUILDING_SETBACK_M from the street centre lines."""
    rows = []
    n_blocks = DOWNTOWN_GRID_NODES - 1
    off = DOWNTOWN_ATTACH_M
    s = BUILDING_SETBACK_M
    for i in range(n_blocks):
        for j in range(n_blocks):
            x0 = off + i * DOWNTOWN_BLOCK_M + s
            x1 = off + (i + 1) * DOWNTOWN_BLOCK_M - s
            y0 = off + j * DOWNTOWN_BLOCK_M + s
            y1 = off + (j + 1) * DOWNTOWN_BLOCK_M - s
            shape = f"{x0:.2f},{y0:.2f} {x1:.2f},{y0:.2f} {x1:.2f},{y1:.2f} {x0:.2f},{y1:.2f} {x0:.2f},{y0:.2f}"
            rows.append(f'    <poly id="bldg_{i}_{j}" type="building" color="0.55,0.5,0.45" '
                        f'fill="1" layer="-1" shape="{shape}"/>')
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            "<!-- Generated by sumo_networks/build.py: one building per downtown block. -->\n"
            "<additional>\n" + "\n".join(rows) + "\n</additional>\n")


def build_all(out_root: Path) -> list[Path]:
    """Build every family under out_root/<family>/ and return the generated file paths."""
    written = []
    for fam in FAMILIES + GENERATED:
        out = out_root / fam
        out.mkdir(parents=True, exist_ok=True)
        if fam == "arterial":
            build_arterial(out)
            cfg = _sumocfg(fam)
        elif fam == "downtown":
            build_downtown(out)
            written.append(out / "downtown.poly.xml")
            cfg = _sumocfg(fam, "downtown.poly.xml")
        else:
            build_plain(fam, out)
            cfg = _sumocfg(fam)
        net = out / f"{fam}.net.xml"
        _strip_header(net)
        written.append(net)
        (out / f"{fam}.sumocfg").write_text(cfg, encoding="utf-8")
        written.append(out / f"{fam}.sumocfg")
    return written


def check_drift() -> list[str]:
    """Rebuild into a temporary folder; return a list of drift messages (empty when in sync)."""
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in build_all(Path(tmp)):
            rel = path.relative_to(tmp)
            committed = HERE / rel
            if not committed.exists():
                problems.append(f"{rel}: missing (run python sumo_networks/build.py)")
                continue
            new, old = path.read_text(encoding="utf-8"), committed.read_text(encoding="utf-8")
            if new != old:
                diff = list(difflib.unified_diff(old.splitlines(), new.splitlines(), lineterm="", n=0))[:8]
                problems.append(f"{rel}: differs from its sources\n  " + "\n  ".join(diff))
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="only report drift; exit 1 if any")
    ap.add_argument("--out", type=Path, default=None, help="write generated files under this folder")
    args = ap.parse_args(argv)
    if args.check:
        problems = check_drift()
        for p in problems:
            print(p)
        print("networks in sync" if not problems else f"{len(problems)} generated file(s) drifted")
        return 1 if problems else 0
    for p in build_all(args.out or HERE):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
