"""Package metadata in one place: mmrbd.__version__ is the installed distribution's version,
which is pyproject.toml's; the license is BSD-3-Clause; the paper URDFs are package data.
(`make package`, run by CI, builds the wheel and the sdist and runs the wheel outside the
checkout.)"""

from __future__ import annotations

import re
from importlib.metadata import metadata
from importlib.resources import files
from pathlib import Path

import mmrbd

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = (ROOT / "pyproject.toml").read_text()


def test_version_comes_from_pyproject():
    declared = re.search(r'^version = "([^"]+)"', PYPROJECT, re.MULTILINE)
    assert declared is not None
    assert mmrbd.__version__ == declared.group(1) == metadata("mmrbd")["Version"]
    assert f"## {mmrbd.__version__}" in (ROOT / "CHANGELOG.md").read_text()


def test_license_is_bsd_3_clause():
    assert re.search(r'^license = "BSD-3-Clause"$', PYPROJECT, re.MULTILINE)
    assert (ROOT / "LICENSE").read_text().startswith("BSD 3-Clause License")
    assert metadata("mmrbd")["License-Expression"] == "BSD-3-Clause"


def test_paper_urdfs_are_package_data():
    packaged = {p.name for p in files("mmrbd.urdf").iterdir() if p.name.endswith(".urdf")}
    assert packaged == {p.name for p in (ROOT / "urdf").glob("*.urdf")}
    assert len(packaged) == 6
