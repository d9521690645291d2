"""Headline numbers of a run: tracking errors, peak inputs, speed."""

from __future__ import annotations

from typing import Any

import numpy as np

from .angles import wrap_angle
from .result import SimulationResult

__all__ = ["compute_metrics", "saturation_report", "tracking_error"]


def tracking_error(result: SimulationResult) -> np.ndarray:
    """y − y_ref (N, k), with a ``theta`` (heading) column wrapped to [−π, π)."""
    e = np.array(result.error, dtype=float)
    if "theta" in result.y_names:
        i = result.y_names.index("theta")
        e[:, i] = wrap_angle(e[:, i])
    return e


def saturation_report(t: np.ndarray, tau: np.ndarray, names: tuple[str, ...],
                      limits: np.ndarray) -> dict[str, dict[str, float]]:
    """Per input with a finite limit: fraction of samples at the limit (|τ| ≥ τ_max) and over
    it (|τ| > τ_max, applied unclamped by the plant), first time and longest stretch [s]."""
    out: dict[str, dict[str, float]] = {}
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for i, name in enumerate(names):
        lim = float(limits[i])
        if not np.isfinite(lim):
            continue
        at = np.abs(tau[:, i]) >= lim * (1.0 - 1e-9)
        over = np.abs(tau[:, i]) > lim * (1.0 + 1e-6)
        longest = run = 0
        for flag in at:
            run = run + 1 if flag else 0
            longest = max(longest, run)
        out[name] = {
            "limit": lim,
            "fraction_at_limit": float(at.mean()),
            "fraction_over_limit": float(over.mean()),
            "first_time_at_limit": float(t[np.argmax(at)]) if at.any() else float("nan"),
            "longest_at_limit_s": longest * dt,
        }
    return out


def compute_metrics(result: SimulationResult, tail: float = 0.2) -> dict[str, Any]:
    """Per tracked output: final |e|, peak |e|, RMS and max |e| over the last ``tail`` fraction;
    per input: peak |τ|; and wall time and real-time factor. JSON-serialisable."""
    out: dict[str, Any] = {
        "duration_s": float(result.t[-1] - result.t[0]),
        "wall_time_s": float(result.meta.get("wall_time", float("nan"))),
        "real_time_factor": float(result.meta.get("real_time_factor", float("nan"))),
        "peak_abs_input": {n: float(np.max(np.abs(result.tau[:, i])))
                           for i, n in enumerate(result.input_names)},
    }
    if result.y.size:
        e = result.error
        k0 = int(len(e) * (1.0 - tail))
        names = result.y_names or tuple(f"y{i}" for i in range(e.shape[1]))
        out["final_abs_error"] = {n: float(abs(e[-1, i])) for i, n in enumerate(names)}
        out["peak_abs_error"] = {n: float(np.max(np.abs(e[:, i]))) for i, n in enumerate(names)}
        out["tail_rms_error"] = {n: float(np.sqrt(np.mean(e[k0:, i] ** 2)))
                                 for i, n in enumerate(names)}
        out["tail_max_abs_error"] = {n: float(np.max(np.abs(e[k0:, i])))
                                     for i, n in enumerate(names)}
        out["tail_fraction"] = tail
    return out
