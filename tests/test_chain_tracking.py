"""Oracles for Dong–Xu's chain error layer of any length s ≥ 3 (controllers/chain_tracking.py):
Ψ against hand-expanded closed forms, the Lyapunov identity V̇_I = −μ2 p² − μ3 c_s e_s² + Λ_Iᵀ ũ
along the chained-form kinematics (central differences, exact for the quadratic V_I), η̇ along
the same motion, and s = 3 against the differential drive's printed formulas, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
from mmrbd.controllers import chain_tracking
from mmrbd.controllers.chain_tracking import ChainGains, ChainTracking, psi_matrix

K = (1.7, 0.6, 2.3, 0.9)


def test_psi_closed_forms():
    """e = Ψ x expanded by hand from e_i = ė_{i−1}/u1* + k_{i−3} e_{i−2} (Jiang–Nijmeijer
    backstepping of ẋ_i = u1* x_{i+1}): e4 = x4 + k1 x2, e5 = x5 + (k1 + k2) x3,
    e6 = x6 + (k1 + k2 + k3) x4 + k1 k3 x2."""
    k1, k2, k3 = K[:3]
    np.testing.assert_array_equal(psi_matrix(K, 3), np.eye(3))
    P6 = psi_matrix(K, 6)
    want = np.eye(6)
    want[3, 1] = k1
    want[4, 2] = k1 + k2
    want[5, 3] = k1 + k2 + k3
    want[5, 1] = k1 * k3
    np.testing.assert_allclose(P6, want, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(psi_matrix(K, 4), want[:4, :4])
    with pytest.raises(mmrbd.ModelError, match="s ≥ 3"):
        psi_matrix(K, 2)
    with pytest.raises(mmrbd.ModelError, match="k_1 … k_3"):
        psi_matrix((1.0,), 6)


def _random_state(rng: np.random.Generator, s: int):
    z = rng.uniform(-1.5, 1.5, s)
    zs = rng.uniform(-1.5, 1.5, s)
    us = np.array([rng.choice([-1, 1]) * rng.uniform(0.3, 1.5), rng.uniform(-1, 1)])
    uds = rng.uniform(-1, 1, 2)
    return z, zs, us, uds, float(rng.uniform(-1, 1))


def _flow(z, u):
    """(10): ż1 = u1, ż_i = z_{i+1} u1, ż_s = u2."""
    return np.concatenate(([u[0]], z[2:] * u[0], [u[1]]))


def _lyapunov_residual(ct: ChainTracking, rng: np.random.Generator) -> float:
    """|V̇_I (central difference along the motion) − (−μ2 p² − μ3 c_s e_s² + Λᵀ ũ)|, relative
    to the size of the terms."""
    g, s = ct.gains, ct.s
    z, zs, us, uds, p = _random_state(rng, s)
    ut = rng.uniform(-1, 1, 2)
    eta = ct.evaluate(z, us, zs, us, uds, p).eta  # η does not depend on the measured u
    u = eta + ut
    r = ct.evaluate(z, u, zs, us, uds, p)
    zd, zsd = _flow(z, u), _flow(zs, us)
    h = 1e-3
    Vp = ct.evaluate(z + h * zd, u, zs + h * zsd, us, uds, p + h * r.pdot).V
    Vm = ct.evaluate(z - h * zd, u, zs - h * zsd, us, uds, p - h * r.pdot).V
    Vdot = (Vp - Vm) / (2 * h)
    c_s = 1.0 / np.prod(g.k)
    terms = np.array([-g.mu2 * p * p, -g.mu3 * c_s * r.e[-1] ** 2, *(r.Lam * ut)])
    return abs(Vdot - terms.sum()) / np.abs(terms).sum()


@pytest.mark.parametrize("s", [3, 4, 5, 6])
def test_lyapunov_identity(s):
    """V̇_I = −μ2 p² − μ3 c_s e_s² + Λ_Iᵀ ũ along (10) with u = η + ũ and ṗ, random states."""
    ct = ChainTracking(ChainGains(k=K[:s - 2], mu1=1.3, mu2=0.7, mu3=2.1))
    rng = np.random.default_rng(40 + s)
    worst = max(_lyapunov_residual(ct, rng) for _ in range(50))
    assert worst < 1e-8


@pytest.mark.parametrize("s", [4, 5])
def test_lyapunov_identity_catches_a_wrong_psi(s, monkeypatch):
    """A sign error in one ψ entry breaks the identity by orders of magnitude."""
    def wrong(k, n):
        P = psi_matrix(k, n)
        P[3, 1] = -P[3, 1]
        return P

    monkeypatch.setattr(chain_tracking, "psi_matrix", wrong)
    ct = ChainTracking(ChainGains(k=K[:s - 2], mu1=1.3, mu2=0.7, mu3=2.1))
    rng = np.random.default_rng(50 + s)
    assert max(_lyapunov_residual(ct, rng) for _ in range(20)) > 1e-2


@pytest.mark.parametrize("s", [3, 4, 5])
def test_eta_dot_along_the_motion(s):
    """η̇_I = dη_I/dt along (10) with the measured u, ṗ and u*(t) = u* + t u̇* (η is quadratic
    in these, so the central difference is exact up to rounding)."""
    ct = ChainTracking(ChainGains(k=K[:s - 2], mu1=1.3, mu2=0.7, mu3=2.1))
    rng = np.random.default_rng(60 + s)
    for _ in range(20):
        z, zs, us, uds, p = _random_state(rng, s)
        u = rng.uniform(-1, 1, 2)
        r = ct.evaluate(z, u, zs, us, uds, p)
        zd, zsd = _flow(z, u), _flow(zs, us)
        h = 1e-3
        eta = [ct.evaluate(z + d * zd, u, zs + d * zsd, us + d * uds, uds, p + d * r.pdot).eta
               for d in (h, -h)]
        fd = (eta[0] - eta[1]) / (2 * h)
        np.testing.assert_allclose(r.eta_dot, fd, rtol=1e-9, atol=1e-9 * np.abs(fd).max())


def test_s3_is_the_differential_drive_block_bit_for_bit():
    """s = 3: the printed (ERRATA) formulas, evaluated here independently, are reproduced
    exactly (==, not approx): the existing dongxu scenarios keep their numbers."""
    mu1, mu2, mu3, k1 = 4.0, 4.0, 2.0, 10.0
    ct = ChainTracking(ChainGains(k=(k1,), mu1=mu1, mu2=mu2, mu3=mu3))
    rng = np.random.default_rng(70)
    for _ in range(200):
        z, zs, us, uds, p = _random_state(rng, 3)
        u = rng.uniform(-1, 1, 2)
        r = ct.evaluate(z, u, zs, us, uds, p)
        e1, e2, e3 = (z - zs).tolist()
        z3, (u1, u2), (us1, us2), (uds1, uds2) = float(z[2]), u.tolist(), us.tolist(), \
            uds.tolist()
        pdot = -mu2 * p - mu1 * e1 - e2 * z3
        e2d, e3d = z3 * u1 - float(zs[2]) * us1, u2 - us2
        assert r.e.tolist() == [e1, e2, e3]
        assert r.pdot == pdot
        assert r.eta.tolist() == [us1 + p, us2 - mu3 * e3 - k1 * us1 * e2]
        assert r.eta_dot.tolist() == [uds1 + pdot,
                                      uds2 - mu3 * e3d - k1 * (uds1 * e2 + us1 * e2d)]
        assert r.Lam.tolist() == [mu1 * e1 + e2 * z3, e3 / k1]
        assert 2 * r.V == p * p + mu1 * e1 ** 2 + e2 ** 2 + e3 ** 2 / k1


def test_gains_and_shapes_are_checked():
    assert ChainGains(k=(1.0, 2.0)).s == 4
    with pytest.raises(mmrbd.ConfigurationError, match="k_2"):
        ChainGains(k=(1.0, -2.0))
    with pytest.raises(mmrbd.ConfigurationError, match="at least k_1"):
        ChainGains(k=())
    with pytest.raises(mmrbd.ConfigurationError, match="sequence"):
        ChainGains(k=1.0)  # type: ignore[arg-type]
    with pytest.raises(mmrbd.ConfigurationError, match="mu3"):
        ChainGains(k=(1.0,), mu3=0.0)
    ct = ChainTracking(ChainGains(k=(1.0, 2.0)))
    with pytest.raises(mmrbd.ModelError, match="s = 4"):
        ct.evaluate(np.zeros(3), np.ones(2), np.zeros(3), np.ones(2), np.zeros(2), 0.0)
