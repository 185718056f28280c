"""The layer, independence and forbidden-import contracts of pyproject.toml hold (import-linter)."""
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import ROOT


def _installed_layout(folder):
    """A copy of the package as it installs: react_cosim/ with vehicle/ and rsu/ inside it (they
    keep top-level folders in the checkout; import-linter reads one folder per package)."""
    skip = shutil.ignore_patterns("*.safetensors", "__pycache__")
    shutil.copytree(ROOT / "react_cosim", folder / "react_cosim", ignore=skip)
    for pkg in ("vehicle", "rsu"):
        shutil.copytree(ROOT / pkg, folder / "react_cosim" / pkg, ignore=skip)
    shutil.copy(ROOT / "pyproject.toml", folder / "pyproject.toml")
    return folder


def _lint(folder):
    exe = shutil.which("lint-imports") or str(ROOT / ".venv" / "bin" / "lint-imports")
    env = {"PYTHONPATH": str(folder), "PATH": str(Path(exe).parent) + ":/usr/bin:/bin"}
    return subprocess.run([exe or sys.executable, "--config", str(folder / "pyproject.toml")], cwd=folder,
                          capture_output=True, text=True, timeout=300, env=env)


def test_import_contracts_are_kept(tmp_path):
    out = _lint(_installed_layout(tmp_path))
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "Contracts: 7 kept, 0 broken." in out.stdout


def test_a_forbidden_import_is_caught(tmp_path):
    """The contracts can fail: a copy of the tree where the sim imports the ego role breaks them."""
    _installed_layout(tmp_path)
    host = tmp_path / "react_cosim" / "sim" / "host.py"
    host.write_text(host.read_text() + "\nimport react_cosim.vehicle.agent  # noqa\n")
    station = tmp_path / "react_cosim" / "rsu" / "station.py"  # an image library, the database, a figure
    station.write_text(station.read_text() + "\nimport cv2  # noqa\nimport duckdb  # noqa\nimport matplotlib  # noqa\n")
    out = _lint(tmp_path)
    assert out.returncode != 0
    assert "react_cosim.sim.host -> react_cosim.vehicle.agent" in out.stdout
    for lib in ("cv2", "duckdb", "matplotlib"):
        assert f"react_cosim.rsu.station -> {lib}" in out.stdout
