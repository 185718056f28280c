"""``react-cosim import-net`` on the shipped OpenStreetMap extract (PBF, through osmium, netconvert
and polyconvert) and on a SUMO network; bad input is one line and leaves nothing behind."""
import gzip
import json
import os
import subprocess
import sys

import pytest
from conftest import ROOT

from react_cosim.netimport import osm, summary
from react_cosim.world import network

PBF = ROOT / "sumo_networks" / "osm_town" / "town.osm.pbf"
HIGHWAY = ROOT / "sumo_networks" / "highway" / "highway.net.xml"


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300, cwd=cwd, env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.fixture(scope="module")
def town(tmp_path_factory):
    out = tmp_path_factory.mktemp("imp") / "town"
    p = _cli("import-net", "--osm", PBF, "--out", out)
    assert p.returncode == 0, p.stderr
    return out, p.stdout


def test_the_shipped_extract_imports_with_roads_and_buildings(town):
    out, stdout = town
    facts = json.loads((out / "network.json").read_text())
    assert facts["edges"] > 400 and facts["junctions"] > 200 and facts["buildings"] > 2000
    assert 50 < facts["road_length_km"] < 100 and 2000 < facts["width_m"] < 2500
    assert f"edges           {facts['edges']}" in stdout and "next: in a scenario, network:" in stdout
    lanes = network.lanes(str(out / "town.net.xml.gz"))
    assert lanes and all(ln.for_cars for ln in lanes if not ln.internal)  # roads open to cars only
    xs = [p[0] for ln in lanes for p in ln.shape]
    assert min(xs) >= -10.0 and max(xs) <= facts["width_m"] + 10.0  # projected to metres, not degrees
    assert oct(out.stat().st_mode & 0o777) == "0o755"
    notice = (out / "ATTRIBUTION.md").read_text()  # the ODbL notice travels with the derived network
    assert "OpenStreetMap contributors" in notice and "ODbL" in notice and "town.osm.pbf" in notice
    assert "ATTRIBUTION.md (ODbL)" in stdout


