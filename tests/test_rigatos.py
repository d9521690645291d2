"""Rigatos flatness controller + derivative-free Kalman filter (issue: Rigatos)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm, solve_discrete_are

import mmrbd
from mmrbd.controllers.kalman import LinearKalmanFilter, discretize
from mmrbd.controllers.rigatos import (
    FlatSample,
    RigatosFlatController,
    RigatosModel,
    extended_model,
    recover_vehicle_inputs,
)


def test_extended_model_matches_errata():
    A, B, C = extended_model()
    ones_A = {(1, 2), (2, 11), (3, 4), (4, 13), (5, 6), (6, 15), (7, 8), (8, 17), (9, 10),
              (10, 19), (11, 12), (13, 14), (15, 16), (17, 18), (19, 20)}
    assert {(i + 1, j + 1) for i, j in zip(*np.nonzero(A))} == ones_A
    assert {(i + 1, j + 1) for i, j in zip(*np.nonzero(B))} == {
        (2, 1), (4, 2), (6, 3), (8, 4), (10, 5), (12, 6), (14, 7), (16, 8), (18, 9), (20, 10)}
    assert {(i + 1, j + 1) for i, j in zip(*np.nonzero(C))} == {
        (1, 1), (2, 3), (3, 5), (4, 7), (5, 9)}


def test_discretisation_against_matrix_exponential():
    A, B, _ = extended_model()
    T = 1e-3
    Ad, Bd = discretize(A, B, T)
    np.testing.assert_allclose(Ad, expm(A * T), atol=1e-15)
    # A is nilpotent (A⁴ = 0): the exponential is a finite series
    assert not np.any(np.linalg.matrix_power(A, 4))
    series = np.eye(20) + A * T + A @ A * T**2 / 2 + A @ A @ A * T**3 / 6
    np.testing.assert_allclose(Ad, series, atol=1e-15)
    Bseries = (np.eye(20) * T + A * T**2 / 2 + A @ A * T**3 / 6 + A @ A @ A * T**4 / 24) @ B
    np.testing.assert_allclose(Bd, Bseries, atol=1e-18)


def test_extended_model_is_observable():
    A, _, C = extended_model()
    O = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(20)])
    assert np.linalg.matrix_rank(O) == 20


def test_kalman_steady_state_gain_equals_dare(rigatos):
    still = FlatSample(np.zeros(5), np.zeros(5), np.zeros(5))  # the reference is not used
    ctrl = RigatosFlatController(rigatos.params, lambda t: still, 1e-3)
    kf = ctrl.kf
    P = solve_discrete_are(kf.A.T, kf.C.T, kf.Q, kf.R)  # prior covariance
    K_dare = P @ kf.C.T @ np.linalg.inv(kf.C @ P @ kf.C.T + kf.R)
    f = LinearKalmanFilter(kf.A, kf.B, kf.C, kf.Q, kf.R, P0=np.eye(20))
    for _ in range(20000):
        f.correct(np.zeros(5))
        f.predict(np.zeros(5))
    # (solve_discrete_are leaves ~1e-8 of round-off in the structurally zero entries)
    np.testing.assert_allclose(f.K, K_dare, rtol=1e-6, atol=1e-6)
    assert np.abs(f.K).max() > 1.0


def test_closed_loop_poles_on_the_nominal_model(rigatos):
    """Linearise the nominal (paper) model closed with the control law (exact states) at a
    set-point: the eigenvalues are the chosen poles, five times each."""
    yref = np.array([0.5, -0.2, 0.3, 0.4, -0.3])
    ctrl = RigatosFlatController(rigatos.params,
                                 lambda t: FlatSample(yref, np.zeros(5), np.zeros(5)), 1e-3,
                                 poles=(-3.0, -4.0), compensate=False)
    model = RigatosModel(rigatos.params)

    def closed_loop(x):
        y, yd = x[:5], x[5:]
        v = -ctrl.k1 * yd - ctrl.k2 * (y - yref)
        F, G = model.drift_and_gain(y, yd)
        u = np.linalg.solve(G, v - F)
        return np.r_[yd, F + G @ u]

    x0 = np.r_[yref, np.zeros(5)]
    eps = 1e-6
    Jac = np.column_stack([(closed_loop(x0 + eps * e) - closed_loop(x0 - eps * e)) / (2 * eps)
                           for e in np.eye(10)])
    eig = np.sort(np.linalg.eigvals(Jac).real)
    np.testing.assert_allclose(eig, [-4.0] * 5 + [-3.0] * 5, atol=1e-6)
    np.testing.assert_allclose(np.sort(ctrl.channel_poles), [-4.0, -3.0])


def test_paper_model_arm_block_equals_pinocchio_at_rest(rigatos):
    """The controller's D, g are the corrected closed forms that Pinocchio reproduces."""
    model = RigatosModel(rigatos.params)
    q = np.array([0, 0, 0, 0.7, -0.4])
    D, _, g = model.arm_terms(q[3:], np.zeros(2), 0.0)
    np.testing.assert_allclose(D, rigatos.mass_matrix(q)[3:, 3:], atol=1e-12)
    np.testing.assert_allclose(g, rigatos.gravity(q)[3:], atol=1e-10)


