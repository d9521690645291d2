"""Mathematical properties of the model on the paper robots and on real URDFs nobody here wrote
(TIAGo as a whole robot; a Panda mounted on the Dong–Xu base; a car-like base).

Each check has an independent reference: finite differences, the symmetry/skew axioms, or
Pinocchio's own KKT (Lagrange-multiplier) constrained dynamics.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import mmrbd

from .conftest import ALL_ROBOTS, random_state

N_SAMPLES = 15


@pytest.fixture(params=ALL_ROBOTS)
def robot(request) -> mmrbd.Robot:
    return request.getfixturevalue(request.param)


def _fd(f, x, direction, eps=1e-6):
    return (f(x + eps * direction) - f(x - eps * direction)) / (2 * eps)


def test_mass_matrix_symmetric_positive_definite(robot):
    rng = np.random.default_rng(10)
    for _ in range(N_SAMPLES):
        q, _ = random_state(robot, rng)
        M = robot.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 0


def test_mdot_minus_2c_is_skew(robot):
    """Ṁ − 2C skew, Ṁ by central differences of M along q̇ (C Christoffel)."""
    rng = np.random.default_rng(11)
    for _ in range(N_SAMPLES):
        q, _ = random_state(robot, rng)
        v = rng.standard_normal(robot.nv)
        Mdot = _fd(robot.mass_matrix, q, v)
        N = Mdot - 2 * robot.coriolis_matrix(q, v)
        scale = max(1.0, np.abs(Mdot).max())
        np.testing.assert_allclose(N + N.T, 0, atol=1e-6 * scale)
        # and C q̇ is the velocity part of the RNEA
        np.testing.assert_allclose(robot.coriolis_matrix(q, v) @ v,
                                   robot.nonlinear_effects(q, v) - robot.gravity(q),
                                   atol=1e-9 * scale)


def test_gravity_is_gradient_of_potential(robot):
    rng = np.random.default_rng(12)
    q, _ = random_state(robot, rng)
    for i in range(robot.nv):
        e = np.zeros(robot.nv)
        e[i] = 1.0
        dV = _fd(lambda x: np.array(robot.potential_energy(x)), q, e)
        assert robot.potential_forces(q)[i] == pytest.approx(float(dV), abs=1e-6)


def test_constraint_null_space(robot):
    """J S = 0, rank S = m, and Ṡ equals the finite-difference derivative along q̇ = S ν."""
    rng = np.random.default_rng(13)
    for _ in range(N_SAMPLES):
        q, nu = random_state(robot, rng)
        J, S = robot.constraint_jacobian(q), robot.null_space(q)
        assert J.shape == (robot.base_model.n_constraints, robot.nv)
        assert S.shape == (robot.nv, robot.n_reduced)
        np.testing.assert_allclose(J @ S, 0, atol=1e-14)
        assert np.linalg.matrix_rank(S) == robot.n_reduced
        assert robot.n_reduced == robot.nv - J.shape[0]
        if J.shape[0]:
            assert np.linalg.matrix_rank(J) == J.shape[0]
        qdot = S @ nu
        np.testing.assert_allclose(robot.null_space_dot(q, nu),
                                   _fd(robot.null_space, q, qdot), atol=1e-7)


def test_reduced_skew_symmetry(robot):
    """d/dt(SᵀMS) − 2(SᵀMṠ + SᵀCS) is skew along q̇ = S ν."""
    rng = np.random.default_rng(14)
    for _ in range(N_SAMPLES):
        q, nu = random_state(robot, rng)
        red = robot.reduced(q, nu)
        qdot = red.S @ nu

        def Mbar(x):
            S = robot.null_space(x)
            return S.T @ robot.mass_matrix(x) @ S

        N = _fd(Mbar, q, qdot) - 2 * red.C
        scale = max(1.0, np.abs(red.M).max() * max(1.0, np.abs(nu).max()))
        np.testing.assert_allclose(N + N.T, 0, atol=1e-6 * scale)
        assert np.linalg.eigvalsh(red.M)[0] > 0


def test_reduced_dynamics_equals_lagrange_multiplier_solution(robot):
    """ν̇ from the projection vs Pinocchio's KKT forward dynamics with J(q), drift J̇ q̇."""
    rng = np.random.default_rng(15)
    data = robot.model.createData()
    for _ in range(N_SAMPLES):
        q, nu = random_state(robot, rng)
        tau = 5.0 * rng.standard_normal(robot.n_inputs)
        S, Sd = robot.null_space(q), robot.null_space_dot(q, nu)
        v = S @ nu
        J = robot.constraint_jacobian(q)
        nud = mmrbd.reduced_acceleration(robot, q, nu, tau)
        qdd_reduced = S @ nud + Sd @ nu
        tau_gen = robot.input_matrix(q) @ tau - robot.spring_forces(q) + robot.damping_forces(v)
        if J.shape[0] == 0:
            qdd_kkt = pin.aba(robot.model, data, q, v, tau_gen)
            lam_kkt = np.zeros(0)
        else:
            eps = 1e-6
            Jdot = (robot.constraint_jacobian(q + eps * v) -
                    robot.constraint_jacobian(q - eps * v)) / (2 * eps)
            qdd_kkt = pin.forwardDynamics(robot.model, data, q, v, tau_gen, J, Jdot @ v)
            lam_kkt = np.array(data.lambda_c)
        scale = max(1.0, np.abs(qdd_kkt).max())
        np.testing.assert_allclose(qdd_reduced, qdd_kkt, atol=1e-6 * scale)
        lam = mmrbd.constraint_force(robot, q, nu, tau)
        np.testing.assert_allclose(lam, lam_kkt, atol=1e-6 * np.abs(lam_kkt).max(initial=1.0))


