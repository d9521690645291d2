"""Base models on their own: constraint, null space, input map, and the fused hot-path fill."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd

BASES = [
    mmrbd.DifferentialDrive(wheel_radius=0.1, half_track=0.2),
    mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.12),
    mmrbd.Holonomic(),
]


@pytest.mark.parametrize("base", BASES, ids=lambda b: type(b).__name__)
def test_fill_blocks_equals_blocks(base):
    rng = np.random.default_rng(20)
    for _ in range(20):
        qb = rng.uniform(-1.2, 1.2, base.nq)
        nub = rng.standard_normal(base.nu)
        ni = len(base.input_names)
        S = np.zeros((base.nq + 2, base.nu + 2))
        Sd, B = np.zeros_like(S), np.zeros((base.nq + 2, ni + 2))
        # constant entries are written once from a neutral configuration, as the simulator does
        S[: base.nq, : base.nu], Sd[: base.nq, : base.nu], B[: base.nq, :ni] = base.blocks(
            np.zeros(base.nq), np.zeros(base.nu))
        base.fill_blocks(qb, nub, S, Sd, B)
        S0, Sd0, B0 = base.blocks(qb, nub)
        np.testing.assert_array_equal(S[: base.nq, : base.nu], S0)
        np.testing.assert_array_equal(Sd[: base.nq, : base.nu], Sd0)
        np.testing.assert_array_equal(B[: base.nq, :ni], B0)
        np.testing.assert_allclose(base.constraint_jacobian(qb) @ S0, 0, atol=1e-15)


def test_differential_drive_kinematics():
    dd = BASES[0]
    qb = np.array([1.0, 2.0, 0.3])
    S = dd.null_space(qb)
    v, w = 0.5, 0.8
    np.testing.assert_allclose(S @ [v, w], [v * np.cos(0.3), v * np.sin(0.3), w])
    # wheel rates: v = R (φ̇r + φ̇l)/2, ω = R (φ̇r − φ̇l)/(2b)
    pr, pl = dd.wheel_rates(np.array([v, w]))
    assert 0.1 * (pr + pl) / 2 == pytest.approx(v)
    assert 0.1 * (pr - pl) / (2 * 0.2) == pytest.approx(w)
    # power balance: input power τᵀ(wheel rates) equals generalized force · q̇
    tau = np.array([0.7, -0.2])
    assert tau @ [pr, pl] == pytest.approx((dd.input_matrix(qb) @ tau) @ (S @ [v, w]))


def test_car_like_kinematics():
    car = BASES[1]
    qb = np.array([0.0, 0.0, 0.4, 0.3])
    S = car.null_space(qb)
    qd = S @ [2.0, 0.1]
    assert qd[2] == pytest.approx(2.0 * np.tan(0.3) / 0.5)  # θ̇ = v tan φ / L
    # front axle point (x + L cos θ, y + L sin θ) moves along θ + φ
    L, th, ph = 0.5, 0.4, 0.3
    front = qd[:2] + L * qd[2] * np.array([-np.sin(th), np.cos(th)])
    assert np.cross([np.cos(th + ph), np.sin(th + ph)], front) == pytest.approx(0, abs=1e-14)


def test_car_like_robot_layout(carlike):
    assert carlike.velocity_names[:4] == ("x", "y", "theta", "phi")
    assert carlike.reduced_names[:2] == ("v", "phidot")
    assert carlike.input_names[:2] == ("drive", "steering")
    assert carlike.composed.locked_wheels == ("wheel_right", "wheel_left")


@pytest.mark.parametrize("base", BASES, ids=lambda b: type(b).__name__)
def test_null_space_dot_is_the_derivative_along_the_motion(base):
    """Ṡ_b from fill_null_space equals the central difference of S_b along q̇_b = S_b ν_b."""
    rng = np.random.default_rng(21)
    eps = 1e-6
    for _ in range(20):
        qb, nub = rng.uniform(-1.2, 1.2, base.nq), rng.standard_normal(base.nu)
        S, Sd = np.zeros((base.nq, base.nu)), np.zeros((base.nq, base.nu))
        base.fill_null_space(qb, nub, S, Sd)
        qd = S @ nub
        fd = (base.null_space(qb + eps * qd) - base.null_space(qb - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(Sd, fd, atol=1e-7)
        np.testing.assert_allclose(base.constraint_jacobian(qb) @ S, 0, atol=1e-15)
        assert np.linalg.matrix_rank(S) == base.nu


def test_car_like_input_matrix_does_the_work_of_its_inputs():
    """Power balance: τ_drive drives the rear axle (force τ/R along the heading), τ_steer φ."""
    car = BASES[1]
    qb = np.array([0.2, -0.1, 0.7, 0.25])
    v, phid = 1.3, -0.4
    qd = car.null_space(qb) @ [v, phid]
    tau = np.array([0.9, 0.3])
    assert (car.input_matrix(qb) @ tau) @ qd == pytest.approx(tau[0] / 0.12 * v + tau[1] * phid)
