"""MkDocs hook: stage the package as it is installed, for mkdocstrings.

The docstrings use Sphinx roles (``:class:`~mmrbd.Robot```), which Markdown would print as they
are; the staged copies show them as inline code (``Robot``; the full name without the ``~``).

The wheel maps the source folders ``controllers/`` and ``urdf/`` into the package as
``mmrbd.controllers`` and ``mmrbd.urdf`` (pyproject.toml, ``package-dir``). griffe, which reads the
sources for mkdocstrings, looks for ``mmrbd.controllers`` under ``mmrbd/`` only, so this hook builds
``build/docs-src/mmrbd``, a copy with the installed layout, before the pages render (griffe
resolves symbolic links, so they would not do).
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Any

from mkdocs.plugins import event_priority

ROOT = Path(__file__).resolve().parents[2]
STAGE = ROOT / "build" / "docs-src"
LAYOUT = {"mmrbd": ROOT / "mmrbd", "mmrbd/controllers": ROOT / "controllers",
          "mmrbd/urdf": ROOT / "urdf"}


_ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):`(~?)([\w.]+)(\(\))?`")


def _role_as_code(m: re.Match[str]) -> str:
    name = m.group(2).rsplit(".", 1)[-1] if m.group(1) else m.group(2)
    return f"`{name}{m.group(3) or ''}`"


def _copy_sources(source: Path, dest: Path) -> None:
    shutil.copytree(source, dest, dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.urdf"))
    for py in dest.rglob("*.py"):
        py.write_text(_ROLE.sub(_role_as_code, py.read_text(encoding="utf-8")), encoding="utf-8")


@event_priority(100)  # before mkdocstrings reads its `paths` (a missing folder is dropped)
def on_config(config: Any) -> Any:
    shutil.rmtree(STAGE, ignore_errors=True)
    for target, source in LAYOUT.items():
        _copy_sources(source, STAGE / target)
    return config
