"""Linear tracking law for an integrator chain y⁽ⁿ⁾ = v + ξ, fed by observer estimates
(Morales et al. (60)):

    v = [y*]⁽ⁿ⁾ − Σ_{j<n} k_j (ŷ⁽ʲ⁾ − [y*]⁽ʲ⁾) − ξ̂

With exact estimates the tracking error obeys e⁽ⁿ⁾ + k_{n−1} e⁽ⁿ⁻¹⁾ + … + k_0 e = 0, whose
characteristic polynomial is the requested Hurwitz one, e.g. (s + b)^n.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mmrbd._checks import FloatArray, as_positive_int
from mmrbd.errors import ConfigurationError

from .polynomials import coefficients_from_roots, repeated_root

__all__ = ["ChainTracker"]


class ChainTracker:
    """Gains k_0 … k_{n−1} from ``rate`` (all roots at −rate) or explicit ``roots``."""

    def __init__(self, n: int, rate: float | None = None,
                 roots: Sequence[complex] | None = None) -> None:
        n = as_positive_int("n", n)
        if (rate is None) == (roots is None):
            raise ConfigurationError("give exactly one of rate= or roots=")
        c = (repeated_root(rate, n) if rate is not None
             else coefficients_from_roots(list(roots or [])))
        if c.shape != (n,):
            raise ConfigurationError(f"need {n} roots, got {c.shape[0]}")
        self.n = n
        self.k = c[::-1].copy()  # [k_0, …, k_{n−1}]

    @property
    def closed_loop_matrix(self) -> FloatArray:
        """Companion matrix of the error dynamics, (n, n)."""
        Acl = np.eye(self.n, k=1)
        Acl[-1, :] = -self.k
        return np.asarray(Acl)

    def __call__(self, y_hat: FloatArray, ref: FloatArray, disturbance: float = 0.0) -> float:
        """v for estimates ŷ (n,), reference derivatives [y*, …, y*⁽ⁿ⁾] (n+1,), ξ̂."""
        return float(ref[self.n] - self.k @ (y_hat[: self.n] - ref[: self.n]) - disturbance)
