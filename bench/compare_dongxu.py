"""The Dong–Xu comparison of issue #15 under the protocol of :mod:`mmrbd.compare` (long runs;
not part of the tests).

For ``dongxu`` and ``dongxu-friction``, all under saturation (``saturate=True``):

* ``ct``: computed torque (the same law with ρ = χ = 0) over kp_scale ∈ {0.5, 1, 2, 4, 8, 16};
* ``robust``: the robust law (split form) with the old bounds from the plant's truth
  (``bounds="truth"``, for reference) and with a-priori bounds (20 % of each link's nominal
  parameters, stated friction × 1.2), at kp_scale 1; ``robust-kp``: the a-priori law at
  kp_scale 0.5, 2 and 4;
* ``outside``: the plant's masses all +40 % (outside the 20 % ball): the a-priori robust law
  and CT at every kp_scale of the sweep;
* ``adaptive``: Slotine–Li adaptive (:mod:`mmrbd.controllers.adaptive`) over γ, at kp_scale 1,
  with and without the +40 % plant; ``adaptive-kp``: the same at kp_scale 4.
* ``sliding``: boundary-layer sliding mode (:mod:`mmrbd.controllers.sliding_mode`; switching
  gain from the same a-priori 20 % / stated-friction bounds as the robust law, φ = 0.01) over
  kp_scale ∈ ``SLIDING_KP``; ``sliding-outside``: the same on the +40 % plant; ``sliding-phi``
  (``sliding-phi-kp4``): the layer φ ∈ ``PHIS`` at kp_scale 1 (4, the best of the kp sweep);
  ``sliding-phi-kp4-outside``: the same on the +40 % plant.

Each finished run appends one JSON line to ``--out`` (default bench/out/compare_dongxu.jsonl),
so an interrupted bench keeps what it finished; ``--table`` prints the markdown table of a
JSONL file (the best CT of each sweep marked), ``--summary`` the headline table. Usage::

    .venv/bin/python bench/compare_dongxu.py --duration 60 --families ct robust
    .venv/bin/python bench/compare_dongxu.py --table bench/out/compare_dongxu.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mmrbd.compare import BASELINE_SWEEPS, DURATION, WINDOW, best, markdown_table, run_case

KP_SCALES = BASELINE_SWEEPS["computed-torque"][1]
GAMMAS = BASELINE_SWEEPS["slotine-li-adaptive"][1]
# the sliding-mode sweep, most informative first (an interrupted bench keeps those)
SLIDING_KP = tuple(sorted(BASELINE_SWEEPS["sliding-mode"][1],
                          key=lambda s: (abs(math.log2(s) - 1.0), s)))
PHIS = (0.001, 0.003, 0.03, 0.1)
SCENARIOS = ("dongxu", "dongxu-friction")
INPUTS = ("wheel_right", "wheel_left", "joint1", "joint2", "joint3")
OUTSIDE = 1.4  # plant masses × 1.4: outside the 20 % ball


def _adaptive(scenario: str) -> Any:
    from mmrbd.controllers.adaptive import adaptive_scenario

    def run(**kw: Any) -> Any:
        return adaptive_scenario(f"{scenario}-ct", **kw)

    run.__name__ = f"{scenario}-adaptive"
    return run


def _sliding(scenario: str) -> Any:
    from mmrbd.controllers.sliding_mode import sliding_mode_scenario

    def run(**kw: Any) -> Any:
        return sliding_mode_scenario(scenario, **kw)

    run.__name__ = f"{scenario}-sliding-mode"
    return run


def cases(scenario: str, families: set[str]) -> Iterator[tuple[str, Any, dict[str, Any]]]:
    """(label, source, options) of every case of ``families`` for ``scenario``."""
    ct = f"{scenario}-ct"
    if "ct" in families:
        for s in KP_SCALES:
            yield f"{scenario} · CT kp×{s:g}", ct, {"kp_scale": s}
    if "robust" in families:
        yield f"{scenario} · robust, bounds from truth", scenario, {"bounds": "truth"}
        yield f"{scenario} · robust, a-priori 20 %", scenario, {"bounds": "a-priori"}
    if "robust-kp" in families:  # the robust law up to the gain the baselines' sweeps found best
        for s in (0.5, 2.0, 4.0):
            yield (f"{scenario} · robust, a-priori 20 % kp×{s:g}", scenario,
                   {"bounds": "a-priori", "kp_scale": s})
    if "outside" in families:
        yield (f"{scenario} +40 % · robust, a-priori 20 %", scenario,
               {"bounds": "a-priori", "plant_masses": OUTSIDE})
        for s in KP_SCALES:
            yield (f"{scenario} +40 % · CT kp×{s:g}", ct,
                   {"kp_scale": s, "plant_masses": OUTSIDE})
    if "adaptive" in families:
        for g in GAMMAS:
            yield f"{scenario} · adaptive γ={g:g}", _adaptive(scenario), {"gamma": g}
        for g in GAMMAS:
            yield (f"{scenario} +40 % · adaptive γ={g:g}", _adaptive(scenario),
                   {"gamma": g, "plant_masses": OUTSIDE})
    if "adaptive-kp" in families:  # adaptive on top of the CT gain the sweep found best
        for g in GAMMAS:
            yield (f"{scenario} · adaptive γ={g:g} kp×4", _adaptive(scenario),
                   {"gamma": g, "kp_scale": 4.0})
    if "sliding" in families:
        for s in SLIDING_KP:
            yield f"{scenario} · sliding mode kp×{s:g}", _sliding(scenario), {"kp_scale": s}
    if "sliding-outside" in families:
        for s in SLIDING_KP:
            yield (f"{scenario} +40 % · sliding mode kp×{s:g}", _sliding(scenario),
                   {"kp_scale": s, "plant_masses": OUTSIDE})
    for fam, kp in (("sliding-phi", 1.0), ("sliding-phi-kp4", 4.0)):
        if fam in families:
            for phi in PHIS:
                yield (f"{scenario} · sliding mode φ={phi:g} kp×{kp:g}", _sliding(scenario),
                       {"phi": phi, "kp_scale": kp})
        if fam + "-outside" in families:
            for phi in PHIS:
                yield (f"{scenario} +40 % · sliding mode φ={phi:g} kp×{kp:g}",
                       _sliding(scenario), {"phi": phi, "kp_scale": kp, "plant_masses": OUTSIDE})


def table(path: Path) -> str:
    """Markdown of a JSONL file: per scenario group, the rows, the best CT and the best
    sliding-mode run marked."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(r["case"].split(" · ")[0], []).append(r)
    out = []
    for g, rs in groups.items():
        for kind in ("CT", "sliding mode"):
            of = [r for r in rs if f"· {kind}" in r["case"]]
            if of:
                try:
                    b = best(of)
                    b["case"] += f" **(best {kind})**"
                except Exception:  # no successful run of that kind: nothing to mark
                    pass
        w = rs[0].get("window_s", WINDOW)
        out.append(f"**{g}** (scored on the last {w:g} s of "
                   f"{rs[0].get('duration_s', float('nan')):g} s runs)\n")
        out.append(markdown_table(rs, INPUTS, w) + "\n")
    return "\n".join(out)


