"""The compiled kernels of the Dong–Xu robust terms and sampling guard (issue #13), each against
an independent evaluation on random inputs: scipy.linalg.eigh for the (generalised)
eigenvalues, numpy's Cholesky and inverse, and the terms' formulas (ERRATA, Dong–Xu (13) and
the split form of :mod:`controllers.robust_terms`) written out in numpy here.

The kernels are private (``_k_*``); the public methods that call them are covered by
tests/test_dongxu.py (formulas, the Lyapunov budget, the guard at its margin, the hold)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import eigh

from mmrbd.controllers import robust_terms as rt
from mmrbd.controllers import sampling_guard as sg
from mmrbd.errors import ControllerError, ShapeError

RTOL = 1e-12


def _spd(rng, m, spread=3.0):
    """A random symmetric positive definite m × m matrix, eigenvalues over 10^±spread/2 (as
    M2: a heavy base and a light wrist), in a random basis."""
    Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
    return np.ascontiguousarray((Q * 10.0 ** rng.uniform(-spread / 2, spread / 2, m)) @ Q.T)


def _sym(rng, m):
    X = rng.standard_normal((m, m)) * 10.0 ** rng.uniform(-3, 3)
    return np.ascontiguousarray(X + X.T)


def _psd(rng, m, rank):
    Y = rng.standard_normal((m, rank)) * 10.0 ** rng.uniform(-2, 2, rank)
    return np.ascontiguousarray(Y @ Y.T)


# --- the guard's linear algebra ------------------------------------------------------------

def test_symmetric_eigenvalues_against_scipy():
    """Jacobi: every eigenvalue to round-off of ‖C‖, on indefinite, spread-out definite,
    rank-deficient, diagonal and repeated-eigenvalue matrices, m = 1 … 10."""
    rng = np.random.default_rng(130)
    cases = [np.eye(4), np.diag([3.0, -1.0, 2.0]), np.zeros((3, 3)), np.array([[2.0]]),
             np.full((5, 5), 1.0)]
    for m in range(1, 11):
        cases += [_sym(rng, m), _spd(rng, m, 8.0), _psd(rng, m, max(1, m // 2))]
    for C in cases:
        got = np.sort(sg._k_sym_eigvals(np.ascontiguousarray(C, dtype=float)))
        want = eigh(C, eigvals_only=True)
        np.testing.assert_allclose(got, want, rtol=0,
                                   atol=4e-15 * C.shape[0] * max(np.abs(want).max(), 1e-300))


def test_cholesky_inverse_against_numpy_and_refuses_what_is_not_definite():
    rng = np.random.default_rng(131)
    for m in (1, 2, 5, 9):
        N = _spd(rng, m)
        Li, ok = sg._k_cholesky_inverse(N)
        assert ok
        want = np.linalg.inv(np.linalg.cholesky(N))
        np.testing.assert_allclose(Li, want, rtol=1e-10, atol=1e-12 * np.abs(want).max())
        assert np.all(np.triu(Li, 1) == 0.0)
        np.testing.assert_allclose(Li @ N @ Li.T, np.eye(m), atol=1e-10)
    for bad in (np.diag([1.0, -1e-9, 2.0]), np.array([[1.0, 2.0], [2.0, 1.0]]),
                np.zeros((3, 3)), np.diag([1.0, np.nan]), _psd(rng, 4, 2) - 1e-9 * np.eye(4)):
        assert not sg._k_cholesky_inverse(np.ascontiguousarray(bad))[1]


def test_generalised_top_eigenvalues_against_scipy():
    """λmax(Li H_k Liᵀ) = λmax(H_k, M2) for M2 = L Lᵀ, Li = L⁻¹, one per H_k of a stack."""
    rng = np.random.default_rng(132)
    for m in (2, 5, 8):
        M2 = _spd(rng, m)
        Li, _ = sg._k_cholesky_inverse(M2)
        H = np.stack([_psd(rng, m, r) for r in (1, m - 1, m, 10)] + [np.zeros((m, m))])
        got = sg._k_top_congruent(Li, H)
        want = [eigh(Hk, M2, eigvals_only=True)[-1] for Hk in H]
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=1e-14 * max(want))


def test_gain_scale_against_scipy():
    """x = 1/λmax(A, L M2 − diag(Kp)); 0 when L M2 − Kp is not positive definite; ∞ at A = 0."""
    rng = np.random.default_rng(133)
    for m in (2, 5, 7):
        M2, A = _spd(rng, m), _psd(rng, m, 3)
        kp = rng.uniform(0.0, 25.0, m)
        lam_kp = eigh(np.diag(kp), M2, eigvals_only=True)[-1]
        for L in (1.2 * lam_kp, 10.0 * lam_kp, 2000.0):
            want = 1.0 / eigh(A, L * M2 - np.diag(kp), eigvals_only=True)[-1]
            assert sg._k_gain_scale(A, M2, kp, L) == pytest.approx(want, rel=RTOL)
        assert sg._k_gain_scale(A, M2, kp, 0.9 * lam_kp) == 0.0  # Kp alone past the limit
        assert sg._k_gain_scale(np.zeros((m, m)), M2, kp, 2.0 * lam_kp) == math.inf


def test_diag_weights_and_normalised_sum():
    rng = np.random.default_rng(134)
    M2 = _spd(rng, 5)
    w = np.full(5, np.nan)
    low = sg._k_diag_weights(M2, w)
    np.testing.assert_array_equal(w, 1.0 / np.diag(M2))
    assert low == np.diag(M2).min()
    H = np.stack([_psd(rng, 5, 2) for _ in range(4)])
    lam = np.array([2.0, 0.0, 0.5, 3.0])  # λ = 0: no share
    want = H[0] / 2.0 + H[2] / 0.5 + H[3] / 3.0
    np.testing.assert_allclose(sg._k_normalised_sum(H, lam, 5), want, rtol=RTOL)


def _per_term_oracle(G_par, G_dist, B, Kp, L_c, L_g):
    """The per-term guard from its definition, with scipy: λ_k = λmax(G_k, B),
    A = Σ G_k/λ_k, s = λmax(A, L B − Kp) for each limit (module doc of sampling_guard)."""
    G = list(G_par) + list(G_dist)
    lam = np.array([eigh(Gk, B, eigvals_only=True)[-1] for Gk in G])
    A = sum(Gk / lk for Gk, lk in zip(G, lam, strict=True) if lk > 0)
    s_c = eigh(A, L_c * B - Kp, eigvals_only=True)[-1]
    s_g = eigh(A, L_g * B - Kp, eigvals_only=True)[-1]
    return lam, s_c, s_g


@pytest.mark.parametrize("dist", ["axes", "norm", "none"])
def test_per_term_guard_kernel_against_its_definition(dist):
    """_k_per_term: λ_k of the ρ-terms (G_k = ρ_k H_k) and of the χ-terms (χ_i² e_i e_iᵀ on the
    live axes, or χ1² I), and the two scales, against scipy's generalised eigenvalues of the
    gains written out; the guard's exact claim T λmax(Kp + Σ G_k/δ_k, B)/2 = 1/margin at
    δ_k = s_g λ_k."""
    rng = np.random.default_rng(135)
    m, T, margin = 5, 1e-3, 1.25
    for _ in range(5):
        B = _spd(rng, m)
        kp = rng.uniform(0.0, 25.0, m)
        rho = rng.uniform(0.1, 2.0, 4)
        H = np.stack([_psd(rng, m, 10) for _ in rho])
        if dist == "axes":
            chi = rng.uniform(0.1, 3.0, m)
            chi[rng.integers(m)] = 0.0  # a dead axis: no term
            G_dist = [c**2 * np.outer(e, e) for c, e in zip(chi, np.eye(m), strict=True)
                      if c > 0]
        elif dist == "norm":
            chi = np.array([rng.uniform(0.1, 3.0)])
            G_dist = [chi[0] ** 2 * np.eye(m)]
        else:
            chi, G_dist = np.zeros(m), []
        L_c, L_g = 2.0 / T, 2.0 / (T * margin)
        lam, s_c, s_g, status = sg._k_per_term(H, rho, chi, dist == "norm", B, kp, L_c, L_g)
        assert status == 0
        w_lam, w_c, w_g = _per_term_oracle(rho[:, None, None] * H, G_dist, B, np.diag(kp),
                                           L_c, L_g)
        np.testing.assert_allclose(lam, w_lam, rtol=RTOL)
        assert s_c == pytest.approx(w_c, rel=RTOL)
        assert s_g == pytest.approx(w_g, rel=RTOL)
        G = list(rho[:, None, None] * H) + G_dist
        held = np.diag(kp) + sum(Gk / (s_g * lk) for Gk, lk in zip(G, lam, strict=True))
        assert T * eigh(held, B, eigvals_only=True)[-1] / 2 == pytest.approx(1 / margin,
                                                                             rel=1e-10)


def test_per_term_guard_kernel_statuses():
    """1: no term with λ > 0; 2: B not positive definite; 3: Kp alone past 1/margin; and no
    guard value asked (L_g = 0): s_g = 0, status 0."""
    rng = np.random.default_rng(136)
    B, kp = _spd(rng, 5), np.full(5, 25.0)
    H, rho = np.stack([_psd(rng, 5, 3)]), np.array([1.0])
    none = np.zeros(5)
    assert sg._k_per_term(0.0 * H, rho, none, False, B, kp, 2e3, 1.6e3)[3] == 1
    assert sg._k_per_term(H, rho, none, False, -B, kp, 2e3, 1.6e3)[3] == 2
    lam_kp = eigh(np.diag(kp), B, eigvals_only=True)[-1]
    assert sg._k_per_term(H, rho, none, False, B, kp, 2 * lam_kp, 0.9 * lam_kp)[3] == 3
    lam, s_c, s_g, status = sg._k_per_term(H, rho, none, False, B, kp, 2 * lam_kp, 0.0)
    np.testing.assert_allclose(lam, [eigh(H[0], B, eigvals_only=True)[-1]], rtol=RTOL)
    assert (status, s_g) == (0, 0.0) and s_c > 0


# --- the robust terms -----------------------------------------------------------------------

def _groups(kind, p):
    """(starts, width, [column index arrays]): the paper's one group, every body, or a subset
    of the bodies out of order."""
    if kind == "whole":
        return np.array([0], dtype=np.intp), p, [np.arange(p)]
    bodies = range(p // 10) if kind == "bodies" else (3, 0, 2)
    starts = np.array([10 * b for b in bodies], dtype=np.intp)
    return starts, 10, [np.arange(s, s + 10) for s in starts]


@pytest.mark.parametrize("kind", ["whole", "bodies", "subset"])
def test_parameter_term_kernels_against_the_formulas(kind):
    """rhs −= Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k), w_k = Y2kᵀ ũ (ERRATA: ρ Y2 Y2ᵀũ/(‖Y2ᵀũ‖ + δ));
    ‖w_k‖; trace(W Σ ρ_k Y2k Y2kᵀ); H_k = Y2k Y2kᵀ; per-term and shared δ, with an offset
    into the δ array."""
    rng = np.random.default_rng(137)
    m, p = 5, 40
    starts, width, cols = _groups(kind, p)
    for _ in range(5):
        Y2 = rng.standard_normal((m, p)) * 10.0 ** rng.uniform(-2, 2, p)
        rho = rng.uniform(0.1, 2.0, starts.size)
        ut = rng.standard_normal(m) * 10.0 ** rng.uniform(-4, 0)
        deltas = 10.0 ** rng.uniform(-3, 0, starts.size + 2)
        for first, shared in ((0, False), (2, False), (0, True)):
            d = [deltas[0] if shared else deltas[first + k] for k in range(starts.size)]
            r = sum(rk * Y2[:, c] @ (Y2[:, c].T @ ut) / (np.linalg.norm(Y2[:, c].T @ ut) + dk)
                    for c, rk, dk in zip(cols, rho, d, strict=True))
            base = rng.standard_normal(m)
            out = base.copy()
            rt._k_group_subtract(out, Y2, starts, width, rho, ut, deltas, first, shared)
            np.testing.assert_allclose(out, base - r, rtol=RTOL, atol=1e-14 * np.abs(r).max())
        norms = [np.linalg.norm(Y2[:, c].T @ ut) for c in cols]
        np.testing.assert_allclose(rt._k_group_norms(Y2, starts, width, ut), norms, rtol=RTOL)
        w = rng.uniform(0.1, 10.0, m)
        tr = np.trace(np.diag(w) @ sum(rk * Y2[:, c] @ Y2[:, c].T
                                       for c, rk in zip(cols, rho, strict=True)))
        assert rt._k_group_trace(Y2, starts, width, rho, w) == pytest.approx(tr, rel=RTOL)
        H = rt._k_group_shapes(Y2, starts, width)
        for Hk, c in zip(H, cols, strict=True):
            want = Y2[:, c] @ Y2[:, c].T
            np.testing.assert_allclose(Hk, want, rtol=RTOL, atol=1e-14 * np.abs(want).max())
            np.testing.assert_array_equal(Hk, Hk.T)


def test_axis_disturbance_kernels_against_the_formulas():
    """The split form's χ_i = Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|), the live axes (count, mask
    Σ 2^i, ‖χ‖), rhs_i −= χ_i² ũ_i/(χ_i |ũ_i| + δ_i) on the live axes with their δ in order
    (per term from an offset, or shared), and Σ_i w_i χ_i²."""
    rng = np.random.default_rng(138)
    nv, m = 6, 5
    for dead in ((), (1,), (0, 4)):
        Om = rng.standard_normal((nv, m))
        c1, c2 = rng.uniform(0.0, 1.0, nv), rng.uniform(0.0, 1.0, nv)
        Om[:, list(dead)] = 0.0  # those axes see no bound: χ_i = 0, not a term
        qdot = rng.standard_normal(nv)
        chi, live, mask, norm = rt._k_axis_chi(Om, c1, c2, qdot)
        want = np.abs(Om).T @ (c1 + c2 * np.abs(qdot))
        np.testing.assert_allclose(chi, want, rtol=RTOL)
        axes = [i for i in range(m) if i not in dead]
        assert live == len(axes) and mask == sum(2**i for i in axes)
        assert norm == pytest.approx(np.linalg.norm(want), rel=RTOL)
        ut = rng.standard_normal(m) * 10.0 ** rng.uniform(-4, 0)
        deltas = 10.0 ** rng.uniform(-3, 0, m + 3)
        for first, shared in ((0, False), (3, False), (0, True)):
            r = np.zeros(m)
            for j, i in enumerate(axes):
                d = deltas[0] if shared else deltas[first + j]
                r[i] = want[i] ** 2 * ut[i] / (want[i] * abs(ut[i]) + d)
            base = rng.standard_normal(m)
            out = base.copy()
            rt._k_axis_subtract(out, chi, ut, deltas, first, shared)
            np.testing.assert_allclose(out, base - r, rtol=RTOL, atol=1e-15)
        w = rng.uniform(0.1, 10.0, m)
        assert rt._k_axis_trace(chi, w) == pytest.approx(float(w @ want**2), rel=RTOL)


def test_norm_disturbance_kernels_against_the_formulas():
    """The paper's χ1 = ‖Ω‖₂ [c1 + c2 (‖q̇_I‖ + ‖q̇_II‖)] for Ω = diag(Ω_I, I) (‖Ω‖₂ by numpy's
    SVD), and rhs −= χ1² ũ/(χ1 ‖ũ‖ + δ)."""
    rng = np.random.default_rng(139)
    for nb, nv in ((3, 6), (4, 7)):
        for scale in (0.1, 1.0, 10.0):  # ‖Ω_I‖ below 1 (then ‖Ω‖₂ = 1) and above
            m = nv - nb + 2
            Om = np.zeros((nv, m))
            Om[:nb, :2] = scale * rng.standard_normal((nb, 2))
            Om[nb:, 2:] = np.eye(nv - nb)
            qdot = rng.standard_normal(nv)
            c1, c2 = rng.uniform(0.1, 2.0, 2)
            want = np.linalg.norm(Om, 2) * (c1 + c2 * (np.linalg.norm(qdot[:nb])
                                                       + np.linalg.norm(qdot[nb:])))
            chi = rt._k_norm_chi(Om, nb, c1, c2, qdot)
            assert chi == pytest.approx(want, rel=RTOL)
            ut, d = rng.standard_normal(m) * 1e-2, 1e-3
            base = rng.standard_normal(m)
            out = base.copy()
            rt._k_norm_subtract(out, chi, ut, d)
            np.testing.assert_allclose(
                out, base - chi**2 * ut / (chi * np.linalg.norm(ut) + d), rtol=RTOL)
            w = rng.uniform(0.1, 10.0, m)
            assert rt._k_sum(w) == pytest.approx(float(np.sum(w)), rel=RTOL)


# --- the kernels write only their destination's length (review 1b, 1d) -------------------

def test_term_kernels_write_only_over_their_destination():
    """A destination shorter than the other arrays (a view into a larger buffer): the terms'
    kernels loop over its length, so the buffer past it is untouched (no write past an
    array)."""
    rng = np.random.default_rng(140)
    m, short = 5, 3
    chi, ut, deltas = rng.uniform(0.5, 1.0, m), rng.standard_normal(m), np.full(m, 0.1)
    Y2 = rng.standard_normal((m, 10))
    starts, rho = np.array([0], dtype=np.intp), np.array([1.0])
    for write in (lambda out: rt._k_axis_subtract(out, chi, ut, deltas, 0, False),
                  lambda out: rt._k_norm_subtract(out, 2.0, ut, 0.1),
                  lambda out: rt._k_group_subtract(out, Y2, starts, 10, rho, ut, deltas, 0,
                                                   False)):
        buf = np.zeros(2 * m)
        write(buf[:short])
        assert np.all(buf[:short] != 0.0)
        np.testing.assert_array_equal(buf[short:], 0.0)


# --- the public methods' shape checks (review 1b, 1d, 2) ----------------------------------

def _bound_terms(shared, norm=False):
    """RobustTerms on m = 5 axes, p = 20 columns (two bodies), nv = 6, bound at a random
    step: (terms, a right-shaped ũ, a right-shaped deltas)."""
    rng = np.random.default_rng(141)
    m, p, nv = 5, 20, 6
    P = rt.ParameterTerms([rt.ParameterGroup("b0", 0, 10, 0.7),
                           rt.ParameterGroup("b1", 10, 20, 0.3)], p)
    D = (rt.NormDisturbanceTerm(0.8, 0.5) if norm
         else rt.AxisDisturbanceTerms(np.full(nv, 0.8), np.full(nv, 0.5), m))
    T = rt.RobustTerms(P, D, m, shared)
    T.bind(rng.standard_normal((m, p)), rng.standard_normal((nv, m)), rng.standard_normal(nv))
    return T, rng.standard_normal(m), 10.0 ** rng.uniform(-3, 0, T.n_deltas)


def _shape_error(fn, name, expected, received):
    with pytest.raises(ShapeError) as err:
        fn()
    assert (err.value.name, err.value.expected, err.value.received) == (name, expected,
                                                                        received)
    assert f"{expected}" in str(err.value) and f"{received}" in str(err.value)


@pytest.mark.parametrize("shared", [False, True])
def test_robust_terms_refuse_wrong_shapes(shared):
    """RobustTerms.rhs / trace / worst_case: a ũ, δ array or weight w of the wrong length is a
    ShapeError naming it with the expected and received shapes (no read past an array, no
    wrong number); the right shapes as lists give the arrays' results."""
    T, ut, d = _bound_terms(shared)
    m, nd = T.m, T.n_deltas
    assert nd == (1 if shared else 2 + 5)
    for bad in (ut[:2], np.zeros(0), np.ones(m + 1), np.ones((m, 1))):
        _shape_error(lambda bad=bad: T.rhs(bad, d), "ut", (m,), bad.shape)
        _shape_error(lambda bad=bad: T.worst_case(bad), "ut", (m,), bad.shape)
        _shape_error(lambda bad=bad: T.trace(bad), "w", (m,), bad.shape)
    for bad in (d[:nd - 1], np.ones(nd + 1)):
        _shape_error(lambda bad=bad: T.rhs(ut, bad), "deltas", (nd,), bad.shape)
    np.testing.assert_array_equal(T.rhs(list(ut), list(d)), T.rhs(ut, d))
    np.testing.assert_array_equal(T.worst_case(list(ut)), T.worst_case(ut))
    w = np.linspace(1.0, 2.0, m)
    assert T.trace(list(w)) == T.trace(w)


