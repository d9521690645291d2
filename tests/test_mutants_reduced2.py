"""mmrbd.reduced's remaining public paths against oracles that do not share their formulas.

The oracle is the KKT (Lagrange-multiplier) solution of the full constrained equations

    [M  −Jᵀ] [q̈]   [B τ + f − (C q̇ + G) − K (q − q_rest) − D q̇]
    [J   0 ] [λ] = [−J̇ q̇                                       ]

(M, C q̇ + G, J, B from the robot's own full-model accessors; J̇ q̇ by central differences), the
gradient of the potential energy (Ḡ = Tᵀ ∇V), and M̄̇ − 2 C̄ skew-symmetric. Covered here:
:meth:`ReducedDynamics.acceleration` (the public method), the terms in a basis T ≠ S
(:class:`ProjectedDynamics` with a :class:`Basis`), :func:`reduced_inverse_dynamics`,
:func:`constraint_force`, and the evaluator of a robot that offers none.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import mmrbd
from mmrbd.reduced import ProjectedDynamics

from .test_mutants_reduced import REST, D, H, K, _along, damped_robots

A = np.array([[2.0, 0.5], [-0.3, 1.5]])  # invertible base block of the basis T = S blkdiag(A, I)


@pytest.fixture(scope="module")
def robots():
    return damped_robots()


def _passive(robot, joint, q, qd):
    """K (q − rest) + D q̇ on the passive joint, zero elsewhere (nv,)."""
    out = np.zeros(robot.nv)
    i = robot.velocity_names.index(joint)
    out[i] = K * (q[i] - REST) + D * qd[i]
    return out


def _kkt(robot, joint, q, qd, tau, f):
    """(q̈ (nv,), λ (k,)) of the full constrained equations (module docstring)."""
    nv = robot.nv
    J = robot.constraint_jacobian(q)
    k = J.shape[0]
    M = robot.mass_matrix(q)
    lhs = np.block([[M, -J.T], [J, np.zeros((k, k))]])
    rhs = np.r_[robot.input_matrix(q) @ tau + f - robot.nonlinear_effects(q, qd)
                - _passive(robot, joint, q, qd), -_along(robot.constraint_jacobian, q, qd) @ qd]
    sol = np.linalg.solve(lhs, rhs)
    return sol[:nv], sol[nv:]


def _samples(robot, seed, n=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (robot.neutral() + rng.uniform(-1, 1, robot.nq), rng.standard_normal(robot.n_reduced),
               rng.standard_normal(robot.n_inputs), rng.standard_normal(robot.nv))


def _tol(x):
    return 1e-7 * max(1.0, float(np.abs(x).max()))


@pytest.mark.parametrize("name", ["dongxu", "gpi"])
def test_reduced_dynamics_acceleration_is_the_kkt_solution(robots, name):
    """ReducedDynamics.acceleration(ν, τ, f̄) with f̄ = Sᵀ (f − D q̇): the damper is not in the
    terms, so it goes in f̄ (the method's docstring); without f̄ the answer differs by M̄⁻¹ f̄."""
    robot, joint = robots[name]
    i = robot.velocity_names.index(joint)
    for q, nu, tau, f in _samples(robot, 21):
        rd = robot.reduced(q, nu)
        S = robot.null_space(q)
        qd = S @ nu
        damper = np.zeros(robot.nv)
        damper[i] = D * qd[i]
        f_red = S.T @ (f - damper)
        nud = rd.acceleration(list(nu), list(tau), list(f_red))  # array-likes are accepted
        qdd = S @ nud + _along(robot.null_space, q, qd) @ nu
        want, _ = _kkt(robot, joint, q, qd, tau, f)
        np.testing.assert_allclose(qdd, want, atol=_tol(want))
        # f_reduced=None is f̄ = 0: the KKT solution for f = D q̇ (cancelling the damper)
        want0, _ = _kkt(robot, joint, q, qd, tau, damper)
        qdd0 = S @ rd.acceleration(nu, tau) + _along(robot.null_space, q, qd) @ nu
        np.testing.assert_allclose(qdd0, want0, atol=_tol(want0))
        assert np.abs(qdd0 - qdd).max() > 1e-3


class _Scaled:
    """The basis T = S(q) blkdiag(A, I): w = blkdiag(A, I)⁻¹ ν, Ṫ = Ṡ blkdiag(A, I)."""

    def __init__(self, robot):
        self.robot, self.columns = robot, robot.n_reduced
        self.P = np.eye(robot.n_reduced)
        self.P[:2, :2] = A

    def fill(self, q, nu, T, Td):
        T[:] = self.robot.null_space(q) @ self.P
        Td[:] = _along(self.robot.null_space, q, self.robot.null_space(q) @ nu) @ self.P

    def coordinates(self, q, nu):
        return np.linalg.solve(self.P, nu)


@pytest.mark.parametrize("name", ["dongxu", "gpi"])
def test_terms_in_another_basis(robots, name):
    """T = S P: M̄ = Tᵀ M T, B̄ = Tᵀ B, Ḡ = Tᵀ ∇V (springs included), M̄ ẇ + C̄ w + Ḡ
    + Tᵀ D q̇ = B̄ τ + Tᵀ f at the KKT q̈ (ẇ = P⁻¹ S⁺ (q̈ − Ṡ ν) = P⁻¹ ν̇), M̄̇ − 2 C̄ skew."""
    robot, joint = robots[name]
    basis = _Scaled(robot)
    ev = ProjectedDynamics(robot, basis)
    for q, nu, tau, f in _samples(robot, 22):
        rd = ev.terms(q, nu)
        T = robot.null_space(q) @ basis.P
        qd = T @ basis.coordinates(q, nu)
        np.testing.assert_allclose(qd, robot.null_space(q) @ nu, atol=1e-12)
        np.testing.assert_allclose(rd.S, T, atol=1e-12)
        np.testing.assert_allclose(rd.M, T.T @ robot.mass_matrix(q) @ T, atol=1e-9)
        np.testing.assert_allclose(rd.B, T.T @ robot.input_matrix(q), atol=1e-12)
        grad = np.array([(robot.potential_energy(q + H * e) - robot.potential_energy(q - H * e))
                         / (2 * H) for e in np.eye(robot.nq)])
        np.testing.assert_allclose(rd.G, T.T @ grad, atol=1e-6)
        qdd, _ = _kkt(robot, joint, q, qd, tau, f)
        nud = np.linalg.lstsq(robot.null_space(q),
                              qdd - _along(robot.null_space, q, qd) @ nu, rcond=None)[0]
        wd, w = np.linalg.solve(basis.P, nud), basis.coordinates(q, nu)
        damper = _passive(robot, joint, q, qd) - _passive(robot, joint, q, 0 * qd)
        lhs = rd.M @ wd + rd.C @ w + rd.G + T.T @ damper
        np.testing.assert_allclose(lhs, rd.B @ tau + T.T @ f, atol=1e-6)
        # the evaluator's own hot path and inverse in this basis, against the same solution
        v, gen = ev.applied(q, nu, tau)
        np.testing.assert_allclose(v, qd, atol=1e-12)
        np.testing.assert_allclose(ev.acceleration(q, v, gen + f), wd, atol=1e-6)
        np.testing.assert_allclose(ev.inverse(q, nu, wd), rd.B @ tau + T.T @ f, atol=1e-6)
        # M̄̇ − 2 C̄ skew-symmetric (M̄̇ along q̇ = T w by central differences)
        Mbar = lambda x: (robot.null_space(x) @ basis.P).T @ robot.mass_matrix(x) @ (  # noqa: E731
            robot.null_space(x) @ basis.P)
        N = _along(Mbar, q, qd) - 2 * rd.C
        np.testing.assert_allclose(N + N.T, 0, atol=1e-6)


@pytest.mark.parametrize("name", ["dongxu", "gpi"])
def test_inverse_dynamics_and_constraint_force_are_the_kkt_solution(robots, name):
    """reduced_inverse_dynamics(ν̇_KKT) = Sᵀ (B τ + f) (damper and spring included on the left),
    and constraint_force = the KKT multiplier λ."""
    robot, joint = robots[name]
    for q, nu, tau, f in _samples(robot, 23):
        S = robot.null_space(q)
        qd = S @ nu
        qdd, lam = _kkt(robot, joint, q, qd, tau, f)
        nud = np.linalg.lstsq(S, qdd - _along(robot.null_space, q, qd) @ nu, rcond=None)[0]
        got = mmrbd.reduced_inverse_dynamics(robot, q, nu, nud)
        np.testing.assert_allclose(got, S.T @ (robot.input_matrix(q) @ tau + f), atol=1e-6)
        np.testing.assert_allclose(mmrbd.constraint_force(robot, q, nu, tau, f), lam,
                                   atol=_tol(lam))
        _, lam0 = _kkt(robot, joint, q, qd, tau, np.zeros(robot.nv))
        np.testing.assert_allclose(mmrbd.constraint_force(robot, q, nu, tau), lam0,
                                   atol=_tol(lam0))
        assert lam.size and np.abs(lam).max() > 1e-3


def test_differential_drive_constraint_force_is_lateral(robots):
    """λ is the ground's lateral force at the axle along (sin θ, −cos θ): a base that moves
    straight with no turn at θ gets Jᵀ λ = λ (sin θ, −cos θ, 0) (the docstring's claim)."""
    robot, joint = robots["dongxu"]
    q = robot.neutral()
    q[2] = 0.7
    nu = np.zeros(robot.n_reduced)
    nu[1] = 1.5  # turning in place: the centripetal force of an off-axle mass is lateral
    tau = np.zeros(robot.n_inputs)
    lam = mmrbd.constraint_force(robot, q, nu, tau)
    _, want = _kkt(robot, joint, q, robot.null_space(q) @ nu, tau, np.zeros(robot.nv))
    np.testing.assert_allclose(lam, want, atol=_tol(want))
    J = robot.constraint_jacobian(q)
    np.testing.assert_allclose(J[0, :3], [np.sin(0.7), -np.cos(0.7), 0.0], atol=1e-12)


def test_holonomic_base_has_no_constraint_force():
    robot = mmrbd.load_paper_robot("rigatos", geometry=False)
    lam = mmrbd.constraint_force(robot, robot.neutral(), np.ones(robot.n_reduced),
                                 np.ones(robot.n_inputs))
    assert lam.shape == (0,)


class _NoEvaluator:
    """A Mechanism without ``projected_dynamics``: the public functions build their own."""

    def __init__(self, robot):
        self._robot = robot

    def __getattr__(self, name: str) -> Any:
        if name == "projected_dynamics":
            raise AttributeError(name)
        return getattr(self._robot, name)


def test_a_mechanism_without_an_evaluator(robots):
    robot, joint = robots["dongxu"]
    mech = _NoEvaluator(robot)
    for q, nu, tau, f in _samples(robot, 24, n=1):
        S = robot.null_space(q)
        qd = S @ nu
        qdd, lam = _kkt(robot, joint, q, qd, tau, f)
        nud = mmrbd.reduced_acceleration(mech, q, nu, tau, f)
        np.testing.assert_allclose(S @ nud + _along(robot.null_space, q, qd) @ nu, qdd,
                                   atol=_tol(qdd))
        np.testing.assert_allclose(mmrbd.reduced_inverse_dynamics(mech, q, nu, nud),
                                   S.T @ (robot.input_matrix(q) @ tau + f), atol=1e-6)
        np.testing.assert_allclose(mmrbd.constraint_force(mech, q, nu, tau, f), lam,
                                   atol=_tol(lam))
        rd = mmrbd.reduced_dynamics(mech, q, nu)
        np.testing.assert_allclose(rd.M, S.T @ robot.mass_matrix(q) @ S, atol=1e-9)


def test_bad_arguments_are_named(robots):
    robot, _ = robots["dongxu"]
    q, nu, tau = robot.neutral(), np.zeros(5), np.zeros(robot.n_inputs)
    for fn, args, name, shape in [
        (mmrbd.reduced_acceleration, (q, nu, tau, np.zeros(2)), "f", "(6,)"),
        (mmrbd.constraint_force, (q, nu, tau, np.zeros(2)), "f", "(6,)"),
        (mmrbd.reduced_inverse_dynamics, (q, nu, np.zeros(2)), "nudot", "(5,)"),
    ]:
        with pytest.raises(mmrbd.ShapeError) as info:
            fn(robot, *args)
        assert str(info.value).startswith(f"{name} must have shape {shape}, received")


class _Counting(_NoEvaluator):
    """A Mechanism whose own evaluator is counted: the public functions must use it."""

    def __init__(self, robot):
        super().__init__(robot)
        self.calls = 0

    def __getattr__(self, name: str) -> Any:
        if name == "projected_dynamics":
            def get():
                self.calls += 1
                return self._robot.projected_dynamics()
            return get
        return getattr(self._robot, name)


def test_the_robots_own_evaluator_is_used(robots):
    robot, _ = robots["dongxu"]
    mech = _Counting(robot)
    q, nu, tau = robot.neutral(), np.ones(5), np.ones(robot.n_inputs)
    mmrbd.reduced_acceleration(mech, q, nu, tau)
    mmrbd.reduced_inverse_dynamics(mech, q, nu, nu)
    mmrbd.constraint_force(mech, q, nu, tau)
    assert mech.calls == 3


@pytest.mark.parametrize("name", ["dongxu", "gpi"])
@pytest.mark.parametrize("scaled", [False, True])
def test_mass_bias_is_the_terms_without_the_coriolis_matrix(robots, name, scaled):
    """ProjectedDynamics.mass_bias (one CRBA, one RNEA) against the full terms' M̄, C̄ w + Ḡ,
    B̄ (to round-off) and against the full model's accessors: Tᵀ (M Ṫ w + n(q, q̇) + K (q −
    rest)), n = C q̇ + G (springs in, damper out, as in terms())."""
    robot, joint = robots[name]
    basis = _Scaled(robot) if scaled else None
    ev = ProjectedDynamics(robot, basis)
    for q, nu, _, _ in _samples(robot, 23):
        M, h, B = ev.mass_bias(q, nu)
        rd = ev.terms(q, nu)
        w = nu if basis is None else basis.coordinates(q, nu)
        np.testing.assert_allclose(M, rd.M, rtol=0, atol=1e-13 * np.abs(rd.M).max())
        np.testing.assert_allclose(B, rd.B, rtol=0, atol=1e-14)
        want = rd.C @ w + rd.G
        np.testing.assert_allclose(h, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))
        T, Td = rd.S, rd.Sdot
        qd = T @ w
        spring = _passive(robot, joint, q, 0 * qd)
        oracle = T.T @ (robot.mass_matrix(q) @ Td @ w + robot.nonlinear_effects(q, qd) + spring)
        np.testing.assert_allclose(h, oracle, rtol=0, atol=1e-9 * max(1.0, np.abs(oracle).max()))
        assert np.abs(T.T @ _passive(robot, joint, q, qd) - T.T @ spring).max() > 1e-3