def _pick(rows: list[dict[str, Any]], kind: str) -> dict[str, Any] | None:
    """The best row of a kind ("CT", "robust, a-priori", "adaptive", "sliding mode") by tail
    max, or None."""
    of = [r for r in rows if r["case"].split(" · ")[1].startswith(kind)]
    try:
        return dict(best(of))
    except Exception:  # none of that kind ran or succeeded
        return None


def summary(path: Path) -> str:
    """Headline markdown: per group the best CT, the a-priori robust law, the best adaptive
    and the best sliding-mode law: tail max / RMS, the peak commanded |τ| over the inputs as a
    share of each limit, the total time clipped, and the best CT's tail max over this law's."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(r["case"].split(" · ")[0], []).append(r)
    from mmrbd.paper_robots import load_paper_robot

    lim = dict(zip(INPUTS, load_paper_robot("dongxu").input_limits, strict=True))
    head = ("| plant | law (best of its sweep) | max ‖e‖ last 10 s | RMS ‖e‖ last 10 s | "
            "peak commanded τ / limit (input) | time clipped, all inputs [s] | "
            "best CT / this |\n|---|---|---|---|---|---|---|")
    out = [head]
    for g, rs in groups.items():
        ct = _pick(rs, "CT")
        for kind in ("CT", "robust, a-priori", "adaptive", "sliding mode"):
            r = _pick(rs, kind)
            if r is None:
                continue
            share = {n: r["peak_tau_cmd"][n] / lim[n] for n in INPUTS}
            worst = max(share, key=lambda n: share[n])
            ratio = f"{ct['tail_max'] / r['tail_max']:.2f}" if ct else "—"
            out.append(f"| {g} | {r['case'].split(' · ')[1]} | {r['tail_max']:.3g} | "
                       f"{r['tail_rms']:.3g} | {share[worst]:.2f} ({worst}) | "
                       f"{sum(r['saturated_s'].values()):.3g} | {ratio} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=DURATION)
    ap.add_argument("--window", type=float, default=WINDOW)
    ap.add_argument("--families", nargs="+", default=["ct", "robust", "outside", "adaptive"])
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--only", nargs="+", default=None,
                    help="run only the cases whose label ends with ' · ' + one of these")
    ap.add_argument("--out", type=Path, default=Path("bench/out/compare_dongxu.jsonl"))
    ap.add_argument("--table", type=Path, help="print the markdown table of a JSONL file")
    ap.add_argument("--summary", type=Path, help="print the headline table of a JSONL file")
    a = ap.parse_args(argv)
    if a.table is not None:
        print(table(a.table))
        return 0
    if a.summary is not None:
        print(summary(a.summary))
        return 0
    a.out.parent.mkdir(parents=True, exist_ok=True)
    common = {"saturate": True, "duration": a.duration}
    for sc in a.scenarios:
        for label, source, opts in cases(sc, set(a.families)):
            if a.only and not any(label.endswith(" · " + o) for o in a.only):
                continue
            row = run_case(label, source, common, window=a.window, **opts)
            with a.out.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(f"{label}: {row.get('tail_max', '-')} {row['status']} "
                  f"({row.get('wall_time_s', 0):.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
