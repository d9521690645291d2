"""The robust terms of the Dong–Xu law as objects (Dong–Xu (13), ERRATA; the split form is
mmrbd's, see :mod:`controllers.dongxu`).

A robust term r_k(ũ; δ_k) is subtracted from the law's right-hand side, with u-coordinate
error ũ (m,) [m/s | rad/s]. Each term offers

* ``rhs``: its contribution r_k (m,) [N | N m, in u coordinates],
* ``gains``: its linearisation near ũ = 0, r_k ≈ (G_k/δ_k) ũ, G_k (m, m) ⪰ 0 [N² …], which the
  sampling guard (:mod:`controllers.sampling_guard`) holds against M2,
* ``vdot_bound``: its share of V̇'s δ budget — for every uncertainty inside the term's bound,
  ũᵀ (uncertainty) − ũᵀ r_k ≤ ρ_k δ_k (parameter term) or δ_k (disturbance term),
* ``worst_case``: the uncertainty's largest ũᵀ (uncertainty) inside that bound,
  ρ_k ‖Y2kᵀ ũ‖ or χ_k ‖ũ_k‖.

Terms of one shape are evaluated together by one family object, vectorised over the family's
terms (a few 5 × 10 blocks: one numpy call per family, not one per term):

* :class:`ParameterTerms`: − ρ_k Y2k w_k/(‖w_k‖ + δ_k), w_k = Y2kᵀ ũ, one term per group of
  Slotine–Li parameters with ‖a_k − a0_k‖ ≤ ρ_k. The paper's form is one group over all
  parameters (ρ bounds ‖a − a0‖), the split form one group per uncertain body.
* :class:`NormDisturbanceTerm`: the paper's − χ1² ũ/(χ1 ‖ũ‖ + δ),
  χ1 = ‖Ω‖ [c1 + c2 (‖q̇_I‖ + ‖q̇_II‖)] ≥ ‖Ωᵀ (F + D)‖ for ‖F + D‖ ≤ c1 + c2 ‖q̇‖.
* :class:`AxisDisturbanceTerms`: the split form's one term per axis i,
  − χ_i² ũ_i/(χ_i |ũ_i| + δ_i) e_i, χ_i = Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|) ≥ |[Ωᵀ (F + D)]_i|
  for |F_j + D_j| ≤ c1_j + c2_j |q̇_j|. Only the live axes (χ_i > 0) are terms.

:class:`RobustTerms` composes the families with a δ per term (split form) or one δ shared by
all terms (the paper's law). Call ``bind`` once per step (it reads the step's Y2, Ω, q̇), then
the other methods; a family keeps only this step's views.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mmrbd._checks import FloatArray, as_gains, as_nonnegative, as_positive_int
from mmrbd.errors import ConfigurationError, ModelError

__all__ = ["AxisDisturbanceTerms", "NormDisturbanceTerm", "ParameterGroup", "ParameterTerms",
           "RobustTerms"]


def _norm(x: FloatArray) -> float:
    """‖x‖₂ of a real vector: √(x·x), numpy's own formula for ``np.linalg.norm(x)`` (so the
    same number) without its dispatch (≈ 1 µs per call on the hot path)."""
    return math.sqrt(float(x.dot(x)))


@dataclass(frozen=True)
class ParameterGroup:
    """One parameter term: ``name``, the columns [start, stop) of the regressor Y it covers and
    its bound ρ ≥ ‖a[start:stop] − a0[start:stop]‖."""

    name: str
    start: int
    stop: int
    rho: float

    def __post_init__(self) -> None:
        # frozen: the checked values are set through object.__setattr__
        object.__setattr__(self, "start", as_positive_int("ParameterGroup.start", self.start, 0))
        object.__setattr__(self, "stop", as_positive_int("ParameterGroup.stop", self.stop, 1))
        object.__setattr__(self, "rho", as_nonnegative("ParameterGroup.rho", self.rho))
        if not self.start < self.stop:
            raise ModelError(f"ParameterGroup needs start < stop, got {self}")


class ParameterTerms:
    """ρ-terms over groups of regressor columns (see the module docstring), m = rows of Y2.

    The groups are disjoint; either one group over all p columns (the paper) or groups of 10
    columns, one per body (the split form)."""

    def __init__(self, groups: Sequence[ParameterGroup], n_columns: int) -> None:
        groups = [g for g in groups if g.rho > 0]
        starts = [g.start for g in groups]
        if len(set(starts)) < len(starts) or any(g.stop > n_columns for g in groups):
            raise ModelError(f"parameter groups must be disjoint and within the {n_columns} "
                             f"columns of Y; got {groups}")
        self.groups = tuple(groups)
        self.rho = np.array([g.rho for g in groups], dtype=float)
        self.n = len(groups)
        self._p = n_columns
        #: p, the regressor's column count (the parameter vector's size) it was built for
        self.n_columns = n_columns
        self._whole = self.n == 1 and (groups[0].start, groups[0].stop) == (0, n_columns)
        widths = {g.stop - g.start for g in groups}
        self._width = widths.pop() if len(widths) == 1 and not self._whole else 0
        if self.n and not self._whole and (self._width != 10 or any(
                g.start % 10 for g in groups)):
            raise ModelError("parameter groups are either all columns or one body's 10 each")
        self._block = np.array([g.start // 10 for g in groups], dtype=np.intp)
        self._all_blocks = bool(np.array_equal(self._block, np.arange(n_columns // 10)))
        self._Yg = np.zeros((0, 0, 10))
        self._Y2 = np.zeros((0, n_columns))
        #: ρ of each column's group (tiled groups only), (p,)
        self._rho_columns = (np.repeat(self.rho, n_columns // self.n) if self._tiled
                             else np.zeros(0))

    def bind(self, Y2: FloatArray) -> None:
        """This step's Y2 (m, p): Y2k (n, m, w) as a view of it where possible."""
        self._Y2 = Y2
        if not self.n:
            self._Yg = np.zeros((0, Y2.shape[0], 10))
        elif self._whole:
            self._Yg = Y2[None]
        elif self._all_blocks:  # every body a group, in order: a view
            self._Yg = Y2.reshape(Y2.shape[0], self.n, 10).transpose(1, 0, 2)
        else:
            self._Yg = Y2.reshape(Y2.shape[0], -1, 10)[:, self._block, :].transpose(1, 0, 2)

    @property
    def _tiled(self) -> bool:
        """The groups tile Y2's columns in order (the paper's one group, or every body in the
        split form): then the per-group sums are reshapes of whole-Y2 products."""
        return self.n > 0 and (self._whole or self._all_blocks)

    @property
    def live(self) -> int:
        return self.n

    def trace(self, w: FloatArray | None = None) -> float:
        """trace(W Σ_k G_k) = Σ_k ρ_k Σ_i w_i ‖row i of Y2k‖² for W = diag(w) (m,), w = 1 if
        None (the held guard's trigger)."""
        if self._tiled:  # Σ_ij ρ(j) w_i Y2_ij², ρ(j) the bound of column j's group
            Y2 = self._Y2
            Yw = Y2 if w is None else Y2 * w[:, None]
            return float(np.vdot(Yw, Y2 * self._rho_columns))
        Yg = self._Yg
        rows = (Yg * Yg).sum(axis=2)  # (n, m)
        return float(self.rho @ (rows.sum(axis=1) if w is None else rows @ w))

    def shapes(self) -> FloatArray:
        """H_k = Y2k Y2kᵀ (n, m, m), so that G_k = ρ_k H_k."""
        Yg = self._Yg
        return np.asarray(Yg @ Yg.transpose(0, 2, 1))

    def gains(self) -> FloatArray:
        """G_k = ρ_k Y2k Y2kᵀ (n, m, m)."""
        return self.rho[:, None, None] * self.shapes()

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        """Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k), w_k = Y2kᵀ ũ, for δ per term ``deltas`` (n,)."""
        if self._tiled:  # w = Y2ᵀ ũ at once; Σ_k c_k Y2k w_k = Y2 (c_k w_k)_k, one gemv each
            Y2 = self._Y2
            W = (ut @ Y2).reshape(self.n, -1)  # (n, w): w_k = Y2kᵀ ũ
            coef = self.rho / (np.sqrt((W * W).sum(axis=1)) + deltas)
            return np.asarray(Y2 @ (W * coef[:, None]).ravel())
        Yg = self._Yg
        W = ut @ Yg  # (n, w): w_k = Y2kᵀ ũ
        coef = self.rho / (np.sqrt((W * W).sum(axis=1)) + deltas)
        return np.asarray(coef @ (Yg @ W[:, :, None])[:, :, 0])

    def worst_case(self, ut: FloatArray) -> FloatArray:
        """ρ_k ‖Y2kᵀ ũ‖ (n,): the largest ũᵀ Y2k (a_k − a0_k) over ‖a_k − a0_k‖ ≤ ρ_k."""
        W = ut @ self._Yg
        return np.asarray(self.rho * np.sqrt((W * W).sum(axis=1)))

    def vdot_bound(self, deltas: FloatArray) -> FloatArray:
        """ρ_k δ_k (n,): each term's share of V̇'s δ budget."""
        return np.asarray(self.rho * deltas)

    def bound_ratio(self, da: FloatArray, scale: float) -> float:
        """max_k ‖da_k‖/ρ_k for the parameter error ``da`` (p,); ∞ if a column outside every
        group differs by more than 1e-12 × ``scale``."""
        covered = np.zeros(da.size, bool)
        worst = 0.0
        for g in self.groups:
            covered[g.start:g.stop] = True
            worst = max(worst, float(np.linalg.norm(da[g.start:g.stop])) / g.rho)
        if np.any(np.abs(da[~covered]) > 1e-12 * max(1.0, scale)):
            return math.inf
        return worst


