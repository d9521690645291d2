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


# ---------------------------------------------------------------- the one evaluator (issue 13)
def _damped(robot: mmrbd.Robot) -> mmrbd.Robot:
    """The robot with its last arm joint passive: spring, rest offset and damper all non-zero."""
    last = robot.arm_joint_names[-1]
    return robot.with_passive({last: mmrbd.PassiveJoint(stiffness=2.0, rest=0.3, damping=0.7)})


def _kkt(robot, data, q, nu, tau, f):
    """q̈, λ from [[M, Jᵀ], [J, 0]] with pin's M and nonLinearEffects; J̇ q̇ by differences."""
    S = robot.null_space(q)
    v = S @ nu
    M = pin.crba(robot.model, data, q)
    h = pin.nonLinearEffects(robot.model, data, q, v)
    K, D = robot.stiffness, robot.damping
    rest = np.zeros(robot.nv)
    rest[-1] = 0.3
    rhs = robot.input_matrix(q) @ tau + f - h - K * (q - rest) - D * v
    J = robot.constraint_jacobian(q)
    k = J.shape[0]
    eps = 1e-6
    Jdot_v = (robot.constraint_jacobian(q + eps * v) - robot.constraint_jacobian(q - eps * v)
              ) @ v / (2 * eps)
    A = np.block([[M, J.T], [J, np.zeros((k, k))]])
    sol = np.linalg.solve(A, np.concatenate((rhs, -Jdot_v)))
    return sol[: robot.nv], -sol[robot.nv:], v   # M q̈ + h + K + D q̇ = B τ + f + Jᵀ λ


@pytest.mark.parametrize("name", ["gpi", "dongxu", "carlike", "rigatos"])
def test_evaluator_against_kkt_with_springs_dampers_and_force(name, request):
    """Every public reduced function (the simulator's one evaluator) against the KKT solution
    on pin's M and nonLinearEffects, with a spring, a rest offset, a damper and an extra f."""
    robot = _damped(request.getfixturevalue(name))
    rng = np.random.default_rng(40)
    data = robot.model.createData()
    for _ in range(8):
        q, nu = random_state(robot, rng)
        tau = 3.0 * rng.standard_normal(robot.n_inputs)
        f = rng.standard_normal(robot.nv)
        qdd, lam, v = _kkt(robot, data, q, nu, tau, f)
        S, Sd = robot.null_space(q), robot.null_space_dot(q, nu)
        nud = mmrbd.reduced_acceleration(robot, q, nu, tau, f)
        scale = max(1.0, np.abs(qdd).max())
        np.testing.assert_allclose(S @ nud + Sd @ nu, qdd, atol=1e-8 * scale)
        np.testing.assert_allclose(mmrbd.constraint_force(robot, q, nu, tau, f), lam,
                                   atol=1e-7 * max(1.0, np.abs(lam).max(initial=0.0)))
        nud_kkt = np.linalg.lstsq(S, qdd - Sd @ nu, rcond=None)[0]
        gen = S.T @ (robot.input_matrix(q) @ tau + f)
        np.testing.assert_allclose(mmrbd.reduced_inverse_dynamics(robot, q, nu, nud_kkt), gen,
                                   atol=1e-8 * max(1.0, np.abs(gen).max()))
        red = robot.reduced(q, nu)  # M̄ ν̇ + C̄ ν + Ḡ = B̄ τ + Sᵀ (f − D q̇)
        lhs = red.M @ nud_kkt + red.C @ nu + red.G
        np.testing.assert_allclose(lhs, red.B @ tau + S.T @ (f - robot.damping * v),
                                   atol=1e-8 * max(1.0, np.abs(lhs).max()))


def test_evaluator_with_a_chained_basis_against_kkt(dongxu):
    """T = Ω (Dong–Xu's chained form): Ωᵀ(M Ω u̇ + (M Ω̇ + C Ω) u + G) = Ωᵀ B τ, with q̈ from
    the KKT solution, u = φ2⁻¹ ν and Ω̇ by finite differences of Ω (not the chain's formula)."""
    from mmrbd.controllers.chained import ThetaChain
    from mmrbd.controllers.dongxu import ChainedBasis, chained_dynamics

    chain, robot = ThetaChain(origin=(0.4, -0.2)), dongxu.with_passive({})
    rng = np.random.default_rng(41)
    data = robot.model.createData()
    basis = ChainedBasis(chain, robot.nv)
    for _ in range(8):
        q, nu = random_state(robot, rng)
        tau = 3.0 * rng.standard_normal(robot.n_inputs)
        qdd, _, v = _kkt(robot, data, q, nu, tau, np.zeros(robot.nv))
        Om = np.zeros((robot.nv, 5))
        basis.fill(q, nu, Om, np.zeros_like(Om))

        def omega(x, nu=nu):
            T = np.zeros((robot.nv, 5))
            basis.fill(x, nu, T, np.zeros_like(T))
            return T

        Omd = _fd(omega, q, v)
        u = np.concatenate((np.linalg.solve(chain.phi2(q[:3]), nu[:2]), nu[2:]))
        np.testing.assert_allclose(Om @ u, v, atol=1e-12)
        ud = np.linalg.lstsq(Om, qdd - Omd @ u, rcond=None)[0]
        M2, C2, G2, B2 = chained_dynamics(robot, chain, q, nu)
        lhs = M2 @ ud + C2 @ u + G2
        np.testing.assert_allclose(lhs, B2 @ tau, atol=1e-6 * max(1.0, np.abs(lhs).max()))