@pytest.mark.sumo
def test_sumo_opens_the_written_configuration(town):
    out, _ = town
    done = subprocess.run([str(osm.sumo_home() / "bin" / "sumo"), "-c", str(out / "town.sumocfg"), "--end", "1",
                           "--no-step-log", "true"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_an_existing_folder_is_refused_and_left_as_it_was(town, tmp_path):
    out, _ = town
    before = sorted((p.name, p.stat().st_size) for p in out.iterdir())
    p = _cli("import-net", "--osm", PBF, "--out", out)
    assert p.returncode == 2 and "exists and is not empty" in p.stderr and "Traceback" not in p.stderr
    assert sorted((p.name, p.stat().st_size) for p in out.iterdir()) == before


def _nested(path, gz=False, comment="", root="osm", levels=9):
    """An XML file whose DTD nests entities ``levels`` deep (ten times each: 10**levels expansions)."""
    ents = ['<!ENTITY e0 "lol">'] + [f'<!ENTITY e{i} "{("&e%d;" % (i - 1)) * 10}">' for i in range(1, levels)]
    doc = (f'<?xml version="1.0" encoding="UTF-8"?>\n{comment}\n<!DOCTYPE {root} [\n' + "\n".join(ents) + "\n]>\n"
           f'<{root} version="0.6"><node id="1" lat="60.0" lon="25.0"><tag k="name" v="&e{levels - 1};"/></node></{root}>\n')
    path.write_bytes(gzip.compress(doc.encode()) if gz else doc.encode())
    return path


def _damaged(path, at):
    """The highway network gzipped, with 64 bytes flipped at ``at`` (None: in the middle)."""
    data = bytearray(gzip.compress(HIGHWAY.read_bytes()))
    at = len(data) // 2 if at is None else at
    data[at:at + 64] = bytes(b ^ 0xFF for b in data[at:at + 64])
    path.write_bytes(bytes(data))
    return path


def test_the_prolog_check_finds_the_root_past_declarations_and_comments(tmp_path):
    """A plain OSM file (declaration, comment, root) passes; a DTD anywhere before the root does not."""
    ok = tmp_path / "ok.osm"
    ok.write_text('\ufeff<?xml version="1.0"?>\n<!-- made by hand -->\n<osm version="0.6"><node id="1"/></osm>\n',
                  encoding="utf-8")
    osm.check_xml_input(ok)
    osm.check_xml_input(HIGHWAY)
    with pytest.raises(osm.NetImportError, match="declares a document type"):
        osm.check_xml_input(_nested(tmp_path / "n.osm", levels=2))
    with pytest.raises(osm.NetImportError, match="expected UTF-8 XML"):
        osm.check_xml_input((tmp_path / "u16.osm").write_text("<osm/>", encoding="utf-16") and tmp_path / "u16.osm")


@pytest.mark.parametrize(("make", "words"), [
    (lambda d: ["--osm", d / "missing.osm.pbf"], "file not found"),
    (lambda d: ["--osm", d / "map.txt"], "expected an OpenStreetMap file"),
    (lambda d: ["--net", PBF], "--net expects a SUMO network"),
    (lambda d: ["--osm", PBF, "--buildings", d / "b.poly.xml"], "--buildings goes with --net"),
    (lambda d: ["--osm", (d / "junk.osm.pbf").write_bytes(b"not a pbf") and d / "junk.osm.pbf"], "cannot be read"),
    (lambda d: ["--osm", (d / "bad.osm").write_text("<osm><way id='x'></osm>") and d / "bad.osm"], "netconvert failed"),
    (lambda d: ["--net", (d / "bad.net.xml").write_text("<net><edge") and d / "bad.net.xml"], "not a readable XML file"),
    (lambda d: ["--net", (d / "cut.net.xml.gz").write_bytes(gzip.compress(HIGHWAY.read_bytes())[:500])
                and d / "cut.net.xml.gz"], "not a readable XML file"),
    # damaged compressed data (zlib.error, a traceback before): early in the stream and later on
    (lambda d: ["--net", _damaged(d / "flip.net.xml.gz", 200)], "flip.net.xml.gz: not a readable"),
    (lambda d: ["--net", _damaged(d / "flipmid.net.xml.gz", None)], "flipmid.net.xml.gz: not a readable"),
    # nested DTD entities (nine levels: netconvert gave no answer in 300 s), refused before any tool runs
    (lambda d: ["--osm", _nested(d / "nested.osm")], "nested.osm: declares a document type"),
    (lambda d: ["--osm", _nested(d / "nested.osm.gz", gz=True)], "nested.osm.gz: declares a document type"),
    (lambda d: ["--osm", _nested(d / "hidden.osm", comment="<!-- <osm> looks like a root -->")],
     "hidden.osm: declares a document type"),
    (lambda d: ["--net", _nested(d / "nested.net.xml", root="net")], "nested.net.xml: declares a document type"),
    (lambda d: ["--net", HIGHWAY, "--buildings", _nested(d / "b.poly.xml", root="additional")],
     "b.poly.xml: declares a document type"),
    (lambda d: ["--osm", (d / "wide.osm").write_text("<!--" + "x" * (2 * osm.PROLOG_MAX_BYTES) + "--><osm/>")
                and d / "wide.osm"], "no root element within the first 1024 KiB"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, make, words):
    (tmp_path / "map.txt").write_text("x")
    out = tmp_path / "out"
    p = _cli("import-net", *make(tmp_path), "--out", out)
    assert p.returncode == 2 and words in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not out.exists() and not [q for q in tmp_path.iterdir() if q.name.startswith(".")]


def test_a_sumo_network_is_copied_with_a_configuration(tmp_path):
    gz = tmp_path / "hw.net.xml.gz"
    gz.write_bytes(gzip.compress(HIGHWAY.read_bytes()))
    p = _cli("import-net", "--net", gz, "--out", tmp_path / "hw")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "hw" / "hw.net.xml.gz").read_bytes() == gz.read_bytes()
    facts = summary.summarize(tmp_path / "hw" / "hw.net.xml.gz")
    assert facts.edges == len(network.load(str(HIGHWAY)).edges) and facts.buildings == 0
    assert 'net-file value="hw.net.xml.gz"' in (tmp_path / "hw" / "hw.sumocfg").read_text()
