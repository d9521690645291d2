"""The papers' figures side by side (issue #15, item 5): for each paper, the run of mmrbd's
scenario for the case the paper plots, drawn panel by panel with the paper's axes, units and
span, and the numbers docs/paper_figures.md compares with the paper's text.

* Dong and Xu, Figs. 2-3: ``dongxu`` (the robust law, 15-20 % mass errors, digital 1 kHz):
  (q − q*) and (q̇ − q̇*) against t, all coordinates on one axis each, 30 s (the paper gives
  no span; the scenario's).
* Morales, Sira-Ramírez, Somolinos, Figs. 2-5 (accurate model, ``gpi``) and 6-9 (5 % mass
  error, ``gpi-mass-error``): the path of O in the (x, y) plane, the flat outputs x, y, F, the
  angles θ, θ1, θ2 and the inputs τr, τl, τ1 against t, 100 s.
* Rigatos et al., Test 1, Figs. 3-6 (``rigatos-1``, DKF compensation on): (a)/(b) panels as
  captioned, real value blue, estimate green, reference red (the paper's colours, Sec. 6),
  20 s (the one t-axis tick the OCR keeps is "20 t (sec)").

Writes ``<out>/<paper>/figN.png`` and ``<out>/summary.json``. Usage::

    .venv/bin/python examples/paper_figures.py --out out/paper_figures
    .venv/bin/python examples/paper_figures.py --span 0.2 --papers dongxu   # smoke run
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mmrbd.metrics import tracking_error
from mmrbd.plots import Panel, panel_figure
from mmrbd.scenarios.runner import run_scenario

#: paper → (scenario(s), span [s] of its figures)
SPANS = {"dongxu": 30.0, "gpi": 100.0, "rigatos": 20.0}
COLOURS = "bgrcmyk"


def settling_time(t: np.ndarray, err: np.ndarray, fraction: float = 0.05) -> float:
    """The first time after which |err| stays ≤ ``fraction`` × max |err| (NaN if never)."""
    a = np.abs(np.asarray(err, float))
    above = np.flatnonzero(a > fraction * a.max())
    if above.size == 0:
        return float(t[0])
    k = above[-1] + 1
    return float(t[k]) if k < t.size else float("nan")


def _stats(t: np.ndarray, e: np.ndarray, names: tuple[str, ...]) -> dict[str, Any]:
    """Per channel: initial, peak and final |e| and the 5 % settling time."""
    return {n: {"initial": float(abs(e[0, i])), "peak": float(np.abs(e[:, i]).max()),
                "final": float(abs(e[-1, i])), "settling_5pct_s": settling_time(t, e[:, i])}
            for i, n in enumerate(names)}


def _lines(t: np.ndarray, data: np.ndarray, names: tuple[str, ...], unit: Callable[[str], str]
           ) -> list[tuple[Any, Any, str, str | None]]:
    return [(t, data[:, i], COLOURS[i % 7], f"{n} [{unit(n)}]") for i, n in enumerate(names)]


def dongxu(out: Path, span: float) -> dict[str, Any]:
    """Figs. 2 and 3: (q − q*) and (q̇ − q̇*)."""
    r = run_scenario("dongxu", progress=False, duration=span)
    t, names = r.t, r.velocity_names
    e = tracking_error(r)
    ed = np.asarray(r.logs["qdot"]) - np.asarray(r.logs["qdot_ref"])
    def length(n: str) -> str:
        return "m" if n in ("x", "y") else "rad"

    panel_figure([Panel(_lines(t, e, names, length), ylabel="q − q* [m | rad]",
                        xlim=(0.0, span), legend={"ncol": 3})],
                 out / "fig2.png", "Dong–Xu Fig. 2: response of (q − q*), scenario dongxu",
                 size=(7.5, 4.2))
    panel_figure([Panel(_lines(t, ed, names, lambda n: length(n) + "/s"),
                        ylabel="q̇ − q̇* [m/s | rad/s]", xlim=(0.0, span), legend={"ncol": 3})],
                 out / "fig3.png", "Dong–Xu Fig. 3: response of (q̇ − q̇*), scenario dongxu",
                 size=(7.5, 4.2))
    return {"scenario": "dongxu", "span_s": span, "q_error": _stats(t, e, names),
            "qdot_error": _stats(t, ed, names),
            "peak_abs_tau": dict(zip(r.input_names, np.abs(r.tau).max(0).tolist()))}


def _gpi_case(scenario: str, out: Path, first: int, span: float) -> dict[str, Any]:
    """Figs. first..first+3: the plane path, flat outputs, angles, inputs."""
    r = run_scenario(scenario, progress=False, duration=span)
    t, y, yr = r.t, r.y, r.y_ref
    tag = "accurate model" if first == 2 else "5 % mass error"
    ref = [(yr[:, 0], yr[:, 1], "r--", "reference (x*, y*)"),
           (y[:, 0], y[:, 1], "b", "point O")]
    panel_figure([Panel(ref, xlabel="x [m]", ylabel="y [m]", equal=True)],
                 out / f"fig{first}.png", f"Morales et al. Fig. {first}: position of O ({tag})",
                 size=(5.6, 5.2))
    units = ("m", "m", "rad")
    panel_figure([Panel([(t, yr[:, i], "r--", f"{n}*"), (t, y[:, i], "b", n)],
                        ylabel=f"{n} [{u}]", xlim=(0.0, span))
                  for i, (n, u) in enumerate(zip(r.y_names, units))],
                 out / f"fig{first + 1}.png", f"Morales et al. Fig. {first + 1}: flat outputs "
                 f"({tag})", size=(7.0, 7.0))
    labels = {"theta": "θ", "theta1": "θ1", "theta2": "θ2"}
    panel_figure([Panel([(t, r.q[:, r.velocity_names.index(n)], "b", None)],
                        ylabel=f"{s} [rad]", xlim=(0.0, span)) for n, s in labels.items()],
                 out / f"fig{first + 2}.png", f"Morales et al. Fig. {first + 2}: orientation θ "
                 f"and joint angles θ1, θ2 ({tag})", size=(7.0, 7.0))
    taus = ("τr", "τl", "τ1")
    panel_figure([Panel([(t, r.tau[:, i], "b", None)], ylabel=f"{s} [N m]", xlim=(0.0, span))
                  for i, s in enumerate(taus)],
                 out / f"fig{first + 3}.png", f"Morales et al. Fig. {first + 3}: inputs ({tag})",
                 size=(7.0, 7.0))
    e = r.error
    dist = np.hypot(e[:, 0], e[:, 1])
    return {"scenario": scenario, "span_s": span, "outputs": _stats(t, e, r.y_names),
            "position_error": {"initial": float(dist[0]), "final": float(dist[-1]),
                               "settling_5pct_s": settling_time(t, dist)},
            "peak_abs_tau": dict(zip(taus, np.abs(r.tau).max(0).tolist()))}


def gpi(out: Path, span: float) -> dict[str, Any]:
    return {"accurate": _gpi_case("gpi", out, 2, span),
            "mass_error": _gpi_case("gpi-mass-error", out, 6, span)}


def rigatos(out: Path, span: float) -> dict[str, Any]:
    """Test 1, Figs. 3-6."""
    r = run_scenario("rigatos-1", progress=False, duration=span)
    t, y, yr, yh = r.t, r.y, r.y_ref, np.asarray(r.logs["y_hat"])
    ee, eer = np.asarray(r.logs["ee"]), np.asarray(r.logs["ee_ref"])
    panel_figure([
        Panel([(yr[:, 0], yr[:, 1], "ro", "reference"), (y[:, 0], y[:, 1], "b", "vehicle")],
              xlabel="X [m]", ylabel="Y [m]", title="(a) vehicle", equal=True),
        Panel([(eer[:, 0], eer[:, 2], "ro", "reference"),
               (ee[:, 0], ee[:, 2], "b", "end effector")],
              xlabel="x [m]", ylabel="z [m]", title="(b) end effector (vertical plane)",
              equal=True)],
        out / "fig3.png", "Rigatos et al. Fig. 3 (Test 1): tracking of the reference path",
        columns=2, size=(10.0, 4.6))
    sym = ("x1 = X [m]", "x3 = Y [m]", "x5 = ψ [rad]", "x7 = θ1 [rad]", "x9 = θ2 [rad]")

    def state(i: int) -> Panel:
        return Panel([(t, yr[:, i], "r", None), (t, yh[:, i], "g", None), (t, y[:, i], "b", None)],
                     ylabel=sym[i], xlabel="t (sec)", xlim=(0.0, span),
                     title="(a)" if i == 0 else "(b)" if i == 3 else "")

    panel_figure([state(i) for i in range(5)], out / "fig4.png",
                 "Rigatos et al. Fig. 4 (Test 1): states (blue), estimates (green), "
                 "setpoints (red)",
                 columns=1, size=(7.0, 11.0))
    d, dh = np.asarray(r.logs["d"]), np.asarray(r.logs["d_hat"])
    dunit = ("m/s²", "m/s²", "rad/s²", "rad/s²", "rad/s²")
    panel_figure([Panel([(t, d[:, i], "b", None), (t, dh[:, i], "g", None)],
                        ylabel=f"d{i + 1} [{dunit[i]}]", xlabel="t (sec)", xlim=(0.0, span),
                        title="(a)" if i == 0 else "(b)" if i == 3 else "") for i in range(5)],
                 out / "fig5.png", "Rigatos et al. Fig. 5 (Test 1): disturbances (blue) and "
                 "DKF estimates (green)", size=(7.0, 11.0))
    uname = ("u1 = F_X [N]", "u2 = F_Y [N]", "u3 = T_Z [N m]", "u4 = T1 [N m]", "u5 = T2 [N m]")
    panel_figure([Panel([(t, r.tau[:, i], "b", None)], ylabel=uname[i], xlabel="t (sec)",
                        xlim=(0.0, span), title="(a)" if i == 0 else "(b)" if i == 3 else "")
                  for i in range(5)],
                 out / "fig6.png", "Rigatos et al. Fig. 6 (Test 1): control inputs",
                 size=(7.0, 11.0))
    half = t >= t[-1] / 2
    return {"scenario": "rigatos-1", "span_s": span, "outputs": _stats(t, r.error, r.y_names),
            "disturbance_estimate_rms_second_half": dict(zip(
                [f"d{i + 1}" for i in range(5)],
                np.sqrt(np.mean((d[half] - dh[half]) ** 2, axis=0)).tolist())),
            "disturbance_rms_second_half": dict(zip(
                [f"d{i + 1}" for i in range(5)], np.sqrt(np.mean(d[half] ** 2, axis=0)).tolist())),
            "peak_abs_tau": dict(zip(r.input_names, np.abs(r.tau).max(0).tolist()))}


PAPERS: dict[str, Callable[[Path, float], dict[str, Any]]] = {
    "dongxu": dongxu, "gpi": gpi, "rigatos": rigatos}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/paper_figures"))
    ap.add_argument("--papers", nargs="+", choices=sorted(PAPERS), default=sorted(PAPERS))
    ap.add_argument("--span", type=float, default=None,
                    help="override every run's span [s] (a smoke run; the papers' spans "
                         "otherwise)")
    a = ap.parse_args(argv)
    summary: dict[str, Any] = {}
    for name in a.papers:
        span = SPANS[name] if a.span is None else a.span
        summary[name] = PAPERS[name](a.out / name, span)
        print(f"{name}: {span:g} s, figures in {a.out / name}", flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
