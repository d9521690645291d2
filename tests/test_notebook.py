"""examples/tour.ipynb runs headless from top to bottom (nbclient, a fresh kernel), and shows
what it promises: the robot's summary, the checks, a plot and the inline Meshcat page."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "tour.ipynb"


def _outputs(cell) -> str:
    parts = []
    for out in cell.get("outputs", []):
        parts.append(out.get("text", ""))
        for mime, data in out.get("data", {}).items():
            parts.append(f"[{mime}]" + (data if isinstance(data, str) else ""))
    return "".join(parts)


@pytest.mark.slow
def test_tour_notebook_runs_headless(tmp_path, monkeypatch):
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend draws PNGs
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        "commit the notebook without outputs"
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = [_outputs(c) for c in nb.cells if c.cell_type == "code"]
    assert "nq = nv = 5" in text[1]                       # the summary
    assert "‖J S‖" in text[2] or "checks pass" in text[2]     # the checks and their numbers
    assert "samples, real-time factor" in text[3] and "final |e|" in text[3]
    assert "[image/png]" in text[4]                       # the plot
    assert "<iframe srcdoc=" in text[5] and "animation.html" in text[5]
    assert "run.mcap" in text[5]
