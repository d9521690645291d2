"""examples/paper_figures.py on a very short span: every paper's figures are written, are PNGs
with something drawn on them, and the summary holds the numbers docs/paper_figures.md quotes;
plus panel_figure's bad input."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from mmrbd.errors import ConfigurationError
from mmrbd.plots import Panel, panel_figure

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "paper_figures.py"
FIGURES = {"dongxu": ["fig2", "fig3"], "gpi": [f"fig{i}" for i in range(2, 10)],
           "rigatos": ["fig3", "fig4", "fig5", "fig6"]}


def _script():
    spec = importlib.util.spec_from_file_location("paper_figures", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_paper_figures_smoke(tmp_path):
    mod = _script()
    assert mod.main(["--out", str(tmp_path), "--span", "0.05"]) == 0
    for paper, figs in FIGURES.items():
        for f in figs:
            png = tmp_path / paper / f"{f}.png"
            assert png.stat().st_size > 10_000, png
            img = imread(png)
            assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
            assert np.std(img[..., :3]) > 0.05  # not a blank canvas
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["dongxu"]["span_s"] == 0.05
    assert set(summary["dongxu"]["q_error"]) == {"x", "y", "theta", "joint1", "joint2", "joint3"}
    assert summary["gpi"]["mass_error"]["scenario"] == "gpi-mass-error"
    assert "d5" in summary["rigatos"]["disturbance_estimate_rms_second_half"]


def test_settling_time_and_panel_figure(tmp_path):
    mod = _script()
    t = np.linspace(0.0, 10.0, 1001)
    e = np.exp(-t)  # |e| ≤ 5 % of its peak from t = ln 20 on
    assert mod.settling_time(t, e) == pytest.approx(np.log(20.0), abs=0.011)
    assert np.isnan(mod.settling_time(t, np.sin(t) * 0 + np.r_[np.zeros(1000), 1.0]))
    p = panel_figure([Panel([(t, e, "b", "e")], ylabel="e [m]")], tmp_path / "a" / "p.png", "t")
    assert p.exists() and p.stat().st_size > 5_000
    with pytest.raises(ConfigurationError, match="Panel"):
        panel_figure([], tmp_path / "x.png")
    with pytest.raises(ConfigurationError, match="columns"):
        panel_figure([Panel([(t, e, "b", None)])], tmp_path / "x.png", columns=0)