class _DisturbanceTerms:
    """χ-terms − χ_k² ũ_k/(χ_k ‖ũ_k‖ + δ_k) on axis sets ũ_k (see the subclasses), with
    c1, c2 ≥ 0 the friction/disturbance bound's constant and viscous parts."""

    def __init__(self, c1: float | FloatArray, c2: float | FloatArray) -> None:
        """c1, c2 checked finite and ≥ 0 by the subclass (scalars or (nv,) arrays)."""
        self.c1, self.c2 = c1, c2
        self.active = bool(np.any(np.asarray(c1) > 0) or np.any(np.asarray(c2) > 0))


class NormDisturbanceTerm(_DisturbanceTerms):
    """The paper's one χ1-term over all axes: − χ1² ũ/(χ1 ‖ũ‖ + δ),
    χ1 = ‖Ω‖₂ [c1 + c2 (‖q̇_I‖ + ‖q̇_II‖)] with scalars c1, c2 (‖F + D‖ ≤ c1 + c2 ‖q̇‖)."""

    def __init__(self, c1: float, c2: float, n_base: int = 3) -> None:
        super().__init__(as_nonnegative("c1", c1), as_nonnegative("c2", c2))
        self._nb = as_positive_int("n_base", n_base, 3)
        #: the base coordinates it was built for (3, or 4 with a steering angle)
        self.n_base = self._nb
        self.chi = 0.0

    def bind(self, Om: FloatArray, qdot: FloatArray) -> None:
        """This step's χ1 from Ω (nv, m) and q̇ (nv,)."""
        nb, c1, c2 = self._nb, self.c1, self.c2
        assert isinstance(c1, float) and isinstance(c2, float)
        self.chi = (_norm2(Om, nb) * (c1 + c2 * (math.sqrt(qdot[:nb].dot(qdot[:nb]))
                                                 + math.sqrt(qdot[nb:].dot(qdot[nb:]))))
                    if self.active else 0.0)

    @property
    def live(self) -> int:
        return 1 if self.chi > 0 else 0

    def live_key(self) -> object:
        """Which terms are live: 0 or 1 (the χ1-term)."""
        return self.live

    def chi_norm(self) -> float:
        return float(self.chi)

    def trace(self, m: int, w: FloatArray | None = None) -> float:
        """trace(W χ1² I), W = diag(w) (I if None)."""
        return (m if w is None else float(w.sum())) * self.chi ** 2

    def gains(self, m: int) -> FloatArray:
        """G = χ1² I (live, m, m)."""
        return np.full((self.live, 1, 1), self.chi ** 2) * np.eye(m)

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        chi = self.chi
        if chi <= 0:
            return np.zeros(ut.size)
        return np.asarray(chi**2 * ut / (chi * _norm(ut) + float(deltas[0])))

    def worst_case(self, ut: FloatArray) -> FloatArray:
        return np.full(self.live, self.chi * float(np.linalg.norm(ut)))

    def vdot_bound(self, deltas: FloatArray) -> FloatArray:
        return np.asarray(deltas, dtype=float).copy()