def test_vehicle_input_recovery():
    # forward: pick F, θ, F_b, ψ and build (F_X, F_Y, T_Z) by the printed (55)
    F, th, Fb, psi, L = 30.0, 0.2, 5.0, 1.0, 0.3
    FX = F * math.cos(psi - th) - Fb * math.cos(psi)
    FY = F * math.sin(psi - th) - Fb * math.sin(psi)
    TZ = F * math.sin(psi - th) * L
    r = recover_vehicle_inputs(FX, FY, TZ, psi, L)
    assert r["F"] == pytest.approx(F) and r["steer"] == pytest.approx(th)
    assert r["brake"] == pytest.approx(Fb) and r["feasible"] == 1.0
    assert recover_vehicle_inputs(FX, FY, TZ, 0.0, L)["singular"] == 1.0


@pytest.fixture(scope="module")
def runs():
    return {name: mmrbd.run_scenario(name, duration=12.0) for name in ("rigatos-3",
                                                                        "rigatos-3-open")}


def _rms_after(res, t0=5.0):
    k = res.t >= t0
    return np.sqrt(np.mean(res.error[k] ** 2, axis=0))


def test_scenario_converges_on_full_plant(runs):
    res = runs["rigatos-3"]
    assert res.y_names == ("X", "Y", "psi", "theta1", "theta2")
    rms = _rms_after(res)
    assert np.all(rms[:2] <= 5e-3) and np.all(rms[2:] <= 5e-3)
    assert res.logs["d"].shape == res.logs["d_hat"].shape == (len(res), 5)
    k = res.t >= 5.0
    d, dh = res.logs["d"][k], res.logs["d_hat"][k]
    rel = np.sqrt(np.mean((d - dh) ** 2, axis=0)) / np.sqrt(np.mean(d**2, axis=0))
    assert np.all(rel[3:] < 0.2)  # arm channels
    assert "vehicle_inputs_feasible_fraction" in res.meta


def test_compensation_helps_tenfold(runs):
    assert np.all(_rms_after(runs["rigatos-3-open"]) >= 10 * _rms_after(runs["rigatos-3"]))


def test_rigatos_figures(runs, tmp_path):
    from mmrbd.plots import plot_result

    names = {p.name for p in plot_result(runs["rigatos-3"], tmp_path)}
    assert {"path.png", "end_effector.png", "disturbances.png", "vehicle_inputs.png",
            "inputs.png"} <= names
    res = runs["rigatos-3"]
    assert res.logs["ee"].shape == res.logs["ee_ref"].shape == (len(res), 3)


