"""The layer, independence and forbidden-import contracts of pyproject.toml hold (import-linter)."""
import shutil
import subprocess
import sys

from conftest import ROOT


def test_import_contracts_are_kept():
    exe = shutil.which("lint-imports") or str(ROOT / ".venv" / "bin" / "lint-imports")
    out = subprocess.run([exe, "--config", str(ROOT / "pyproject.toml")], cwd=ROOT, capture_output=True,
                         text=True, timeout=300, env=None)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "Contracts: 7 kept, 0 broken." in out.stdout


def test_a_forbidden_import_is_caught(tmp_path):
    """The contracts can fail: a copy of the tree where the sim imports the ego role breaks them."""
    for pkg in ("react_cosim", "vehicle", "rsu"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("*.safetensors", "__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    host = tmp_path / "react_cosim" / "sim" / "host.py"
    host.write_text(host.read_text() + "\nimport vehicle.agent  # noqa\n")
    station = tmp_path / "rsu" / "station.py"  # a figure, an image library and the database outside their homes
    station.write_text(station.read_text() + "\nimport cv2  # noqa\nimport duckdb  # noqa\nimport matplotlib  # noqa\n")
    exe = shutil.which("lint-imports")
    env = {"PYTHONPATH": str(tmp_path), "PATH": str(ROOT / ".venv" / "bin") + ":/usr/bin:/bin"}
    out = subprocess.run([exe or sys.executable, "--config", str(tmp_path / "pyproject.toml")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode != 0
    assert "react_cosim.sim.host -> vehicle.agent" in out.stdout
    for lib in ("cv2", "duckdb", "matplotlib"):
        assert f"rsu.station -> {lib}" in out.stdout
