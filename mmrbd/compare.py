"""The honest comparison protocol (issue #15): how two controllers are run and scored.

Rules (each is code here, not a convention):

1. **Same limits.** Every case of a comparison runs with the same ``common`` scenario options
   (:func:`run_case` passes them unchanged), in particular ``saturate=True``: the applied
   torques are clipped at the URDF effort limits (:mod:`mmrbd.controllers.saturation`).
2. **Converged windows.** Runs last ``DURATION`` = 60 s and are scored on the last
   ``WINDOW`` = 10 s only (:func:`score`): max and RMS over the window of ‖q − q*‖ (the
   Euclidean norm over x, y [m], θ [rad, wrapped] and the arm joints [rad]: mixed units, the
   same for every controller), the peak |τ| per input over the whole run (applied, and
   commanded before clipping), and the time each input spent clipped.
3. **Best baseline.** A baseline is swept over its gain (:func:`sweep`) and the comparison uses
   its best setting by the window's max error (:func:`best`), never one hand-picked setting. A
   setting that fails (diverges, or a controller refuses its configuration) is reported as such
   and not chosen.
4. **A-priori bounds.** Robust bounds come from stated fractions of the nominal parameters
   (the scenarios' ``bounds="a-priori"``), never from the plant's truth; a case with the truth
   outside the ball is reported next to it. The same stated bounds set the sliding-mode
   baseline's switching gain.
5. **Baselines.** Computed torque (the robust law with ρ = χ = 0, swept over ``kp_scale``),
   Slotine–Li adaptive control (:mod:`mmrbd.controllers.adaptive`, swept over γ) and
   boundary-layer sliding mode (:mod:`mmrbd.controllers.sliding_mode`, swept over
   ``kp_scale``; ``bench/compare_dongxu.py`` also sweeps its layer φ), all on the same reduced
   model, the same reference and the same limits; :data:`BASELINE_SWEEPS` names each one's
   swept option and values.

Rows are plain dicts (JSON-serialisable); :func:`markdown_table` prints them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ConfigurationError, MmrbdError
from .metrics import tracking_error
from .result import SimulationResult

__all__ = ["BASELINE_SWEEPS", "DURATION", "WINDOW", "best", "markdown_table", "run_case",
           "saturated_time", "score", "sweep"]

#: run length [s] and the scored tail window [s] of the protocol
DURATION, WINDOW = 60.0, 10.0

#: baseline → (swept option, its values): the sweeps a comparison runs for each baseline
BASELINE_SWEEPS: dict[str, tuple[str, tuple[float, ...]]] = {
    "computed-torque": ("kp_scale", (0.5, 1.0, 2.0, 4.0, 8.0, 16.0)),
    "slotine-li-adaptive": ("gamma", (0.01, 0.1, 1.0)),
    "sliding-mode": ("kp_scale", (0.5, 1.0, 2.0, 4.0, 8.0, 16.0)),
}


def saturated_time(result: SimulationResult) -> dict[str, float]:
    """{input: time [s] its command was clipped}: the saturation wrapper's count
    (``meta["saturation"]``) or, without clipping, the time the plant got |τ| ≥ limit."""
    sat = result.meta.get("saturation")
    if sat is not None:
        return {k: float(v["saturated_time_s"]) for k, v in sat.items()}
    span = float(result.t[-1] - result.t[0])
    return {k: float(v["fraction_at_limit"]) * span
            for k, v in result.meta.get("input_saturation", {}).items()}


def score(result: SimulationResult, window: float = WINDOW) -> dict[str, Any]:
    """The protocol's numbers of one run: ``tail_max`` and ``tail_rms`` of ‖q − q*‖ over the
    last ``window`` seconds, ``peak_tau`` / ``peak_tau_cmd`` {input: peak |τ|} [N m | N]
    applied / commanded, and ``saturated_s`` {input: s}."""
    if not (math.isfinite(window) and window > 0):
        raise ConfigurationError(f"window must be a finite duration > 0 s, got {window!r}")
    t = np.asarray(result.t)
    span = float(t[-1] - t[0])
    if window > span + 1e-9:
        raise ConfigurationError(f"window {window} s is longer than the run ({span:.6g} s)")
    if result.y.size == 0:
        raise ConfigurationError("the result has no tracked outputs (y, y_ref) to score")
    norm = np.linalg.norm(tracking_error(result), axis=1)
    tail = norm[t >= t[-1] - window - 1e-9]
    tau = np.abs(np.asarray(result.tau))
    peak = {n: float(tau[:, i].max()) for i, n in enumerate(result.input_names)}
    cmd = result.meta.get("saturation")
    return {
        "tail_max": float(tail.max()), "tail_rms": float(np.sqrt(np.mean(tail ** 2))),
        "window_s": float(window), "duration_s": span,
        "peak_tau": peak,
        "peak_tau_cmd": ({k: float(v["peak_commanded"]) for k, v in cmd.items()}
                         if cmd is not None else dict(peak)),
        "saturated_s": saturated_time(result),
    }


def run_case(label: str, source: Any, common: Mapping[str, Any], *, window: float = WINDOW,
             run: Callable[..., SimulationResult] | None = None, **options: Any
             ) -> dict[str, Any]:
    """Run one case and score it: ``source`` (a scenario name, or a callable
    ``(**options) -> SimulationResult``) with ``common`` (the comparison's shared options, e.g.
    ``saturate``, ``duration``) and the case's own ``options`` (e.g. ``kp_scale``). A run that
    fails with an :class:`~mmrbd.errors.MmrbdError` gives a row with ``status`` naming it.

    Raises:
        ConfigurationError: an option given both in ``common`` and in ``options`` (a case may
            not change the shared limits).
    """
    clash = sorted(set(common) & set(options))
    if clash:
        raise ConfigurationError(f"case {label!r} overrides the comparison's common options "
                                 f"{clash}: every case runs under the same limits")
    kwargs = {**common, **options}
    row: dict[str, Any] = {"case": label, "source": source if isinstance(source, str) else
                           getattr(source, "__name__", "callable"),
                           "options": {k: v for k, v in options.items()}}
    try:
        if callable(source):
            result = source(**kwargs)
        else:
            if run is None:
                from .scenarios.runner import run_scenario
                run = run_scenario
            result = run(source, progress=False, **kwargs)
    except MmrbdError as exc:
        row["status"] = f"failed: {type(exc).__name__}: {str(exc).splitlines()[0][:160]}"
        return row
    row.update(score(result, window))
    row["status"] = "ok"
    row["wall_time_s"] = float(result.meta.get("wall_time", float("nan")))
    for key in ("controller", "parameter_bound_ratio", "rho", "kp_scale", "gamma", "phi",
                "rho_fraction"):
        if result.meta.get(key) is not None:
            row[key] = result.meta[key]
    return row


def sweep(label: str, source: Any, common: Mapping[str, Any], key: str,
          values: Iterable[Any], **options: Any) -> list[dict[str, Any]]:
    """One :func:`run_case` per value of the swept option ``key`` (e.g. ``kp_scale``)."""
    return [run_case(f"{label} {key}={v}", source, common, **{key: v, **options})
            for v in values]


def best(rows: Sequence[Mapping[str, Any]], by: str = "tail_max") -> Mapping[str, Any]:
    """The successful row with the smallest ``by``; ConfigurationError if none succeeded."""
    ok = [r for r in rows if r.get("status") == "ok" and math.isfinite(r[by])]
    if not ok:
        raise ConfigurationError(f"no successful run among {[r['case'] for r in rows]}")
    return min(ok, key=lambda r: r[by])


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.3g}"
    return str(x)


def markdown_table(rows: Sequence[Mapping[str, Any]], inputs: Sequence[str],
                   window: float = WINDOW) -> str:
    """A markdown table: case, tail max/RMS ‖q − q*‖, peak |τ| commanded / applied and the
    saturated time per input in ``inputs``, and the status."""
    head = ["case", f"max ‖e‖ last {window:g} s", f"RMS ‖e‖ last {window:g} s",
            *[f"{n}: peak cmd / applied [N m], sat. [s]" for n in inputs], "status"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if r.get("status") != "ok":
            cells = [r["case"], "—", "—", *["—"] * len(inputs), r.get("status", "?")]
        else:
            cells = [r["case"], _fmt(r["tail_max"]), _fmt(r["tail_rms"]),
                     *[f"{r['peak_tau_cmd'][n]:.3g} / {r['peak_tau'][n]:.3g}, "
                       f"{r['saturated_s'][n]:.3g}" for n in inputs], "ok"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