def test_inputs_by_block_structure_equal_the_full_solve(rigatos):
    """RigatosModel.inputs (G⁻¹ = diag(mt, mt, J, D)) against u = G⁻¹ (v − F̃) by a 5 × 5
    solve of drift_and_gain's G; D⁻¹ written out against numpy's inverse."""
    model = RigatosModel(rigatos.params)
    rng = np.random.default_rng(40)
    for _ in range(20):
        y, yd, v = rng.uniform(-1.5, 1.5, 5), rng.standard_normal(5), rng.standard_normal(5)
        F, G = model.drift_and_gain(y, yd)
        np.testing.assert_allclose(model.inputs(y, yd, v), np.linalg.solve(G, v - F),
                                   rtol=1e-12, atol=1e-12)
        D = model.arm_terms(y[3:], yd[3:], yd[2])[0]
        np.testing.assert_allclose(G[3:, 3:], np.linalg.inv(D), rtol=1e-12)


def _paper_lagrangian_accel(p, y, yd, u):
    """ÿ of the paper's block-diagonal model from its Lagrangian, written out here from the
    symbols: L = ½ mt (Ẋ² + Ẏ²) + ½ J(θ2) ψ̇² + ½ θ̇ᵀ D(θ2) θ̇ − V(θ),
    J = Iz + I1 + I2 + m1 lc1² + m2 (l1 + lc2 cos θ2)², V = g (m1 lc1 cos θ1 + m2 (l1 cos θ1 +
    lc2 cos(θ1 + θ2))) (θ1 from the upward vertical). With the kinetic matrix M(y):
    M ÿ + Ṁ ẏ − ½ ẏᵀ ∂M/∂y ẏ + ∂V/∂y = u, the derivatives by central differences."""
    mt = p["M"] + p["m1"] + p["m2"]
    m1, m2, l1, lc1, lc2 = p["m1"], p["m2"], p["l1"], p["lc1"], p["lc2"]

    def kinetic(y):
        c2 = math.cos(y[4])
        J = p["Iz"] + p["I1"] + p["I2"] + m1 * lc1**2 + m2 * (l1 + lc2 * c2) ** 2
        d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + p["I1"] + p["I2"]
        d12 = m2 * (lc2**2 + l1 * lc2 * c2) + p["I2"]
        Mk = np.diag([mt, mt, J, 0.0, 0.0])
        Mk[3:, 3:] = [[d11, d12], [d12, m2 * lc2**2 + p["I2"]]]
        return Mk

    def potential(y):
        return p["g"] * (m1 * lc1 * math.cos(y[3])
                         + m2 * (l1 * math.cos(y[3]) + lc2 * math.cos(y[3] + y[4])))

    h = 1e-6
    E = np.eye(5)
    dM = [(kinetic(y + h * e) - kinetic(y - h * e)) / (2 * h) for e in E]
    dV = np.array([(potential(y + h * e) - potential(y - h * e)) / (2 * h) for e in E])
    Mdot = sum(dMk * ydk for dMk, ydk in zip(dM, yd))
    rhs = u - Mdot @ yd + 0.5 * np.array([yd @ dMk @ yd for dMk in dM]) - dV
    return np.linalg.solve(kinetic(y), rhs)


def test_drift_and_gain_are_the_paper_lagrangian(rigatos):
    """F̃ + G u (and inputs() inverting it) against the Euler–Lagrange equations of the paper's
    Lagrangian at random states: the velocity terms h, the yaw inertia J(θ2) and F̃3 (the
    ψ̇ θ̇2 coupling) included, which the at-rest Pinocchio check does not see."""
    model = RigatosModel(rigatos.params)
    rng = np.random.default_rng(41)
    for _ in range(20):
        y, yd, u = rng.uniform(-1.5, 1.5, 5), 2 * rng.standard_normal(5), rng.standard_normal(5)
        F, G = model.drift_and_gain(y, yd)
        ydd = _paper_lagrangian_accel(rigatos.params, y, yd, u)
        np.testing.assert_allclose(F + G @ u, ydd, rtol=0, atol=1e-7 * np.abs(ydd).max())
        np.testing.assert_allclose(model.inputs(y, yd, ydd), u, rtol=0, atol=1e-7)
