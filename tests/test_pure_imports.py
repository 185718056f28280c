"""The pure modules must import without libsumo, zenoh, torch or transformers."""
import subprocess
import sys

from conftest import ROOT

PURE = ["react_cosim.scenario", "react_cosim.conditions", "react_cosim.geometry", "react_cosim.messages",
        "react_cosim.keys", "react_cosim.metrics", "react_cosim.results", "react_cosim.seeds", "react_cosim.netinfo",
        "react_cosim.demand", "react_cosim.lanepath", "vehicle.nominal", "vehicle.planners", "vehicle.v2x", "vehicle.agent", "rsu.detector",
        "rsu.station", "react_cosim.denm", "react_cosim.channel", "react_cosim.signing", "react_cosim.attackers",
        "react_cosim.dataset", "react_cosim.cli_ml", "react_cosim.cli", "vehicle.recorder", "vehicle.vlm.grammar",
        "vehicle.vlm.chat", "vehicle.vlm.paths"]
HEAVY = ["libsumo", "traci", "zenoh", "torch", "transformers"]


def test_pure_modules_do_not_import_heavy_dependencies():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in PURE) +
            f"bad = [m for m in {HEAVY!r} if m in sys.modules]\nprint(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"pure modules pulled in: {out.stdout.strip()}"


def test_only_the_adapter_imports_libsumo_and_only_zsession_imports_zenoh():
    offenders = []
    for path in list((ROOT / "react_cosim").glob("*.py")) + list((ROOT / "vehicle").glob("*.py")) + list((ROOT / "rsu").glob("*.py")):
        text = path.read_text()
        if ("import libsumo" in text or "import traci" in text) and path.name != "sumo_adapter.py":
            offenders.append(path.name)
        if ("import zenoh" in text) and path.name != "zsession.py":
            offenders.append(path.name)
    assert offenders == []


def test_only_the_vlm_modules_import_torch_and_transformers():
    allowed = {"model.py", "backend.py", "train.py", "evaluate.py"}
    offenders = []
    for path in list((ROOT / "react_cosim").glob("*.py")) + list((ROOT / "vehicle").rglob("*.py")) + list((ROOT / "rsu").glob("*.py")):
        text = path.read_text()
        heavy = any(f"import {m}" in text or f"from {m}" in text for m in ("torch", "transformers"))
        if heavy and not (path.parent.name == "vlm" and path.name in allowed):
            offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []
