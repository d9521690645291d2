"""Run a paper scenario for a few seconds, write its figures and a self-contained HTML animation.

Run: python examples/export_animation.py [OUT_DIR]   (headless; open OUT_DIR/animation.html)
"""

import sys
import tempfile
from pathlib import Path

import mmrbd
from mmrbd.plots import plot_result
from mmrbd.viz import export_html

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="mmrbd-"))
result = mmrbd.run_scenario("gpi", duration=5.0)          # GPI controller, Morales et al.
pngs = plot_result(result, out)                             # what the paper plots
html = export_html(mmrbd.load_paper_robot("gpi"), result, out / "animation.html", fps=10)
print(f"final |e| = {abs(result.error[-1]).round(4)}; wrote {len(pngs)} figures and {html}")
