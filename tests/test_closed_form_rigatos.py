"""Pinocchio against Rigatos et al.'s arm model (corrected in ERRATA.md) and against a
hand-written, physically consistent 3-D model of the whole machine.

Convention (urdf/rigatos_arm.urdf): θ1 from the upward vertical, θ2 relative, both about the
base's y axis; q = [X, Y, ψ, θ1, θ2]; the arm mounts h = 0.2 m above the base's centre of mass.
"""

from __future__ import annotations

import numpy as np

from .conftest import random_state

g = 9.81
M_base, Iz = 40.0, 2.97
m1, l1, lc1 = 4.0, 0.5, 0.25
m2, l2, lc2 = 2.5, 0.4, 0.2
I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12  # about the joint axis, at the centre of mass
I1_axial, I2_axial = 0.5 * m1 * 0.03**2, 0.5 * m2 * 0.025**2
h = 0.2


def arm_block(q, qd):
    """Corrected (25)-(27): D (2×2), h (2,) with the base at rest, g (2,)."""
    s1, s2, c2 = np.sin(q[3]), np.sin(q[4]), np.cos(q[4])
    s12 = np.sin(q[3] + q[4])
    D11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    D12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    D22 = m2 * lc2**2 + I2
    t1d, t2d = qd[3], qd[4]
    h1 = -m2 * l1 * lc2 * s2 * (2 * t1d * t2d + t2d**2)
    h2 = m2 * l1 * lc2 * s2 * t1d**2
    g1 = -g * (m1 * lc1 * s1 + m2 * (l1 * s1 + lc2 * s12))
    g2 = -g * m2 * lc2 * s12
    return np.array([[D11, D12], [D12, D22]]), np.array([h1, h2]), np.array([g1, g2])


def test_arm_block_matches_corrected_paper(rigatos):
    rng = np.random.default_rng(3)
    for _ in range(200):
        q, _ = random_state(rigatos, rng)
        qd = np.zeros(5)
        qd[3:] = rng.standard_normal(2)
        D, hh, gg = arm_block(q, qd)
        M = rigatos.mass_matrix(q)
        np.testing.assert_allclose(M[3:, 3:], D, atol=1e-12)
        np.testing.assert_allclose(rigatos.nonlinear_effects(q, qd)[3:] - rigatos.gravity(q)[3:],
                                   hh, atol=1e-12)
        np.testing.assert_allclose(rigatos.gravity(q)[3:], gg, atol=1e-10)


def test_printed_arm_block_is_wrong(rigatos):
    """The print: D12 with m1 (not m2), D21 = m2 lc1² + m2 l1 lc2 c2 (not symmetric), no I2."""
    q = np.array([0, 0, 0, 0.4, 0.7])
    M = rigatos.mass_matrix(q)
    c2 = np.cos(q[4])
    printed_D21 = m2 * lc1**2 + m2 * l1 * lc2 * c2
    assert abs(printed_D21 - M[4, 3]) > 0.01  # m2 (lc1² − lc2²) − I2 = 0.023 here
    # and the printed gravity signs (+sin) hold only for θ from the downward vertical
    printed_g2 = +m2 * g * lc2 * np.sin(q[3] + q[4])
    assert abs(printed_g2 - rigatos.gravity(q)[4]) > 1.0


def _Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def consistent_model(q):
    """M (5×5) and G (5,) of the consistent 3-D model: M = Σ m JvᵀJv + Jωᵀ (R I Rᵀ) Jω."""
    _, _, psi, t1, t2 = q
    Rz = _Rz(psi)
    zhat, yhat = np.array([0, 0, 1.0]), np.array([0, 1.0, 0])
    M = np.diag([M_base, M_base, Iz, 0.0, 0.0])
    G = np.zeros(5)
    links = [
        (m1, np.diag([I1, I1, I1_axial]), t1,
         lambda a, b: np.array([lc1 * np.sin(a), 0, h + lc1 * np.cos(a)]),
         lambda a, b: (np.array([lc1 * np.cos(a), 0, -lc1 * np.sin(a)]), np.zeros(3)), [1, 0]),
        (m2, np.diag([I2, I2, I2_axial]), t1 + t2,
         lambda a, b: np.array([l1 * np.sin(a) + lc2 * np.sin(a + b), 0,
                                h + l1 * np.cos(a) + lc2 * np.cos(a + b)]),
         lambda a, b: (np.array([l1 * np.cos(a) + lc2 * np.cos(a + b), 0,
                                 -l1 * np.sin(a) - lc2 * np.sin(a + b)]),
                       np.array([lc2 * np.cos(a + b), 0, -lc2 * np.sin(a + b)])), [1, 1]),
    ]
    for m, Ibody, pitch, r_of, dr_of, sel in links:
        r = r_of(t1, t2)
        dr1, dr2 = dr_of(t1, t2)
        Jv = np.zeros((3, 5))
        Jv[:, 0] = [1, 0, 0]
        Jv[:, 1] = [0, 1, 0]
        Jv[:, 2] = np.cross(zhat, Rz @ r)
        Jv[:, 3] = Rz @ dr1
        Jv[:, 4] = Rz @ dr2
        Jw = np.zeros((3, 5))
        Jw[:, 2] = zhat
        Jw[:, 3] = sel[0] * (Rz @ yhat)
        Jw[:, 4] = sel[1] * (Rz @ yhat)
        R = Rz @ _Ry(pitch)
        M += m * Jv.T @ Jv + Jw.T @ (R @ Ibody @ R.T) @ Jw
        G += m * g * Jv[2, :]  # ∂(m g z)/∂q
    return M, G


def test_full_mass_matrix_and_gravity_consistent_model(rigatos):
    rng = np.random.default_rng(4)
    for _ in range(200):
        q, _ = random_state(rigatos, rng)
        M, G = consistent_model(q)
        np.testing.assert_allclose(rigatos.mass_matrix(q), M, atol=1e-12)
        np.testing.assert_allclose(rigatos.gravity(q), G, atol=1e-10)


def test_paper_neglects_base_arm_coupling(rigatos):
    """ERRATA: the paper's block-diagonal model drops X/Y–θ1 coupling and θ1 in the yaw
    inertia; the consistent model has them (normalised coupling up to ~0.33)."""
    worst = 0.0
    for t1 in np.linspace(-np.pi, np.pi, 73):
        for psi in (0.0, 0.7):
            M = rigatos.mass_matrix(np.array([0, 0, psi, t1, 0.3]))
            worst = max(worst, abs(M[0, 3]) / np.sqrt(M[0, 0] * M[3, 3]))
    assert 0.2 < worst < 0.4
