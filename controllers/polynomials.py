"""Hurwitz polynomials for pole placement: coefficients from roots."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mmrbd._checks import FloatArray, as_positive, as_positive_int
from mmrbd.errors import ModelError

__all__ = ["coefficients_from_roots", "repeated_root"]


def coefficients_from_roots(roots: Sequence[complex]) -> FloatArray:
    """[c_{N−1}, …, c_1, c_0] of the monic ∏(s − r_i) = s^N + c_{N−1} s^{N−1} + … + c_0.

    Raises:
        ModelError: a root not in the open left half-plane, or complex roots without their
            conjugates (the coefficients must be real).
    """
    try:
        r = np.asarray(roots, dtype=complex)
    except (TypeError, ValueError):
        raise ModelError(f"roots must be a list of numbers, got {roots!r}") from None
    if r.ndim != 1:
        raise ModelError(f"roots must be a flat list of numbers, got {roots!r}")
    if r.size == 0 or np.any(r.real >= 0):
        raise ModelError(f"roots must be non-empty and in the open left half-plane, got {r}")
    c = np.poly(r)
    if np.max(np.abs(c.imag)) > 1e-9 * np.max(np.abs(c)):
        raise ModelError(f"complex roots must come in conjugate pairs, got {r}")
    return np.asarray(c.real[1:], dtype=float)


def repeated_root(rate: float, order: int) -> FloatArray:
    """Coefficients of (s + rate)^order, rate > 0 [1/s]: binomial, exact."""
    rate, order = as_positive("rate", rate), as_positive_int("order", order)
    if not rate > 0 or order < 1:
        raise ModelError(f"need rate > 0 and order ≥ 1, got rate={rate}, order={order}")
    from math import comb

    return np.array([comb(order, k) * rate**k for k in range(1, order + 1)], dtype=float)