def test_term_families_refuse_wrong_shapes():
    """ParameterTerms.rhs / worst_case / trace and the disturbance families' rhs / worst_case /
    trace: wrong-length ũ, δ (one per term of the family) or w is a ShapeError naming it."""
    T, ut, _ = _bound_terms(False)
    P, D, m = T.parameters, T.disturbance, T.m
    assert P.m == m and D.live == m
    _shape_error(lambda: P.rhs(ut, np.ones(1)), "deltas", (2,), (1,))
    _shape_error(lambda: P.rhs(ut[:2], np.ones(2)), "ut", (m,), (2,))
    _shape_error(lambda: P.worst_case(ut[:2]), "ut", (m,), (2,))
    _shape_error(lambda: P.trace(np.ones(2)), "w", (m,), (2,))
    _shape_error(lambda: D.rhs(ut[:1], np.ones(m)), "ut", (m,), (1,))
    _shape_error(lambda: D.rhs(ut, np.ones(2)), "deltas", (m,), (2,))
    _shape_error(lambda: D.worst_case(ut[:2]), "ut", (m,), (2,))
    _shape_error(lambda: D.trace(m, np.ones(2)), "w", (m,), (2,))
    N = _bound_terms(True, norm=True)[0].disturbance
    assert N.live == 1
    _shape_error(lambda: N.rhs(ut, np.zeros(0)), "deltas", (1,), (0,))
    _shape_error(lambda: N.trace(m, np.ones(2)), "w", (m,), (2,))


