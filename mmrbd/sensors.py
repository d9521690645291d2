"""Sensor models between the plant and a controller: what the controller measures."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ._checks import FloatArray, as_callable, as_positive_int
from .errors import ConfigurationError, ShapeError

__all__ = ["MeasurementNoise"]


class MeasurementNoise:
    """Wrap a controller so that it sees q + n_q and ν + n_ν, Gaussian, white per sample.

    Args:
        controller: the wrapped controller (its ``reset``/``log`` are passed through).
        q_std: standard deviation per entry of q [m or rad] (scalar or (nq,)).
        nu_std: standard deviation per entry of ν [m/s or rad/s] (scalar or (m,)).
        seed: seed of the generator (reset() restarts the same sequence), an int ≥ 0.

    Raises:
        ConfigurationError: a negative, non-finite or non-numeric std, a bad seed, or a
            controller that is not callable. ShapeError: a std array whose length differs from
            q's or ν's (on the first call, when those lengths are known).
    """

    def __init__(self, controller: Any, q_std: float | Sequence[float] | FloatArray = 0.0,
                 nu_std: float | Sequence[float] | FloatArray = 0.0, seed: int = 0) -> None:
        self.controller = as_callable("controller", controller, "(t, q, nu) -> tau")
        self._checked: tuple[tuple[int, ...], tuple[int, ...]] | None = None
        self.q_std = q_std  # the setters check and convert
        self.nu_std = nu_std
        self.seed = as_positive_int("seed", seed, minimum=0)
        self.rng = np.random.default_rng(seed)

    # The stds are checked on assignment (finite, ≥ 0) and their shapes against q, ν on the
    # next call: a new std resets the shape-check cache.
    @property
    def q_std(self) -> FloatArray:
        """Standard deviation of n_q [m or rad], a scalar or (nq,) array."""
        return self._q_std

    @q_std.setter
    def q_std(self, value: float | Sequence[float] | FloatArray) -> None:
        self._q_std = _std("q_std", value)
        self._checked = None

    @property
    def nu_std(self) -> FloatArray:
        """Standard deviation of n_ν [m/s or rad/s], a scalar or (m,) array."""
        return self._nu_std

    @nu_std.setter
    def nu_std(self, value: float | Sequence[float] | FloatArray) -> None:
        self._nu_std = _std("nu_std", value)
        self._checked = None

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        if hasattr(self.controller, "reset"):
            self.controller.reset()

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> Any:
        shapes = (q.shape, nu.shape)
        if shapes != self._checked:  # the first call (or a plant of other sizes): once
            for name, std, x in (("q_std", self.q_std, q), ("nu_std", self.nu_std, nu)):
                if std.ndim and std.shape != np.shape(x):
                    raise ShapeError(f"MeasurementNoise.{name} (scalar or one per entry)",
                                     np.shape(x), std.shape)
            self._checked = shapes
        rng = self.rng
        qm = q + self._q_std * rng.standard_normal(shapes[0])
        num = nu + self._nu_std * rng.standard_normal(shapes[1])
        return self.controller(t, qm, num)

    def log(self) -> dict[str, Any]:
        fn = getattr(self.controller, "log", None)
        return fn() if fn is not None else {}


def _std(name: str, value: Any) -> FloatArray:
    """A standard deviation: a scalar or a 1-D array, finite and ≥ 0."""
    try:
        std = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a number or a list of numbers ≥ 0, "
                                 f"received {value!r}") from None
    if std.ndim > 1 or not np.all(np.isfinite(std)) or np.any(std < 0):
        raise ConfigurationError(f"{name} must be finite and ≥ 0, a scalar or one value per "
                                 f"entry, received {value!r}")
    return std
