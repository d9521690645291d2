"""Argument checking shared by every layer: one helper, messages with expected vs received."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigurationError, ShapeError

FloatArray = NDArray[np.float64]


def as_array(name: str, value: Any, shape: tuple[int, ...], *, finite: bool = True) -> FloatArray:
    """Return ``value`` as a float64 array of exactly ``shape``.

    Raises:
        ShapeError: the shape differs (the message gives expected and received shapes).
        ConfigurationError: ``finite`` and the array holds NaN or inf.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name} must be an array of numbers: {exc}") from None
    if arr.shape != shape:
        raise ShapeError(name, shape, arr.shape)
    if finite and not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr.ravel()))
        raise ConfigurationError(
            f"{name} contains non-finite values (NaN or inf) at flat indices {bad.tolist()}"
        )
    return arr


def as_positive(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0, or raise :class:`ConfigurationError`."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a number, received {value!r}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise ConfigurationError(f"{name} must be finite and > 0, received {x}")
    return x
