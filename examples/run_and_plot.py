"""Run a paper scenario and write the figures its paper plots.

Run: python examples/run_and_plot.py [OUT_DIR]   (headless)
"""

import sys
import tempfile
from pathlib import Path

import mmrbd
from mmrbd.plots import plot_result

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="mmrbd-"))
result = mmrbd.run_scenario("rigatos-2", duration=6.0)    # Rigatos et al., our test 2
for png in plot_result(result, out):                       # paths, outputs, d vs d̂, inputs…
    print("wrote", png)
print(mmrbd.compute_metrics(result)["tail_rms_error"])
