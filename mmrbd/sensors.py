"""Sensor models between the plant and a controller: what the controller measures."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ._checks import FloatArray

__all__ = ["MeasurementNoise"]


class MeasurementNoise:
    """Wrap a controller so that it sees q + n_q and ν + n_ν, Gaussian, white per sample.

    Args:
        controller: the wrapped controller (its ``reset``/``log`` are passed through).
        q_std: standard deviation per entry of q [m or rad] (scalar or (nq,)).
        nu_std: standard deviation per entry of ν [m/s or rad/s] (scalar or (m,)).
        seed: seed of the generator (reset() restarts the same sequence).
    """

    def __init__(self, controller: Any, q_std: float | Sequence[float] | FloatArray = 0.0,
                 nu_std: float | Sequence[float] | FloatArray = 0.0, seed: int = 0) -> None:
        self.controller = controller
        self.q_std = np.asarray(q_std, dtype=float)
        self.nu_std = np.asarray(nu_std, dtype=float)
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        if hasattr(self.controller, "reset"):
            self.controller.reset()

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> Any:
        qm = q + self.q_std * self.rng.standard_normal(q.shape)
        num = nu + self.nu_std * self.rng.standard_normal(nu.shape)
        return self.controller(t, qm, num)

    def log(self) -> dict[str, Any]:
        fn = getattr(self.controller, "log", None)
        return fn() if fn is not None else {}
