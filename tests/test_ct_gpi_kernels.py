"""The compiled kernels of ComputedTorque, the GPI controller and ProjectedDynamics.inverse
against independent numpy / Pinocchio evaluations written here (random inputs, tight tolerances).

``reduced.ProjectedDynamics.inverse`` (``_inverse_point`` + RNEA + ``_project``) vs
Sᵀ(M(Sν̇ + Ṡν) + C Sν + G + K(q − q_rest) + D Sν) from pin.crba / computeCoriolisMatrix /
computeGeneralizedGravity; ``_linsolve.lu_solve`` vs np.linalg.solve; ComputedTorque's
``_desired_dd`` (the look-ahead law written with the matrices T, Ṫ and a solve),
``_desired_joints``, ``_input_matrix`` (SᵀB); GPI's ``bank_update`` (block product), ``_flat_law``
(Δ as a matrix, (60) with the tracker gains) and ``_torque_rows`` (the passive row, then
a solve with B̄[:3]), ``_circle_and_sinusoid`` ((69) as cos/sin with phase shifts).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import mmrbd
from mmrbd.controllers._linsolve import lu_solve
from mmrbd.controllers.computed_torque import _desired_dd, _desired_joints, _input_matrix
from mmrbd.controllers.gpi_observer import GPIObserver, GPIObserverBank, bank_update
from mmrbd.controllers.gpi_wmm import _flat_law, _torque_rows, circle_and_sinusoid
from mmrbd.reduced import ProjectedDynamics

RNG = np.random.default_rng(13)


def _state(robot):
    q = robot.neutral() + RNG.uniform(-1.0, 1.0, robot.nq)
    return q, RNG.standard_normal(robot.n_reduced)


@pytest.mark.parametrize("name", ["gpi", "dongxu", "rigatos"])
def test_inverse_matches_pinocchio_terms(name):
    robot = mmrbd.load_paper_robot(name, geometry=False)
    ev = ProjectedDynamics(robot)
    model, data = robot.model, robot.model.createData()
    K, D = robot.stiffness, robot.damping
    for _ in range(5):
        q, nu = _state(robot)
        nud = RNG.standard_normal(robot.n_reduced)
        S, Sd = robot.null_space(q), robot.base_model.null_space_dot(q, nu)
        Sd_full = np.zeros_like(S)
        Sd_full[: Sd.shape[0], : Sd.shape[1]] = Sd
        v = S @ nu
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, v)
        G = pin.computeGeneralizedGravity(model, data, q)
        spring = robot.spring_forces(q)
        want = S.T @ (M @ (S @ nud + Sd_full @ nu) + C @ v + G + spring + D * v)
        got = ev.inverse(q, nu, nud)
        assert np.any(K != 0) == (name == "gpi")
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-11 * np.abs(want).max())


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_lu_solve_matches_numpy(n):
    for _ in range(10):
        A = RNG.standard_normal((n, n))
        if n > 1:
            A[0, 0] = 0.0  # needs a row swap
        b = RNG.standard_normal(n)
        out = np.empty(n)
        assert lu_solve(A.copy(), b.copy(), out) == 0
        np.testing.assert_allclose(out, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)


def test_lu_solve_reports_a_singular_matrix():
    A = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 0.0]])
    assert lu_solve(A, np.ones(3), np.empty(3)) != 0


def test_desired_dd_matches_the_lookahead_law_in_matrix_form():
    L, n_arm = 0.3, 3
    m = 2 + n_arm
    for extra in (0, 2):  # q* and q with or without two wheel angles before the arm
        q = RNG.standard_normal(3 + extra + n_arm)
        rq = RNG.standard_normal(3 + n_arm)
        nu, rnu, rnd = (RNG.standard_normal(m) for _ in range(3))
        kp, kd = RNG.uniform(1, 5, m), RNG.uniform(1, 5, m)

        def T(th):
            return np.array([[math.cos(th), -L * math.sin(th)], [math.sin(th), L * math.cos(th)]])

        def Td(th, w):
            return w * np.array([[-math.sin(th), -L * math.cos(th)],
                                 [math.cos(th), -L * math.sin(th)]])

        def p(qq):
            return qq[:2] + L * np.array([math.cos(qq[2]), math.sin(qq[2])])

        pdd = (T(rq[2]) @ rnd[:2] + Td(rq[2], rnu[1]) @ rnu[:2]
               + kd[:2] * (T(rq[2]) @ rnu[:2] - T(q[2]) @ nu[:2]) + kp[:2] * (p(rq) - p(q)))
        want = np.empty(m)
        want[:2] = np.linalg.solve(T(q[2]), pdd - Td(q[2], nu[1]) @ nu[:2])
        want[2:] = rnd[2:] + kd[2:] * (rnu[2:] - nu[2:]) + kp[2:] * (rq[3:] - q[3 + extra:])
        got = np.empty(m)
        _desired_dd(q, nu, rq, rnu, rnd, kp, kd, L, got)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_desired_joints_and_input_matrix():
    m, nv = 5, 7
    q, nu, rq, rnu, rnd, kp, kd = (RNG.standard_normal(m) for _ in range(7))
    got = np.empty(m)
    _desired_joints(q, nu, rq, rnu, rnd, kp, kd, got)
    np.testing.assert_allclose(got, rnd + kd * (rnu - nu) + kp * (rq - q), rtol=1e-14)
    S, B = RNG.standard_normal((nv, m)), RNG.standard_normal((nv, m))
    A = np.empty((m, m))
    _input_matrix(S, B, A)
    np.testing.assert_allclose(A, S.T @ B, rtol=1e-13, atol=1e-13)


def test_bank_update_matches_each_observers_step_matrix():
    obs = [GPIObserver(3, 5, 1e-3, rate=15.0), GPIObserver(4, 5, 1e-3, rate=15.0)]
    bank = GPIObserverBank(obs)
    bank.reset([0.3, -0.2], [[0.1], [0.4]])
    z0 = [o.z.copy() for o in obs]
    y, bu = np.array([0.31, -0.21]), np.array([0.5, -0.7])
    bank_update(bank._step, bank.z, np.empty(bank.z.size + 6), y, bu,
                np.array([0.3, -0.2]), 1e-3)
    for i, o in enumerate(obs):
        x = np.concatenate([z0[i], [bu[i], [0.3, -0.2][i], (y[i] - [0.3, -0.2][i]) / 1e-3]])
        want = o.step_matrix @ x
        np.testing.assert_allclose(o.z, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_flat_law_matches_delta_inverse():
    k = [RNG.uniform(0.1, 2, 3), RNG.uniform(0.1, 2, 3), RNG.uniform(0.1, 2, 4)]
    z = [RNG.standard_normal(8), RNG.standard_normal(8), RNG.standard_normal(9)]
    r = [RNG.standard_normal(4), RNG.standard_normal(4), RNG.standard_normal(5)]
    sf, th, v, g, tau_a = 0.7, 0.4, 1.3, 2.5, 0.2
    theta = np.array([ri[kk.size] - sf * (kk @ (zi[: kk.size] - ri[: kk.size]) + zi[kk.size])
                      for zi, kk, ri in zip(z, k, r)])  # (60)
    Delta = np.array([[math.cos(th), -v * math.sin(th), 0.0],
                      [math.sin(th), v * math.cos(th), 0.0], [0.0, g, g]])  # (46)
    want = np.linalg.solve(Delta, theta)  # [τ̇a, τb, τc]
    law, bu = np.array([tau_a, 0.0, 0.0, 0.0]), np.empty(3)
    _flat_law(np.concatenate(z), (0, 8, 16), *k, *r, sf, th, v, g, law, bu)
    np.testing.assert_allclose(law, [tau_a, want[1], want[2], want[0]], rtol=1e-12)
    np.testing.assert_allclose(bu, theta, rtol=1e-12)  # Δ Δ⁻¹ ϑ


def test_torque_rows_close_the_passive_row():
    M = RNG.standard_normal((5, 5))
    M = M @ M.T + 5 * np.eye(5)
    S, B3, f0 = RNG.standard_normal((5, 4)), RNG.standard_normal((3, 3)), RNG.standard_normal(4)
    m = S.T @ M[:, 4]
    th2 = -f0[3] / m[3]  # the passive row: f0₃ + θ̈2 m₃ = 0
    want = np.linalg.solve(B3, f0[:3] + th2 * m[:3])
    tau, A, b = np.empty(3), np.empty((3, 3)), f0.copy()
    _torque_rows(b, M, S, B3, A)
    np.testing.assert_array_equal(A, B3)
    assert lu_solve(A, b, tau) == 0
    np.testing.assert_allclose(tau, want, rtol=1e-10, atol=1e-12)


def test_circle_and_sinusoid_kernel_is_69_and_its_derivatives():
    R, w1, A, w2 = 15.0, 0.1, math.pi / 2, 0.06
    ref = circle_and_sinusoid(R, w1, A, w2)
    for t in RNG.uniform(0.0, 200.0, 5):
        r = ref(t)
        x = [R * w1**k * math.cos(w1 * t + k * math.pi / 2) for k in range(4)]
        y = [R * w1**k * math.sin(w1 * t + k * math.pi / 2) for k in range(4)]
        F = [A * w2**k * math.cos(w2 * t + k * math.pi / 2) for k in range(5)]
        np.testing.assert_allclose(r.x, x, rtol=1e-12, atol=1e-12 * R)
        np.testing.assert_allclose(r.y, y, rtol=1e-12, atol=1e-12 * R)
        np.testing.assert_allclose(r.F, F, rtol=1e-12, atol=1e-12 * A)


def test_computed_torque_checks_each_reference_sample_for_its_kernels():
    from mmrbd.controllers import ComputedTorque
    from mmrbd.controllers.references import RefSample
    from mmrbd.errors import ShapeError

    robot = mmrbd.load_paper_robot("rigatos", geometry=False)
    n = robot.nq
    calls = []

    def ref(t):
        calls.append(t)
        if t < 1.0:
            return RefSample(np.zeros(n), np.zeros(n), np.zeros(n))
        if t < 2.0:  # lists of ints: converted
            return RefSample([0] * n, [0] * n, [0] * n)
        return RefSample(np.zeros(n - 1), np.zeros(n), np.zeros(n))  # wrong shape

    ctrl = ComputedTorque(robot, ref, kp=9.0, kd=6.0)
    q, nu = robot.neutral() + 0.1, np.full(n, 0.2)
    np.testing.assert_array_equal(ctrl(1.5, q, nu), ctrl(0.5, q, nu))
    with pytest.raises(ShapeError, match=r"reference\(2.5\)\.q"):
        ctrl(2.5, q, nu)


@pytest.mark.parametrize("name", ["dongxu", "rigatos"])
def test_computed_torque_step_solves_the_reduced_model(name):
    """τ with Sᵀ B(q) τ = M̄ ν̇_d + C̄ ν + Ḡ at the logged ν̇_d, the terms from Pinocchio."""
    from mmrbd.controllers import ComputedTorque
    from mmrbd.controllers.references import RefSample

    robot = mmrbd.load_paper_robot(name, geometry=False)
    m, model, data = robot.n_reduced, robot.model, robot.model.createData()
    n_ref = 3 + len(robot.arm_joint_names) if name == "dongxu" else robot.nq
    sample = RefSample(RNG.standard_normal(n_ref), RNG.standard_normal(m),
                       RNG.standard_normal(m))
    ctrl = ComputedTorque(robot, lambda t: sample, kp=4.0, kd=3.0)
    for _ in range(3):
        q, nu = _state(robot)
        tau = ctrl(0.0, q, nu)
        a = ctrl.log()["nudot_des"]
        S, Sd_b = robot.null_space(q), robot.base_model.null_space_dot(q, nu)
        Sd = np.zeros_like(S)
        Sd[: Sd_b.shape[0], : Sd_b.shape[1]] = Sd_b
        h = pin.rnea(model, data, q, S @ nu, S @ a + Sd @ nu)
        want = np.linalg.solve(S.T @ robot.input_matrix(q), S.T @ h)
        np.testing.assert_allclose(tau, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())


def test_gpi_controller_copies_step_like_the_original():
    """A deep copy (a sweep copies its setup) steps exactly like the controller it came from:
    the law reads the bank's own state, not views a copy would detach."""
    import copy

    from mmrbd.scenarios import scenario

    setup = scenario("gpi").build(duration=0.01)
    ctrl = setup.controller
    q, nu = setup.q0.copy(), setup.nu0.copy()
    ctrl(0.0, q, nu)
    twin = copy.deepcopy(ctrl)
    for k in range(1, 4):  # after the clutch's fade-in (3 s): the observers count
        t = 3.0 + k * 1e-3
        np.testing.assert_array_equal(twin(t, q, nu), ctrl(t, q, nu))
