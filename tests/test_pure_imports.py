"""Pure modules load without libsumo, zenoh, torch or transformers (every subpackage, found with
rglob); which module may import which is checked by import-linter (``tests/test_layers.py``)."""
import subprocess
import sys

from conftest import ROOT

HEAVY = ["libsumo", "traci", "sumolib", "zenoh", "torch", "transformers"]
PACKAGES = ("react_cosim", "vehicle", "rsu")
# modules that import a heavy dependency when loaded (zenoh, torch), and the CLI entry that runs on import
NOT_PURE = {"react_cosim.wire.zsession", "react_cosim.wire.participant", "react_cosim.orchestrate.links",
            "react_cosim.orchestrate.connect", "react_cosim.orchestrate.service", "react_cosim.orchestrate.run",
            "react_cosim.orchestrate.replay", "react_cosim.learn.train", "react_cosim.learn.evaluate",
            "react_cosim.vehicle.vlm.model", "react_cosim.vehicle.vlm.backend", "react_cosim.vehicle.vlm.fixed_shape",
            "react_cosim.vehicle.vlm.decode", "react_cosim.vehicle.vlm.service", "react_cosim.vehicle.vlm.client",
            "react_cosim.vehicle.process", "react_cosim.rsu.process", "react_cosim.cli.__main__"}


def _modules() -> list[str]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            name = ".".join(rel.parts).removesuffix(".__init__")
            out.append(name if pkg == "react_cosim" else f"react_cosim.{name}")  # vehicle/, rsu/: installed inside
    return out


def test_every_subpackage_is_searched():
    mods = _modules()
    assert {"react_cosim.world.geometry", "react_cosim.vehicle.vlm.grammar", "react_cosim.vehicle.react.bev",
            "react_cosim.rsu.detector"} <= set(mods)


def test_pure_modules_do_not_import_heavy_dependencies():
    pure = [m for m in _modules() if m not in NOT_PURE]
    code = ("import sys\n" + "".join(f"import {m}\n" for m in pure) +
            f"bad = [m for m in {HEAVY!r} if m in sys.modules]\nprint(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"pure modules pulled in: {out.stdout.strip()}"
    assert len(pure) > 40
