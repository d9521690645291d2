"""Oracles for the compiled step of Dong–Xu (controllers/dongxu_kernels.py): each kernel against
an independent evaluation on random inputs — the chain layer against its formulas written out
with a dense Ψ (numpy), the chain maps against φ2, f = S_b and a 2 × 2 solve (Ω̇_I also by a
central difference along the motion), the step before the Pinocchio calls against numpy
products of Ω and q̇* = S_b(q*) ν*, the step after them against numpy's Ωᵀ products, a direct
solve and V, and the whole law against τ = B2⁻¹ [M2 η̇ + C2 η + G2 − Kp ũ − Λ] from the one
projected-dynamics evaluator (chained_dynamics, no regressor), on the z1 = θ chain (compiled
maps), the z1 = x chain (maps given by Python) and the car-like chain (s = 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mmrbd
from mmrbd.controllers import dongxu_kernels as K
from mmrbd.controllers.chain_tracking import ChainGains, ChainTracking, psi_matrix
from mmrbd.controllers.chained import CarLikeChain, ThetaChain, XChain
from mmrbd.controllers.dongxu import DongXuGains, DongXuRobust, chained_dynamics
from mmrbd.controllers.references import CirclePath, RefSample, SinusoidJoints, UnicycleReference
from mmrbd.paper_robots import urdf_path

GAINS = (1.7, 0.6, 2.3, 0.9)
MU = (1.3, 0.7, 2.1)


# ---------------------------------------------------------------------------- independent oracles
def chain_oracle(k, mu, z, u, zs, us, uds, p):
    """(e, η1, η2, η̇1, η̇2, ṗ, Λ1, Λ2, V_I) from chain_tracking's module docstring, with the
    dense Ψ and numpy sums (1-based formulas, 0-based arrays)."""
    mu1, mu2, mu3 = mu
    s = len(z)
    P = psi_matrix(k, s)
    x = z - zs
    xd = np.concatenate(([u[0] - us[0]], z[2:] * u[0] - zs[2:] * us[0], [u[1] - us[1]]))
    e, ed = P @ x, P @ xd
    c = np.array([np.nan, 1.0, *(1.0 / np.cumprod(k[:s - 2]))])  # c_j at index j − 1
    W = np.array([np.nan] + [sum(P[j, i] * z[i + 1] for i in range(1, min(j, s - 2) + 1))
                             for j in range(1, s)])
    T = sum(P[s - 1, i] * x[i + 1] for i in range(1, s - 1))
    Td = sum(P[s - 1, i] * xd[i + 1] for i in range(1, s - 1))
    S = float(np.sum(c[1:] * e[1:] * W[1:]))
    kl = k[s - 3]
    eta1, pdot = us[0] + p, -mu2 * p - mu1 * e[0] - S
    eta2 = us[1] - mu3 * e[-1] - kl * us[0] * e[-2] - us[0] * T
    eta2d = (uds[1] - mu3 * ed[-1] - kl * (uds[0] * e[-2] + us[0] * ed[-2])
             - (uds[0] * T + us[0] * Td))
    V = 0.5 * (p * p + mu1 * e[0] ** 2 + float(np.sum(c[1:] * e[1:] ** 2)))
    return e, eta1, eta2, uds[0] + pdot, eta2d, pdot, mu1 * e[0] + S, c[-1] * e[-1], V


def theta_oracle(origin, qI, nuI):
    """z, u = φ2⁻¹ ν, Ω_I = S_b φ2 of the z1 = θ chain from its definition (unicycle S_b)."""
    x, y, th = qI[0] - origin[0], qI[1] - origin[1], qI[2]
    c, s = math.cos(th), math.sin(th)
    z = np.array([th, x * s - y * c, x * c + y * s])
    phi2 = np.array([[z[1], 1.0], [1.0, 0.0]])
    Sb = np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])
    return z, np.linalg.solve(phi2, nuI), Sb @ phi2


def _random_chain(rng, s):
    z, zs = rng.uniform(-1.5, 1.5, s), rng.uniform(-1.5, 1.5, s)
    u = rng.uniform(-1, 1, 2)
    us = np.array([rng.choice([-1, 1]) * rng.uniform(0.3, 1.5), rng.uniform(-1, 1)])
    return z, u, zs, us, rng.uniform(-1, 1, 2), float(rng.uniform(-1, 1))


# ---------------------------------------------------------------------------- chain layer
@pytest.mark.parametrize("s", [3, 4, 5, 6])
def test_chain_errors_equal_the_formulas(s):
    k = GAINS[:s - 2]
    ct = ChainTracking(ChainGains(k=k, mu1=MU[0], mu2=MU[1], mu3=MU[2]))
    rng = np.random.default_rng(80 + s)
    for _ in range(100):
        args = _random_chain(rng, s)
        e = np.empty(s)
        got = K.chain_errors(ct.params, ct.psi, *args, e)
        want = chain_oracle(k, MU, *args)
        np.testing.assert_allclose(e, want[0], rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(got, want[1:], rtol=1e-13, atol=1e-13)


# ---------------------------------------------------------------------------- z1 = θ chain maps
@pytest.mark.parametrize("origin", [(0.0, 0.0), (0.3, -1.2)])
def test_theta_maps_and_reference_equal_the_definition(origin):
    """z, u, Ω_I against φ2, S_b and a solve; Ω̇_I against a central difference of Ω_I along
    q̇_I = S_b ν_I; u̇* = φ2⁻¹ (ν̇* − φ̇2 u*) with φ̇2 = [[ż2, 0], [0, 0]], ż2 = z3 ω. Only the
    top-left (3, 2) blocks of a larger Ω are written."""
    rng = np.random.default_rng(90)
    ox, oy = origin
    for _ in range(50):
        qI, nuI, nud = rng.uniform(-3, 3, 3), rng.standard_normal(2), rng.standard_normal(2)
        z, u, Om, Omd = np.empty(3), np.empty(2), np.full((6, 5), 7.0), np.full((6, 5), 7.0)
        K.theta_maps(ox, oy, qI, nuI, z, u, Om, Omd)
        zo, uo, Oo = theta_oracle(origin, qI, nuI)
        np.testing.assert_allclose(z, zo, atol=1e-14)
        np.testing.assert_allclose(u, uo, atol=1e-12)
        np.testing.assert_allclose(Om[:3, :2], Oo, atol=1e-14)
        assert np.all(Om[3:] == 7.0) and np.all(Om[:, 2:] == 7.0)
        assert np.all(Omd[3:] == 7.0) and np.all(Omd[:, 2:] == 7.0)
        qd, h = np.array([nuI[0] * math.cos(qI[2]), nuI[0] * math.sin(qI[2]), nuI[1]]), 1e-6
        fd = (theta_oracle(origin, qI + h * qd, nuI)[2]
              - theta_oracle(origin, qI - h * qd, nuI)[2]) / (2 * h)
        np.testing.assert_allclose(Omd[:3, :2], fd, atol=1e-8)
        zs, us, uds, OmR = np.empty(3), np.empty(2), np.empty(2), np.empty((3, 2))
        K.theta_reference(ox, oy, qI, nuI, nud, zs, us, uds, OmR)
        np.testing.assert_allclose(zs, zo, atol=1e-14)
        np.testing.assert_allclose(us, uo, atol=1e-12)
        np.testing.assert_allclose(OmR, Oo, atol=1e-14)
        phi2 = np.array([[zo[1], 1.0], [1.0, 0.0]])
        phi2d = np.array([[zo[2] * nuI[1], 0.0], [0.0, 0.0]])
        np.testing.assert_allclose(uds, np.linalg.solve(phi2, nud - phi2d @ uo), atol=1e-12)


# ---------------------------------------------------------------------------- the step
def _ct_controller(robot, chain=None):
    ref = UnicycleReference(CirclePath(1.5, 0.3, start=(0.2, -0.4)),
                            SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6]))
    gains = DongXuGains(mu1=4.0, mu2=3.0, mu3=2.0, k1=10.0, K_II=[5.0, 4.0, 3.0],
                        Kp=[25.0, 20.0, 15.0, 10.0, 5.0])
    return DongXuRobust(robot, ref, 1e-3, gains=gains,
                        chain=chain or ThetaChain(origin=(0.2, 1.1)))


def _packed(ctrl, kind):
    """dims, par, w of the kernels built here from the public layouts and the controller's
    public attributes (not its own packing)."""
    tr, chain, nb, nv, m = ctrl._tracking, ctrl.chain, ctrl.n_base, ctrl.model.nv, ctrl.m
    s, p = tr.s, ctrl.a0.size
    dims = np.array([kind, s, nb, nv, m, p], dtype=np.int64)
    P = K.par_layout(s, nv - nb, m, p)
    par = np.zeros(P.size)
    if isinstance(chain, ThetaChain):
        par[P.origin:P.origin + 2] = chain.origin
    par[P.min_rate] = getattr(chain, "min_rate", 0.0)
    par[P.g:P.g + s + 1] = [ctrl.g.mu1, ctrl.g.mu2, ctrl.g.mu3, *tr.gains.k]
    par[P.psi:P.psi + s * s] = psi_matrix(tr.gains.k, s).ravel()
    par[P.K_II:P.K_II + nv - nb], par[P.Kp:P.Kp + m] = ctrl.K_II, ctrl.Kp
    par[P.a0:P.a0 + p] = ctrl.a0
    W = K.work_layout(s, nb, nv, m)
    w = np.zeros(W.size)
    w[W.Om:W.Om + nv * m].reshape(nv, m)[nb:, 2:] = np.eye(nv - nb)
    return dims, par, w


def _near_reference(ctrl, rng, t):
    ref = ctrl.reference(t)
    q = ref.q + rng.uniform(-0.3, 0.3, ref.q.size)
    return ref, q, ref.nu + rng.uniform(-0.3, 0.3, ref.nu.size), np.array([rng.uniform(-1, 1)])


def test_prepare_step_equals_numpy(dongxu):
    """Everything before the Pinocchio calls on the θ chain: e, η, η̇, Λ, u, q̇ = Ω u, ξ = Ω η,
    ξ̇ = Ω̇ η + Ω η̇, v2 = 2 V_I + e_IIᵀ e_II, ṗ and q̇* = S_b(q*) ν* (the base's own map)."""
    ctrl = _ct_controller(dongxu)
    g, nb, nv, m = ctrl.g, 3, dongxu.nv, ctrl.m
    dims, par, w = _packed(ctrl, K.KIND_THETA)
    W, O = K.work_layout(3, nb, nv, m), K.out_layout(3, nv, m)
    rng = np.random.default_rng(91)
    origin = ctrl.chain.origin
    for t in (0.0, 0.7, 3.1, 8.4):
        ref, q, nu, xc = _near_reference(ctrl, rng, t)
        out = np.full(O.size, np.nan)
        assert K.prepare_step(dims, par, w, q, nu, xc, ref.q, ref.nu, ref.nudot, out) == 0
        z, uI, OmI = theta_oracle(origin, q[:3], nu[:2])
        zs, us, _ = theta_oracle(origin, ref.q[:3], ref.nu[:2])
        phi2 = np.array([[zs[1], 1.0], [1.0, 0.0]])
        phi2d = np.array([[zs[2] * ref.nu[1], 0.0], [0.0, 0.0]])
        uds = np.linalg.solve(phi2, ref.nudot[:2] - phi2d @ us)
        e, eta1, eta2, etad1, etad2, pdot, lam1, lam2, VI = chain_oracle(
            (g.k1,), (g.mu1, g.mu2, g.mu3), z, uI, zs, us, uds, float(xc[0]))
        eII = q[nb:] - ref.q[nb:]
        eta = np.array([eta1, eta2, *(ref.nu[2:] - ctrl.K_II * eII)])
        eta_dot = np.array([etad1, etad2, *(ref.nudot[2:] - ctrl.K_II * (nu[2:] - ref.nu[2:]))])
        Om = np.zeros((nv, m))
        Om[:3, :2], Om[3:, 2:] = OmI, np.eye(3)
        Omd = w[W.Omd:W.Omd + nv * m].reshape(nv, m)  # checked in the θ-maps test
        u = np.concatenate((uI, nu[2:]))
        np.testing.assert_allclose(w[W.Om:W.Om + nv * m].reshape(nv, m), Om, atol=1e-14)
        for got, want in ((out[O.e:O.e + 3], e), (out[O.eta:O.eta + m], eta),
                          (out[O.eta_dot:O.eta_dot + m], eta_dot),
                          (w[W.lam:W.lam + m], [lam1, lam2, *eII]), (w[W.u:W.u + m], u),
                          (out[O.qdot:O.qdot + nv], Om @ u), (w[W.qd:W.qd + nv], Om @ u),
                          (w[W.xi:W.xi + nv], Om @ eta),
                          (w[W.xid:W.xid + nv], Omd @ eta + Om @ eta_dot),
                          (out[O.qdot_ref:O.qdot_ref + nv], np.concatenate(
                              (dongxu.base_model.null_space(ref.q) @ ref.nu[:2], ref.nu[2:]))),
                          ([out[O.pdot], out[O.p], w[W.v2]], [pdot, xc[0], 2 * VI + eII @ eII])):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        # the velocity of the robot itself: q̇ = Ω u = S ν
        np.testing.assert_allclose(out[O.qdot:O.qdot + nv], dongxu.velocity(q, nu), atol=1e-12)


def test_prepare_step_statuses(dongxu):
    """Non-finite q, ν or x_c → NON_FINITE before anything else; |u1*| < min_rate →
    SMALL_RATE with u* in w."""
    ctrl = _ct_controller(dongxu)
    dims, par, w = _packed(ctrl, K.KIND_THETA)
    W, O = K.work_layout(3, 3, dongxu.nv, ctrl.m), K.out_layout(3, dongxu.nv, ctrl.m)
    ref, q, nu, xc = _near_reference(ctrl, np.random.default_rng(92), 0.5)
    out = np.empty(O.size)
    for bad in (np.nan, np.inf, -np.inf):
        for which in range(3):
            state = [q.copy(), nu.copy(), xc.copy()]
            state[which][-1] = bad
            assert K.prepare_step(dims, par, w, *state, ref.q, ref.nu, ref.nudot,
                                  out) == K.NON_FINITE
    slow = ref.nu.copy()
    slow[1] = 0.5 * ctrl.chain.min_rate  # u1* = ω*
    assert K.prepare_step(dims, par, w, q, nu, xc, ref.q, slow, ref.nudot, out) == K.SMALL_RATE
    assert w[W.us] == slow[1]
    assert K.prepare_step(dims, par, w, q, nu, xc, ref.q, ref.nu, ref.nudot, out) == 0


def _random_omega(rng, nv, m, nb):
    Om = np.zeros((nv, m))
    Om[:nb, :2] = rng.standard_normal((nb, 2))
    Om[nb:, 2:] = np.eye(nv - nb)
    return Om


def test_after_the_pinocchio_calls_equals_numpy():
    """finish_certainty, project_torque, project_regressor and solve_step on random Ω, M, B,
    Y, rhs: Ωᵀ tn, Ωᵀ Y, Y2 a0, B2 = Ωᵀ B, M2 = Ωᵀ M Ω, ũ = u − η, τ = B2⁻¹ (rhs − Kp ũ − Λ)
    by numpy's solve, V = ½ (v2 + ũᵀ M2 ũ)."""
    rng = np.random.default_rng(93)
    for s, nb, n2 in ((3, 3, 3), (4, 4, 2), (3, 3, 7)):
        nv, m, p = nb + n2, 2 + n2, 10 * (n2 + 1)
        dims = np.array([K.KIND_GIVEN, s, nb, nv, m, p], dtype=np.int64)
        P, W, O = K.par_layout(s, n2, m, p), K.work_layout(s, nb, nv, m), K.out_layout(s, nv, m)
        for _ in range(20):
            par, w, out = rng.standard_normal(P.size), np.zeros(W.size), rng.standard_normal(O.size)
            Om = _random_omega(rng, nv, m, nb)
            w[W.Om:W.Om + nv * m] = Om.ravel()
            u, lam, v2 = rng.standard_normal(m), rng.standard_normal(m), rng.uniform(0, 3)
            w[W.u:W.u + m], w[W.lam:W.lam + m], w[W.v2] = u, lam, v2
            A = rng.standard_normal((nv, nv))
            M, B = A @ A.T + nv * np.eye(nv), rng.standard_normal((nv, m))
            tn, Y = rng.standard_normal(nv), rng.standard_normal((nv, p))
            eta = out[O.eta:O.eta + m].copy()
            ut = u - eta
            B2, M2 = Om.T @ B, Om.T @ M @ Om
            Kp, a0 = par[P.Kp:P.Kp + m], par[P.a0:P.a0 + p]
            V = 0.5 * (v2 + ut @ M2 @ ut)
            # certainty equivalence, fused
            o1, w1 = out.copy(), w.copy()
            assert K.finish_certainty(dims, par, w1, tn, M, B, o1) == 0
            tau = np.linalg.solve(B2, Om.T @ tn - Kp * ut - lam)
            np.testing.assert_allclose(o1[O.tau:O.tau + m], tau, rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(o1[O.ut:O.ut + m], ut, atol=1e-14)
            np.testing.assert_allclose(w1[W.ut:W.ut + m], ut, atol=1e-14)
            assert o1[O.V] == pytest.approx(V, rel=1e-12)
            np.testing.assert_allclose(w1[W.M2:W.M2 + m * m].reshape(m, m), M2, rtol=1e-12,
                                       atol=1e-12)
            # the regressor path, with the terms' change of rhs in between
            o2, w2, Y2, M2k = out.copy(), w.copy(), np.empty((m, p)), np.empty((m, m))
            K.project_regressor(dims, par, w2, Y, M, B, Y2, M2k, o2)
            np.testing.assert_allclose(Y2, Om.T @ Y, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(M2k, M2, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(w2[W.B2:W.B2 + m * m].reshape(m, m), B2, rtol=1e-12,
                                       atol=1e-12)
            np.testing.assert_allclose(w2[W.rhs:W.rhs + m], (Om.T @ Y) @ a0, rtol=1e-12,
                                       atol=1e-11)
            robust = rng.standard_normal(m)
            w2[W.rhs:W.rhs + m] -= robust
            assert K.solve_step(dims, par, w2, M2k, o2) == 0
            tau = np.linalg.solve(B2, (Om.T @ Y) @ a0 - robust - Kp * ut - lam)
            np.testing.assert_allclose(o2[O.tau:O.tau + m], tau, rtol=1e-9, atol=1e-9)
            assert o2[O.V] == pytest.approx(V, rel=1e-12)
            # the torque path without the solve
            o3, w3, M2t = out.copy(), w.copy(), np.empty((m, m))
            K.project_torque(dims, par, w3, tn, M, B, M2t, o3)
            np.testing.assert_allclose(w3[W.rhs:W.rhs + m], Om.T @ tn, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(M2t, M2, rtol=1e-12, atol=1e-12)


def test_solve_step_pivots_and_reports_a_singular_b2():
    """A zero leading entry needs a row swap (the solve is still exact); an exactly singular
    B2 gives SINGULAR_B2."""
    s, nb, nv, m = 3, 3, 4, 3
    dims = np.array([K.KIND_GIVEN, s, nb, nv, m, 0], dtype=np.int64)
    P, W, O = K.par_layout(s, 1, m, 0), K.work_layout(s, nb, nv, m), K.out_layout(s, nv, m)
    par, M2 = np.zeros(P.size), np.eye(m)
    for B2, ok in ((np.array([[0.0, 2.0, 1.0], [3.0, 0.0, 1.0], [1.0, 1.0, 0.0]]), True),
                   (np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]]), False),
                   (np.zeros((3, 3)), False)):
        w, out = np.zeros(W.size), np.zeros(O.size)
        rhs = np.array([1.0, -2.0, 0.5])
        w[W.B2:W.B2 + m * m], w[W.rhs:W.rhs + m] = B2.ravel(), rhs
        status = K.solve_step(dims, par, w, M2, out)
        if ok:
            assert status == 0
            np.testing.assert_allclose(out[O.tau:O.tau + m], np.linalg.solve(B2, rhs),
                                       atol=1e-14)
        else:
            assert status == K.SINGULAR_B2


# ---------------------------------------------------------------------------- the whole law
def _law_oracle(ctrl, robot, t, q, nu, p):
    """τ = B2⁻¹ [M2 η̇ + C2 η + G2 − Kp ũ − Λ] with M2, C2, G2, B2 from chained_dynamics (the
    projected-dynamics evaluator: no regressor), the chain layer from chain_oracle and the
    chain's own (Python) maps, and V."""
    nb, chain, g = ctrl.n_base, ctrl.chain, ctrl.g
    ref = ctrl.reference(t)
    z, uI = ChainedFormMaps.z_u(chain, q[:nb], nu[:2])
    zs, us, uds = ChainedFormMaps.reference(chain, ref.q[:nb], ref.nu[:2], ref.nudot[:2])
    k = (g.k1,) if g.k is None else g.k
    e, eta1, eta2, etad1, etad2, _, lam1, lam2, VI = chain_oracle(
        k, (g.mu1, g.mu2, g.mu3), z, uI, zs, us, uds, p)
    eII = q[nb:] - ref.q[nb:]
    eta = np.array([eta1, eta2, *(ref.nu[2:] - ctrl.K_II * eII)])
    eta_dot = np.array([etad1, etad2, *(ref.nudot[2:] - ctrl.K_II * (nu[2:] - ref.nu[2:]))])
    M2, C2, G2, B2 = chained_dynamics(robot, chain, q, nu)
    ut = np.concatenate((uI, nu[2:])) - eta
    rhs = M2 @ eta_dot + C2 @ eta + G2 - ctrl.Kp * ut - np.array([lam1, lam2, *eII])
    V = 0.5 * (2 * VI + eII @ eII + ut @ M2 @ ut)
    return np.linalg.solve(B2, rhs), V, e


class ChainedFormMaps:
    """z, u = φ2⁻¹ ν and z*, u*, u̇* = φ2⁻¹ (ν̇* − φ̇2 u*) from the chain's definitions (the
    z1 = θ chain's written out here: its φ2 = [[z2, 1], [1, 0]], φ̇2 = [[z3 ω, 0], [0, 0]])."""

    @staticmethod
    def _defs(chain, qI, nuI):
        if isinstance(chain, ThetaChain):
            z = theta_oracle(chain.origin, qI, nuI)[0]
            return (z, np.array([[z[1], 1.0], [1.0, 0.0]]),
                    np.array([[z[2] * nuI[1], 0.0], [0.0, 0.0]]))
        return chain.z(qI), chain.phi2(qI), chain.phi2_dot(qI, nuI)

    @staticmethod
    def z_u(chain, qI, nuI):
        z, P, _ = ChainedFormMaps._defs(chain, qI, nuI)
        return z, np.linalg.solve(P, nuI)

    @staticmethod
    def reference(chain, qI, nuI, nud):
        z, P, Pd = ChainedFormMaps._defs(chain, qI, nuI)
        u = np.linalg.solve(P, nuI)
        return z, u, np.linalg.solve(P, nud - Pd @ u)


@pytest.mark.parametrize("chain", [None, XChain()], ids=["theta-compiled", "x-given"])
def test_certainty_equivalence_law_equals_the_projected_dynamics(dongxu, chain):
    ctrl = _ct_controller(dongxu, chain)
    rng = np.random.default_rng(94)
    for t in (0.0, 0.9, 2.6, 3.4):  # θ* = 0.3 t: away from the x chain's ±π/2
        _, q, nu, xc = _near_reference(ctrl, rng, t)
        tau, pdot = ctrl.evaluate(t, q, nu, xc)
        want, V, e = _law_oracle(ctrl, dongxu, t, q, nu, float(xc[0]))
        np.testing.assert_allclose(tau, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        log = ctrl.log()
        assert log["V"] == pytest.approx(V, rel=1e-11)
        np.testing.assert_allclose(log["e_chain"], e, atol=1e-12)
        assert log["p"] == xc[0] and pdot.shape == (1,)


class _CarRef:
    """A car-like reference: straight along the heading θ0 at speed v with a sinusoidal
    steering angle φ*(t) (integrated by the closed form of the kinematics is not needed: the
    test evaluates the law at states near q*(t), which need not be consistent over time)."""

    def __init__(self, base):
        self.base = base

    def __call__(self, t):
        ph, phd, phdd = 0.2 * math.sin(t), 0.2 * math.cos(t), -0.2 * math.sin(t)
        arm = SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6])(t)
        return RefSample(np.array([0.5 * t, 0.1, 0.3, ph, *arm[0]]),
                         np.array([0.5, phd, *arm[1]]), np.array([0.0, phdd, *arm[2]]))


def test_car_like_law_s4_equals_the_projected_dynamics():
    base = mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.1)
    car = mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=urdf_path("dongxu_arm.urdf"),
                           mount="arm_mount", base_model=base, geometry=False)
    ctrl = DongXuRobust(car, _CarRef(base), 1e-3, chain=CarLikeChain(base),
                        gains=DongXuGains(mu1=2.0, mu2=3.0, mu3=1.5, k=(2.0, 16.0), K_II=4.0,
                                          Kp=[20.0, 15.0, 10.0, 8.0, 6.0]))
    rng = np.random.default_rng(95)
    for t in (0.0, 1.1, 2.9):
        ref = ctrl.reference(t)
        q = ref.q + rng.uniform(-0.1, 0.1, ref.q.size)
        nu, xc = ref.nu + rng.uniform(-0.2, 0.2, ref.nu.size), np.array([rng.uniform(-1, 1)])
        tau, _ = ctrl.evaluate(t, q, nu, xc)
        want, V, e = _law_oracle(ctrl, car, t, q, nu, float(xc[0]))
        np.testing.assert_allclose(tau, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        assert ctrl.log()["V"] == pytest.approx(V, rel=1e-11)
        np.testing.assert_allclose(ctrl.log()["e_chain"], e, atol=1e-12)


def test_controller_errors_keep_their_messages(dongxu):
    ctrl = _ct_controller(dongxu)
    _, q, nu, xc = _near_reference(ctrl, np.random.default_rng(96), 0.4)
    for arr in (q, nu, xc):
        bad = arr.copy()
        bad[0] = np.nan
        args = [bad if a is arr else a for a in (q, nu, xc)]
        with pytest.raises(mmrbd.ControllerError, match="non-finite state"):
            ctrl.evaluate(0.4, *args)
    xctrl = _ct_controller(dongxu, XChain())
    qi = q.copy()
    qi[2] = np.inf  # before the chain's own check (cos(inf) is a math domain error)
    with pytest.raises(mmrbd.ControllerError, match="non-finite state"):
        xctrl.evaluate(0.4, qi, nu, xc)
    still = DongXuRobust(dongxu, UnicycleReference(
        CirclePath(1e9, 1e-9), SinusoidJoints([0.0] * 3, [0.1] * 3, [0.5] * 3)), 1e-3)
    with pytest.raises(mmrbd.ControllerError, match=r"u1\* = .* is too small"):
        still.evaluate(0.0, q, nu, xc)
    ctrl._B[3:, 2:] = 0.0  # the arm's inputs gone: B2 singular
    with pytest.raises(mmrbd.ControllerError, match="B2 = Ωᵀ B is singular"):
        ctrl.evaluate(0.4, q, nu, xc)


def test_log_arrays_are_each_steps_own(dongxu):
    """The log's arrays are views of one fresh array per step: a second step leaves the first
    step's log unchanged; {} before the first step and after reset."""
    ctrl = _ct_controller(dongxu)
    assert ctrl.log() == {}
    _, q, nu, xc = _near_reference(ctrl, np.random.default_rng(97), 0.2)
    tau1, _ = ctrl.evaluate(0.2, q, nu, xc)
    first = {k: np.array(v) for k, v in ctrl.log().items()}
    held = ctrl.log()
    tau2, _ = ctrl.evaluate(0.3, q + 0.05, nu, xc)
    assert not np.allclose(tau1, tau2)
    for key, val in first.items():
        np.testing.assert_array_equal(held[key], val)
    ctrl.reset()
    assert ctrl.log() == {}


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_controller_computes_what_the_original_does(dongxu, how):
    """The step's scratch is one array and Python holds views of it: a deep copy or an
    unpickled controller (a sweep copies its setup) must rebuild them on its own copy, and
    compute exactly the original's τ and log, robust terms included."""
    import copy
    import pickle

    for rho in (0.0, 3.0):
        ctrl = _ct_controller(dongxu)
        if rho:
            ctrl = DongXuRobust(dongxu, ctrl.reference, 1e-3, rho=rho, c1=0.5, c2=0.2,
                                gains=ctrl.g, chain=ctrl.chain)
        _, q, nu, xc = _near_reference(ctrl, np.random.default_rng(98), 0.6)
        ctrl.evaluate(0.5, q, nu, xc)
        twin = copy.deepcopy(ctrl) if how == "deepcopy" else pickle.loads(pickle.dumps(ctrl))
        for t, dq in ((0.6, 0.0), (0.7, 0.03), (0.8, -0.02)):
            a, b = ctrl.evaluate(t, q + dq, nu, xc)[0], twin.evaluate(t, q + dq, nu, xc)[0]
            np.testing.assert_array_equal(a, b)
            for key, val in ctrl.log().items():
                np.testing.assert_array_equal(twin.log()[key], val)
