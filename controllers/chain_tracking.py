"""Dong–Xu's kinematic error layer for one chain of any length s ≥ 3 (Dong–Xu Sec. 3, with the
corrections of ERRATA.md "Dong and Xu": general chains).

One chain, m = 2 base inputs (u1, u2), chained form (10) and its reference:

    ż1 = u1,   ż_i = z_{i+1} u1  (2 ≤ i ≤ s − 1),   ż_s = u2                      (10)
    ż1* = u1*, ż_i* = z*_{i+1} u1*,                  ż_s* = u2*

z, z* (s,) [chain units], u, u* (2,) [chain units / s], u̇* (2,). The errors are
e = Ψ (z − z*) (s,), with Ψ (s, s) unit lower triangular (Dong–Xu, Sec. 3):

    ψ_ii = 1,  ψ_ij = 0 (i < j),  ψ_i1 = 0 (i ≥ 2),  ψ_ij = 0 (i − j odd),
    ψ_ij = k_{i−3} ψ_{i−2,j} + ψ_{i−1,j−1}   (4 ≤ i ≤ s, 2 ≤ j ≤ s),   k_0 = 1,

so Ψ = I for s = 3, e4 = x4 + k1 x2, e5 = x5 + (k1 + k2) x3, e6 = x6 + (k1 + k2 + k3) x4
+ k1 k3 x2 (x = z − z*). Ψ is the backstepping change of coordinates of the linear chain
ẋ_i = u1* x_{i+1}: along u1 = u1* it gives ė_2 = u1* e_3, ė_j = u1* (e_{j+1} − k_{j−2} e_{j−1})
(3 ≤ j ≤ s − 1). Gains k_1 … k_{s−3} shape Ψ; k_{s−2} is the last loop's (for s = 3, k1 only).

With c_j = 1/(k_0 k_1 ⋯ k_{j−2}) (c_2 = 1, c_s = 1/(k_1 ⋯ k_{s−2})) and, for 2 ≤ j ≤ s,
W_j = Σ_{i=2}^{min(j, s−1)} ψ_{j,i} z_{i+1} (actual z) and
T = Σ_{i=2}^{s−1} ψ_{s,i} (z_{i+1} − z*_{i+1}):

    η1 = u1* + p                                                        Dong–Xu η_I, row 1
    η2 = u2* − μ3 e_s − k_{s−2} u1* e_{s−1} − u1* T                     ERRATA's η_{l+1}
    ṗ  = −μ2 p − μ1 e1 − S,    S = Σ_{j=2}^{s} c_j e_j W_j              ṗ with ψ_{j,i} (ERRATA)
    Λ_I = [μ1 e1 + S,  c_s e_s]                                        Λ with the factors ψ z
    V_I = ½ (p² + μ1 e1² + Σ_{j=2}^{s} c_j e_j²)                        V, the chain's part

Departures from the print (ERRATA): in ṗ, the inner sum carries ψ_{j,i} (the print: ψ_{s_l,i});
Λ's first row carries ψ_{j,i} z_{i+1} and ψ_{s,j} z_{j+1} (the print lost the z); η2's sum is
u1* Σ ψ_{s,i} (z_{i+1} − z*_{i+1}) as printed. For s = 3 (Ψ = I, W_2 = z3, W_3 = 0, T = 0) these
are the differential drive's formulas: η2 = u2* − μ3 e3 − k1 u1* e2, ṗ = −μ2 p − μ1 e1 − e2 z3,
Λ_I = [μ1 e1 + e2 z3, e3/k1], V_I = ½ (p² + μ1 e1² + e2² + e3²/k1) — and evaluated here with the
same floating-point operations in the same order (tests/test_chain_tracking.py checks equality).
The layer is compiled (:func:`.dongxu_kernels.chain_errors`), the one code of the controller's
step and of :meth:`ChainTracking.evaluate`.

Lyapunov property (the oracle of the tests): with u = η_I + ũ_I, along (10) and ṗ,

    V̇_I = −μ2 p² − μ3 c_s e_s² + Λ_Iᵀ ũ_I,

since ė_1 = p + ũ1, ė_j = u1* (e_{j+1} − k_{j−2} e_{j−1}) + (p + ũ1) W_j (the k-term absent
for j = 2), ė_s = −μ3 e_s − k_{s−2} u1* e_{s−1} + ũ2 + (p + ũ1) W_s, and c_j k_{j−2} = c_{j−1}
telescopes the u1* cross terms. The dynamics layer adds ũᵀ M2 ũ / 2 and cancels Λ_Iᵀ ũ_I.

η̇_I (for η̇ in the Slotine–Li regressor; needs u̇*, the reference C², and the measured u):
ẋ_1 = u1 − u1*, ẋ_i = z_{i+1} u1 − z*_{i+1} u1* (2 ≤ i ≤ s − 1), ẋ_s = u2 − u2*, ė = Ψ ẋ,

    η̇1 = u̇1* + ṗ,
    η̇2 = u̇2* − μ3 ė_s − k_{s−2} (u̇1* e_{s−1} + u1* ė_{s−1}) − (u̇1* T + u1* Ṫ),
    Ṫ = Σ_{i=2}^{s−1} ψ_{s,i} ẋ_{i+1}.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from mmrbd._checks import FloatArray, as_array, as_positive, as_positive_int, as_scalar
from mmrbd.errors import ConfigurationError, ModelError

from .dongxu_kernels import chain_errors

__all__ = ["ChainError", "ChainGains", "ChainTracking", "psi_matrix"]


@dataclass(frozen=True)
class ChainGains:
    """Dong–Xu's chain gains: ``k`` = (k_1, …, k_{s−2}) > 0 for a chain of length
    s = len(k) + 2 ≥ 3, and μ1, μ2, μ3 > 0 (the (e1, p) loop and the last chain error's)."""

    k: tuple[float, ...]
    mu1: float = 1.0
    mu2: float = 2.0
    mu3: float = 2.0

    def __post_init__(self) -> None:
        try:
            if isinstance(self.k, (str, bytes)):  # a string iterates into digits
                raise TypeError
            ks = tuple(float(v) for v in self.k)
        except (TypeError, ValueError):
            raise ConfigurationError(f"ChainGains.k must be a sequence (k_1, …, k_{{s−2}}) "
                                     f"of numbers > 0, got {self.k!r}") from None
        if not ks:
            raise ConfigurationError("ChainGains.k needs at least k_1 (a chain of length "
                                     "s ≥ 3 has s − 2 gains k_1 … k_{s−2})")
        for i, v in enumerate(ks, start=1):
            as_positive(f"ChainGains.k[{i - 1}] (k_{i})", v)
        object.__setattr__(self, "k", ks)
        for name in ("mu1", "mu2", "mu3"):
            object.__setattr__(self, name, as_positive(f"ChainGains.{name}",
                                                       getattr(self, name)))

    @property
    def s(self) -> int:
        """The chain length s = len(k) + 2."""
        return len(self.k) + 2


def psi_matrix(k: Sequence[float], s: int) -> FloatArray:
    """Ψ (s, s) of Dong–Xu Sec. 3 from k = (k_1, …, k_{s−3}, …) (entries past k_{s−3} unused):
    ψ_ii = 1, ψ_ij = k_{i−3} ψ_{i−2,j} + ψ_{i−1,j−1} for i ≥ 4, j ≥ 2 (k_0 = 1), zero above
    the diagonal, in column 1 below it, and where i − j is odd."""
    s = as_positive_int("psi_matrix's s (the chain length)", s)
    if s < 3:
        raise ModelError(f"a chain needs length s ≥ 3, got s = {s}")
    if isinstance(k, (str, bytes)) or not isinstance(k, (Sequence, np.ndarray)):
        raise ConfigurationError(f"psi_matrix's k must be a sequence (k_1, …) of numbers > 0, "
                                 f"got {k!r}")
    if len(k) < s - 3:
        raise ModelError(f"Ψ of a chain of length s = {s} needs k_1 … k_{s - 3}, got "
                         f"{len(k)} gains")
    kk = (1.0, *(as_positive(f"psi_matrix's k[{i}] (k_{i + 1})", v) for i, v in enumerate(k)))
    P = np.eye(s)
    for i in range(4, s + 1):  # 1-based indices as in the paper
        for j in range(2, i):
            if (i - j) % 2:
                continue
            P[i - 1, j - 1] = kk[i - 3] * P[i - 3, j - 1] + P[i - 2, j - 2]
    return P


class ChainError(NamedTuple):
    """The chain's error layer at one instant (s the chain length).

    e (s,): Ψ (z − z*);  eta, eta_dot (2,): η_I, η̇_I;  pdot: ṗ;  Lam (2,): Λ_I;
    V: V_I = ½ (p² + μ1 e1² + Σ c_j e_j²), the chain's part of Dong–Xu's V."""

    e: FloatArray
    eta: FloatArray
    eta_dot: FloatArray
    pdot: float
    Lam: FloatArray
    V: float


class ChainTracking:
    """η_I, η̇_I, ṗ, Λ_I and V_I of a chain of length s = ``gains.s`` (module docstring),
    compiled (:func:`~.dongxu_kernels.chain_errors`, also the controller's step).

    Only Ψ's non-zero entries below the diagonal are summed (s = 3: none, and the formulas
    are the differential drive's, operation for operation).

    Attributes: ``gains``, ``s``, ``psi`` (Ψ (s, s)), ``params`` (the kernel's constants
    [μ1, μ2, μ3, k_1, …, k_{s−2}], (s + 1,)).
    """

    def __init__(self, gains: ChainGains) -> None:
        if not isinstance(gains, ChainGains):
            raise ModelError(f"gains must be a ChainGains, got {type(gains).__name__}")
        self.gains = gains
        self.s = s = gains.s
        self.psi = psi_matrix(gains.k, s)
        self.params = np.array([gains.mu1, gains.mu2, gains.mu3, *gains.k])

    def evaluate(self, z: FloatArray, u: FloatArray, zs: FloatArray, us: FloatArray,
                 uds: FloatArray, p: float) -> ChainError:
        """The layer at chain state z (s,), measured u (2,), reference z* (s,), u* (2,),
        u̇* (2,) and internal state p (arrays or sequences of numbers; checked).

        Raises:
            ModelError: a vector of the wrong length. ConfigurationError: not numbers, or
                NaN/inf.
        """
        s = self.s
        za, ua, zsa, usa, udsa = (_vector(name, val, n) for name, val, n in (
            ("z", z, s), ("u", u, 2), ("z*", zs, s), ("u*", us, 2), ("u̇*", uds, 2)))
        e = np.empty(s)
        eta1, eta2, etad1, etad2, pdot, lam1, lam2, V = chain_errors(
            self.params, self.psi, za, ua, zsa, usa, udsa, as_scalar("p", p), e)
        return ChainError(e, np.array([eta1, eta2]), np.array([etad1, etad2]), pdot,
                          np.array([lam1, lam2]), V)


def _vector(name: str, value: Any, n: int) -> FloatArray:
    """``value`` as a finite float vector of length n (ModelError for another length)."""
    try:
        shape = np.shape(value)
    except ValueError:  # ragged
        shape = None
    if shape != (n,):
        what = "the chain's length s" if name.startswith("z") else "length"
        raise ModelError(f"ChainTracking.evaluate: {name} must be a vector of {what} = {n}, "
                         f"got shape {shape}")
    return as_array(f"ChainTracking.evaluate's {name}", value, (n,))