# --- the guard's M2 (review 1b, 8) --------------------------------------------------------

def test_guard_weights_write_only_over_their_destination():
    """The held check's weights w = 1/(M2)_ii into a w shorter than M2 (a view into a larger
    buffer): the kernel loops over w's length, the buffer past it is untouched."""
    m, short = 5, 3
    buf = np.full(2 * m, 7.0)
    assert sg._k_diag_weights(2.0 * np.eye(m), buf[:short]) == 2.0
    np.testing.assert_array_equal(buf[:short], 0.5)
    np.testing.assert_array_equal(buf[short:], 7.0)


def _guard(kind="generalized", kp=1.0, margin=3.0):
    return sg.make_guard(kind, 1e-3, margin, 0.0, np.full(5, kp))


@pytest.mark.parametrize("shared", [False, True])
def test_guard_refuses_an_m2_of_the_wrong_shape(shared):
    """deltas(terms, M2, …) with M2 not (m, m): a ShapeError naming M2 and m (expected (m, m),
    the received shape), guarded or not, held or not; a right-shaped list is accepted."""
    T, _, _ = _bound_terms(shared)
    M2 = _spd(np.random.default_rng(142), 5)
    want = _guard().deltas(T, M2, 0.01, True, None)
    for bad in (np.eye(40), np.eye(4), np.ones(5), np.ones((5, 6))):
        for guarded, t in ((True, 0.5), (False, None), (True, None)):
            _shape_error(lambda bad=bad, g=guarded, t=t: _guard().deltas(T, bad, 0.01, g, t),
                         "M2 (m × m, m = 5)", (5, 5), bad.shape)
    got = _guard().deltas(T, M2.tolist(), 0.01, True, None)
    np.testing.assert_array_equal(got[0], want[0])
    assert got[1] == want[1]


