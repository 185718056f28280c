"""Release bookkeeping: the version lives in one place and CHANGELOG.md has its section; the
package ships its type annotations (py.typed)."""
import re

import pytest
from conftest import ROOT

import react_cosim

tomllib = pytest.importorskip("tomllib")  # Python 3.11+


def test_the_version_has_one_home_and_a_changelog_section():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "react_cosim.__version__"}
    releases = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - \d{4}-\d{2}-\d{2}$", (ROOT / "CHANGELOG.md").read_text(encoding="utf-8"),
                          flags=re.M)
    assert releases and releases[0] == react_cosim.__version__, (releases[:3], react_cosim.__version__)


def test_py_typed_is_shipped():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert (ROOT / "react_cosim" / "py.typed").is_file()
    assert "py.typed" in project["tool"]["setuptools"]["package-data"]["react_cosim"]
