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


def _moving_reference(t):
    """A smooth reference in every channel (the law's ÿ*, ẏ*, y* terms all nonzero)."""
    w = np.array([0.5, 0.7, 0.9, 1.1, 1.3])
    a = np.array([0.4, -0.3, 0.2, 0.5, -0.4])
    return FlatSample(a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t))


@pytest.mark.parametrize("compensate", [True, False])
def test_controller_step_is_the_law_on_the_filter_estimate(rigatos, compensate):
    """Each call: the DKF's posterior (against a dense filter fed the same z and v), then
    v = ÿ* − k1 (ẏ̂ − ẏ*) − k2 (ŷ − y*) − d̂ (d̂ only when compensating) and u = G⁻¹ (v − F̃)
    by a 5 × 5 solve of drift_and_gain, all written out here from the log."""
    ctrl = RigatosFlatController(rigatos.params, _moving_reference, 1e-3, compensate=compensate)
    model = RigatosModel(rigatos.params)
    kf = ctrl.kf
    dense = None
    rng = np.random.default_rng(42)
    for k in range(30):
        t = 1e-3 * k
        q = np.array([0.1, -0.2, 0.3, 0.4, -0.5]) + 0.05 * rng.standard_normal(5)
        u = ctrl(t, q, np.zeros(5))
        log = ctrl.log()
        if dense is None:  # after the first call set x0, P0
            x0 = np.zeros(20)
            x0[0:10:2] = q
            P0 = np.diag(np.r_[np.tile([ctrl.meas_std.max() ** 2, 1.0], 5), np.full(10, 10.0)])
            dense = LinearKalmanFilter(kf.A, kf.B, kf.C, kf.Q, kf.R, x0=x0, P0=P0,
                                       channels=False)
        xh = dense.correct(q[:5])
        for key, sl in (("y_hat", slice(0, 10, 2)), ("yd_hat", slice(1, 10, 2)),
                        ("d_hat", slice(10, 20, 2))):
            np.testing.assert_allclose(log[key], xh[sl], rtol=0,
                                       atol=1e-10 * max(1.0, np.abs(xh[sl]).max()))
        r = _moving_reference(t)
        d = log["d_hat"] if compensate else 0.0
        v = (r.ydd - ctrl.k1 * (log["yd_hat"] - r.yd) - ctrl.k2 * (log["y_hat"] - r.y) - d)
        np.testing.assert_allclose(log["v"], v, rtol=1e-12, atol=1e-12)
        F, G = model.drift_and_gain(log["y_hat"], log["yd_hat"])
        np.testing.assert_allclose(u, np.linalg.solve(G, v - F), rtol=1e-12, atol=1e-10)
        dense.predict(log["v"])
        np.testing.assert_allclose(kf.x, dense.x, rtol=0, atol=1e-10 * np.abs(dense.x).max())
    assert np.abs(log["d_hat"]).max() > 1e-3  # the d̂ term is exercised


@pytest.mark.parametrize("bad", [
    lambda t: FlatSample(np.zeros(4), np.zeros(4), np.zeros(4)),
    lambda t: FlatSample(np.zeros(5), np.zeros(5), np.zeros(6)),
    lambda t: None,
    lambda t: (np.zeros(5), np.zeros(5)),
])
def test_a_reference_that_turns_bad_is_a_controller_error(rigatos, bad):
    """The reference is checked at t = 0 when the controller is built; a sample of the wrong
    shape later is a ControllerError at its time (never a silently truncated law)."""
    good = FlatSample(np.zeros(5), np.zeros(5), np.zeros(5))
    ctrl = RigatosFlatController(rigatos.params, lambda t: good if t == 0.0 else bad(t), 1e-3)
    ctrl(0.0, np.zeros(5), np.zeros(5))
    with pytest.raises(mmrbd.ControllerError, match="reference"):
        ctrl(1e-3, np.zeros(5), np.zeros(5))


def test_model_methods_check_their_vectors(rigatos):
    model = RigatosModel(rigatos.params)
    z = np.zeros(5)
    with pytest.raises(mmrbd.ShapeError, match="y "):
        model.drift_and_gain(np.zeros(4), z)
    with pytest.raises(mmrbd.ShapeError, match="yd"):
        model.inputs(z, np.zeros(6), z)
    with pytest.raises(mmrbd.ShapeError, match="v "):
        model.inputs(z, z, np.zeros((5, 1)))
    # lists of numbers are vectors too
    np.testing.assert_array_equal(model.inputs([0.0] * 5, z, [1.0] * 5), model.inputs(z, z, z + 1))


def test_input_applied_corrects_every_channel(rigatos):
    """v_a = v + G (u_a − u) with drift_and_gain's G (the arm's 2 × 2 block included) and the
    prior moved by B_d (v_a − v), against a twin controller told nothing."""
    ctrl = RigatosFlatController(rigatos.params, _moving_reference, 1e-3)
    twin = RigatosFlatController(rigatos.params, _moving_reference, 1e-3)
    q = np.array([0.1, -0.2, 0.05, 0.3, 0.2])
    for k in range(3):
        u, u_twin = ctrl(1e-3 * k, q, np.zeros(5)), twin(1e-3 * k, q, np.zeros(5))
    np.testing.assert_array_equal(u, u_twin)
    log = ctrl.log()
    ua = u + np.array([5.0, -3.0, 0.7, 0.4, -0.9])
    ctrl.input_applied(ua)
    _, G = RigatosModel(rigatos.params).drift_and_gain(log["y_hat"], log["yd_hat"])
    va = log["v"] + G @ (ua - u)
    np.testing.assert_allclose(ctrl.log()["v_applied"], va, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ctrl.kf.x, twin.kf.x + twin.kf.B @ (va - log["v"]), rtol=0,
                               atol=1e-12 * np.abs(twin.kf.x).max())


def test_scenario_disturbance_is_the_documented_forces():
    """disturbance_force (a compiled kernel) against the forces as the scenario documents them:
    F_X 20 sin(0.5t), F_Y 15 cos(0.4t+1), T_Z 2 sin(0.3t), T1 3 sin(0.7t), T2 1.5 cos(0.6t)."""
    from mmrbd.scenarios.rigatos import disturbance_force

    for t in np.linspace(0.0, 40.0, 37):
        want = [20 * math.sin(0.5 * t), 15 * math.cos(0.4 * t + 1), 2 * math.sin(0.3 * t),
                3 * math.sin(0.7 * t), 1.5 * math.cos(0.6 * t)]
        f = disturbance_force(t)
        np.testing.assert_allclose(f, want, rtol=0, atol=1e-12)
        assert f is not disturbance_force(t)  # a new array per call (the simulator adds to it)
