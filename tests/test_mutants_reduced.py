"""The public reduced acceleration against oracles that do not share its formula: the KKT
(Lagrange-multiplier) solution of the full constrained equations, and the energy balance
Ė = q̇ᵀ (B τ + f) − q̇ᵀ D q̇. Written to kill the mutant that drops the damper term −Sᵀ D q̇ from
``mmrbd.reduced_acceleration`` (all other tests passed with it), and its siblings (spring,
applied force, input map)."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd

K, REST, D = 3.0, 0.2, 0.7  # the passive joint's spring [N m/rad], rest [rad], damper [N m s/rad]
H = 1e-5  # central differences along q̇: error O(H²) ≈ 1e-10


def damped_robots():
    """Dong–Xu robot with joint2 passive, spring and damper of known coefficients, and the GPI
    robot with its passive θ2 given a damper: {name: (robot, passive joint)}."""
    dx = mmrbd.load_paper_robot("dongxu", geometry=False).with_passive(
        {"joint2": mmrbd.PassiveJoint(stiffness=K, rest=REST, damping=D)})
    gpi = mmrbd.load_paper_robot("gpi", geometry=False).with_passive(
        {"theta2": mmrbd.PassiveJoint(stiffness=K, rest=REST, damping=D)})
    return {"dongxu": (dx, "joint2"), "gpi": (gpi, "theta2")}


@pytest.fixture(scope="module")
def damped():
    return damped_robots()


def _along(fn, q, qd):
    """d/dt fn(q) along q̇ (central difference)."""
    return (fn(q + H * qd) - fn(q - H * qd)) / (2 * H)


def _kkt_qddot(robot, joint, q, qd, tau, f):
    """q̈ from [M −Jᵀ; J 0] [q̈; λ] = [B τ + f − (C q̇ + G) − K (q − rest) − D q̇; −J̇ q̇]."""
    nv = robot.nv
    i = robot.velocity_names.index(joint)
    spring_damper = np.zeros(nv)
    spring_damper[i] = K * (q[i] - REST) + D * qd[i]
    J = robot.constraint_jacobian(q)
    k = J.shape[0]
    Jd_qd = _along(robot.constraint_jacobian, q, qd) @ qd
    A = np.block([[robot.mass_matrix(q), -J.T], [J, np.zeros((k, k))]])
    rhs = np.r_[robot.input_matrix(q) @ tau + f - robot.nonlinear_effects(q, qd) - spring_damper,
                -Jd_qd]
    return np.linalg.solve(A, rhs)[:nv]


@pytest.mark.parametrize("name", ["dongxu", "gpi"])
def test_reduced_acceleration_is_the_kkt_solution(damped, name):
    robot, joint = damped[name]
    rng = np.random.default_rng(11)
    for _ in range(4):
        q = robot.neutral() + rng.uniform(-1, 1, robot.nq)
        nu = rng.standard_normal(robot.n_reduced)
        tau = rng.standard_normal(robot.n_inputs)
        f = rng.standard_normal(robot.nv)
        S = robot.null_space(q)
        qd = S @ nu
        nud = mmrbd.reduced_acceleration(robot, q, nu, tau, f)
        qdd = S @ nud + _along(robot.null_space, q, qd) @ nu
        want = _kkt_qddot(robot, joint, q, qd, tau, f)
        np.testing.assert_allclose(qdd, want, atol=1e-7 * max(1.0, np.abs(want).max()))
        # the damper's share is far above that tolerance: the test sees a dropped −D q̇
        i = robot.velocity_names.index(joint)
        assert abs(D * qd[i]) > 1e-3


@pytest.mark.parametrize("name", ["dongxu", "gpi"])
def test_energy_decays_at_the_damper_power(damped, name):
    """τ = 0, f = 0: Ė = −D q̇_j², with Ė = q̇ᵀ M q̈ + ½ q̇ᵀ Ṁ q̇ + dV/dt (Ṁ, dV/dt by central
    differences of M and of the potential energy, springs included)."""
    robot, joint = damped[name]
    i = robot.velocity_names.index(joint)
    rng = np.random.default_rng(12)
    for _ in range(4):
        q = robot.neutral() + rng.uniform(-1, 1, robot.nq)
        nu = rng.standard_normal(robot.n_reduced)
        S = robot.null_space(q)
        qd = S @ nu
        nud = mmrbd.reduced_acceleration(robot, q, nu, np.zeros(robot.n_inputs))
        qdd = S @ nud + _along(robot.null_space, q, qd) @ nu
        Md = _along(robot.mass_matrix, q, qd)
        dV = _along(lambda x: np.array(robot.potential_energy(x)), q, qd)
        Edot = qd @ robot.mass_matrix(q) @ qdd + 0.5 * qd @ Md @ qd + float(dV)
        assert Edot == pytest.approx(-D * qd[i] ** 2, abs=1e-6)
        assert D * qd[i] ** 2 > 1e-3
