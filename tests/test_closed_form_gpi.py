"""Pinocchio + mmrbd's projection against the GPI paper's closed-form reduced model.

Morales, Sira-Ramírez, Somolinos (17)-(18), as corrected in ERRATA.md (squares restored in a1, a0;
input matrix without the spurious −1 at (2,3) of (27)/(29)/(30)/(43)); and, for arms that are
not counterbalanced, Kane's equations written out by hand (independent of Pinocchio).
"""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
from mmrbd.paper_robots import urdf_path

from .conftest import random_state

P = dict(m0=10.0, I0=0.5, a=0.2, d=0.4, R=0.1, b=0.2, m1=1.0, m2=1.0, I1=0.1, I2=0.1,
         l1=0.3, k2=1.0)


def paper_model(q, nu, p=P):
    """(17)-(18) corrected: A, D, G, J for q = [x, y, θ, θ1, θ2], ν = [v, θ̇, θ̇1, θ̇2]."""
    m0, m1, m2, a, d = p["m0"], p["m1"], p["m2"], p["a"], p["d"]
    lc1 = -m2 * p["l1"] / m1  # counterbalance
    c0 = m0 * a + (m1 + m2) * d
    a0 = m0 * a**2 + (m1 + m2) * d**2
    a1 = m1 * lc1**2 + m2 * p["l1"] ** 2
    a11 = m0 + m1 + m2
    a22 = a0 + a1 + p["I0"] + p["I1"] + p["I2"]
    a3 = a1 + p["I1"] + p["I2"]
    a4 = p["I2"]
    A = np.array([[a11, 0, 0, 0], [0, a22, a3, a4], [0, a3, a3, a4], [0, a4, a4, a4]])
    v, thd = nu[0], nu[1]
    D = np.array([-c0 * thd**2, c0 * thd * v, 0.0, 0.0])
    G = np.array([0, 0, 0, p["k2"] * q[4]])
    R, b = p["R"], p["b"]
    J = np.array([[1 / R, 1 / R, 0], [b / R, -b / R, 0], [0, 0, 1], [0, 0, 0]])
    return A, D, G, J


def test_table1_derived_constants():
    """ERRATA: with Table 1, c0 = 2.8, a0 = 0.72, a1 = 0.18, a11 = 12, a22 = 1.6, a3 = 0.38."""
    A, D, _, _ = paper_model(np.zeros(5), np.array([1.0, 1.0, 0, 0]))
    assert A[0, 0] == pytest.approx(12.0)
    assert A[1, 1] == pytest.approx(1.6)
    assert A[1, 2] == pytest.approx(0.38)
    assert A[3, 3] == pytest.approx(0.1)
    assert D[1] == pytest.approx(2.8)


def test_reduced_model_matches_paper(gpi):
    rng = np.random.default_rng(0)
    for _ in range(200):
        q, nu = random_state(gpi, rng, scale=2.0)
        A, D, G, J = paper_model(q, nu)
        red = gpi.reduced(q, nu)
        np.testing.assert_allclose(red.M, A, rtol=0, atol=1e-12)
        np.testing.assert_allclose(red.C @ nu, D, rtol=0, atol=1e-12)
        np.testing.assert_allclose(red.G, G, rtol=0, atol=1e-12)
        np.testing.assert_allclose(red.B, J, rtol=0, atol=1e-12)


def test_printed_input_matrix_entry_is_wrong(gpi):
    """(27)/(29)/(30)/(43) print −1 at (2,3): τ1 does no work on θ (θ1 is relative)."""
    red = gpi.reduced(gpi.neutral(), np.zeros(4))
    assert red.B[1, 2] == 0.0
    assert abs(red.B[1, 2] - (-1.0)) == 1.0


def test_inputs_and_names(gpi):
    assert gpi.velocity_names == ("x", "y", "theta", "theta1", "theta2")
    assert gpi.reduced_names == ("v", "omega", "theta1", "theta2")
    assert gpi.input_names == ("wheel_right", "wheel_left", "theta1")
    assert gpi.base_model.wheel_radius == pytest.approx(0.1)
    assert gpi.base_model.half_track == pytest.approx(0.2)
    assert gpi.params["k2"] == 1.0


# ------------------------------------------------------------------ not counterbalanced: Kane


def _e(phi):
    return np.array([np.cos(phi), np.sin(phi)])


def _n(phi):
    return np.array([-np.sin(phi), np.cos(phi)])