def test_scaling_all_masses_scales_the_mass_matrix(dongxu):
    """M is linear in the inertial parameters: scaling every body by s scales M and G by s."""
    heavy = dongxu.with_parameters(masses=1.2)
    q = np.array([0.3, -0.2, 0.5, 0.4, -0.3, 0.9])
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.2 * dongxu.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(heavy.gravity(q), 1.2 * dongxu.gravity(q), rtol=1e-12, atol=1e-12)
    one = dongxu.with_parameters(masses={"link3": 1.15})
    assert sum(one.link_masses().values()) - sum(dongxu.link_masses().values()) == \
        pytest.approx(0.15 * 1.5)
    assert dongxu.link_masses()["link3"] == 1.5  # the original is unchanged


@pytest.mark.parametrize("name", ["gpi", "dongxu", "carlike"])
def test_energy_balance_unforced(name, request):
    """No input, no friction: springs and gravity only ⇒ energy constant (RK4, dt = 1 ms)."""
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(16)
    q0, nu0 = random_state(robot, rng, scale=0.5)
    res = mmrbd.simulate(robot, lambda t, q, nu: np.zeros(robot.n_inputs), q0, nu0, 3.0, 1e-3)
    E = np.array([robot.energy(q, robot.velocity(q, nu)) for q, nu in zip(res.q, res.nu)])
    scale = max(1.0, np.abs(E).max())
    assert np.ptp(E) < 1e-7 * scale
    # the constraint holds along the run
    drift = max(np.abs(robot.constraint_jacobian(q) @ robot.velocity(q, nu)).max()
                for q, nu in zip(res.q[::50], res.nu[::50]))
    assert drift < 1e-12


def test_energy_balance_with_inputs_and_damping(gpi):
    """dE/dt = (B τ − D q̇)ᵀ q̇: the work of the inputs and dampers equals the energy change."""
    robot = gpi.with_passive({"theta2": mmrbd.PassiveJoint(stiffness=1.0, damping=0.3)})
    tau = np.array([0.4, -0.1, 0.2])
    res = mmrbd.simulate(robot, lambda t, q, nu: tau, np.zeros(5),
                         np.array([0.2, 0.1, 0.3, 0.5]), 2.0, 1e-3)
    qd = np.array([robot.velocity(q, nu) for q, nu in zip(res.q, res.nu)])
    power = np.array([(robot.input_matrix(q) @ tau + robot.damping_forces(v)) @ v
                      for q, v in zip(res.q, qd)])
    work = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))
    E = np.array([robot.energy(q, v) for q, v in zip(res.q, qd)])
    assert abs(work) > 0.1  # the check is not vacuous
    assert E[-1] - E[0] == pytest.approx(work, abs=1e-5)