class AxisDisturbanceTerms(_DisturbanceTerms):
    """The split form's χ-term per axis i, χ_i = Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|), c1, c2 (nv,)
    with |F_j + D_j| ≤ c1_j + c2_j |q̇_j| [N | N m, N s/m | N m s]; the terms are the live axes
    (χ_i > 0), in order."""

    def __init__(self, c1: FloatArray, c2: FloatArray, m: int) -> None:
        nv = int(np.size(c1)) if np.ndim(c1) == 1 else 0
        if not nv:
            raise ConfigurationError(f"c1 must be one bound per coordinate, an (nv,) array; got "
                                     f"{c1!r}")
        super().__init__(as_gains("c1", c1, nv), as_gains("c2", c2, nv))
        self.m = m  # the axes of u
        self.chi = np.zeros(m)
        self.axes: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self._zero, self._none = self.chi, self.axes

    def bind(self, Om: FloatArray, qdot: FloatArray) -> None:
        """This step's χ (m,) and live axes from Ω (nv, m) and q̇ (nv,)."""
        if self.active:
            self.chi = np.abs(Om).T @ (self.c1 + self.c2 * np.abs(qdot))
            self.axes = np.flatnonzero(self.chi > 0)
        else:
            self.chi, self.axes = self._zero, self._none

    @property
    def live(self) -> int:
        return int(self.axes.size)

    def live_key(self) -> object:
        """Which terms are live: the live axes (as bytes, comparable with ==)."""
        return self.axes.tobytes()

    def chi_norm(self) -> float:
        return _norm(self.chi) if self.active else 0.0

    def trace(self, m: int, w: FloatArray | None = None) -> float:
        """trace(W Σ_i χ_i² e_i e_iᵀ), W = diag(w) (I if None)."""
        return float(self.chi @ self.chi if w is None else (self.chi * self.chi) @ w)

    def gains(self, m: int) -> FloatArray:
        """G_i = χ_i² e_i e_iᵀ (live, m, m)."""
        G = np.zeros((self.live, m, m))
        G[np.arange(self.live), self.axes, self.axes] = self.chi[self.axes] ** 2
        return G

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        axes, chi = self.axes, self.chi
        if axes.size == ut.size:  # every axis live (c1 > 0): the same numbers without indexing
            return np.asarray(chi * chi * ut / (chi * np.abs(ut) + deltas))
        out = np.zeros(ut.size)
        if axes.size:
            c, ua = self.chi[axes], ut[axes]
            out[axes] = c * c * ua / (c * np.abs(ua) + deltas)
        return out

    def worst_case(self, ut: FloatArray) -> FloatArray:
        return np.asarray(self.chi[self.axes] * np.abs(ut[self.axes]))

    def vdot_bound(self, deltas: FloatArray) -> FloatArray:
        return np.asarray(deltas, dtype=float).copy()