def kane_reduced(q, nu, p):
    """M̄ (4×4) and C̄ν (4,) by Kane's method for general lc1, lc2 (hand-written kinematics).

    Bodies: base centre of mass at O + a e(θ); link 1 centre of mass at P1 + lc1 e(θ+θ1),
    P1 = O + d e(θ); link 2 centre of mass at P1 + l1 e(θ+θ1) + lc2 e(θ+θ1+θ2).
    With ν = [v, θ̇, θ̇1, θ̇2]: velocity = J ν, velocity-product acceleration a (ν̇ = 0);
    M̄ = Σ m JᵀJ + I jᵀj,  C̄ν = Σ m Jᵀ a.
    """
    th, t1, t2 = q[2], q[3], q[4]
    v, thd, t1d, t2d = nu
    f1, f12 = th + t1, th + t1 + t2
    w1, w12 = thd + t1d, thd + t1d + t2d
    a, d, l1, lc1, lc2 = p["a"], p["d"], p["l1"], p["lc1"], p["lc2"]
    z = np.zeros(2)
    bodies = [
        (p["m0"], p["I0"], np.column_stack([_e(th), a * _n(th), z, z]), [0, 1, 0, 0],
         v * thd * _n(th) - a * thd**2 * _e(th)),
        (p["m1"], p["I1"],
         np.column_stack([_e(th), d * _n(th) + lc1 * _n(f1), lc1 * _n(f1), z]), [0, 1, 1, 0],
         v * thd * _n(th) - d * thd**2 * _e(th) - lc1 * w1**2 * _e(f1)),
        (p["m2"], p["I2"],
         np.column_stack([_e(th), d * _n(th) + l1 * _n(f1) + lc2 * _n(f12),
                          l1 * _n(f1) + lc2 * _n(f12), lc2 * _n(f12)]), [0, 1, 1, 1],
         v * thd * _n(th) - d * thd**2 * _e(th) - l1 * w1**2 * _e(f1) - lc2 * w12**2 * _e(f12)),
    ]
    M = np.zeros((4, 4))
    Cn = np.zeros(4)
    for m, inertia, J, j, acc in bodies:
        j = np.array(j, float)
        M += m * J.T @ J + inertia * np.outer(j, j)
        Cn += m * J.T @ acc
    return M, Cn


@pytest.fixture(scope="module")
def gpi_unbalanced():
    arm = urdf_path("gpi_arm.urdf").read_text()
    link1 = '<origin xyz="-0.3 0 0" rpy="0 0 0"/>\n      <mass value="1.0"/>'
    link2 = '<origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="1.0"/>'
    assert arm.count(link1) == 1 and arm.count(link2) == 1
    arm = arm.replace(link1, link1.replace("-0.3 0 0", "0.1 0 0"))
    arm = arm.replace(link2, link2.replace('"0 0 0"', '"0.12 0 0"', 1))
    return mmrbd.load_robot(base=urdf_path("gpi_base.urdf"), arm=arm, mount="arm_mount",
                            passive={"theta2": mmrbd.PassiveJoint(stiffness=1.0)},
                            geometry=False)


def test_kane_reproduces_paper_when_counterbalanced(gpi):
    rng = np.random.default_rng(1)
    p = {**P, "lc1": -0.3, "lc2": 0.0}
    for _ in range(20):
        q, nu = random_state(gpi, rng)
        M, Cn = kane_reduced(q, nu, p)
        A, D, _, _ = paper_model(q, nu)
        np.testing.assert_allclose(M, A, atol=1e-12)
        np.testing.assert_allclose(Cn, D, atol=1e-12)


def test_unbalanced_arm_against_kane(gpi_unbalanced):
    """lc1 = 0.1, lc2 = 0.12: A depends on θ1, θ2 and a12 ≠ 0 (ERRATA); still exact."""
    rng = np.random.default_rng(2)
    p = {**P, "lc1": 0.1, "lc2": 0.12}
    a12 = []
    for _ in range(200):
        q, nu = random_state(gpi_unbalanced, rng, scale=2.0)
        M, Cn = kane_reduced(q, nu, p)
        red = gpi_unbalanced.reduced(q, nu)
        np.testing.assert_allclose(red.M, M, atol=1e-12)
        np.testing.assert_allclose(red.C @ nu, Cn, atol=1e-11)
        a12.append(red.M[0, 1])
    assert np.ptp(a12) > 0.05  # the coupling really varies with the configuration