@pytest.mark.parametrize("kind", ["generalized", "errata"])
@pytest.mark.parametrize("shared", [False, True])
def test_guard_says_m2_is_not_definite_and_kp_too_stiff_only_when_it_is(kind, shared):
    """An M2 (positive diagonal) whose leading 2 × 2 minor is −3: the error says M2 is not
    positive definite and where (that minor, its determinant), on the shared-δ path as on the
    per-term one, guarded or not; not "Kp is too stiff … = inf". A Kp with T λmax(Kp, M2)/2 ≥
    1/margin at a positive definite M2 still says Kp is too stiff (generalized guard: ERRATA's
    leaves Kp out)."""
    T, _, _ = _bound_terms(shared)
    M2 = np.eye(5)
    M2[:2, :2] = [[1.0, 2.0], [2.0, 1.0]]
    for guarded in (True, False):
        with pytest.raises(ControllerError, match=r"M2 = Ωᵀ M Ω is not positive definite: its "
                           r"leading 2 × 2 minor \(determinant -3\) fails") as err:
            _guard(kind).deltas(T, M2, 0.01, guarded, None)
        assert "too stiff" not in str(err.value)
    if kind == "generalized":
        kp = 0.9 * 2 / 1e-3  # T Kp/2 = 0.9 ≥ 1/margin = 1/3 at M2 = I
        with pytest.raises(ControllerError, match=r"Kp is too stiff for the period T = 0.001 s: "
                           r"T λmax\(Kp, M2\)/2 = 0.9 ≥ 1/sampling_margin = 0.333"):
            _guard(kind, kp).deltas(T, np.eye(5), 0.01, True, None)
