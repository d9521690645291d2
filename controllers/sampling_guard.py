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
  δ_c = λ(G) T/2, δ = margin × δ_c. Cruder (3.8 × δ_c on ``dongxu``).

Both hold their result for ``period`` seconds between evaluations (0: every step), and
re-evaluate early when the M2-weighted trace Σ_i (Σ G)_ii/(M2)_ii grows or min diag(M2) falls
by more than 5 % since the last evaluation (weighted, gain moving onto a light axis at a
constant plain trace is seen), or when the live set changes (which terms are live and on
which axes, not only how many: in the paper's shared form there is one δ whether the χ1-term
is live or not, and in the split form two live axes can swap at the same count). The hold is
not part of the proof: V̇ ≤ … + Σ ρ_k δ_k holds for any δ_k > 0, held or not.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dsyevd as _dsyevd
from scipy.linalg.lapack import dsygvd as _dsygvd
from scipy.linalg.lapack import dtrtri as _dtrtri

from mmrbd._checks import FloatArray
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


def _inv(x: float) -> float:
    """1/x with 1/0 = ∞ and 1/∞ = 0."""
    return math.inf if x == 0 else 1.0 / x


class _Guard:
    """The shared part: the hold, and the two ways of combining the terms (one δ or one per
    term). Subclasses give ``scales`` (the held-loop limit for a gain A) and ``_metric``."""

    def __init__(self, dt: float, margin: float, period: float, Kp: FloatArray) -> None:
        if not (period >= 0 and math.isfinite(period)):
            raise ModelError(f"guard_period must be ≥ 0 s, got {period}")
        self.dt, self.margin, self.period = float(dt), float(margin), float(period)
        self._Kp = np.diag(np.asarray(Kp, float))
        self.m = self._Kp.shape[0]
        self.reset()

    def reset(self) -> None:
        # the held result: (time of its evaluation, guard δ per entry, δ_c, weighted trace,
        # min diag M2, the live set's key)
        self._held: tuple[float, FloatArray, float, float, float, object] | None = None

    def scales(self, A: FloatArray, M2: FloatArray, guarded: bool
               ) -> tuple[float, float | None]:
        """(s_c, s_g): the 1/δ multipliers of A (⪰ 0, the held gain per unit 1/δ) that put
        the held loop at its stability limit and at 1/margin (None unless ``guarded`` and
        margin > 0)."""
        raise NotImplementedError

    def deltas(self, terms: RobustTerms, M2: FloatArray, delta: float, guarded: bool,
               t: float | None) -> tuple[FloatArray, float]:
        n = terms.n_deltas
        if not n:
            return np.zeros(0), 0.0
        now = t if guarded else None  # the held result may be used and kept
        d2 = M2.diagonal()
        # the M2-weighted trace Σ_i (ΣG)_ii/(M2)_ii: gain moving onto a light axis shows
        trace = terms.trace(1.0 / d2) if now is not None else 0.0
        mdiag = float(d2.min()) if now is not None else 0.0
        key = terms.live_key() if now is not None else None
        held = self._held
        if now is not None and held is not None:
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
        s_c, s_g = self.scales(terms.gains().sum(axis=0), M2, guarded)
        return (None if s_g is None else np.array([s_g])), s_c

    def _per_term(self, terms: RobustTerms, M2: FloatArray, guarded: bool
                  ) -> tuple[FloatArray | None, float]:
        """δ_k = s λ_k: λ_k of each term, then one scale for A = Σ G_k/λ_k."""
        m, P = self.m, terms.parameters
        metric = self._metric(M2)
        H = P.shapes()  # G_k = ρ_k H_k, so G_k/λ_k = H_k/λ(H_k)
        lam_h = metric.top(H)
        lam_d, A_d = metric.disturbance(terms)
        lam_k = np.concatenate((P.rho * lam_h, lam_d))
        if not (lam_k > 0).any():
            return None, 0.0
        wh = np.divide(1.0, lam_h, out=np.zeros(P.n), where=lam_h > 0)
        A = (wh @ H.reshape(P.n, m * m)).reshape(m, m) if P.n else np.zeros((m, m))
        if lam_d.size:
            A += A_d
        s_c, s_g = self.scales(A, M2, guarded)
        delta_c = float(s_c * lam_k.max())
        return (None if s_g is None else s_g * lam_k), delta_c

    def _metric(self, M2: FloatArray) -> _Metric:
        raise NotImplementedError


class _Metric:
    """λ(G) of the guard for G of the terms' shapes at this M2 (see the subclasses)."""

    inv_diag: FloatArray  # λ(e_i e_iᵀ) (m,)
    inv_min: float  # λ(I)

    def top(self, H: FloatArray) -> FloatArray:
        """λ(H_k) for a stack H (n, m, m)."""
        raise NotImplementedError

    def disturbance(self, terms: RobustTerms) -> tuple[FloatArray, FloatArray]:
        """(λ_k of the live disturbance terms, Σ G_k/λ_k (m, m)) from the rank-one and identity
        closed forms λ(χ_i² e_i e_iᵀ) = χ_i² λ(e_i e_iᵀ), λ(χ1² I) = χ1² λ(I)."""
        D, m = terms.disturbance, self.inv_diag.size
        A = np.zeros((m, m))
        if not D.live:
            return np.zeros(0), A
        if isinstance(D, AxisDisturbanceTerms):
            axes, d = D.axes, self.inv_diag
            A[axes, axes] = 1.0 / d[axes]
            return np.asarray(D.chi[axes] ** 2 * d[axes]), A
        A[np.diag_indices(m)] = 1.0 / self.inv_min
        return np.array([D.chi ** 2 * self.inv_min]), A


