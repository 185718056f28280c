"""Pure modules load without libsumo, zenoh, torch or transformers (every subpackage, found with
rglob); which module may import which is checked by import-linter (``tests/test_layers.py``)."""
import subprocess
import sys

from conftest import ROOT

HEAVY = ["libsumo", "traci", "sumolib", "zenoh", "torch", "transformers"]
PACKAGES = ("react_cosim", "vehicle", "rsu")
# modules that import a heavy dependency when loaded (zenoh, torch), and the CLI entry that runs on import
NOT_PURE = {"react_cosim.wire.zsession", "react_cosim.wire.participant", "react_cosim.orchestrate.links", "react_cosim.orchestrate.connect",
            "react_cosim.orchestrate.service", "react_cosim.orchestrate.run", "react_cosim.orchestrate.replay",
            "react_cosim.learn.train", "react_cosim.learn.evaluate", "vehicle.vlm.model", "vehicle.vlm.backend",
            "vehicle.vlm.fixed_shape", "vehicle.vlm.decode", "vehicle.vlm.service", "vehicle.vlm.client",
            "vehicle.process", "rsu.process", "react_cosim.cli.__main__"}


def _modules() -> list[str]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            name = ".".join(rel.parts).removesuffix(".__init__")
            out.append(name)
    return out


def test_every_subpackage_is_searched():
    mods = _modules()
    assert {"react_cosim.world.geometry", "vehicle.vlm.grammar", "vehicle.react.bev", "rsu.detector"} <= set(mods)


def test_pure_modules_do_not_import_heavy_dependencies():
    pure = [m for m in _modules() if m not in NOT_PURE]
    code = ("import sys\n" + "".join(f"import {m}\n" for m in pure) +
            f"bad = [m for m in {HEAVY!r} if m in sys.modules]\nprint(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"pure modules pulled in: {out.stdout.strip()}"
    assert len(pure) > 40
