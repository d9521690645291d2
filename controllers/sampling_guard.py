"""The sampling guard of the Dong–Xu law (mmrbd's addition; ERRATA's "sampling matters"): the
δ of each robust term kept above where the held loop chatters.

Near ũ = 0 the robust terms act as the gain Σ_k G_k/δ_k (:mod:`controllers.robust_terms`) on
top of Kp. Held over a period T, the loop M2 ũ̇ = −(Kp + Σ G_k/δ_k) ũ is forward Euler, stable
only while T λmax(Kp + Σ G_k/δ_k, M2)/2 < 1. A guard returns, for this step,

* δ_c: the δ at which that number is 1 (the stability limit; with a δ per term, δ_c is the
  largest term's δ_k at the limit), and
* the guarded δ per term, max(δ(t), its guard value), where the guard value puts the number at
  1/``margin`` (``margin`` = 0: no guard, δ(t) as given).

With one δ for all terms (the paper's law) the guard works on G = Σ G_k. With a δ per term,
δ_k = s λ_k, λ_k = λ(G_k) (the term's own held-loop eigenvalue) and one scale s found for the
normalised gain A = Σ G_k/λ_k, so a light wrist does not throttle the heavy base terms.

Two strategies behind one protocol (:class:`SamplingGuard`):

* :class:`GeneralizedGuard` (default): exact, with generalised eigenvalues: λ(G) = λmax(G, M2),
  and the scale in closed form, x = 1/λmax(A, L·M2 − Kp) for the limit L (see ``scales``).
* :class:`ErrataGuard`: ERRATA's bound λ(G) = λmax(G)/λmin(M2), without Kp:
  δ_c = λ(G) T/2, δ = margin × δ_c. Cruder (3.8 × δ_c on ``dongxu``). It is the generalised
  guard's eigenproblem with M2 replaced by λmin(M2) I and Kp by 0 (one code path for both).

Both hold their result for ``period`` seconds between evaluations (0: every step), and
re-evaluate early when the M2-weighted trace Σ_i (Σ G)_ii/(M2)_ii grows or min diag(M2) falls
by more than 5 % since the last evaluation (weighted, gain moving onto a light axis at a
constant plain trace is seen), or when the live set changes (which terms are live and on
which axes, not only how many: in the paper's shared form there is one δ whether the χ1-term
is live or not, and in the split form two live axes can swap at the same count). The hold is
not part of the proof: V̇ ≤ … + Σ ρ_k δ_k holds for any δ_k > 0, held or not.

The evaluation is compiled (:func:`mmrbd._jit.jit`, the ``_k_*`` functions; one call,
:func:`_k_per_term`, for the per-term guard): λmax(G, N) for N ≻ 0 is λmax(L⁻¹ G L⁻ᵀ) with
N = L Lᵀ (Cholesky: the reduction scipy's dsygvd makes) and a symmetric eigensolver (cyclic
Jacobi, :func:`_k_sym_eigvals`, in place of LAPACK's dsyevd: the same eigenvalues to round-off,
without LAPACK's per-call workspace queries on these m × m matrices, m = 5 on the paper robot).
The held check's weights 1/(M2)_ii and min diag M2 are one kernel call.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from mmrbd._checks import FloatArray, as_array
from mmrbd._jit import jit
from mmrbd.errors import ControllerError, ModelError

from .robust_terms import AxisDisturbanceTerms, RobustTerms

__all__ = ["ErrataGuard", "GeneralizedGuard", "SamplingGuard", "make_guard"]


class SamplingGuard(Protocol):
    """δ per term for a held loop of period ``dt`` (see the module docstring)."""

    dt: float
    margin: float
    period: float

    def deltas(self, terms: RobustTerms, M2: FloatArray, delta: float, guarded: bool,
               t: float | None) -> tuple[FloatArray, float]:
        """(δ per entry of the terms' δ array (``terms.n_deltas``,), δ_c) at this step, for
        δ(t) = ``delta``; ``guarded``: apply the guard (else only δ_c is evaluated); ``t``:
        this step's time if the held result may be used, else None."""
        ...

    def reset(self) -> None:
        """Forget the held result."""
        ...


@jit
def _k_diag_weights(M2: FloatArray, w: FloatArray) -> float:
    """w = 1/(M2)_ii (m,) in place; returns min_i (M2)_ii: the held check's weights and its mass
    floor. Loops over w's length (the destination's)."""
    low = M2[0, 0]
    for i in range(w.shape[0]):
        w[i] = 1.0 / M2[i, i]
        low = min(low, M2[i, i])
    return low


@jit
def _k_cholesky_inverse(N: FloatArray) -> tuple[FloatArray, bool]:
    """(L⁻¹ (m, m) lower triangular, True) for N = L Lᵀ (the lower triangle of N is read),
    or (·, False) if N is not positive definite (a pivot ≤ 0 or NaN, LAPACK dpotrf's test)."""
    m = N.shape[0]
    L = np.zeros((m, m))
    Li = np.zeros((m, m))
    for j in range(m):
        s = N[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return Li, False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, m):
            s = N[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    for j in range(m):  # L Li = I column by column (forward substitution)
        Li[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, m):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * Li[k, j]
            Li[i, j] = s / L[i, i]
    return Li, True


@jit
def _k_rotate(a: FloatArray, i: int, j: int, k: int, l: int, s: float, tau: float) -> None:
    """One Jacobi rotation of the pair (a_ij, a_kl)."""
    g, h = a[i, j], a[k, l]
    a[i, j] = g - s * (h + g * tau)
    a[k, l] = h + s * (g - h * tau)


@jit
def _k_sym_eigvals(C: FloatArray) -> FloatArray:
    """The eigenvalues (m,), unordered, of a symmetric C (m, m) (its upper triangle is read)
    by cyclic Jacobi rotations
    (Rutishauser's; Press et al., Numerical Recipes, ``jacobi``): backward stable, the
    eigenvalues to round-off of ‖C‖, ≈ 5 sweeps for m ≤ 10; no allocation beyond three
    (m,) vectors and one copy."""
    m = C.shape[0]
    a = C.copy()
    d = np.empty(m)
    for i in range(m):
        d[i] = a[i, i]
    b = d.copy()
    z = np.zeros(m)
    for sweep in range(1, 60):
        off = 0.0
        for p in range(m - 1):
            for q in range(p + 1, m):
                off += abs(a[p, q])
        if off == 0.0:
            break
        tresh = 0.2 * off / (m * m) if sweep < 4 else 0.0
        for p in range(m - 1):
            for q in range(p + 1, m):
                g = 100.0 * abs(a[p, q])
                if sweep > 4 and abs(d[p]) + g == abs(d[p]) and abs(d[q]) + g == abs(d[q]):
                    a[p, q] = 0.0
                elif abs(a[p, q]) > tresh:
                    h = d[q] - d[p]
                    if abs(h) + g == abs(h):
                        t = a[p, q] / h
                    else:
                        theta = 0.5 * h / a[p, q]
                        t = 1.0 / (abs(theta) + math.sqrt(1.0 + theta * theta))
                        if theta < 0.0:
                            t = -t
                    c = 1.0 / math.sqrt(1.0 + t * t)
                    s = t * c
                    tau = s / (1.0 + c)
                    h = t * a[p, q]
                    z[p] -= h
                    z[q] += h
                    d[p] -= h
                    d[q] += h
                    a[p, q] = 0.0
                    for j in range(p):
                        _k_rotate(a, j, p, j, q, s, tau)
                    for j in range(p + 1, q):
                        _k_rotate(a, p, j, j, q, s, tau)
                    for j in range(q + 1, m):
                        _k_rotate(a, p, j, q, j, s, tau)
        for i in range(m):
            b[i] += z[i]
            d[i] = b[i]
            z[i] = 0.0
    return d


@jit
def _k_top_one(Li: FloatArray, G: FloatArray) -> float:
    """λmax(Li G Liᵀ) for a symmetric G (m, m) and a lower triangular Li."""
    m = G.shape[0]
    T = np.empty((m, m))
    C = np.empty((m, m))
    for a in range(m):  # T = Li G
        for b in range(m):
            acc = 0.0
            for c in range(a + 1):
                acc += Li[a, c] * G[c, b]
            T[a, b] = acc
    for a in range(m):  # C = T Liᵀ, one triangle, mirrored (symmetric exactly)
        for b in range(a + 1):
            acc = 0.0
            for c in range(b + 1):
                acc += T[a, c] * Li[b, c]
            C[a, b] = acc
            C[b, a] = acc
    return float(_k_sym_eigvals(C).max())


@jit
def _k_top_congruent(Li: FloatArray, H: FloatArray) -> FloatArray:
    """λmax(Li H_k Liᵀ) (n,) for a stack H (n, m, m) of symmetric matrices."""
    out = np.empty(H.shape[0])
    for k in range(H.shape[0]):
        out[k] = _k_top_one(Li, H[k])
    return out


@jit
def _k_gain_scale(A: FloatArray, M2: FloatArray, Kp: FloatArray, limit: float) -> float:
    """x = 1/λmax(A, limit·M2 − diag(Kp)) (∞ if λmax ≤ 0), or 0 if limit·M2 − diag(Kp) is not
    positive definite."""
    m = M2.shape[0]
    N = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            N[i, j] = limit * M2[i, j] - (Kp[i] if i == j else 0.0)
    Li, ok = _k_cholesky_inverse(N)
    if not ok:
        return 0.0
    lam = _k_top_one(Li, A)
    return math.inf if lam <= 0 else 1.0 / lam


@jit
def _k_normalised_sum(H: FloatArray, lam: FloatArray, m: int) -> FloatArray:
    """Σ_{λ_k > 0} H_k/λ_k (m, m) (as H_k × (1/λ_k)) for a stack H (n, m, m)."""
    A = np.zeros((m, m))
    for k in range(H.shape[0]):
        if lam[k] > 0:
            wk = 1.0 / lam[k]
            for a in range(m):
                for b in range(m):
                    A[a, b] += wk * H[k, a, b]
    return A


@jit
def _k_inv(x: float) -> float:
    """1/x with 1/0 = ∞ and 1/∞ = 0."""
    return math.inf if x == 0 else 1.0 / x


@jit
def _k_per_term(H: FloatArray, rho: FloatArray, chi: FloatArray, norm_term: bool,
                B: FloatArray, kp: FloatArray, limit_c: float, limit_g: float
                ) -> tuple[FloatArray, float, float, int]:
    """The per-term guard (module docstring) in the metric B (M2, or ERRATA's λmin(M2) I):
    (λ_k per live term, s_c, s_g, status). λ_k = ρ_k λ(H_k) for the parameter terms (H_k
    (n, m, m)), then the χ-terms in closed form: the χ1-term (``norm_term``, χ1 = chi[0])
    λ = χ1²/λmin(B), or the live axes (χ_i > 0 of chi (m,)) λ_i = χ_i² (B⁻¹)_ii;
    A = Σ G_k/λ_k; s = 1/x, x = 1/λmax(A, limit·B − diag(kp)) for limit_c, and for limit_g if
    limit_g > 0 (else s_g = 0). status: 0 ok, 1 no λ_k > 0, 2 B not positive definite,
    3 limit_g·B − diag(kp) not positive definite (Kp alone past the guard's limit)."""
    m = B.shape[0]
    Li, ok = _k_cholesky_inverse(B)
    if not ok:
        return np.zeros(0), 0.0, 0.0, 2
    n = H.shape[0]
    lam_h = _k_top_congruent(Li, H)
    A = _k_normalised_sum(H, lam_h, m)
    nd = 0
    for i in range(chi.size):
        if chi[i] > 0:
            nd += 1
    lam = np.empty(n + nd)
    for k in range(n):
        lam[k] = rho[k] * lam_h[k]
    if norm_term and nd:  # λ(χ1² I) = χ1² λ(I), λ(I) = 1/λmin(B); G/λ = λmin(B) I
        inv_min = 1.0 / _k_sym_eigvals(B).min()
        lam[n] = chi[0] ** 2 * inv_min
        for i in range(m):
            A[i, i] += 1.0 / inv_min
    elif nd:  # λ(χ_i² e_i e_iᵀ) = χ_i² (B⁻¹)_ii, (B⁻¹)_ii = Σ_r (L⁻¹)_ri²; G_i/λ_i on e_i e_iᵀ
        j = n
        for i in range(m):
            if chi[i] > 0:
                inv_ii = 0.0
                for r in range(m):
                    inv_ii += Li[r, i] * Li[r, i]
                lam[j] = chi[i] ** 2 * inv_ii
                A[i, i] += 1.0 / inv_ii
                j += 1
    if not (lam > 0).any():
        return lam, 0.0, 0.0, 1
    s_c = _k_inv(_k_gain_scale(A, B, kp, limit_c))
    if not limit_g > 0:
        return lam, s_c, 0.0, 0
    x_g = _k_gain_scale(A, B, kp, limit_g)
    return lam, s_c, _k_inv(x_g), 3 if x_g == 0.0 else 0


def _check_definite(M2: FloatArray) -> None:
    """Raise :class:`ControllerError` naming the first leading k × k block of M2 that is not
    positive definite (the guard's Cholesky test, :func:`_k_cholesky_inverse`, on M2[:k, :k];
    its determinant given), if there is one. Only on the guard's error path."""
    for k in range(1, M2.shape[0] + 1):
        lead = np.ascontiguousarray(M2[:k, :k], dtype=float)
        if not _k_cholesky_inverse(lead)[1]:
            raise ControllerError(
                f"M2 = Ωᵀ M Ω is not positive definite: its leading {k} × {k} minor "
                f"(determinant {float(np.linalg.det(lead)):.6g}) fails the Cholesky test "
                f"at this configuration (M2 diagonal {np.round(np.diag(M2), 4).tolist()})")


class _Guard:
    """The shared part: the hold, and the two ways of combining the terms (one δ or one per
    term). Subclasses give ``scales`` (the held-loop limit for a gain A) and ``_metric``."""

    def __init__(self, dt: float, margin: float, period: float, Kp: FloatArray) -> None:
        if not (period >= 0 and math.isfinite(period)):
            raise ModelError(f"guard_period must be ≥ 0 s, got {period}")
        self.dt, self.margin, self.period = float(dt), float(margin), float(period)
        self._kp = np.array(Kp, dtype=float)  # diag(Kp) (m,), for the kernels
        self._Kp = np.diag(self._kp)
        self.m = self._Kp.shape[0]
        self._shape = (self.m, self.m)  # M2's
        self._w = np.empty(self.m)
        self.reset()

    def reset(self) -> None:
        # the held result: (time of its evaluation, guard δ per entry, δ_c, weighted trace,
        # min diag M2, the live set's key)
        self._held: tuple[float, FloatArray, float, float, float, object] | None = None

    def _problem(self, M2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(B, kp): the held-loop eigenproblem λmax(diag(kp) + G/δ, B) the guard solves at this
        M2 (the subclasses: exact, or ERRATA's bound)."""
        raise NotImplementedError

    def _limits(self, guarded: bool) -> tuple[float, float]:
        """(L_c, L_g): λmax at the stability limit, 2/T, and at 1/margin, 2/(T margin) (0:
        no guard value, unless ``guarded`` and margin > 0)."""
        return 2.0 / self.dt, (2.0 / (self.dt * self.margin) if guarded and self.margin > 0
                               else 0.0)

    def scales(self, A: FloatArray, M2: FloatArray, guarded: bool
               ) -> tuple[float, float | None]:
        """(s_c, s_g): the 1/δ multipliers of A (⪰ 0, the held gain per unit 1/δ) that put
        the held loop at its stability limit and at 1/margin (None unless ``guarded`` and
        margin > 0). In closed form, one generalised eigenproblem per limit L:
        λmax(Kp + x A, B) ≤ L ⟺ Kp + x A ⪯ L B ⟺ x A ⪯ N = L B − Kp, and for N ≻ 0 that holds
        iff x λmax(A, N) ≤ 1, so x = 1/λmax(A, N) puts λmax(Kp + x A, B) at L exactly (∞ when
        A = 0), s = 1/x. N not positive definite means λmax(Kp, B) ≥ L: Kp alone reaches the
        limit, x = 0; for the guard that is a ``ControllerError``."""
        B, kp = self._problem(M2)
        L_c, L_g = self._limits(guarded)
        x_c = _k_gain_scale(A, B, kp, L_c)
        if x_c == 0.0:  # Kp alone at the stability limit, or M2 not positive definite
            _check_definite(M2)
        if not L_g > 0:
            return _k_inv(x_c), None
        x_g = _k_gain_scale(A, B, kp, L_g)
        if x_g == 0.0:
            raise self._too_stiff(M2)
        return _k_inv(x_c), _k_inv(x_g)

    def _too_stiff(self, M2: FloatArray) -> ControllerError:
        """Kp alone past the margin at this M2: T λmax(Kp, M2)/2 ≥ 1/margin (for an M2 that
        is positive definite; else that error is raised)."""
        _check_definite(M2)
        lam = _k_inv(_k_gain_scale(self._Kp, M2, np.zeros(self.m), 1.0))  # λmax(Kp, M2)
        return ControllerError(
            f"Kp is too stiff for the period T = {self.dt:g} s: T λmax(Kp, M2)/2 = "
            f"{self.dt * lam / 2:.3g} ≥ 1/sampling_margin = {1 / self.margin:.3g}"
            f" at this configuration (M2 diagonal {np.round(np.diag(M2), 4).tolist()}); "
            f"lower Kp on the light axes, raise the control rate, or lower sampling_margin")

    def deltas(self, terms: RobustTerms, M2: FloatArray, delta: float, guarded: bool,
               t: float | None) -> tuple[FloatArray, float]:
        """See :class:`SamplingGuard`; M2 (m, m) is checked (a tuple compare per step: a
        wrong shape is a :class:`~mmrbd.errors.ShapeError` naming M2, the expected (m, m) and
        the received shape)."""
        if getattr(M2, "shape", None) != self._shape:
            M2 = as_array(f"M2 (m × m, m = {self.m})", M2, self._shape, finite=False)
        n = terms.n_deltas
        if not n:
            return np.zeros(0), 0.0
        now = t if guarded else None  # the held result may be used and kept
        trace = mdiag = 0.0
        key = None
        if now is not None:
            # the M2-weighted trace Σ_i (ΣG)_ii/(M2)_ii: gain moving onto a light axis shows
            w = self._w  # scratch: the weights are used at once, never kept
            mdiag = _k_diag_weights(M2, w)
            trace, key = terms.trace(w), terms.live_key()
            held = self._held
            if held is not None:
                t0, g0, dc, tr0, m0, key0 = held
                if (0.0 <= now - t0 < self.period and key == key0 and trace <= 1.05 * tr0
                        and mdiag >= 0.95 * m0):
                    return np.maximum(delta, g0), dc
        g, delta_c = (self._shared if terms.shared_delta else self._per_term)(terms, M2, guarded)
        if g is None:
            return np.full(n, delta), delta_c
        if now is not None:
            self._held = (now, g, delta_c, trace, mdiag, key)
        return np.maximum(delta, g), delta_c

    def _shared(self, terms: RobustTerms, M2: FloatArray, guarded: bool
                ) -> tuple[FloatArray | None, float]:
        """One δ: the scales of G = Σ G_k directly."""
        s_c, s_g = self.scales(terms.gain_sum(), M2, guarded)
        return (None if s_g is None else np.array([s_g])), s_c

    def _per_term(self, terms: RobustTerms, M2: FloatArray, guarded: bool
                  ) -> tuple[FloatArray | None, float]:
        """δ_k = s λ_k: λ_k of each term, then one scale for A = Σ G_k/λ_k (one kernel call,
        :func:`_k_per_term`)."""
        D = terms.disturbance
        if isinstance(D, AxisDisturbanceTerms):
            chi, norm_term = np.asarray(D.chi, dtype=float), False
        else:
            chi, norm_term = np.array([D.chi], dtype=float), True
        B, kp = self._problem(M2)
        L_c, L_g = self._limits(guarded)
        lam_k, s_c, s_g, status = _k_per_term(terms.parameters.shapes(), terms.parameters.rho,
                                              chi, norm_term, B, kp, L_c, L_g)
        if status == 2:  # B = M2, or λmin(M2) I (ERRATA): M2 is not positive definite
            _check_definite(M2)
            raise ControllerError("M2 = Ωᵀ M Ω is not positive definite (its Cholesky "
                                  "factorisation failed)")
        if status == 3:
            raise self._too_stiff(M2)
        if status == 1:
            return None, 0.0
        delta_c = float(s_c * lam_k.max())
        return (s_g * lam_k if L_g > 0 else None), delta_c


class GeneralizedGuard(_Guard):
    """T λmax(Kp + Σ G_k/δ_k, M2)/2 = 1/margin exactly (generalised eigenvalues)."""

    def _problem(self, M2: FloatArray) -> tuple[FloatArray, FloatArray]:
        return M2, self._kp


class ErrataGuard(_Guard):
    """ERRATA's bound: δ_c = λmax(A)/λmin(M2) · T/2, δ = margin × δ_c (Kp left out): the
    generalised guard's eigenproblem with M2 replaced by λmin(M2) I and Kp by 0, so that
    λ(G) = λmax(G)/λmin(M2) and s = λmax(A)/λmin(M2) · T/(2 margin)."""

    def _problem(self, M2: FloatArray) -> tuple[FloatArray, FloatArray]:
        lmin = float(np.linalg.eigvalsh(M2)[0])
        return lmin * np.eye(self.m), np.zeros(self.m)


_GUARDS: dict[str, type[_Guard]] = {"generalized": GeneralizedGuard, "errata": ErrataGuard}


def make_guard(name: str, dt: float, margin: float, period: float, Kp: FloatArray) -> _Guard:
    """The guard called ``name`` ("generalized" or "errata")."""
    if name not in _GUARDS:
        raise ModelError(f"guard must be 'generalized' or 'errata', got {name!r}")
    return _GUARDS[name](dt, margin, period, Kp)