def test_mass_matrix_is_exactly_symmetric(robot):
    """Robot.mass_matrix returns pin's CRBA unchanged: it must hold the full symmetric M."""
    q, _ = random_state(robot, np.random.default_rng(42))
    M = robot.mass_matrix(q)
    np.testing.assert_array_equal(M, M.T)
    assert np.abs(np.tril(M, -1)).max() > 0 or robot.nv == 1


def test_per_thread_data_gives_correct_results_concurrently(dongxu):
    """Two threads on the SAME robot, at different q, switching every µs: each gets its own
    answers (frame placement reads data after a kinematics pass; the evaluator keeps state
    between its two halves), equal to those of single-threaded fresh computations."""
    import sys
    import threading

    robot = _damped(dongxu)
    rng = np.random.default_rng(43)
    states = [random_state(robot, rng) for _ in range(2)]
    tau = np.array([1.0, -0.5, 2.0, 0.3, 0.1])[: robot.n_inputs]
    fresh = mmrbd.load_paper_robot("dongxu", geometry=False)
    fresh = _damped(fresh)
    want = [(fresh.mass_matrix(q), fresh.frame_position(q, fresh.end_effector),
             mmrbd.reduced_acceleration(fresh, q, nu, tau), fresh.reduced(q, nu).C)
            for q, nu in states]
    errors: list[str] = []
    barrier = threading.Barrier(2)

    def work(k: int) -> None:
        q, nu = states[k]
        barrier.wait()
        for _ in range(300):
            got = (robot.mass_matrix(q), robot.frame_position(q, robot.end_effector),
                   mmrbd.reduced_acceleration(robot, q, nu, tau), robot.reduced(q, nu).C)
            for name, a, b in zip(("M", "frame", "nudot", "C"), got, want[k]):
                if not np.array_equal(a, b):
                    errors.append(f"thread {k}: {name} differs by {np.abs(a - b).max():.3g}")
                    return

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join(timeout=120)
    finally:
        sys.setswitchinterval(old)
    assert not errors, errors
    assert robot.local_workspace() is robot.local_workspace()


def test_pickled_robot_builds_its_own_scratch(dongxu):
    """A Robot sent to a worker (pickle) or copied carries no pin.Data of its sender."""
    import copy
    import pickle

    q = dongxu.neutral() + 0.2
    ws = dongxu.local_workspace()
    for other in (pickle.loads(pickle.dumps(dongxu)), copy.deepcopy(dongxu)):
        assert other.local_workspace() is not ws
        assert other.local_workspace().data is not ws.data
        np.testing.assert_array_equal(other.mass_matrix(q), dongxu.mass_matrix(q))


def test_energy_balance_damper_from_its_coefficients(dongxu):
    """dE/dt = (B τ − D q̇)ᵀ q̇ with D taken from the PassiveJoint coefficients (robot.damping),
    not from robot.damping_forces: the simulator's spring/damper path is checked against an
    independent formula."""
    robot = _damped(dongxu)
    tau = np.array([0.6, 0.2, -1.0, 0.5])
    res = mmrbd.simulate(robot, lambda t, q, nu: tau, robot.neutral(),
                         np.array([0.2, 0.1, 0.3, -0.2, 1.0]), 1.5, 1e-3)
    qd = np.array([robot.velocity(q, nu) for q, nu in zip(res.q, res.nu)])
    D = robot.damping
    assert D[-1] == 0.7
    power = np.array([(robot.input_matrix(q) @ tau - D * v) @ v for q, v in zip(res.q, qd)])
    from scipy.integrate import simpson

    damper_work = simpson((D * qd * qd).sum(1), x=res.t)
    work = simpson(power, x=res.t)  # O(dt⁴): the quadrature error is far below the damper's
    E = np.array([robot.energy(q, v) for q, v in zip(res.q, qd)])
    assert damper_work > 0.05  # the damper does measurable work
    assert E[-1] - E[0] == pytest.approx(work, abs=1e-6)