def _norm2(Om: FloatArray, nb: int) -> float:
    """‖Ω‖₂ of Ω = diag(Ω_I, I) with Ω_I (nb, 2): max(1, √λmax(Ω_Iᵀ Ω_I)) (the 2 × 2
    eigenvalue in closed form)."""
    OmI = Om[:nb, :2]
    (a, b), (_, d) = (OmI.T @ OmI).tolist()
    return max(1.0, math.sqrt(0.5 * (a + d) + math.hypot(0.5 * (a - d), b)))


Disturbance = NormDisturbanceTerm | AxisDisturbanceTerms


class RobustTerms:
    """The law's robust terms: a :class:`ParameterTerms` family and a disturbance family, with
    one δ per term, or (``shared_delta``, the paper's law) one δ for all of them.

    The terms are numbered parameters first, then live disturbance axes; ``deltas`` arrays
    (one entry per term, or one entry when shared) follow that order."""

    def __init__(self, parameters: ParameterTerms, disturbance: Disturbance, m: int,
                 shared_delta: bool) -> None:
        self.parameters, self.disturbance = parameters, disturbance
        self.m, self.shared_delta = m, bool(shared_delta)
        self.rho = float(parameters.rho.sum())
        self.needs_regressor = parameters.n > 0
        #: no term can ever be live (ρ = 0 and c1 = c2 = 0: the certainty-equivalence law)
        self.empty = parameters.n == 0 and not disturbance.active

    def bind(self, Y2: FloatArray, Om: FloatArray, qdot: FloatArray) -> None:
        """Read this step's Y2 (m, p), Ω (nv, m), q̇ (nv,)."""
        self.parameters.bind(Y2)
        self.disturbance.bind(Om, qdot)

    @property
    def live(self) -> int:
        """Number of live terms (parameter groups + live disturbance terms)."""
        return self.parameters.live + self.disturbance.live

    def live_key(self) -> tuple[int, object]:
        """Identifies the live set (which terms, on which axes), not only its size: a held δ
        array is valid only for the same key (see :mod:`controllers.sampling_guard`)."""
        return self.parameters.live, self.disturbance.live_key()

    @property
    def n_deltas(self) -> int:
        """Entries of a ``deltas`` array: 1 if shared (and any term live), else ``live``."""
        return min(1, self.live) if self.shared_delta else self.live

    def trace(self, w: FloatArray | None = None) -> float:
        """trace(W Σ G) over all terms, W = diag(w) (m,), I if None."""
        return self.parameters.trace(w) + self.disturbance.trace(self.m, w)

    def gains(self) -> FloatArray:
        """G per live term (live, m, m), parameters first."""
        return np.concatenate((self.parameters.gains(), self.disturbance.gains(self.m)))

    def per_term(self, deltas: FloatArray) -> FloatArray:
        """δ for each live term (live,) from a ``deltas`` array."""
        if self.shared_delta:
            live = self.live
            return np.full(live, float(deltas[0])) if live else np.zeros(0)
        return deltas

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        """Σ of all terms' contributions r_k (m,) for ``deltas``."""
        d = self.per_term(deltas)
        n = self.parameters.n
        out = self.parameters.rhs(ut, d[:n]) if n else np.zeros(self.m)
        if self.disturbance.live:
            out = out + self.disturbance.rhs(ut, d[n:])
        return out

    def subtract_from(self, rhs: FloatArray, ut: FloatArray, deltas: FloatArray) -> None:
        """rhs −= each family's contribution, in place (the law's order of operations)."""
        d = self.per_term(deltas)
        n = self.parameters.n
        if n:
            rhs -= self.parameters.rhs(ut, d[:n])
        if self.disturbance.live:
            rhs -= self.disturbance.rhs(ut, d[n:])

    def worst_case(self, ut: FloatArray) -> FloatArray:
        """The uncertainty's largest ũᵀ (uncertainty) per live term, inside its bound."""
        return np.concatenate((self.parameters.worst_case(ut), self.disturbance.worst_case(ut)))

    def vdot_bound(self, deltas: FloatArray) -> FloatArray:
        """Each live term's share of V̇'s δ budget: ρ_k δ_k, δ_i (the paper: ρ δ and δ)."""
        d = self.per_term(deltas)
        n = self.parameters.n
        return np.concatenate((self.parameters.vdot_bound(d[:n]),
                               self.disturbance.vdot_bound(d[n:])))
