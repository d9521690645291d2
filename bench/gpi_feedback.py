"""State feedback (``gpi``) against output feedback (``gpi-output``) of the GPI controller,
with and without measurement noise: the README "GPI output feedback" table.

    .venv/bin/python bench/gpi_feedback.py [duration] [out.json]

Per run (default span 100 s, converged window = the last 20 s): max and RMS tracking error of
x, y [m] and F [rad]; peak |τ| over the whole run and in the window [N m]; RMS error of the
observers' θ̂ = atan2(ẏ̂, ẋ̂) [rad] and v̂ = √(ẋ̂² + ẏ̂²) [m/s] against the plant's θ, v; RMS
error of the θ, v that Δ actually used (measured, or the observers'). Noise: the scenarios'
``noise=σ`` (q, m/rad) and ``velocity_noise=σ_ν`` (ν, m/s, rad/s), seeded.
"""

from __future__ import annotations

import json
import sys

import numpy as np

import mmrbd

WINDOW = 20.0  # s
NOISE = ((0.0, 0.0), (0.0, 1e-3), (1e-4, 1e-4), (1e-3, 1e-3))  # (σ on q, σ on ν)


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a**2)))


def measure(name: str, duration: float, sigma: float, sigma_nu: float) -> dict[str, object]:
    res = mmrbd.run_scenario(name, duration=duration, noise=sigma, velocity_noise=sigma_nu,
                             progress=False)
    k = slice(0, len(res.t) - 1)  # the last row's log is the previous period's
    w = res.t[k] >= duration - WINDOW
    L = {key: np.asarray(val)[k][w] for key, val in res.logs.items()}
    th, v = res.q[k, 2][w], res.nu[k, 0][w]

    def dth(a: np.ndarray) -> np.ndarray:
        return np.angle(np.exp(1j * (a - th)))

    e = res.error[k][w]
    return {
        "scenario": name, "sigma_q": sigma, "sigma_nu": sigma_nu,
        "e_max": np.abs(e).max(axis=0).tolist(), "e_rms": np.sqrt((e**2).mean(axis=0)).tolist(),
        "tau_peak": np.abs(res.tau).max(axis=0).tolist(),
        "tau_peak_window": np.abs(res.tau[k][w]).max(axis=0).tolist(),
        "observer_theta_rms": _rms(dth(np.arctan2(L["y_hat"][:, 1], L["x_hat"][:, 1]))),
        "observer_v_rms": _rms(np.hypot(L["x_hat"][:, 1], L["y_hat"][:, 1]) - v),
        "used_theta_rms": _rms(dth(L["theta_used"])), "used_v_rms": _rms(L["v_used"] - v),
    }


def main(duration: float = 100.0, out: str | None = None) -> list[dict[str, object]]:
    rows = []
    for sigma, sigma_nu in NOISE:
        for name in ("gpi", "gpi-output"):
            rows.append(measure(name, duration, sigma, sigma_nu))
            print(json.dumps(rows[-1]), flush=True)
    if out:
        with open(out, "w") as fh:
            json.dump(rows, fh, indent=1)
    return rows


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 100.0,
         sys.argv[2] if len(sys.argv) > 2 else None)