class _GeneralizedMetric(_Metric):
    """λ(G) = λmax(G, M2) from one Cholesky factor M2 = L Lᵀ: λ(L⁻¹ G L⁻ᵀ), M2⁻¹ = L⁻ᵀ L⁻¹."""

    def __init__(self, M2: FloatArray) -> None:
        L, info = _dpotrf(M2, lower=1, clean=1)
        if info == 0:
            Li, info = _dtrtri(L, lower=1)
        if info != 0:
            raise ControllerError(f"M2 = Ωᵀ M Ω is not positive definite (LAPACK info {info})")
        self._Li = Li
        self.inv_diag = np.asarray((Li * Li).sum(axis=0), dtype=float)
        self._M2 = M2

    @property
    def inv_min(self) -> float:  # type: ignore[override]
        return 1.0 / float(np.linalg.eigvalsh(self._M2)[0])

    def top(self, H: FloatArray) -> FloatArray:
        Li = self._Li
        # one LAPACK dsyevd per term: a batched np.linalg.eigvalsh costs more on a few 5 × 5
        return np.array([_dsyevd(Hk, compute_v=0, lower=1)[0][-1] for Hk in Li @ H @ Li.T],
                        dtype=float)


class _ErrataMetric(_Metric):
    """ERRATA: λ(G) = λmax(G)/λmin(M2)."""

    def __init__(self, M2: FloatArray) -> None:
        self._lmin = float(np.linalg.eigvalsh(M2)[0])
        self.inv_diag = np.full(M2.shape[0], 1.0 / self._lmin)
        self.inv_min = 1.0 / self._lmin

    def top(self, H: FloatArray) -> FloatArray:
        if not H.shape[0]:
            return np.zeros(0)
        return np.asarray(np.linalg.eigvalsh(H)[:, -1] / self._lmin, dtype=float)


class GeneralizedGuard(_Guard):
    """T λmax(Kp + Σ G_k/δ_k, M2)/2 = 1/margin exactly (generalised eigenvalues)."""

    def _metric(self, M2: FloatArray) -> _Metric:
        return _GeneralizedMetric(M2)

    def scales(self, A: FloatArray, M2: FloatArray, guarded: bool
               ) -> tuple[float, float | None]:
        """In closed form, one generalised eigenproblem per limit L: λmax(Kp + x A, M2) ≤ L ⟺
        Kp + x A ⪯ L M2 ⟺ x A ⪯ N = L M2 − Kp, and for N ≻ 0 that holds iff
        x λmax(A, N) ≤ 1, so x = 1/λmax(A, N) puts λmax(Kp + x A, M2) at L exactly (∞ when
        A = 0), s = 1/x. N not positive definite means λmax(Kp, M2) ≥ L: Kp alone reaches the
        limit, x = 0; for the guard that is a ``ControllerError``."""
        x_c = self._gain_scale(A, M2, 2.0 / self.dt)
        if not (guarded and self.margin > 0):
            return _inv(x_c), None
        x_g = self._gain_scale(A, M2, 2.0 / (self.dt * self.margin))
        if x_g == 0.0:
            w, _, _ = _dsygvd(self._Kp, M2, jobz="N")
            raise ControllerError(
                f"Kp is too stiff for the period T = {self.dt:g} s: T λmax(Kp, M2)/2 = "
                f"{self.dt * float(w[-1]) / 2:.3g} ≥ 1/sampling_margin = {1 / self.margin:.3g}"
                f" at this configuration (M2 diagonal {np.round(np.diag(M2), 4).tolist()}); "
                f"lower Kp on the light axes, raise the control rate, or lower sampling_margin")
        return _inv(x_c), _inv(x_g)

    def _gain_scale(self, A: FloatArray, M2: FloatArray, limit: float) -> float:
        """x = 1/λmax(A, limit·M2 − Kp), or 0 if limit·M2 − Kp is not positive definite."""
        w, _, info = _dsygvd(A, limit * M2 - self._Kp, jobz="N")
        if info > self.m:  # dsygvd: the metric's Cholesky factorisation failed
            return 0.0
        if info != 0:
            raise ControllerError(f"the sampling guard's eigenproblem failed (dsygvd info {info})")
        lam = float(w[-1])
        return math.inf if lam <= 0 else 1.0 / lam


class ErrataGuard(_Guard):
    """ERRATA's bound: δ_c = λmax(A)/λmin(M2) · T/2, δ = margin × δ_c (Kp left out)."""

    def _metric(self, M2: FloatArray) -> _Metric:
        return _ErrataMetric(M2)

    def scales(self, A: FloatArray, M2: FloatArray, guarded: bool
               ) -> tuple[float, float | None]:
        s_c = float(np.linalg.eigvalsh(A)[-1]) / float(np.linalg.eigvalsh(M2)[0]) * self.dt / 2.0
        return s_c, (self.margin * s_c if guarded and self.margin > 0 else None)


_GUARDS: dict[str, type[_Guard]] = {"generalized": GeneralizedGuard, "errata": ErrataGuard}


def make_guard(name: str, dt: float, margin: float, period: float, Kp: FloatArray) -> _Guard:
    """The guard called ``name`` ("generalized" or "errata")."""
    if name not in _GUARDS:
        raise ModelError(f"guard must be 'generalized' or 'errata', got {name!r}")
    return _GUARDS[name](dt, margin, period, Kp)
