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

Terms of one shape are evaluated together by one family object, one compiled kernel call per
family and operation, not one per term (``subtract``: rhs −= the family's Σ r_k in place, the
law's hot path; ``rhs`` is the same kernel on zeros):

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

The per-step arithmetic (χ from Ω and q̇, the terms' contributions, the weighted trace, the
shapes H_k) is in compiled kernels (:func:`mmrbd._jit.jit`, the ``_k_*`` functions) on Y2's
columns: a group is its first column and a width (10 per body, or all p), so one kernel covers
the paper's one group, every body, and any subset of the bodies.

Checks: the controller's hot path is unchecked — ``bind``, ``subtract`` and
``RobustTerms.subtract_from`` take the controller's own float64 arrays as given (views, not
copies; :class:`~controllers.dongxu.DongXuRobust` builds them at the right shapes once). Every
other method taking arrays (``rhs``, ``trace``, ``worst_case``) checks their shapes against the
bound step (m = rows of Y2, the live terms) and raises :class:`~mmrbd.errors.ShapeError`
naming the argument, the expected and the received shape; the check is a tuple compare for a
float64 array of the right shape (``RobustTerms.trace`` is the guard's once per step). The
kernels loop over their destination's length.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmrbd._checks import FloatArray, as_array, as_gains, as_nonnegative, as_positive_int
from mmrbd._jit import jit
from mmrbd.errors import ConfigurationError, ModelError

__all__ = ["AxisDisturbanceTerms", "NormDisturbanceTerm", "ParameterGroup", "ParameterTerms",
           "RobustTerms"]


def _vector(name: str, value: Any, n: int) -> FloatArray:
    """``value`` as a float64 (n,) array: a float64 ndarray of that shape as given (a tuple
    compare), else :func:`~mmrbd._checks.as_array` (lists converted; a wrong shape is a
    :class:`~mmrbd.errors.ShapeError` naming ``name``, the expected and the received shape)."""
    if type(value) is np.ndarray and value.shape == (n,) and value.dtype == np.float64:
        return value
    return as_array(name, value, (n,), finite=False)


@jit
def _k_project(Y2: FloatArray, start: int, width: int, ut: FloatArray, w: FloatArray) -> float:
    """w = Y2kᵀ ũ (width,) for the group's columns [start, start + width) of Y2 (m, p), into
    ``w``; returns ‖w‖²."""
    m = Y2.shape[0]
    norm2 = 0.0
    for j in range(width):
        acc = 0.0
        for i in range(m):
            acc += Y2[i, start + j] * ut[i]
        w[j] = acc
        norm2 += acc * acc
    return norm2


@jit
def _k_group_subtract(out: FloatArray, Y2: FloatArray, starts: NDArray[np.intp], width: int,
                      rho: FloatArray, ut: FloatArray, deltas: FloatArray, first: int,
                      shared: bool) -> None:
    """out −= Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k), w_k = Y2kᵀ ũ (Dong–Xu (13), ERRATA), the sum
    formed first; δ_k = deltas[0] if ``shared`` else deltas[first + k]. Loops over out's
    length (the destination's), m."""
    m = out.shape[0]
    r = np.zeros(m)
    w = np.empty(width)
    for k in range(starts.size):
        s0 = starts[k]
        norm = math.sqrt(_k_project(Y2, s0, width, ut, w))
        c = rho[k] / (norm + (deltas[0] if shared else deltas[first + k]))
        for j in range(width):
            cw = c * w[j]
            for i in range(m):
                r[i] += Y2[i, s0 + j] * cw
    for i in range(m):
        out[i] -= r[i]


@jit
def _k_group_norms(Y2: FloatArray, starts: NDArray[np.intp], width: int,
                   ut: FloatArray) -> FloatArray:
    """‖Y2kᵀ ũ‖ per group (n,)."""
    out = np.empty(starts.size)
    w = np.empty(width)
    for k in range(starts.size):
        out[k] = math.sqrt(_k_project(Y2, starts[k], width, ut, w))
    return out


@jit
def _k_group_trace(Y2: FloatArray, starts: NDArray[np.intp], width: int, rho: FloatArray,
                   w: FloatArray) -> float:
    """Σ_k ρ_k Σ_i w_i Σ_{j ∈ k} Y2_ij² = trace(diag(w) Σ_k ρ_k Y2k Y2kᵀ)."""
    m = Y2.shape[0]
    tr = 0.0
    for k in range(starts.size):
        s0 = starts[k]
        acc = 0.0
        for i in range(m):
            row = 0.0
            for j in range(s0, s0 + width):
                row += Y2[i, j] * Y2[i, j]
            acc += w[i] * row
        tr += rho[k] * acc
    return tr


@jit
def _k_group_shapes(Y2: FloatArray, starts: NDArray[np.intp], width: int) -> FloatArray:
    """H_k = Y2k Y2kᵀ (n, m, m), both triangles computed the same way (symmetric exactly)."""
    m = Y2.shape[0]
    H = np.empty((starts.size, m, m))
    for k in range(starts.size):
        s0 = starts[k]
        for a in range(m):
            for b in range(a + 1):
                acc = 0.0
                for j in range(s0, s0 + width):
                    acc += Y2[a, j] * Y2[b, j]
                H[k, a, b] = acc
                H[k, b, a] = acc
    return H


@jit
def _k_axis_chi(Om: FloatArray, c1: FloatArray, c2: FloatArray,
                qdot: FloatArray) -> tuple[FloatArray, int, int, float]:
    """(χ (m,), live count, live mask Σ_{χ_i > 0} 2^i, ‖χ‖) with χ_i = Σ_j |Ω_ji| (c1_j +
    c2_j |q̇_j|)."""
    nv, m = Om.shape
    chi = np.zeros(m)
    for j in range(nv):
        b = c1[j] + c2[j] * abs(qdot[j])
        for i in range(m):
            chi[i] += abs(Om[j, i]) * b
    live, mask, norm2 = 0, 0, 0.0
    for i in range(m):
        if chi[i] > 0:
            live += 1
            mask += 1 << i
        norm2 += chi[i] * chi[i]
    return chi, live, mask, math.sqrt(norm2)


@jit
def _k_axis_trace(chi: FloatArray, w: FloatArray) -> float:
    """Σ_i w_i χ_i² = trace(diag(w) Σ_i χ_i² e_i e_iᵀ)."""
    tr = 0.0
    for i in range(chi.size):
        tr += w[i] * (chi[i] * chi[i])
    return tr


@jit
def _k_axis_subtract(out: FloatArray, chi: FloatArray, ut: FloatArray, deltas: FloatArray,
                     first: int, shared: bool) -> None:
    """out_i −= χ_i² ũ_i/(χ_i |ũ_i| + δ) on the live axes (χ_i > 0), the j-th live axis with
    δ = deltas[0] if ``shared`` else deltas[first + j]. Loops over out's length (the
    destination's), m."""
    j = 0
    for i in range(out.shape[0]):
        c = chi[i]
        if c > 0:
            d = deltas[0] if shared else deltas[first + j]
            out[i] -= c * c * ut[i] / (c * abs(ut[i]) + d)
            j += 1


@jit
def _k_norm_chi(Om: FloatArray, nb: int, c1: float, c2: float, qdot: FloatArray) -> float:
    """χ1 = ‖Ω‖₂ [c1 + c2 (‖q̇_I‖ + ‖q̇_II‖)] for Ω = diag(Ω_I, I), Ω_I (nb, 2): ‖Ω‖₂ =
    max(1, √λmax(Ω_Iᵀ Ω_I)), the 2 × 2 eigenvalue in closed form."""
    a = b = d = 0.0
    for i in range(nb):
        a += Om[i, 0] * Om[i, 0]
        b += Om[i, 0] * Om[i, 1]
        d += Om[i, 1] * Om[i, 1]
    norm = max(1.0, math.sqrt(0.5 * (a + d) + math.hypot(0.5 * (a - d), b)))
    s1 = s2 = 0.0
    for i in range(qdot.size):
        if i < nb:
            s1 += qdot[i] * qdot[i]
        else:
            s2 += qdot[i] * qdot[i]
    return norm * (c1 + c2 * (math.sqrt(s1) + math.sqrt(s2)))


@jit
def _k_sum(w: FloatArray) -> float:
    """Σ_i w_i, in order."""
    acc = 0.0
    for i in range(w.size):
        acc += w[i]
    return acc


@jit
def _k_norm_subtract(out: FloatArray, chi: float, ut: FloatArray, delta: float) -> None:
    """out −= χ1² ũ/(χ1 ‖ũ‖ + δ), written over out's length (the destination's)."""
    s = 0.0
    for i in range(ut.size):
        s += ut[i] * ut[i]
    den = chi * math.sqrt(s) + delta
    for i in range(out.shape[0]):
        out[i] -= chi * chi * ut[i] / den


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
        #: p, the regressor's column count (the parameter vector's size) it was built for
        self.n_columns = n_columns
        whole = self.n == 1 and (groups[0].start, groups[0].stop) == (0, n_columns)
        if self.n and not whole and any(g.stop - g.start != 10 or g.start % 10 for g in groups):
            raise ModelError("parameter groups are either all columns or one body's 10 each")
        #: the kernels' view of the groups: first columns (n,) and the common width
        self._starts = np.array(starts, dtype=np.intp)
        self._width = n_columns if whole else 10
        self._Y2 = np.zeros((0, n_columns))

    def bind(self, Y2: FloatArray) -> None:
        """This step's Y2 (m, p), float64 C-contiguous (kept, not copied; unchecked)."""
        self._Y2 = Y2

    @property
    def m(self) -> int:
        """Rows of the bound Y2 (the axes of u; 0 before the first ``bind``)."""
        return int(self._Y2.shape[0])

    @property
    def live(self) -> int:
        return self.n

    def trace(self, w: FloatArray | None = None) -> float:
        """trace(W Σ_k G_k) = Σ_k ρ_k Σ_i w_i ‖row i of Y2k‖² for W = diag(w) (m,), w = 1 if
        None (the held guard's trigger)."""
        return self._trace(None if w is None else _vector("w", w, self.m))

    def _trace(self, w: FloatArray | None) -> float:
        """``trace`` for a w of shape (m,) (unchecked)."""
        Y2 = self._Y2
        return float(_k_group_trace(Y2, self._starts, self._width, self.rho,
                                    np.ones(Y2.shape[0]) if w is None else w))

    def shapes(self) -> FloatArray:
        """H_k = Y2k Y2kᵀ (n, m, m), so that G_k = ρ_k H_k."""
        return np.asarray(_k_group_shapes(self._Y2, self._starts, self._width))

    def gains(self) -> FloatArray:
        """G_k = ρ_k Y2k Y2kᵀ (n, m, m)."""
        return self.rho[:, None, None] * self.shapes()

    def subtract(self, out: FloatArray, ut: FloatArray, deltas: FloatArray, first: int,
                 shared: bool) -> None:
        """out −= Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k) in place, w_k = Y2kᵀ ũ, with δ_k =
        deltas[0] if ``shared`` else deltas[first + k]. Unchecked (the hot path): out, ũ (m,)
        float64 and enough δ entries are the caller's."""
        if self.n:
            _k_group_subtract(out, self._Y2, self._starts, self._width, self.rho, ut, deltas,
                              first, shared)

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        """Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k) (m,), w_k = Y2kᵀ ũ, for ũ (m,) and δ per term
        ``deltas`` (n,)."""
        m = self.m
        out = np.zeros(m)
        self.subtract(out, _vector("ut", ut, m), _vector("deltas", deltas, self.n), 0, False)
        return -out

    def worst_case(self, ut: FloatArray) -> FloatArray:
        """ρ_k ‖Y2kᵀ ũ‖ (n,) for ũ (m,): the largest ũᵀ Y2k (a_k − a0_k) over
        ‖a_k − a0_k‖ ≤ ρ_k."""
        return self._worst_case(_vector("ut", ut, self.m))

    def _worst_case(self, ut: FloatArray) -> FloatArray:
        """``worst_case`` for a ũ of shape (m,) (unchecked)."""
        return np.asarray(self.rho * _k_group_norms(self._Y2, self._starts, self._width, ut))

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
        c1, c2 = self.c1, self.c2
        assert isinstance(c1, float) and isinstance(c2, float)
        self.chi = _k_norm_chi(Om, self._nb, c1, c2, qdot) if self.active else 0.0

    @property
    def live(self) -> int:
        return 1 if self.chi > 0 else 0

    def live_key(self) -> object:
        """Which terms are live: 0 or 1 (the χ1-term)."""
        return self.live

    def chi_norm(self) -> float:
        return float(self.chi)

    def trace(self, m: int, w: FloatArray | None = None) -> float:
        """trace(W χ1² I), W = diag(w) (m,) (I if None)."""
        return self._trace(m, None if w is None else _vector("w", w, m))

    def _trace(self, m: int, w: FloatArray | None) -> float:
        """``trace`` for a w of shape (m,) (unchecked)."""
        if not self.chi > 0:
            return 0.0
        return (m if w is None else _k_sum(w)) * self.chi ** 2

    def gains(self, m: int) -> FloatArray:
        """G = χ1² I (live, m, m)."""
        return np.full((self.live, 1, 1), self.chi ** 2) * np.eye(m)

    def subtract(self, out: FloatArray, ut: FloatArray, deltas: FloatArray, first: int,
                 shared: bool) -> None:
        """out −= χ1² ũ/(χ1 ‖ũ‖ + δ) in place, δ = deltas[0] if ``shared`` else
        deltas[first] (nothing if χ1 = 0). Unchecked (the hot path)."""
        if self.chi > 0:
            _k_norm_subtract(out, self.chi, ut, float(deltas[0 if shared else first]))

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        """χ1² ũ/(χ1 ‖ũ‖ + δ) (m,) for ũ (m,) (any m) and ``deltas`` (live,)."""
        ut = _vector("ut", ut, int(np.size(ut)))  # 1-D
        out = np.zeros(ut.size)
        self.subtract(out, ut, _vector("deltas", deltas, self.live), 0, False)
        return -out

    def worst_case(self, ut: FloatArray) -> FloatArray:
        return self._worst_case(_vector("ut", ut, int(np.size(ut))))

    def _worst_case(self, ut: FloatArray) -> FloatArray:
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
        self._zero = np.zeros(m)
        self.chi = self._zero
        # this step's live count, live mask Σ_{χ_i > 0} 2^i and ‖χ‖ (from the bind kernel)
        self._live, self._mask, self._norm = 0, 0, 0.0

    def bind(self, Om: FloatArray, qdot: FloatArray) -> None:
        """This step's χ (m,) and live axes from Ω (nv, m) and q̇ (nv,)."""
        if self.active:
            c1, c2 = self.c1, self.c2
            assert isinstance(c1, np.ndarray) and isinstance(c2, np.ndarray)
            self.chi, self._live, self._mask, self._norm = _k_axis_chi(Om, c1, c2, qdot)
        else:
            self.chi, self._live, self._mask, self._norm = self._zero, 0, 0, 0.0

    @property
    def axes(self) -> NDArray[np.intp]:
        """The live axes (χ_i > 0), in order."""
        return np.flatnonzero(self.chi > 0)

    @property
    def live(self) -> int:
        return self._live

    def live_key(self) -> object:
        """Which terms are live: the live axes as the mask Σ_{χ_i > 0} 2^i."""
        return self._mask

    def chi_norm(self) -> float:
        return self._norm

    def trace(self, m: int, w: FloatArray | None = None) -> float:
        """trace(W Σ_i χ_i² e_i e_iᵀ), W = diag(w) (I if None) with w (m,) for this family's
        m (the argument m is the families' common signature; ``self.m`` is used)."""
        return self._trace(self.m, None if w is None else _vector("w", w, self.m))

    def _trace(self, m: int, w: FloatArray | None) -> float:
        """``trace`` for a w of shape (m,) (unchecked)."""
        if not self._live:
            return 0.0
        return float(_k_axis_trace(self.chi, np.ones(m) if w is None else w))

    def gains(self, m: int) -> FloatArray:
        """G_i = χ_i² e_i e_iᵀ (live, m, m)."""
        axes = self.axes
        G = np.zeros((axes.size, m, m))
        G[np.arange(axes.size), axes, axes] = self.chi[axes] ** 2
        return G

    def subtract(self, out: FloatArray, ut: FloatArray, deltas: FloatArray, first: int,
                 shared: bool) -> None:
        """out_i −= χ_i² ũ_i/(χ_i |ũ_i| + δ_i) in place on the live axes, δ_i = deltas[0] if
        ``shared`` else deltas[first + j] for the j-th live axis. Unchecked (the hot path):
        out, ũ (m,) float64 and enough δ entries are the caller's."""
        if self._live:
            _k_axis_subtract(out, self.chi, ut, deltas, first, shared)

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        """χ_i² ũ_i/(χ_i |ũ_i| + δ_i) e_i summed over the live axes (m,), for ũ (m,) and
        ``deltas`` (live,)."""
        out = np.zeros(self.m)
        self.subtract(out, _vector("ut", ut, self.m), _vector("deltas", deltas, self._live), 0,
                      False)
        return -out

    def worst_case(self, ut: FloatArray) -> FloatArray:
        """χ_i |ũ_i| per live axis, for ũ (m,)."""
        return self._worst_case(_vector("ut", ut, self.m))

    def _worst_case(self, ut: FloatArray) -> FloatArray:
        """``worst_case`` for a ũ of shape (m,) (unchecked)."""
        axes = self.axes
        return np.asarray(self.chi[axes] * np.abs(ut[axes]))

    def vdot_bound(self, deltas: FloatArray) -> FloatArray:
        return np.asarray(deltas, dtype=float).copy()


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
        """Read this step's Y2 (m, p), Ω (nv, m), q̇ (nv,) (unchecked: the controller's own
        float64 arrays, shaped once at its construction)."""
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
        """trace(W Σ G) over all terms, W = diag(w) (m,), I if None (w checked once: the
        guard's per-step call)."""
        if w is not None:
            w = _vector("w", w, self.m)
        return self.parameters._trace(w) + self.disturbance._trace(self.m, w)

    def gains(self) -> FloatArray:
        """G per live term (live, m, m), parameters first."""
        return np.concatenate((self.parameters.gains(), self.disturbance.gains(self.m)))

    def per_term(self, deltas: FloatArray) -> FloatArray:
        """δ for each live term (live,) from a ``deltas`` array."""
        if self.shared_delta:
            live = self.live
            return np.full(live, float(deltas[0])) if live else np.zeros(0)
        return deltas

    def gain_sum(self) -> FloatArray:
        """Σ G over all live terms (m, m): Σ_k ρ_k H_k, then the χ-terms' diagonal."""
        G = self.parameters.gains().sum(axis=0) if self.parameters.n else np.zeros(
            (self.m, self.m))
        D = self.disturbance
        if D.live:
            G.flat[::self.m + 1] += np.asarray(D.chi) ** 2  # χ1² I, or χ_i² (0 off the live)
        return np.asarray(G)

    def rhs(self, ut: FloatArray, deltas: FloatArray) -> FloatArray:
        """Σ of all terms' contributions r_k (m,) for ũ (m,) and ``deltas``
        (``n_deltas``,)."""
        out = np.zeros(self.m)
        self.subtract_from(out, _vector("ut", ut, self.m),
                           _vector("deltas", deltas, self.n_deltas))
        return -out

    def subtract_from(self, rhs: FloatArray, ut: FloatArray, deltas: FloatArray) -> None:
        """rhs −= each family's contribution, in place (the law's order of operations: the
        parameter terms' sum, then the disturbance terms'). Unchecked (the hot path): rhs, ũ
        (m,) float64 are the controller's own, ``deltas`` (``n_deltas``,) the guard's."""
        self.parameters.subtract(rhs, ut, deltas, 0, self.shared_delta)
        self.disturbance.subtract(rhs, ut, deltas, self.parameters.n, self.shared_delta)

    def worst_case(self, ut: FloatArray) -> FloatArray:
        """The uncertainty's largest ũᵀ (uncertainty) per live term, inside its bound, for
        ũ (m,)."""
        ut = _vector("ut", ut, self.m)
        return np.concatenate((self.parameters._worst_case(ut),
                               self.disturbance._worst_case(ut)))

    def vdot_bound(self, deltas: FloatArray) -> FloatArray:
        """Each live term's share of V̇'s δ budget: ρ_k δ_k, δ_i (the paper: ρ δ and δ)."""
        d = self.per_term(deltas)
        n = self.parameters.n
        return np.concatenate((self.parameters.vdot_bound(d[:n]),
                               self.disturbance.vdot_bound(d[n:])))
